# Every hyper-parameter of the pipeline. Sized so that the whole default `dvc repro` runs in
# about 13 minutes on a 2-core CPU (786 s on 2026-12-16; 879 s with the install) and every variant learns (README "Learning on the default");
# README "Paper-scale settings" lists the seed-scale overrides.
seeds: [0]         # training seeds: every variant is trained and scored once per seed (train@<variant>-<seed>);
                   # with 2 or more, the report gives means over seeds with 95 % t-intervals (README "Several seeds")
loss: l2           # default loss of every variant that sets none: l2 | l1 | scaled_l2 | scaled_l1 | posenet | homoscedastic | reprojection

capture:
  source: synthetic_room   # synthetic_room | synthetic_ultrasound | synthetic_turntable | folder | video (README: Sources)
  seed: 0
  # synthetic_room
  trajectory: handheld     # handheld (smooth 6-DoF) | robot (planar, constant height, yaw only)
  frames: 200              # 1.7 loops of the room: more views, at a lower resolution, than the old 80 at 320x240
  width: 160
  height: 120
  fov_deg: 70.0
  # synthetic_ultrasound (seed 000): B-mode in an 850x649 machine screen, tracker poses in cm
  preset: forearm          # forearm (6-DoF hand-held) | forearm_1axis (x only) | forearm_fan (rotation only) | phantom (CIRS-like)
  ultrasound:
    frames: 300            # 210 training frames: at 150 (105) no variant learned rotation within the default epochs
    noise_mm: 1.0          # tracker position noise
  # synthetic_turntable (seed 002, small NORB): 9 elevations x 18 azimuths x lightings
  turntable:
    frames: null           # null = the full grid; a number picks views evenly
    width: 96
    height: 96
    lightings: 1
    distance: 0.6          # m
    rgb: false
  # folder / video sources: path, format, units, every (keep every k-th frame), keep_split, options (per format)
  path: null
  format: images           # plus | cambridge | 7scenes | tum | middlebury | colmap | nerf | csv | images
  units: null
  every: 1
  keep_split: false
  options: {}

crop:
  mode: auto               # auto (the capture's image region, e.g. ultrasound's 555x555; else none) | none | center_square | box
  box: null                # [x, y, width, height] in pixels, for mode: box

image:
  resize: shorter          # none | shorter (shorter side to size) | square (size x size)
  size: 120

sfm:
  labels: auto             # auto (SfM unless the capture brings its own poses: tracker, calibration, NeRF) | sfm (always SfM; known poses become the reference)
  matching: sequential     # sequential | exhaustive
  overlap: 10              # sequential matching: neighbours matched per frame
  max_num_features: 4096
  min_registered_fraction: 0.8
  align_to_ground_truth: true
  seed: 0

standardize:
  method: zscore           # zscore (seed 001: per axis, positions) | none (seed 000: raw positions in the data's units)

split:
  strategy: random         # random | blocks | given (the data set's own split; capture.keep_split)
  train_fraction: 0.7
  block_size: 10           # frames per block, for strategy: blocks
  seed: 0

