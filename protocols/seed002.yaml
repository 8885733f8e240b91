# Seed 002 (002_51661b95ac548bb7.txt): capsule networks for camera pose (dynamic and EM routing).
# Run: python -m posereg protocol seed002   (README "Seed protocols"; --paper for the seed's schedules)
seed: 002_51661b95ac548bb7.txt
summary: >-
  PoseCap (dynamic routing), Caps-Pos-Net + Caps-Ori-Net and EMPoseCap beside PoseNet on the rendered
  room, with the seed's beta-loss ||x - x'|| + beta ||q - q'/||q'|| || (§3.3), random 48 px crops of
  56 px images (loadSize 56 -> fineSize 48) and EMPoseCap's piecewise-constant schedule (Table A.2),
  scaled to the CPU's epochs.
tables: [Table 4.4, Table 4.5, Table 4.6, Table A.3]
set:
  - "seeds=[0,1,2]"                          # three training seeds: the claims' verdicts count training variation (README "Claims")
  - loss=posenet                             # §3.3's beta-loss for every variant
  - train.beta=1.0                           # positions z-scored: beta 1 weighs the two terms alike here
  - +models.posecap.random_crop=8            # loadSize 56 -> fineSize 48
  - ~models.posecap_split                    # Table 4.5: Caps-Pos-Net and Caps-Ori-Net trained apart, scored together
  - "+models.caps_pos={arch: posecap_split, part: position, beta: 0.0, conv_channels: 64, primary_types: 8, image_size: 48, input_size: 48, random_crop: 8, epochs: 40}"
  - "+models.caps_ori={arch: posecap_split, part: rotation, beta: 500.0, conv_channels: 64, primary_types: 8, image_size: 48, input_size: 48, random_crop: 8, epochs: 40}"
  - "+combine.posecap_split={position: caps_pos, rotation: caps_ori}"
  - +models.emposecap.lr_schedule=piecewise   # Table A.2: 0.001 / 1e-4 / 5e-5 for 250 / 100 / 100 epochs
  - "+models.emposecap.lr_steps=[[14, 0.01], [6, 0.001], [4, 0.0005]]"
  - ~models.posenet_bn_scaled_l2
  - ~models.posenet_bn_l1
  - ~models.posenet_bn_scaled_l1
  - ~models.posenet_bn_large
  - ~models.posenet_bn_l1_large
  - ~models.posenet_bn_nodropout
  - ~models.contextualnet
  - ~models.spaceynet_v1
  - ~models.spaceynet_v2
paper:                                       # Tables 3.1, 4.5, A.1, A.2
  - models.posecap.conv_channels=256
  - models.posecap.primary_types=32
  - models.caps_pos.conv_channels=256
  - models.caps_pos.primary_types=32
  - models.caps_ori.conv_channels=256
  - models.caps_ori.primary_types=32
  - models.posecap.epochs=320
  - models.caps_pos.epochs=320               # Table 4.5's best epochs
  - models.caps_ori.epochs=860
  - models.emposecap.primary_types=32
  - models.emposecap.convcaps1_types=32
  - models.emposecap.convcaps2_types=32
  - models.emposecap.image_size=48
  - models.emposecap.routing_iterations=3
  - "models.emposecap.lr_steps=[[250, 0.001], [100, 0.0001], [100, 0.00005]]"
  - models.emposecap.epochs=450
  - "seeds=[0,1,2,3,4]"
departures: >-
  Caps-Pos-Net and Caps-Ori-Net train apart as in Table 4.5 (beta 0 and 500), at the same 40 epochs on
  the CPU (the paper scale takes the seed's best epochs, 320 and 860). The small-NORB task is not a 2-D azimuth /
  elevation regression here: the turntable source (-S capture.source=turntable) gives a 7-D pose, whose
  azimuth and elevation errors the report adds. The positions are z-scored, so the seed's x100 output
  scale of the positions is the output_scale option's [3, 3, 3, 2, 2, 2, 2]. EMPoseCap's lr is 10x
  the seed's (at 1e-3 it stays at chance in the CPU budget) and its activation costs are normalised
  across parents (relative_cost: true; false is Eq A.5 as written).
