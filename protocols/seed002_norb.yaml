# Seed 002 (002_51661b95ac548bb7.txt), its small-NORB task: camera azimuth and elevation regressed by MSE.
# Run: python -m posereg protocol seed002_norb   (README "Seed protocols"; --paper for the seed's sizes)
seed: 002_51661b95ac548bb7.txt
summary: >-
  The synthetic turntable (small NORB's 9 elevations x 18 azimuths of one object, 96 x 96 grey) with the
  seed's 2-D target: the camera's azimuth and elevation in degrees (§3.4.1), an L2 (MSE) loss, PoseNet and
  the dynamic-routing PoseCap with its outputs multiplied by 360 and 90 (Table 4.2's note), and EMPoseCap
  (Table A.3); the report's small-NORB tables get our MSE of the two angles beside the seed's.
tables: [Table 4.1, Table 4.2, Table 4.3, Table A.3]
set:
  - "seeds=[0,1,2]"                          # three training seeds: the claims' verdicts count training variation (README "Claims")
  - capture.source=synthetic_turntable
  - image.resize=square
  - image.size=96
  - train.target=azimuth_elevation_deg         # the 2-D regression; poses decoded on the fitted viewing sphere
  - loss=l2                                    # MSE, as Tables 4.1-4.3 score it
  - train.lr=0.0001                            # Table 4.1's best PoseNet lr
  - "+models.posecap.output_scale=[360, 90, 1, 1, 1, 1, 1]"
  - +models.posecap.lr=0.001                   # Table 4.2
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
  - "report.visualize=[{variant: posecap, layer: net.primary, channels: [0, 5]}]"
paper:                                         # Tables 3.1, 4.2, A.1
  - capture.turntable.lightings=6
  - models.posecap.conv_channels=256
  - models.posecap.primary_types=32
  - models.posecap.epochs=1490
  - models.emposecap.primary_types=32
  - models.emposecap.convcaps1_types=32
  - models.emposecap.convcaps2_types=32
  - models.emposecap.image_size=48
  - models.emposecap.routing_iterations=3
  - "seeds=[0,1,2,3,4]"
departures: >-
  A rendered toy in place of small NORB's hippopotamus (the same 9 x 18 grid of views, one lighting on the
  CPU, six at paper scale). The seed regressed raw angles and scored a raw MSE; ours wraps the azimuth
  difference (350 against 10 degrees is 20 apart), which the raw MSE would count as 340. The seven-output
  heads keep five idle outputs (weight 0 in the loss) so that every architecture serves both tasks.
  EMPoseCap keeps its lr of 0.01 (at 1e-3 it stays at chance in the CPU budget).
