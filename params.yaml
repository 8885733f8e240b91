# Every hyper-parameter of the pipeline (docs/params.md describes each key). Sized so that a fresh
# `make repro` fits about 12 minutes on a 2-core CPU and every variant learns (docs/learning.md: why each
# value); each thesis's own scale is its protocol's --paper (README "Thesis protocols").
seeds: [0]         # training seeds: every variant is trained and scored once per seed (train@<variant>-<seed>);
                   # with 2 or more, the report gives means over seeds with 95 % t-intervals (README "Claims and several seeds")
loss: l2           # default loss of every variant that sets none: l2 | l1 | scaled_l2 | scaled_l1 | posenet | homoscedastic | reprojection

capture:
  source: synthetic_room   # synthetic_room | synthetic_ultrasound | synthetic_turntable | folder | video (README "Sources")
  seed: 0
  room:                    # synthetic_room
    trajectory: handheld   # handheld (smooth 6-DoF) | robot (planar, constant height, yaw only)
    frames: 200            # one loop of the room (any longer sequence goes round once, more densely)
    width: 160
    height: 120
    fov_deg: 70.0
  ultrasound:              # synthetic_ultrasound (the ultrasound PoseNet thesis): B-mode in an 850x649 machine screen, tracker poses in cm
    preset: forearm        # forearm (6-DoF hand-held) | forearm_1axis (x only) | forearm_fan (rotation only) | phantom (CIRS-like)
    frames: 300            # 210 training frames: with 105 no variant learned rotation within the default epochs
    passes: 1              # the preset's scanning pattern performed this many times over the frames
    noise_mm: 1.0          # tracker position noise
  turntable:               # synthetic_turntable (the PoseCap thesis, small NORB): 9 elevations x 18 azimuths x lightings
    frames: null           # null = the full grid; a number picks views evenly
    width: 96
    height: 96
    lightings: 1
    distance: 0.6          # m
    rgb: false
    fov_deg: 32.0          # the camera's horizontal field of view
  folder:                  # folder and video sources: a data set you have
    path: null
    format: images         # plus | cambridge | 7scenes | tum | middlebury | strecha | colmap | nerf | csv | images
    units: null
    every: 1               # keep every k-th frame
    keep_split: false      # the data set's own train / test split (split.strategy: given)
    options: {}            # per format

crop:
  mode: auto               # auto (the capture's image region, e.g. ultrasound's 555x555; else none) | none | center_square | box
  box: null                # [x, y, width, height] in pixels, for mode: box

image:
  resize: shorter          # none | shorter (shorter side to size) | square (size x size)
  size: 120

sfm:
  labels: auto             # auto (SfM unless the capture brings its own poses: tracker, calibration, NeRF) | sfm (always SfM; known poses become the reference)
  matching: sequential     # sequential | exhaustive | retrieval (each frame against its retrieval_k most similar by VLAD; unordered photo collections)
  overlap: 10              # sequential matching: neighbours matched per frame
  retrieval_k: 20          # retrieval matching: most similar frames matched per frame (hloc's 20 to 50)
  max_num_features: 4096
  max_image_size: 1600     # px, the longer side: SfM and localize read the cropped frames at their own resolution up to
                           # this (as hloc's 1600; COLMAP's 3200), whatever image.size the networks take
  max_mapped_frames: 250    # a longer capture: this many frames, evenly spaced, are reconstructed and the others
                           # localised in their model, so that SfM grows as N, not N^2 (README "Large captures"); null: all
  min_registered_fraction: 0.8
  align_to_ground_truth: true
  seed: 0

standardize:
  method: zscore           # zscore (the SpaceYNet thesis: per axis, positions) | none (the ultrasound PoseNet thesis: raw positions in the data's units)
  min_relative_spread: 0.05  # an axis spread less than this x the widest axis's (label error: an SfM robot's height) is centred, not scaled
  min_spread_over_noise: 2.0  # so is one spread less than this x the labels' own error per axis, where known (sfm.json label_error)

split:
  strategy: random         # random | blocks | given (the data set's own split; capture.keep_split)
  train_fraction: 0.7
  block_size: 10           # frames per block, for strategy: blocks
  seed: 0

