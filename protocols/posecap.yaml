# The PoseCap thesis (shared/seeds/002_51661b95ac548bb7.txt), its camera-pose task on Cambridge Landmarks'
# Shop Facade: PoseCap (dynamic routing) and Caps-Pos-Net + Caps-Ori-Net beside PoseNet. Citations:
# section or table, and the line of the thesis's text file. Run: python -m posereg protocol posecap
# (--dry-run prints the settings table; --paper takes the thesis's own values wherever departures does
# not keep ours). EMPoseCap is the small-NORB protocol's (posecap_norb): the thesis ran it there only.
thesis: 002_51661b95ac548bb7.txt
summary: >-
  PoseCap, Caps-Pos-Net + Caps-Ori-Net (trained apart, scored as one: Table 4.5) and PoseNet on the rendered
  room with a hand-held camera, regressing raw metres (§4.1.2) with the thesis's beta-loss ||x - x'|| +
  beta ||q - q'/||q'|| || (§3.3) at each network's own β (PoseNet 100, PoseCap 1000, Caps-Pos-Net 0,
  Caps-Ori-Net 500) and the capsules' positions x 100, and random 48 px crops of 56 px images for the
  capsule nets (loadSize 56 -> fineSize 48); posenet_bn beside the LRN PoseNet as the normalised
  reference, at PoseNet's β. The thesis scored each network at its epoch of least test error (Tables
  4.4-4.6); this run scores the last epoch and never selects on the test split (fixed, below).
tables: [Table 1.1, Table 4.4, Table 4.5, Table 4.6, Table 4.7]
set:
  - "seeds=[0,1,2,3,4]"                      # five training seeds: at three, posecap_split vs posecap was inconclusive (Holm p 0.050) and its plan asked for 4 or more (README "Claims and several seeds")
  - loss=posenet
  - standardize.method=none                  # raw metres (§4.1.2, l. 449)
  - +models.posenet.beta=100                 # Table 4.4 (l. 438)
  - +models.posenet_bn.beta=100              # the normalised reference at PoseNet's β (no thesis row)
  - +models.posecap.beta=1000                # Table 4.6 (l. 504)
  - "+models.posecap.output_scale=[100,100,100,1,1,1,1]"   # positions x 100 (l. 476)
  - +models.posecap.random_crop=8
  - +models.posenet.epochs=42                # the CPU epochs of this file's runs, fixed here, not the default run's
  - +models.posenet_bn.epochs=42
  - models.posecap.epochs=40
  - ~models.posecap_split                    # Table 4.5: Caps-Pos-Net and Caps-Ori-Net trained apart, scored together
  - "+models.caps_pos={arch: posecap_split, part: position, beta: 0.0, position_output_scale: 100, conv_channels: 64, primary_types: 8, image_size: 48, random_crop: 8, epochs: 40}"
  - "+models.caps_ori={arch: posecap_split, part: rotation, beta: 500.0, orientation_output_scale: 1, conv_channels: 64, primary_types: 8, image_size: 48, random_crop: 8, epochs: 40}"
  - "+combine.posecap_split={position: caps_pos, rotation: caps_ori}"
  - ~models.posenet_bn_scaled_l2
  - ~models.posenet_bn_l1
  - ~models.posenet_bn_scaled_l1
  - ~models.posenet_bn_large
  - ~models.posenet_bn_l1_large
  - ~models.posenet_bn_nodropout
  - ~models.contextualnet
  - ~models.spaceynet_v1
  - ~models.spaceynet_v2
  - report.headline=posecap                # the thesis's own model leads the report's conclusion
  - ~models.emposecap
