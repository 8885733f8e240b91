# The PoseCap thesis (shared/seeds/002_51661b95ac548bb7.txt), its camera-pose task on Cambridge Landmarks'
# Shop Facade: PoseCap (dynamic routing) and Caps-Pos-Net + Caps-Ori-Net beside PoseNet. Citations:
# section or table, and the line of the thesis's text file. Run: python -m posereg protocol posecap
# (--dry-run prints the settings table; --paper takes the thesis's own values wherever departures does
# not keep ours). EMPoseCap is the small-NORB protocol's (posecap_norb): the thesis ran it there only.
thesis: 002_51661b95ac548bb7.txt
summary: >-
  PoseCap, Caps-Pos-Net + Caps-Ori-Net (trained apart, scored as one: Table 4.5) and PoseNet on the rendered
  room with a hand-held camera, with the thesis's beta-loss ||x - x'|| + beta ||q - q'/||q'|| || (§3.3) and
  random 48 px crops of 56 px images for the capsule nets (loadSize 56 -> fineSize 48); posenet_bn beside
  the LRN PoseNet as the normalised reference.
tables: [Table 1.1, Table 4.4, Table 4.5, Table 4.6, Table 4.7]
set:
  - "seeds=[0,1,2]"                          # three training seeds: the claims' verdicts count training variation (README "Claims and several seeds")
  - loss=posenet
  - +models.posecap.random_crop=8
  - ~models.posecap_split                    # Table 4.5: Caps-Pos-Net and Caps-Ori-Net trained apart, scored together
  - "+models.caps_pos={arch: posecap_split, part: position, beta: 0.0, conv_channels: 64, primary_types: 8, image_size: 48, input_size: 48, random_crop: 8, epochs: 40}"
  - "+models.caps_ori={arch: posecap_split, part: rotation, beta: 500.0, conv_channels: 64, primary_types: 8, image_size: 48, input_size: 48, random_crop: 8, epochs: 40}"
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
  - ~models.emposecap
thesis_settings:
  capture.source: {value: "Shop Facade, Cambridge Landmarks (455 x 256 colour)", cite: "§3.4.1 (l. 295), Table 3.2 (l. 329)"}
  capture.frames: {value: 334, cite: "Table 3.2 (l. 329): 231 training, 103 test"}
  split.train_fraction: {value: 0.6916, cite: "Table 3.2 (l. 329): 231 of 334"}
  standardize.method: {value: none, cite: "§4.1.2 (l. 449): raw positions, the capsules' outputs x 100 to reach them"}
  loss: {value: posenet, cite: "§3.3 (l. 277-287)"}
  train.optimizer: {value: adam, cite: "§3.4.2 (l. 333), Table 3.3 (l. 338): β1 0.9, β2 0.999"}
  train.batch_size: {value: 77, cite: "Table 3.3 (l. 339)"}
  train.lr_schedule: {value: none, cite: "Table 3.3 (l. 342): one rate a run, no schedule"}
  train.warmup_steps: {value: 0, cite: "Table 3.3 (l. 335-345): no warm-up"}
  models.posenet.lr: {value: 0.0005, cite: "Table 4.4 (l. 438)"}
  models.posenet.beta: {value: 100, cite: "Table 4.4 (l. 438)"}
  models.posenet.epochs: {value: 425, cite: "Table 4.4 (l. 438): the epoch of the least error"}
  models.posenet.image_size: {value: 224, cite: "Table 3.3 (l. 341), §3.4.3 (l. 351)"}
  models.posenet.random_crop: {value: 32, cite: "Table 3.3 (l. 340): loadSize 256"}
  models.posecap.lr: {value: 0.001, cite: "Table 4.6 (l. 503)"}
  models.posecap.beta: {value: 1000, cite: "Table 4.6 (l. 504), the best of 1 / 100 / 500 / 1000"}
  models.posecap.epochs: {value: 1110, cite: "Table 4.6 (l. 505): the epoch of the least error"}
  models.posecap.output_scale: {value: [100, 100, 100, 1, 1, 1, 1], cite: "§4.1.2 (l. 476): positions x 100"}
  models.caps_pos.lr: {value: 0.001, cite: "Table 4.5 (l. 472)"}
  models.caps_pos.beta: {value: 0.0, cite: "Table 4.5 (l. 473)"}
  models.caps_pos.epochs: {value: 320, cite: "Table 4.5 (l. 474)"}
  models.caps_pos.position_output_scale: {value: 100, cite: "§4.1.2 (l. 449)"}
  models.caps_ori.lr: {value: 0.001, cite: "Table 4.5 (l. 472)"}
  models.caps_ori.beta: {value: 500.0, cite: "Table 4.5 (l. 473)"}
  models.caps_ori.epochs: {value: 860, cite: "Table 4.5 (l. 474)"}
  models.posecap.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.posecap.random_crop: {value: 8, cite: "Table 3.3 (l. 340): loadSize 56 for PoseCap"}
  models.caps_pos.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.caps_pos.random_crop: {value: 8, cite: "Table 3.3 (l. 340): loadSize 56 for PoseCap"}
  models.caps_ori.image_size: {value: 48, cite: "Table 3.3 (l. 341): fineSize 48 for PoseCap"}
  models.caps_ori.random_crop: {value: 8, cite: "Table 3.3 (l. 340): loadSize 56 for PoseCap"}
  models.*.conv_channels: {value: 256, cite: "Table 3.1 (l. 263)"}
  models.*.primary_types: {value: 32, cite: "Table 3.1 (l. 264)"}
  models.*.routing_iterations: {value: 3, cite: "§3.1 (l. 253)"}