train:
  target: quaternion       # what is regressed: quaternion (signed towards the training mean) | euler_xyz_deg (the ultrasound PoseNet thesis §2.1; element-wise losses only) | azimuth_elevation_deg (the PoseCap thesis small NORB)
  optimizer: adam          # adam | amsgrad | sgd | adadelta | rmsprop
  lr: 0.001
  weight_decay: 0.0
  lr_schedule: cosine      # none | exponential (a = lr * lr_decay^(step / decay_steps)) | step (x lr_decay every step_epochs) | cosine (lr to 0 over the run) | time (lr / (1 + lr_decay * step), Keras' decay; the SpaceYNet thesis) | piecewise (lr_steps)
  lr_decay: 0.96
  decay_steps: 1000
  step_epochs: 10
  lr_steps: []             # piecewise: [[epochs, lr], ...] in turn, the last lr after them (the PoseCap thesis Table A.2: [[250, 0.001], [100, 0.0001], [100, 0.00005]])
  warmup_steps: 30         # linear warm-up of the first steps, under any schedule
  epochs: 36               # the PoseNet rows (the other families set their own); at 30 the best is 1.21x retrieval (docs/learning.md)
  batch_size: 32
  image_size: 64           # network input, square
  random_crop: 0           # px: train on random image_size crops of images decoded image_size + random_crop wide; test on the centre crop
  validation_fraction: 0.0 # share of the training split held out for validation (never the test split)
  patience: 0              # epochs without validation gain before stopping; 0 = no early stopping
  depth_weight: 0.0        # weight of the depth loss (depth-predicting models)
  depth_max_mm: 10000.0    # depth scaled to [0, 1] by this
  beta: 1.0                # weight of the quaternion elements in the loss
  scaled_range_floor: 0.05 # scaled_l2 / scaled_l1: each element's range at least this x the widest one's (no weight above 20x another)
  device: auto             # auto (CUDA when present) | cpu | cuda
  precision: auto          # auto (bf16 where the CPU/GPU supports it, else fp16 on a GPU) | fp32 | bf16 | fp16
  threads: 1               # torch CPU threads a train stage uses (0: torch's default, every core); make repro runs
                           # cores / threads stages at once (two 1-thread train stages: 1.43-1.54x one on 2; docs/performance.md)
  cudnn_benchmark: false   # CUDA: time cuDNN's deterministic algorithms, keep the fastest (faster; last bits may vary between runs)
  images_in_memory_mib: 4096  # decoded training images (uint8 at image_size + random_crop) beyond this many MiB are
                           # memory-mapped from a temporary file, not held in memory: the same batches and results
  resume_every_s: 60       # the resume state (.resume/<variant>.pt) is written after an epoch once this many seconds have passed; 0 = every epoch
  max_steps: null          # optimiser steps at most (null: every epoch); protocol --paper --smoke sets 3
  micro_batch_size: null   # a batch's forward and backward in pieces of at most this many samples, the gradients
                           # summed: the same step in less memory (null: one piece; refused with batch norm)

