# The PoseCap thesis (shared/seeds/002_51661b95ac548bb7.txt), its small-NORB task: the camera's azimuth and
# elevation regressed from one view of a toy on a turntable. Citations: section or table, and the line of
# the thesis's text file. Run: python -m posereg protocol posecap_norb (--dry-run prints the settings
# table; --paper takes the thesis's own values wherever departures does not keep ours).
thesis: 002_51661b95ac548bb7.txt
summary: >-
  The synthetic turntable (small NORB's 9 elevations x 18 azimuths of one object, 96 x 96 grey) with the
  thesis's 2-D target, the camera's azimuth and elevation in degrees (§3.4.1), an L2 (MSE) loss; PoseNet,
  the dynamic-routing PoseCap with its outputs multiplied by 360 and 90 (§4.1.1) and EMPoseCap with
  Table A.2's schedule; the report's small-NORB tables get our MSE of the two angles beside the thesis's.
tables: [Table 4.1, Table 4.2, Table 4.3, Table A.3]
set:
  - "seeds=[0,1,2,3,4,5]"                    # six training seeds: at three, EMPoseCap vs PoseNet's plan asked for 6 (README "Claims and several seeds")
  - capture.source=synthetic_turntable
  - image.resize=square
  - image.size=96
  - train.target=azimuth_elevation_deg       # the 2-D regression; poses decoded on the fitted viewing sphere
  - loss=l2
  - train.batch_size=54
  - split.train_fraction=0.6667
  - models.posenet.lr=0.0003                 # departures: models.posenet.lr
  - +models.posecap.random_crop=8            # loadSize 56 -> fineSize 48
  - "+models.posecap.output_scale=[360, 90, 1, 1, 1, 1, 1]"
  - models.posecap.epochs=80                 # 160 steps at batch 54 (departures)
  - +models.posenet.epochs=42                # the CPU epochs of this file's runs, fixed here, not the default run's
  - +models.posenet_bn.epochs=42
  - models.emposecap.epochs=24
  - +models.emposecap.batch_size=32         # departures: models.emposecap.batch_size
  - +models.emposecap.lr_schedule=piecewise  # Table A.2's 250 / 100 / 100 epochs, scaled to the run's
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
  - ~models.posecap_split
  - report.headline=posecap                # the thesis's own model leads the report's conclusion
  - "report.visualize=[{variant: posecap, layer: net.primary, channels: [0, 5]}]"
thesis_settings:
  capture.source: {value: "small NORB, the first instance (a hippopotamus), one camera", cite: "§3.4.1 (l. 305-317)"}
  capture.turntable.lightings: {value: 6, cite: "§3.4.1 (l. 307): 6 lighting conditions"}
  capture.turntable.width: {value: 96, cite: "Table 3.2 (l. 328)"}
  capture.turntable.rgb: {value: false, cite: "§5.1 (l. 524, 597): small NORB's images are 'in grayscale', 'grey images'"}
  split.train_fraction: {value: 0.6667, cite: "Table 3.2 (l. 328): 648 / (648 + 324)"}
  split.seed: {value: 420, cite: "§3.4.1 (l. 323): NumPy's shuffle with a seed of 420"}
  train.target: {value: azimuth_elevation_deg, cite: "§3.4.1 (l. 305), §4.1.1 (l. 365)"}
  loss: {value: l2, cite: "Tables 4.1-4.3 (l. 367, 395, 414): MSE"}
  train.optimizer: {value: adam, cite: "§3.4.2 (l. 333), §4.1.1 (l. 363)"}
  train.lr: {value: null, cite: "Table 3.3 (l. 342): 0.01 / 0.001 / 0.0001, per network in Tables 4.1, 4.2, A.2"}
  train.batch_size: {value: 54, cite: "Table 3.3 (l. 339)"}
  models.posenet.lr: {value: 0.0001, cite: "Table 4.1 (l. 370): the best of 1e-4, 5e-4, 1e-3"}
  models.posenet.image_size: {value: 224, cite: "Table 3.3 (l. 341): fineSize 224 for PoseNet"}
  models.posenet.random_crop: {value: 32, cite: "Table 3.3 (l. 340-341): loadSize 256, fineSize 224: 256 - 224"}
  models.posenet.epochs: {value: null, cite: "§4.1.1 (l. 363): not given"}
  models.posecap.lr: {value: 0.001, cite: "Table 4.2 (l. 398)"}
  models.posecap.epochs: {value: 1490, cite: "Table 4.2 (l. 398)"}
  models.posecap.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.posecap.random_crop: {value: 8, cite: "Table 3.3 (l. 340-341): loadSize 56, fineSize 48: 56 - 48"}
  models.posecap.output_scale: {value: [360, 90, 1, 1, 1, 1, 1], cite: "§4.1.1 (l. 393): outputs x 360 and x 90"}
  models.posecap.conv_channels: {value: 256, cite: "Table 3.1 (l. 263)"}
  models.posecap.kernel: {value: 9, cite: "Table 3.1 (l. 263-264): kernel size 9, strides 1 and 2 (fixed, below)"}
  models.posecap.capsule_dim: {value: 7, cite: "§3.1 (l. 251): 7D (vector) capsules"}
  models.posecap.primary_types: {value: 32, cite: "Table 3.1 (l. 264)"}
  models.posecap.routing_iterations: {value: 3, cite: "§3.1 (l. 253)"}
  models.emposecap.batch_size: {value: 3, cite: "Table A.2 (l. 737)"}
  models.emposecap.image_size: {value: 48, cite: "Table A.2 (l. 738-739): load and fine size 48"}
  models.emposecap.routing_iterations: {value: 3, cite: "§A.3 (l. 728), Table A.2 (l. 740)"}
  models.emposecap.lr: {value: 0.001, cite: "Table A.2 (l. 741)"}
  models.emposecap.lr_schedule: {value: piecewise, cite: "§A.3 (l. 728): a schedule of learning rates"}
  models.emposecap.lr_steps: {value: [[250, 0.001], [100, 0.0001], [100, 0.00005]], cite: "Table A.2 (l. 741-743)"}
  models.emposecap.epochs: {value: 450, cite: "Table A.2 (l. 741-744): 250 + 100 + 100, the least test error at 445 (fixed, below)"}
  models.emposecap.conv_channels: {value: 32, cite: "§A.2 (l. 706), Table A.1 (l. 718): ReLU Conv1, 5x5, stride 2, 32 channels (fixed, below)"}
  models.emposecap.primary_types: {value: 32, cite: "Table A.1 (l. 719): 'outputting 32 capsules'"}
  models.emposecap.convcaps1_types: {value: 32, cite: "Table A.1 (l. 720): 3x3x32x32x4x4 parameters, 32 types out"}
  models.emposecap.convcaps2_types: {value: 32, cite: "Table A.1 (l. 722): the pose capsule's 32x1x4x4 parameters, 32 ConvCaps2 types in"}
  models.emposecap.lambda_step: {value: 1.0, cite: "§A.1 (l. 700): λ 'increased by 1 after each routing iteration'"}
  models.emposecap.head_norm: {value: false, cite: "§A.2 (l. 708): the final 16D pose matrix regressed to the 2-D output, no normalisation between"}
  models.emposecap.relative_cost: {value: false, cite: "§A.1, Eq A.5 (l. 698): cost_j^h = (ln σ_j^h + β_v) Σ_i r_ij, as written"}
departures:
  capture.source:
    why: a rendered toy in place of small NORB's hippopotamus, the same 9 x 18 grid of views
    keep: true
  capture.turntable.lightings: one lighting (162 views) for the CPU budget
  split.seed:
    why: our split's generator is not NumPy's shuffle of their file list, so 420 would not give their split; 0, as every protocol
    keep: true
  models.posenet.lr: >-
    the LRN PoseNet at its 3e-4 (at 1e-3 most of its ReLUs die in the first steps); at 1e-4 the BN PoseNet
    stayed at chance in the CPU's steps (1.03x in position, measured at 4682c90) and runs at the default 1e-3
  models.posenet.image_size: 64 px inputs for the CPU budget
  models.posenet.random_crop: no crop at 64 px (the 96 px frames are the views' own size)
  models.posecap.epochs: >-
    80 epochs (160 steps of 54) for the CPU budget: at 40 (80 steps) PoseCap reached 0.46x chance in
    position, one training seed
  models.posecap.conv_channels: 64 channels for the CPU budget
  models.posecap.primary_types: 8 types for the CPU budget
  models.emposecap.image_size: 24 px, 4.6x fewer routed votes than 48 px; EM routing dominates its step
  models.emposecap.routing_iterations: 2, a third less routing (the thesis notes many implementations do best with 2, §A.3 l. 728)
  models.emposecap.batch_size: >-
    32 with 10x the rates: at Table A.2's batch 3 and 1e-3 (864 steps) it reached an MSE of 758 deg² (0.12x
    the mean's 6411), at 32 and 1e-2 (96 steps, in a third of the time) 321 (0.05x), one training seed
  models.emposecap.lr: 10x Table A.2's rate, with the batch of 32 (models.emposecap.batch_size)
  models.emposecap.lr_steps: 10x Table A.2's three rates over 14 / 6 / 4 of the run's 24 epochs (its 250 / 100 / 100 of 450)
  models.emposecap.epochs: 24 epochs for the CPU budget
  models.emposecap.primary_types: 8 capsule types for the CPU budget
  models.emposecap.convcaps1_types: 8 capsule types for the CPU budget
  models.emposecap.convcaps2_types: 8 capsule types for the CPU budget
  models.emposecap.head_norm: >-
    batch norm on the final capsule's 16 entries before the regressor (not in the thesis): without it the
    final capsule, an activation-weighted mean of its votes, barely varies across images and the regressor
    sees almost a constant (output spread 0.07 of the targets'; docs/learning.md)
  models.emposecap.relative_cost: >-
    each parent's activation cost centred and scaled across the parents at its position (Suofei Zhang's
    implementation): Eq A.5's raw cost grows with the number of children and -log σ and drives the logistic
    to 0 or 1, where it has no gradient (§A.3's instabilities, l. 726; models/emposecap.py)
fixed:
  - what: the epoch scored (a departure no setting expresses)
    thesis: the epoch of the least test error
    cite: "Table A.2 (l. 744-745): EMPoseCap's 'Epoch 445', 'Min Error 16.26', of 450 (Table 4.2, l. 398, does not say which epoch)"
    ours: the last epoch, of the epochs the run trains
    why: we never select on the test split; choosing the epoch there would score the choice on the images that made it
  - what: Adam's β1, β2
    thesis: 0.9, 0.999
    cite: "Table 3.3 (l. 338)"
    ours: 0.9, 0.999 (torch's defaults, training.py)
    why: the same; no setting changes them
  - what: PoseCap's convolutions
    thesis: 9x9, stride 1, then the primary capsules' 9x9, stride 2; 8192 primary capsules of 7-D at 48 px
    cite: "§3.1, Table 3.1 (l. 251-265)"
    ours: the same (models/posecap.py); 16 x 16 x primary_types capsules at 48 px, 8192 at the thesis's 32 types
    why: the same; models.posecap.kernel and primary_types are the settings
  - what: EMPoseCap's layers
    thesis: ReLU Conv1 5x5, stride 2; capsules of a 4x4 pose matrix and an activation; ConvCaps1 3x3 stride 2, ConvCaps2 3x3 stride 1
    cite: "§A.2 (l. 706), Table A.1 (l. 718-722)"
    ours: the same (models/emposecap.py)
    why: the same; no setting changes them
  - what: the azimuth error scored
    thesis: the raw difference
    cite: "Tables 4.1-4.3 (l. 367-416): an MSE of the raw angles"
    ours: the difference wrapped to [-180, 180] in the report's MSE (the loss regresses the raw angles, as the thesis)
    why: the raw MSE counts 350 against 10 degrees as 340 apart, not 20
  - what: outputs
    thesis: two numbers
    cite: "§A.2 (l. 708): a 2-D output for elevation and azimuth"
    ours: seven, five idle (weight 0 in the loss)
    why: one head for every target