train:
  target: quaternion       # the rotation regressed: quaternion (signed towards the training mean) | euler_xyz_deg (seed 000 §2.1; element-wise losses only)
  optimizer: adam          # adam | amsgrad | sgd | adadelta | rmsprop
  lr: 0.001
  weight_decay: 0.0
  lr_schedule: cosine      # none | exponential (a = lr * lr_decay^(step / decay_steps)) | step (x lr_decay every step_epochs) | cosine (lr to 0 over the run) | time (lr / (1 + lr_decay * step), Keras' decay; seed 001) | piecewise (lr_steps)
  lr_decay: 0.96
  decay_steps: 1000
  step_epochs: 10
  lr_steps: []             # piecewise: [[epochs, lr], ...] in turn, the last lr after them (seed 002 Table A.2: [[250, 0.001], [100, 0.0001], [100, 0.00005]])
  warmup_steps: 30         # linear warm-up of the first steps, under any schedule
  epochs: 28               # PoseNet rows: at 12 (60 steps) posenet_bn_nodropout fitted even its training images only to 0.11 m (README)
  batch_size: 32
  image_size: 64           # network input, square
  random_crop: 0           # px: train on random image_size crops of images decoded image_size + random_crop wide; test on the centre crop
  validation_fraction: 0.0 # share of the training split held out for validation (never the test split)
  patience: 0              # epochs without validation gain before stopping; 0 = no early stopping
  depth_weight: 0.0        # weight of the depth loss (depth-predicting models)
  depth_max_mm: 10000.0    # depth scaled to [0, 1] by this
  beta: 1.0                # weight of the quaternion elements in the loss
  device: auto             # auto (CUDA when present) | cpu | cuda
  precision: auto          # auto (bf16 where the CPU/GPU supports it, else fp16 on a GPU) | fp32 | bf16 | fp16
  threads: 0               # torch CPU threads; 0 = torch's default
  cudnn_benchmark: false   # CUDA: time cuDNN's deterministic algorithms, keep the fastest (faster; last bits may vary between runs)
  resume_every_s: 60       # the resume state (.resume/<variant>.pt) is written after an epoch once this many seconds have passed; 0 = every epoch

models:
  # Seed 000 Table 3.2, the eight PoseNet rows (GoogLeNet; Kendall et al. 2015)
  posenet:                 # baseline: LRN, L2 (the top-level loss)
    arch: posenet
    norm: lrn
    lr: 0.0003             # no batch norm: at 1e-3 most ReLUs die in the first steps (README)
  posenet_bn:              # batch norm after every conv, no LRN (§3.2)
    arch: posenet
    norm: batch
  posenet_bn_scaled_l2:    # each element weighted by 1/range of the training set (§3.3)
    arch: posenet
    norm: batch
    loss: scaled_l2
  posenet_bn_l1:           # the seed's best (§3.4)
    arch: posenet
    norm: batch
    loss: l1
  posenet_bn_scaled_l1:
    arch: posenet
    norm: batch
    loss: scaled_l1
  posenet_bn_large:        # the larger input (seed: 512 vs 256, 2x the side; here 1.25x, 80 vs 64 px, for the CPU budget)
    arch: posenet
    norm: batch
    image_size: 80
  posenet_bn_l1_large:
    arch: posenet
    norm: batch
    loss: l1
    image_size: 80
  posenet_bn_nodropout:
    arch: posenet
    norm: batch
    dropout: 0.0
    aux_dropout: 0.0       # "No Dropout" means none in the two auxiliary heads either (they keep 0.7 otherwise)
  # Seed 001
  contextualnet:           # PoseNet features -> LSTM 512 -> LSTM 50, windows of consecutive frames (§2.2.5.2)
    arch: contextualnet
    norm: batch
    sequence_window: 3
    epochs: 10             # three frames a sample; at 6 epochs its rotation stayed at 0.61x chance
  spaceynet_v1:            # U-Net depth path + inception pose path, loss = Eq 4.3 + alpha Eq 4.2 (§4.3)
    arch: spaceynet_v1
    base_width: 8          # the seed's widths are base_width 32
    partition_dropout: 0.0 # the seed's 30% in every partition stops the unnormalised encoder learning (README)
    depth_weight: 1.0
    epochs: 40             # about 3x cheaper a step than PoseNet; at 20 the cosine ends before x is learned (0.67x chance)
  spaceynet_v2:            # + two LSTM layers before the pose regression (Fig 4.7)
    arch: spaceynet_v2
    base_width: 8
    lstm_hidden: [128, 50]
    partition_dropout: 0.0
    depth_weight: 1.0
    epochs: 60             # at 40 still 0.35x chance in position, at 60 0.23x
  # Seed 002
  posecap:                 # conv 256 k9 -> 7-D primary capsules -> dynamic routing -> pose capsule (§3.1)
    arch: posecap
    conv_channels: 64      # Table 3.1: 256
    primary_types: 8       # Table 3.1: 32
    image_size: 48
    input_size: 48
    epochs: 40             # fast (about 25 s); 20 epochs left 0.43x chance in position, 40 give 0.33x
  posecap_split:           # Caps-Pos-Net + Caps-Ori-Net, evaluated together (Table 4.5)
    arch: posecap_split
    conv_channels: 64
    primary_types: 8
    image_size: 48
    input_size: 48
    epochs: 40
  emposecap:               # matrix capsules with EM routing (Appendix A, Table A.1)
    arch: emposecap
    primary_types: 8       # Table A.1: 32
    convcaps1_types: 8
    convcaps2_types: 8
    image_size: 24         # 4.6x fewer routed votes than 48 px; EM routing dominates its step
    routing_iterations: 2  # the seed ran 3 and notes many implementations do best with 2 (§A.3); a third of the cost
    lr: 0.01               # Table A.2: 0.001; at 1e-3 it stays at chance for the CPU budget (README)
    epochs: 24