thesis_settings:
  capture.source: {value: "Shop Facade, Cambridge Landmarks (455 x 256 colour)", cite: "§3.4.1 (l. 295), Table 3.2 (l. 329)"}
  capture.room.frames: {value: 334, cite: "Table 3.2 (l. 329): 231 training and 103 test, 231 + 103"}
  split.train_fraction: {value: 0.6916, cite: "Table 3.2 (l. 329): 231 / (231 + 103)"}
  standardize.method: {value: none, cite: "§4.1.2 (l. 449): raw positions, the capsules' outputs x 100 to reach them"}
  loss: {value: posenet, cite: "§3.3 (l. 277-287)"}
  train.optimizer: {value: adam, cite: "§3.4.2 (l. 333), Table 3.3 (l. 338): β1 0.9, β2 0.999 (fixed, below)"}
  train.batch_size: {value: 77, cite: "Table 3.3 (l. 339)"}
  train.lr_schedule: {value: none, cite: "Table 3.3 (l. 342): one rate a run, no schedule"}
  train.warmup_steps: {value: 0, cite: "Table 3.3 (l. 335-345): no warm-up"}
  models.posenet.lr: {value: 0.0005, cite: "Table 4.4 (l. 438)"}
  models.posenet.beta: {value: 100, cite: "Table 4.4 (l. 438)"}
  models.posenet.epochs: {value: 425, cite: "Table 4.4 (l. 438): the epoch of the least test error (fixed, below)"}
  models.posenet.image_size: {value: 224, cite: "Table 3.3 (l. 341), §3.4.3 (l. 351)"}
  models.posenet.random_crop: {value: 32, cite: "Table 3.3 (l. 340-341): loadSize 256, fineSize 224: 256 - 224"}
  models.posecap.lr: {value: 0.001, cite: "Table 4.6 (l. 503)"}
  models.posecap.beta: {value: 1000, cite: "Table 4.6 (l. 504), the best of 1 / 100 / 500 / 1000"}
  models.posecap.epochs: {value: 1110, cite: "Table 4.6 (l. 505): the epoch of the least test error"}
  models.posecap.output_scale: {value: [100, 100, 100, 1, 1, 1, 1], cite: "§4.1.2 (l. 476): positions x 100"}
  models.caps_pos.lr: {value: 0.001, cite: "Table 4.5 (l. 472)"}
  models.caps_pos.beta: {value: 0.0, cite: "Table 4.5 (l. 473)"}
  models.caps_pos.epochs: {value: 320, cite: "Table 4.5 (l. 474)"}
  models.caps_pos.position_output_scale: {value: 100, cite: "§4.1.2 (l. 449): 'greater than the maximum output expected'"}
  models.caps_ori.orientation_output_scale: {value: 1, cite: "§4.1.2 (l. 449): only the position network's outputs are multiplied"}
  models.caps_ori.lr: {value: 0.001, cite: "Table 4.5 (l. 472)"}
  models.caps_ori.beta: {value: 500.0, cite: "Table 4.5 (l. 473)"}
  models.caps_ori.epochs: {value: 860, cite: "Table 4.5 (l. 474)"}
  models.posecap.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.posecap.random_crop: {value: 8, cite: "Table 3.3 (l. 340-341): loadSize 56, fineSize 48 for PoseCap: 56 - 48"}
  models.caps_pos.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.caps_pos.random_crop: {value: 8, cite: "Table 3.3 (l. 340-341): loadSize 56, fineSize 48 for PoseCap: 56 - 48"}
  models.caps_ori.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.caps_ori.random_crop: {value: 8, cite: "Table 3.3 (l. 340-341): loadSize 56, fineSize 48 for PoseCap: 56 - 48"}
  models.*.conv_channels: {value: 256, cite: "Table 3.1 (l. 263)"}
  models.*.kernel: {value: 9, cite: "Table 3.1 (l. 263-264): kernel size 9, strides 1 and 2 (fixed, below)"}
  models.posecap.capsule_dim: {value: 7, cite: "§3.1 (l. 251): 7D (vector) capsules"}
  models.*.primary_types: {value: 32, cite: "Table 3.1 (l. 264)"}
  models.*.routing_iterations: {value: 3, cite: "§3.1 (l. 253)"}
departures:
  capture.source:
    why: >-
      Shop Facade is not shipped; the rendered room with a hand-held trajectory stands in (the real scene
      runs with capture.source=folder, capture.folder.format=cambridge)
    keep: true
  capture.room.frames: 200 frames (140 training) so that five variants at three training seeds fit the CPU
  split.train_fraction: 0.7 of a random split (231 / 103 is the scene's own split; split.strategy=given with capture.folder.keep_split on the real scene)
  train.batch_size: 32, so that an epoch of 140 frames is 5 steps rather than 2
  train.lr_schedule: the default run's cosine to 0 over the CPU's epochs, with which every variant learns here; a constant rate not measured
  train.warmup_steps: the default run's 30-step warm-up, as the schedule
  models.posenet.lr: the LRN PoseNet keeps its 3e-4 (at 1e-3 most of its ReLUs die in the first steps); 5e-4 not measured
  models.posenet.epochs: 42 for the CPU budget (the default run's before it was cut to 36); the thesis's 425 is its epoch of least test error
  models.posenet.image_size: 64 px inputs for the CPU budget
  models.posenet.random_crop: no crop at 64 px
  models.posecap.epochs: 40 epochs for the CPU budget; the thesis's 1110 is its epoch of least test error
  models.caps_pos.epochs: 40, as PoseCap's
  models.caps_ori.epochs: 40, as PoseCap's
  models.*.conv_channels: 64 channels for the CPU budget
  models.*.primary_types: 8 types for the CPU budget
fixed:
  - what: the epoch scored (a departure no setting expresses)
    thesis: the epoch of the least test error
    cite: "Tables 4.4-4.6 (l. 435-505): Min Error, Epoch"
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
    why: the same; models.*.kernel and primary_types are the settings