departures:
  capture.source:
    why: >-
      Shop Facade is not shipped; the rendered room with a hand-held trajectory stands in (the real scene
      runs with capture.source=folder, capture.format=cambridge)
    keep: true
  capture.frames: 200 frames (140 training) so that five variants at three training seeds fit the CPU
  split.train_fraction: 0.7 of a random split (231 / 103 is the scene's own split; split.strategy=given with capture.keep_split on the real scene)
  standardize.method:
    why: >-
      positions z-scored, so that one β and one output scale serve any scene (the room spans a few metres,
      Shop Facade tens); the thesis's β and x 100 output scales, set for raw metres, depart with it
    keep: true
  models.posenet.beta:
    why: with z-scored positions β 1 weighs the two terms alike (the thesis's role for β, §3.3 l. 285)
    keep: true
  models.posecap.beta:
    why: as PoseNet's
    keep: true
  models.posecap.output_scale:
    why: the z-scored positions lie within about 3 standard deviations, so x 3 reaches them; the unit quaternion needs x 2 (the squash stays below 1)
    keep: true
  models.caps_pos.position_output_scale:
    why: as PoseCap's
    keep: true
  train.batch_size: 32, so that an epoch of 140 frames is 5 steps rather than 2
  train.lr_schedule: the default run's cosine to 0 over the CPU's epochs, with which every variant learns here; a constant rate not measured
  train.warmup_steps: the default run's 30-step warm-up, as the schedule
  models.posenet.lr: the LRN PoseNet keeps its 3e-4 (at 1e-3 most of its ReLUs die in the first steps); 5e-4 not measured
  models.posenet.epochs: the default run's 42 for the CPU budget
  models.posenet.image_size: 64 px inputs for the CPU budget
  models.posenet.random_crop: no crop at 64 px
  models.posecap.epochs: 40 epochs for the CPU budget
  models.caps_pos.epochs: 40, as PoseCap's
  models.caps_ori.epochs: 40, as PoseCap's
  models.*.conv_channels: 64 channels for the CPU budget
  models.*.primary_types: 8 types for the CPU budget
fixed:
  - what: the epoch scored
    thesis: the epoch of the least test error
    cite: "Tables 4.4-4.6 (l. 435-505): Min Error, Epoch"
    ours: the last epoch
    why: choosing the epoch on the test split would score the choice on the images that made it