localize:                  # structure-based baseline (hloc-like): map from training images only
  min_tri_angle_deg: 1.5   # map points: triangulation angle (COLMAP default)
  max_reprojection_error_px: 4.0
  ratio: 0.8               # Lowe ratio, 2D-3D matches
  max_error_px: 12.0       # absolute-pose RANSAC threshold
  min_inliers: 12          # fewer inliers: the image is a failure
  seed: 0

retrieve:                  # nearest training image by a global descriptor (Sattler et al. 2019)
  descriptor: dense_vlad   # dense_vlad | vlad | thumbnail
  k: 1                     # poses of the k nearest averaged
  weighting: uniform       # uniform | similarity
  vocabulary_size: 64
  dense_step: 8            # px
  max_features: 2000       # vlad: DoG keypoints per image
  seed: 0

evaluate:
  thresholds:              # [position, angle_deg] pairs, both must hold; null = no bound; per data unit
    m: [[0.25, 2], [0.5, 5], [5, 10]]
    cm: [[1, null], [2, null], [null, 10], [1, 10]]
    mm: [[10, null], [20, null], [null, 10], [10, 10]]
  relative:                # [fraction of the scene's extent (split.json), angle_deg] pairs, in any unit
    - [0.05, null]
    - [0.1, null]
    - [0.05, 10]
  angle_error: geodesic    # geodesic | euler (seed 000's distance of xyz Euler angles, §3.1.1; what the report's % within shows)

