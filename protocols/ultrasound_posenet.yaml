# The Ultrasound PoseNet thesis (shared/seeds/000_61db34d65fb79272.txt): PoseNet / GoogLeNet regressing a
# hand-held ultrasound probe's pose from one B-mode frame. Citations: section or table, and the line
# of the thesis's text file. Run: python -m posereg protocol ultrasound_posenet (--dry-run prints the settings
# table; --paper takes the thesis's own values wherever departures does not keep ours).
thesis: 000_61db34d65fb79272.txt
summary: >-
  The eight PoseNet rows of Table 3.2 on the simulated forearm ultrasound, regressing the thesis's 6-D
  target (position in raw cm, x, y, z rotations in degrees) with its losses as written (plain L2 weighs
  every element alike, the scaled rows 1 / range, every row at one rate), and scored as the thesis
  scored (% within 1 cm, 2 cm, 10 deg, the angle on the Euclidean distance of the Euler angles). A plain
  row that stays near chance on raw cm and degrees is the thesis's own setting, whose plain rows were
  poor (Table 3.2, l. 248-250). For Tables 4.1 / 4.2 add -S capture.ultrasound.preset=phantom or -S
  capture.ultrasound.preset=forearm_1axis.
tables: [Table 3.2, Chapter 3 text, Table 4.1, Table 4.2]
set:
  - "seeds=[0,1,2,3]"                        # four training seeds: at three, BN + L1 vs LRN's plan asked for 4, and five would pass the CPU hour (README "Claims and several seeds")
  - capture.source=synthetic_ultrasound
  - capture.ultrasound.preset=forearm
  - standardize.method=none
  - train.target=euler_xyz_deg
  - evaluate.angle_error=euler
  - train.lr_schedule=exponential
  - train.lr_decay=0.00316
  - capture.ultrasound.frames=900            # three times the default's, at the same optimiser steps (departures)
  - train.epochs=15                          # 300 steps of 630 training frames, as the default's 294 of 210
  - train.decay_steps=2389                   # the thesis's decay over this run's 300 steps (departures)
  - ~models.posenet.lr                       # every row at one rate, the LRN baseline too (Table 3.1; departures: train.lr)
  - train.scaled_range_floor=0.0             # the scaled rows' 1 / range(y_i) as written (§3.3, l. 296)
  - ~models.contextualnet
  - ~models.spaceynet_v1
  - ~models.spaceynet_v2
  - ~models.posecap
  - ~models.posecap_split
  - ~models.emposecap
  - "report.visualize=[{variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}]"
thesis_settings:
  capture.source: {value: "GE LOGIQ 9 recordings of a forearm, OptiTrack poses", cite: "§2.1, Fig 2-2 (l. 76, 94)"}
  capture.ultrasound.preset: {value: forearm, cite: "§2.1 (l. 89): the first dataset, full 6-DoF motion on a forearm; Table 4.1's phantom (4059 frames, l. 89, 385) is -S capture.ultrasound.preset=phantom, Table 4.2's one-axis set (1687, l. 89) -S capture.ultrasound.preset=forearm_1axis"}
  capture.ultrasound.frames: {value: 9418, cite: "§2.1 (l. 89), §3 (l. 215): 6592 training + 2826 test; l. 76 says 9,416: the file takes 9418, stated at l. 89 and the sum of l. 215's split. The phantom has 4059 (l. 89, 385), the one-axis set 1687 (l. 89; 1686 at l. 400)"}
  split.train_fraction: {value: 0.7, cite: "§2.1 (l. 89)"}
  split.strategy: {value: null, cite: "§2.1 (l. 89): 70 % / 30 %, how not stated"}
  crop.mode: {value: auto, cite: "§2.1.1 (l. 104): the 555 x 555 image region of the 850 x 649 screen (550 px at l. 83 and 336; the file takes §2.1.1's 555, the one line that describes the crop)"}
  train.image_size: {value: 256, cite: "Table 3.1 (l. 230), §2.1.1 (l. 104)"}
  models.posenet_bn_large.image_size: {value: 512, cite: "§3.5 (l. 336)"}
  models.posenet_bn_l1_large.image_size: {value: 512, cite: "§3.5.2 (l. 346)"}
  train.random_crop: {value: 0, cite: "§2.1.1 (l. 104): crop and subsample only"}
  standardize.method: {value: none, cite: "§2.1 (l. 100): positions in cm, rotations in degrees"}
  train.target: {value: euler_xyz_deg, cite: "§2.1 (l. 76): x, y, z position, x, y, z rotation"}
  train.optimizer: {value: null, cite: "Table 3.1 (l. 227): no optimiser named"}
  train.lr: {value: 0.00316, cite: "Table 3.1 (l. 233)"}
  train.lr_schedule: {value: exponential, cite: "§3.1 (l. 221-225): a = a0 k^(t/T), t the global step"}
  train.lr_decay: {value: 0.00316, cite: "Table 3.1 (l. 234)"}
  train.decay_steps: {value: 210000, cite: "Table 3.1 (l. 235)"}
  train.warmup_steps: {value: 0, cite: "§3.1 (l. 223): a = a0 k^(t/T) from the first step"}
  train.batch_size: {value: 5, cite: "Table 3.1 (l. 231), §2.3.1 (l. 148)"}
  train.epochs: {value: 20, cite: "Table 3.1 (l. 236), §3 (l. 215): 20; §2.5 (l. 205) says 30 for every version: the file takes the 20 that this chapter's table and text give its rows"}
  train.beta: {value: 1.0, cite: "§2.4.1 (l. 160): S = Σ (y_i − f(x_i))², every element alike"}
  train.scaled_range_floor: {value: 0.0, cite: "§3.3 (l. 296): each element weighted by 1 / range(y_i)"}
  models.posenet.norm: {value: lrn, cite: "§3.1 (l. 259)"}
  models.posenet_bn.norm: {value: batch, cite: "§3.2 (l. 273): batch norm after each convolution"}
  models.posenet.loss: {value: l2, cite: "§3.1 (l. 259)"}
  models.posenet_bn.loss: {value: l2, cite: "§3.4.1 (l. 322): 'batch normalization and unscaled L2 loss'"}
  models.posenet_bn_scaled_l2.loss: {value: scaled_l2, cite: "§3.3 (l. 292)"}
  models.posenet_bn_l1.loss: {value: l1, cite: "§3.4 (l. 308)"}
  models.posenet_bn_scaled_l1.loss: {value: scaled_l1, cite: "§3.4.2 (l. 326)"}
  models.posenet_bn_large.loss: {value: l2, cite: "§3.5.1 (l. 338)"}
  models.posenet_bn_l1_large.loss: {value: l1, cite: "§3.5.2 (l. 346)"}
  models.posenet_bn_nodropout.dropout: {value: 0.0, cite: "Table 3.2 (l. 255): 'No Dropout', no text"}
  models.*.dropout: {value: null, cite: "§2.2.1 (l. 162): the rate is never given"}
  models.*.feature_dim: {value: 2048, cite: "§2.3 (l. 136): a fully connected layer of feature size 2048 before the final layer"}
  evaluate.angle_error: {value: euler, cite: "§3.1.1 (l. 263), Fig 3-1: the Euclidean angle distance"}
  evaluate.thresholds.cm: {value: [[1, null], [2, null], [null, 10], [1, 10]], cite: "Table 3.2 caption (l. 245)"}