models:
  # The ultrasound PoseNet thesis Table 3.2, the eight PoseNet rows (GoogLeNet; Kendall et al. 2015)
  posenet:                 # baseline: LRN, L2 (the top-level loss)
    arch: posenet
    norm: lrn
    lr: 0.0003             # no batch norm: at 1e-3 most ReLUs die in the first steps (docs/learning.md)
  posenet_bn:              # batch norm after every conv, no LRN (§3.2)
    arch: posenet
    norm: batch
  posenet_bn_scaled_l2:    # each element weighted by 1/range of the training set (§3.3)
    arch: posenet
    norm: batch
    loss: scaled_l2
  posenet_bn_l1:           # the thesis's best (§3.4)
    arch: posenet
    norm: batch
    loss: l1
  posenet_bn_scaled_l1:
    arch: posenet
    norm: batch
    loss: scaled_l1
  posenet_bn_large:        # the larger input (the thesis: 512 vs 256, 2x the side; here 80 vs 64 px, for the CPU budget)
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
  # The SpaceYNet thesis
  contextualnet:           # PoseNet features -> LSTM 512 -> LSTM 50, windows of consecutive frames (§2.2.5.2)
    arch: contextualnet
    norm: batch
    sequence_window: 3
    epochs: 10             # three frames a sample; fewer leave its rotation unlearned
  spaceynet_v1:            # U-Net depth path + inception pose path, loss = Eq 4.3 + alpha Eq 4.2 (§4.3)
    arch: spaceynet_v1
    base_width: 8          # the thesis's widths are base_width 32
    partition_dropout: 0.0 # the thesis's 30% in every partition stops the unnormalised encoder learning (docs/learning.md)
    depth_weight: 1.0
    epochs: 30             # about 3x cheaper a step than PoseNet; at 20 the cosine ends before x is learned
  spaceynet_v2:            # + two LSTM layers before the pose regression (Fig 4.7)
    arch: spaceynet_v2
    base_width: 8
    lstm_hidden: [128, 50]
    partition_dropout: 0.0
    depth_weight: 1.0
    epochs: 45             # 0.09x chance in position (docs/learning.md)
  # The PoseCap thesis
  posecap:                 # conv 256 k9 -> 7-D primary capsules -> dynamic routing -> pose capsule (§3.1)
    arch: posecap
    conv_channels: 64      # Table 3.1: 256
    primary_types: 8       # Table 3.1: 32
    image_size: 48
    epochs: 30             # fast a step; at 20 its position is not yet learned
  posecap_split:           # Caps-Pos-Net + Caps-Ori-Net, evaluated together (Table 4.5)
    arch: posecap_split
    conv_channels: 64
    primary_types: 8
    image_size: 48
    epochs: 30
  emposecap:               # matrix capsules with EM routing (Appendix A, Table A.1)
    arch: emposecap
    primary_types: 8       # Table A.1: 32
    convcaps1_types: 8
    convcaps2_types: 8
    image_size: 24         # 4.6x fewer routed votes than 48 px; EM routing dominates its step
    routing_iterations: 2  # the thesis ran 3 and notes many implementations do best with 2 (§A.3); a third of the cost
    lr: 0.01               # Table A.2: 0.001, at which it stays at chance within the CPU budget (docs/learning.md)
    epochs: 18

combine: {}                # variants joined at evaluation: name: {position: <variant>, rotation: <variant>}, e.g. the PoseCap thesis's
                           # Caps-Pos-Net and Caps-Ori-Net trained apart (posecap_split with part: position / rotation; the posecap protocol)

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
  max_image_size: 256      # px, the longer side: larger frames are described downscaled to it (dense SIFT of a
                           # 512 px frame takes 4x the time of a 256 px one, and a paper-scale split would not fit)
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
  angle_error: geodesic    # geodesic | euler (the ultrasound PoseNet thesis's distance of xyz Euler angles, §3.1.1; what the report's % within shows)

report:
  baselines: [mean, localize, retrieve]   # baseline stages whose results/<name>/ the report includes; mean is chance
  chance_factor: 0.5       # a variant learned if each median error is at most this x the mean baseline's
  chance_min_rotation_deg: 2.0   # chance rotation error below this: rotation not judged (translation-only capture)
  chance_min_position: 0.0       # the same for position, in data units (rotation-only capture)
  headline: posenet_bn_l1  # the variant the conclusion leads with, fixed in advance (the ultrasound PoseNet thesis's final
                           # model, §5.1); null: the lowest median position error, marked as picked after the fact
  claims: theses           # the theses' 31 claims (src/posereg/claims.yaml, each citing its table), or a list of your own (docs/claims.md)
  alpha: 0.05              # family-wise error rate of the claims' verdicts (Holm over the claims judged in one run)
  visualize:               # the PoseCap thesis §5.1.1: inputs that maximally activate chosen units
    - {variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}
    - {variant: posecap, layer: net.primary, channels: [0, 5]}
  visualize_steps: 48
  protocol: null           # the thesis protocol (protocols/<name>.yaml) whose settings table the report shows; set by python -m posereg protocol
