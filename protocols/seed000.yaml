# Seed 000 (000_61db34d65fb79272.txt): PoseNet/GoogLeNet regressing an ultrasound probe's pose.
# Run: python -m posereg protocol seed000   (README "Seed protocols"; --paper for Table 3.1's scale)
seed: 000_61db34d65fb79272.txt
summary: >-
  The eight PoseNet rows of Table 3.2 on the simulated forearm ultrasound, regressing the seed's 6-D
  target (position in cm, raw, and the x, y, z Euler angles in degrees) with its losses, and scored as
  the seed scored (% within 1 cm, 2 cm, 10 deg on the Euclidean distance of the Euler angles). For
  Tables 4.1 / 4.2 add -S capture.preset=phantom or -S capture.preset=forearm_1axis.
tables: [Table 3.2, Chapter 3 text, Table 4.1, Table 4.2]
set:
  - "seeds=[0,1,2]"                          # three training seeds: the claims' verdicts count training variation (README "Claims")
  - capture.source=synthetic_ultrasound
  - capture.preset=forearm
  - standardize.method=none                  # §2.3: raw cm
  - train.target=euler_xyz_deg               # §2.1: x, y, z rotations in degrees
  - evaluate.angle_error=euler               # §3.1.1: "% within 10°" on the Euler distance
  - train.lr_schedule=exponential            # Table 3.1: a = a0 k^(t/T), k 0.00316, T 210000
  - train.lr_decay=0.00316
  - train.decay_steps=210000
  - ~models.contextualnet
  - ~models.spaceynet_v1
  - ~models.spaceynet_v2
  - ~models.posecap
  - ~models.posecap_split
  - ~models.emposecap
  - "report.visualize=[{variant: posenet_bn, layer: encoder.trunk.inception.3b, channels: [0, 7]}]"
paper:                                       # Table 3.1 and §3: 256 px, batch 5, lr 0.00316, 20 epochs
  - capture.ultrasound.frames=2000
  - image.size=256
  - train.image_size=256
  - models.posenet_bn_large.image_size=512
  - models.posenet_bn_l1_large.image_size=512
  - train.batch_size=5
  - train.lr=0.00316
  - models.posenet.lr=0.00316
  - train.lr_schedule=exponential
  - train.epochs=20
  - "seeds=[0,1,2,3,4]"
departures: >-
  Simulated forearm ultrasound instead of the GE LOGIQ 9 recordings (6592 / 2826 images); 64 px inputs
  (80 for the "Size 512" rows), batch 32 and lr 1e-3 (3e-4 for the LRN baseline) so that 42 epochs fit
  the CPU; the exponential decay then barely moves over a few hundred steps, as over the seed's
  20 epochs of 1318 steps.