departures:
  capture.source:
    why: the recordings are not public; the simulated forearm sweep (six degrees of freedom, 555 x 555 B-mode) stands in
    keep: true
  capture.ultrasound.frames: >-
    900 frames (630 training, 270 test) so that eight rows at four training seeds fit the CPU hour, trained
    for the default run's number of optimiser steps (train.epochs). They sample one pass of the scanning
    pattern, as the default's 300 do: more frames of one path are more alike, not more independent test
    images (lag 1 of the paired within-2 cm difference 0.87-0.91 at 900). The pattern performed 4 times
    in the same frames and steps (capture.ultrasound.passes=4) moved the probe about 4x as far between
    frames but left six of the eight rows under 2x better than chance (posenet_bn 0.69x chance in
    position at seed 0, against 0.29x over three seeds at one pass), so the run keeps one pass
  train.image_size: 64 px inputs for the CPU budget
  models.posenet_bn_large.image_size: 80 px, 1.25x the others' 64 (the thesis's 2x would cost 4x a step)
  models.posenet_bn_l1_large.image_size: 80 px, as posenet_bn_large
  train.lr: >-
    1e-3 at batch 32 for every row, the default run's rate (the thesis's 0.00316 was for batch 5); the LRN
    baseline too, since the thesis ran every row at one rate and BN against LRN is what its first claim
    compares: at 1e-3 the LRN's ReLUs mostly die in the first steps (docs/learning.md: 0.48x chance in
    position, where its own 3e-4 reached 0.09x), and the thesis's own baseline was poor (l. 263)
  train.decay_steps: >-
    scaled with the run: the rate falls by 0.00316^(26368 / 210000) = 0.49 over the thesis's 26,368
    steps and by the same over this run's 300 (210000 x 300 / 26368)
  train.warmup_steps: the default run's 30-step linear warm-up, with which every row learns; not measured without it
  train.batch_size: 32, so that an epoch is 20 steps of the CPU's fastest size
  train.epochs: 15 epochs of 630 frames (300 steps); the thesis's 20 epochs were 26,368 steps
fixed:
  - what: rotation target
    thesis: the tracker's x, y, z rotations
    cite: "§2.1 (l. 76)"
    ours: x, y, z Euler angles of the rotation relative to the training split's mean
    why: the simulated probe sits at a pitch of -90 deg, the xyz singularity, where poses a degree apart have x and z angles 180 deg apart
  - what: pixels
    thesis: not stated (256 x 256 grey)
    cite: "§2.1.1 (l. 104)"
    ours: x / 255 - 0.5, over 0.25
    why: one centring for every network (data.PIXEL_MEAN); the LRN baseline does not learn on [0, 1] pixels
  - what: input channels
    thesis: grayscale
    cite: "§2.6 (l. 209): 256x256 pixel grayscale ultrasound images"
    ours: one grey channel (the B-mode frames are grey; the first layer takes the frames' channels)
    why: the same; no setting changes it
  - what: output
    thesis: six numbers
    cite: "§2.3 (l. 135)"
    ours: seven, the seventh idle (weight 0 in every loss)
    why: one head for every target
