# Seed 001 (001_e209dc5d0f27c904.txt): SfM-labelled robot frames; SpaceYNet v1 / v2, PoseNet, ContextualNet.
# Run: python -m posereg protocol seed001   (README "Seed protocols"; --paper for §5.1.1's 500 epochs)
seed: 001_e209dc5d0f27c904.txt
summary: >-
  A robot's route through the rendered room, labelled by SfM (pycolmap in place of VisualSfM), poses
  z-scored (§4.2, Eq 4.1); PoseNet, ContextualNet and SpaceYNet v1 / v2 (pose + depth) trained with
  Keras' time-based decay lr / (1 + k t), lr 0.00146 and k = lr / epochs (§5.1.1); the report's
  per-axis and accumulated-error figures are the seed's Figs 5.3 and 5.4.
tables: [Table 5.1, Figure 5.2, Figure 5.8, Figure 5.19]
set:
  - "seeds=[0,1,2]"                          # three training seeds: the claims' verdicts count training variation (README "Claims")
  - capture.trajectory=robot
  - sfm.labels=sfm
  - standardize.method=zscore
  - train.target=quaternion
  - train.lr_schedule=time                   # §5.1.1
  - train.lr=0.00146
  - train.lr_decay=0.00000695                # k = lr / epochs over 210 steps a run (42 epochs of 5 steps)
  - +models.spaceynet_v2.sequence_window=3   # v2's LSTMs over consecutive frames, as ContextualNet (§4.4, Figs 5.17-5.20)
  - models.spaceynet_v2.epochs=20            # three frames a sample; 20 epochs cost about 1.7x the single-image 60
  - ~models.posenet_bn_scaled_l2
  - ~models.posenet_bn_l1
  - ~models.posenet_bn_scaled_l1
  - ~models.posenet_bn_large
  - ~models.posenet_bn_l1_large
  - ~models.posenet_bn_nodropout
  - ~models.posecap
  - ~models.posecap_split
  - ~models.emposecap
  - "report.visualize=[{variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}]"
paper:                                       # §5.1.1: 500 epochs, stop after 30 without validation gain
  - capture.frames=1000
  - image.size=256
  - train.image_size=256
  - train.epochs=500
  - models.contextualnet.epochs=500
  - models.spaceynet_v1.epochs=500
  - models.spaceynet_v2.epochs=500
  - models.spaceynet_v1.base_width=32
  - models.spaceynet_v2.base_width=32
  - train.lr_decay=0.00000292
  - train.validation_fraction=0.1
  - train.patience=30
  - "seeds=[0,1,2,3,4]"
departures: >-
  The LaSER lab's robot tour (RGB-D, odometry) is a rendered room with a robot trajectory; SpaceYNet's
  widths are a quarter of the seed's (base_width 8) and its partition dropout is 0 (README, Learning on
  the default run: at the seed's 30 % the unnormalised encoder does not learn); posenet_bn stays beside
  the LRN PoseNet as the normalised reference, and the LRN PoseNet keeps its lr of 3e-4 (at 1e-3 most of
  its ReLUs die in the first steps; README, Learning on the default run). Table 5.1's four optimisers are one -S each
  (train.optimizer=amsgrad | adam | sgd | rmsprop).