report:
  baselines: [mean, localize, retrieve]   # baseline stages whose results/<name>/ the report includes; mean is chance
  chance_factor: 0.5       # a variant learned if each median error is at most this x the mean baseline's
  chance_min_rotation_deg: 2.0   # chance rotation error below this: rotation not judged (translation-only capture)
  chance_min_position: 0.0       # the same for position, in data units (rotation-only capture)
  # The seeds' claims, each a paired comparison of a and b on the same test images (README "Claims"):
  # a is claimed better (lower error) than b; a claim whose methods are not run is listed as skipped.
  claims:
    # --- seed 000: PoseNet/GoogLeNet on a forearm ultrasound capture, Table 3.2 and Chapter 3 ---
    - a: posenet_bn
      b: posenet
      metric: position_error_median
      source: "000 Table 3.2, §3.2.1"
      statement: >-
        Position: batch norm after every conv instead of LRN improves PoseNet: within 2 cm 16.34% vs 5.52%,
        mean distance 4.02 cm vs 6.00 ("around 2x more accurate in terms of position").
    - a: posenet_bn
      b: posenet
      metric: rotation_error_deg_median
      source: "000 Table 3.2, §3.2.1"
      statement: >-
        Rotation: batch norm instead of LRN improves PoseNet: within 10° 49.75% vs 29.98%, mean angle 13.19° vs
        19.95° ("around 1.5x more accurate in rotation").
    - a: posenet_bn_l1
      b: posenet_bn
      metric: position_error_median
      source: "000 Table 3.2, §3.4.1"
      statement: >-
        Position: L1 loss instead of L2 (with batch norm) improves position: within 1 cm 10.65% vs 3.47%,
        within 2 cm 34.75% vs 16.34% ("the positional accuracy more than doubled"); mean 4.00 cm vs 4.02.
    - a: posenet_bn_l1
      b: posenet_bn
      metric: rotation_error_deg_median
      source: "000 Table 3.2, §3.4.1"
      statement: >-
        Rotation: with L1 loss "angle accuracy slightly improved": within 10° 50.92% vs 49.75%; the seed's
        mean angle is worse, 14.42° vs 13.19°.
    - a: posenet_bn
      b: posenet_bn_scaled_l2
      metric: position_error_median
      source: "000 Table 3.2, §3.3.1"
      statement: >-
        Position: weighting each pose element by 1/range in the L2 loss hurts ("scaling the loss function was
        detrimental", confirmed by two retrainings): within 2 cm 6.90% vs 16.34%, mean 5.13 cm vs 4.02.
    - a: posenet_bn
      b: posenet_bn_scaled_l2
      metric: rotation_error_deg_median
      source: "000 Table 3.2, §3.3.1"
      statement: >-
        Rotation: the scaled L2 loss hurts rotation too: within 10° 44.83% vs 49.75%, mean 14.06° vs 13.19°.
    - a: posenet_bn_l1
      b: posenet_bn_scaled_l1
      metric: position_error_median
      source: "000 Table 3.2, §3.4.2"
      statement: >-
        Position: the scaled L1 loss is "more or less the same" as unscaled L1 and "slightly went down": within
        1 cm 10.65% both, within 2 cm 35.56% vs 34.75%, mean 4.09 cm vs 4.00. The seed's numbers are a tie:
        "not supported" (given a margin) agrees with its conclusion that scaling "did not contribute".
    - a: posenet_bn_l1
      b: posenet_bn_scaled_l1
      metric: rotation_error_deg_median
      source: "000 Table 3.2, §3.4.2"
      statement: >-
        Rotation: the scaled L1 loss is slightly worse than unscaled L1: within 10° 45.08% vs 50.92%, mean
        15.63° vs 14.42°.
    - a: posenet_bn_large
      b: posenet_bn
      metric: position_error_median
      source: "000 Table 3.2, §3.5.1"
      statement: >-
        Position: a larger input (512 vs 256 px) improves the L2 model: within 2 cm 28.13% vs 16.34%, within
        1 cm 5.13% vs 3.47% (mean 4.16 cm vs 4.02).
    - a: posenet_bn_large
      b: posenet_bn
      metric: rotation_error_deg_median
      source: "000 Table 3.2, §3.5.1"
      statement: >-
        Rotation: a larger input improves the L2 model: within 10° 52.87% vs 49.75%, mean 12.72° vs 13.19°.
    - a: posenet_bn_l1
      b: posenet_bn_l1_large
      metric: position_error_median
      source: "000 Table 3.2, §3.5.2 and §3.7"
      statement: >-
        Position: with L1 loss the larger input is much worse ("unexpectedly poor", blamed on the curse of
        dimensionality): within 1 cm 2.37% vs 10.65%, mean 5.49 cm vs 4.00 (rotation also worse: within 10°
        25.80% vs 50.92%).
    - a: posenet_bn
      b: posenet_bn_nodropout
      metric: position_error_median
      source: "000 Table 3.2"
      statement: >-
        Position: dropping dropout hurts (Table 3.2 only, no text): within 1 cm 1.78% vs 3.47%, within 2 cm
        8.95% vs 16.34%.
    - a: posenet_bn
      b: posenet_bn_nodropout
      metric: rotation_error_deg_median
      source: "000 Table 3.2"
      statement: >-
        Rotation: dropping dropout hurts (Table 3.2 only, no text): within 10° 22.04% vs 49.75%.
    # --- seed 001: SpaceYNet, ContextualNet and PoseNet on robot frames (RGB-D Scenes v2, LaSER) ---
    - a: spaceynet_v1
      b: posenet
      metric: position_error_median
      source: "001 Fig 5.2 (§5.1.2.1), Fig 5.8 (§5.1.3.1), Abstract"
      statement: >-
        Position: SpaceYNet v.1 is closer to the ground truth than PoseNet on most test frames: RGB-D Scenes v2
        X 59.55%, Y 69.60%, Z 56.36%, 61.83% on average; LaSER 57.55% (Abstract: 58.42% and 56.06%). The seed
        counts per-axis wins, not error statistics; on yaw PoseNet was better on RGB-D, SpaceYNet on LaSER.
    - a: spaceynet_v2
      b: spaceynet_v1
      metric: position_error_median
      source: "001 Fig 5.19, §5.1.3.2"
      statement: >-
        Position: two LSTMs before the pose regression (v.2) beat v.1 on LaSER: v.2 closer 67.5% of the time,
        Y axis 72.45% vs 27.55% (yaw 51.44% vs 48.56%, close to a tie).
    - a: contextualnet
      b: posenet
      metric: position_error_median
      source: "001 §5.1.3.2, Figs 5.17-5.18"
      statement: >-
        Position: recurrent layers on PoseNet features (ContextualNet) give "less noise", "enhancing ... the old
        PoseNet's (now called ContextualNet) performance" on LaSER; the seed gives no number for this pair.
    # --- seed 002: capsule networks for camera pose (small NORB, Shop Facade) ---
    - a: posenet
      b: posecap
      metric: position_error_median
      source: "002 Table 4.7, §4.1.2"
      statement: >-
        Position: PoseCap "fell short" of PoseNet on Shop Facade: 6.49 vs 1.25 (m). (On small NORB, Table 4.3,
        PoseCap was better: azimuth/elevation MSE 5.45 vs 44.67.)
    - a: posenet
      b: posecap
      metric: rotation_error_deg_median
      source: "002 Table 4.7, §4.1.2"
      statement: >-
        Rotation: PoseCap is worse than PoseNet on Shop Facade: 12.91° vs 7.33°.
    - a: posecap_split
      b: posecap
      metric: position_error_median
      source: "002 Tables 4.5-4.7, §4.1.2"
      statement: >-
        Position: separate capsule networks for position and orientation (Caps-Pos-Net + Caps-Ori-Net) beat the
        joint PoseCap: 4.77 vs 6.49 (m).
    - a: posecap_split
      b: posecap
      metric: rotation_error_deg_median
      source: "002 Tables 4.5-4.7, §4.1.2"
      statement: >-
        Rotation: the split networks beat the joint PoseCap, 5.45° vs 12.91°, and PoseNet's 7.33° ("a better
        accuracy for orientation than PoseNet").
    - a: posecap
      b: emposecap
      metric: position_error_median
      source: "002 Appendix A.3, Table A.3"
      statement: >-
        Position (camera azimuth/elevation on small NORB): dynamic routing beats EM routing, MSE 5.45 vs 16.26
        (PoseNet 44.67); the seed blames EM's untuned hyperparameters.
    # --- baselines: Sattler et al. 2019, as cited in seed 002 §1.2.2 and Table 1.1 ---
    - a: retrieve
      b: posenet_bn
      metric: position_error_median
      source: "002 §1.2.2 (Sattler et al. 2019)"
      statement: >-
        Position: APR methods "did not consistently outperform a handcrafted image retrieval baseline", i.e.
        retrieval is at least as good: "supported" and "not supported" (a tie within the margin) agree with
        the claim, "reversed" contradicts it. Table 1.1 (Shop Facade): DenseVLAD 0.98 m vs PoseNet 1.19 m.
    - a: localize
      b: posenet_bn
      metric: position_error_median
      source: "002 §1.2.2, Table 1.1 (Sattler et al. 2019)"
      statement: >-
        Position: APR methods are "significantly less accurate than structure-based methods"; Table 1.1 (Shop
        Facade): Active Search 0.01 m vs PoseNet 1.19 m.
    - a: localize
      b: posenet_bn
      metric: rotation_error_deg_median
      source: "002 §1.2.2, Table 1.1 (Sattler et al. 2019)"
      statement: >-
        Rotation: structure-based localization is more accurate than APR; Table 1.1 (Shop Facade): Active
        Search 0.04° vs PoseNet 6.88°.
  visualize:               # seed 002 §5.1.1: inputs that maximally activate chosen units
    - {variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}
    - {variant: posecap, layer: net.primary, channels: [0, 5]}
  visualize_steps: 48
