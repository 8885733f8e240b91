# The SpaceYNet thesis (shared/seeds/001_e209dc5d0f27c904.txt, OCR'd): SpaceYNet v1 / v2 (pose + depth, LSTMs),
# PoseNet and ContextualNet on SfM-labelled robot frames. Citations: section or table, and the line of
# the thesis's text file. Run: python -m posereg protocol spaceynet (--dry-run prints the settings table;
# --paper takes the thesis's own values wherever departures does not keep ours).
thesis: 001_e209dc5d0f27c904.txt
summary: >-
  A robot's route through the rendered room, labelled by SfM (pycolmap in place of VisualSfM), positions
  z-scored (§4.2.2, Eq 4.1); PoseNet, ContextualNet and SpaceYNet v1 / v2 (pose + depth) trained with
  Adam (AMSGrad) at lr 0.00146 (Keras' time-based decay lr / (1 + k t), k = lr / 500 epochs, at --paper; §5.1.1);
  the report's per-axis and accumulated-error figures are the thesis's Figs 5.3 and 5.4. Table 5.1's
  four optimisers are one -S each: train.optimizer=sgd | amsgrad | adadelta | rmsprop (the thesis ran them
  10 epochs on reduced data, SGD with momentum 0.9 and Nesterov, l. 1624-1629). One run stands in for
  the thesis's two experiments, mixed: the robot's route and frame count are LaSER's (§4.2.2, l. 1396-1416:
  a Turtlebot's 17,483 frames labelled by odometry), the SfM labelling is RGB-D Scenes v2's (§4.2.1,
  l. 1355-1392: 14 scenes, 11,422 images, labels by VisualSfM), and the claims compare with both (SpaceYNet
  v1 against PoseNet: Fig 5.2 on RGB-D Scenes v2, Fig 5.8 on LaSER; v2 against v1: Fig 5.19 on LaSER).
tables: [Table 5.1, Figure 5.2, Figure 5.8, Figure 5.19]
set:
  - "seeds=[0,1,2,3,4]"                      # five training seeds: at three, v2 vs v1's seeds were most of its error and its plan asked for 5 (README "Claims and several seeds")
  - capture.room.trajectory=robot
  - sfm.labels=sfm
  - standardize.method=zscore
  - train.target=quaternion
  - train.optimizer=amsgrad
  - train.lr_schedule=cosine                 # departures: train.lr_schedule (--paper: the thesis's time decay)
  - train.lr=0.00146
  - train.lr_decay=0.00000292
  - models.posenet.lr=0.0003                 # the LRN baseline keeps its own rate (departures: train.lr)
  - +models.spaceynet_v2.sequence_window=3   # v2's LSTMs over consecutive frames, as ContextualNet (§4.4, Figs 5.17-5.20)
  - models.spaceynet_v2.epochs=20            # three frames a sample; 20 epochs cost about 1.7x the single-image 60
  - +models.posenet.epochs=42                # the CPU epochs of this file's runs, fixed here, not the default run's
  - +models.posenet_bn.epochs=42
  - models.spaceynet_v1.epochs=40
  - models.contextualnet.epochs=10
  - ~models.posenet_bn_scaled_l2
  - ~models.posenet_bn_l1
  - ~models.posenet_bn_scaled_l1
  - ~models.posenet_bn_large
  - ~models.posenet_bn_l1_large
  - ~models.posenet_bn_nodropout
  - ~models.posecap
  - ~models.posecap_split
  - ~models.emposecap
  - report.headline=spaceynet_v2           # the thesis's own model leads the report's conclusion
  - "report.visualize=[{variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}]"
thesis_settings:
  capture.source: {value: "the LaSER robot tour (Turtlebot 2, Kinect RGB-D)", cite: "§4.2.2 (l. 1396-1404)"}
  capture.room.trajectory: {value: robot, cite: "§4.2.2 (l. 1414-1416): the robot on a flat surface, z constant"}
  capture.room.frames: {value: 17483, cite: "§4.2.2 (l. 1406-1407): LaSER's 17483 RGB and 17483 depth images (RGB-D Scenes v2 has 11422, l. 1356)"}
  sfm.labels: {value: "wheel odometry and gyroscope through an EKF", cite: "§4.2.2 (l. 1404), §5.1.3 (l. 1898)"}
  standardize.method: {value: zscore, cite: "§4.2.2, Eq 4.1 (l. 1416-1428), §5.1.1 (l. 1656)"}
  split.train_fraction: {value: 0.7, cite: "§5.1.1 (l. 1657)"}
  split.strategy: {value: null, cite: "§5.1.1 (l. 1657): 70 % / 30 %, how not stated"}
  train.image_size: {value: 256, cite: "§4.2 (l. 1343)"}
  train.target: {value: quaternion, cite: "§4.3.2 (l. 1546-1549): position and quaternion (W, P, Q, R)"}
  loss: {value: l2, cite: "§4.3.2, Eq 4.3 (l. 1553-1557): the mean squares of position and quaternion"}
  train.beta: {value: null, cite: "§4.3.2 (l. 1555): β of Eq 4.3, its value not given"}
  train.optimizer: {value: amsgrad, cite: "§4.3 (l. 1473-1477), Table 5.1 note (l. 1629): Adam with AMSGrad, at a rate whose exponent the OCR lost ('10~*')"}
  train.lr: {value: 0.00146, cite: "§5.1.1 (l. 1678)"}
  train.lr_schedule: {value: time, cite: "§5.1.1 (l. 1675-1678) with Keras 2.0 (§4.1, l. 1291): lr / (1 + k t)"}
  train.lr_decay: {value: 0.00000292, cite: "§5.1.1 (l. 1675-1678): k = learning_rate / epochs = 0.00146 / 500"}
  train.warmup_steps: {value: 0, cite: "§5.1.1 (l. 1675-1678): lr / (1 + k t) from the first step"}
  train.batch_size: {value: null, cite: "§4.3 (l. 1477): mini-batches, no size"}
  train.epochs: {value: 500, cite: "§5.1.1 (l. 1673); Table 5.1's optimiser test ran 10 epochs on less data (l. 1624-1626)"}
  train.patience: {value: 30, cite: "§5.1.1 (l. 1673, 1678): stops if the validation cost does not fall for 30 epochs"}
  train.validation_fraction: {value: "a share of the 70 %, not sized", cite: "§5.1.1 (l. 1657-1661)"}
  models.contextualnet.lstm_sizes: {value: [512, 50], cite: "§2.2.5.2 (l. 983-985)"}
  models.*.sequence_window: {value: null, cite: "§2.2.5.2 (l. 981), §5.1.3.2 (l. 1940): no window length"}
  models.spaceynet_v1.partition_dropout: {value: 0.3, cite: "§4.3 (l. 1481)"}
  models.spaceynet_v2.partition_dropout: {value: 0.3, cite: "§4.3 (l. 1481)"}
  models.*.base_width: {value: 32, cite: "§4.3 (l. 1440): 'less than half neurons number' of U-Net: U-Net's 64 to 1024 filters halved (models/spaceynet.py; 64 is Ronneberger et al.'s, not in this text)"}
  models.spaceynet_v2.lstm_hidden: {value: [512, 50], cite: "§4.4 (l. 1584): v2 'similar to ContextualNet', whose two LSTMs have 512 and 50 cells (§2.2.5.2, l. 983-985); §4.3 (l. 1443) gives no sizes"}
  models.*.depth_weight: {value: null, cite: "§4.3.1, Eq 4.2 (l. 1519-1522): α not given"}
departures:
  capture.source:
    why: the robot tour is not public; a rendered room on a robot's planar route (yaw only, constant height) stands in
    keep: true
  capture.room.frames:
    why: 200 frames (140 training) so that five variants at five training seeds fit the CPU
  sfm.labels:
    why: >-
      pycolmap SfM labels the route, in place of LaSER's odometry: the SfM labelling is the thesis's for
      RGB-D Scenes v2 (§4.2.1, l. 1389-1392; §5.1.1, l. 1651-1653), odometry is not simulated, and so this
      one run mixes the two experiments (summary)
    keep: true
  train.image_size: 64 px inputs for the CPU budget
  models.*.base_width: 8, a quarter of the thesis's widths, for the CPU budget (a scaling of both SpaceYNets alike)
  models.spaceynet_v2.lstm_hidden: "[128, 50] for the CPU budget: 128 cells over 8-wide features (the thesis's 512 at --paper)"
  train.lr: the LRN PoseNet keeps its 3e-4 (at 1e-3 most of its ReLUs die in the first steps; README, Learning on the default run)
  train.lr_schedule: >-
    cosine to 0 over the CPU's epochs: at a near-constant rate (k t is 0.0006 at the end) the last
    iterate lands where the noise puts it; ContextualNet reached 0.23x chance in position at 10 epochs and
    0.56x at 20 (one training seed; 0.38x with plain Adam), 0.20x / 0.09x in rotation under cosine
  train.warmup_steps: the default run's 30-step warm-up, with the cosine schedule
  train.epochs: for the CPU budget (the PoseNet rows 42, ContextualNet 10, SpaceYNet v1 40, v2 20 of three-frame windows)
  train.patience: no early stopping at the CPU's epochs, which end before a plateau
  train.validation_fraction:
    why: no validation slice at the CPU scale (no early stopping); --paper holds out 10 % of the training 70 %
    paper: 0.1
  models.spaceynet_v1.partition_dropout: at the thesis's 30 % the unnormalised encoder does not learn within the CPU's epochs (README, Learning on the default run)
  models.spaceynet_v2.partition_dropout: as SpaceYNet v1
fixed:
  - what: SGD's momentum (Table 5.1's -S train.optimizer=sgd)
    thesis: momentum 0.9, Nesterov
    cite: "Table 5.1 note (l. 1628)"
    ours: momentum 0.9, Nesterov (training.py)
    why: the same; no setting changes it
  - what: pixels
    thesis: "[0, 1]"
    cite: "§4.2 (l. 1344)"
    ours: x / 255 - 0.5, over 0.25
    why: one centring for every network (data.PIXEL_MEAN); the unnormalised SpaceYNet and the LRN PoseNet do not learn on [0, 1] pixels
  - what: the robot's height
    thesis: z not considered
    cite: "§4.2.2 (l. 1415), §5.1.3.1 (l. 1869)"
    ours: centred, not scaled, and not judged (standardize.min_relative_spread)
    why: the same; SfM's z is label error on a planar route
