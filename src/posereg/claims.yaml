# The theses' claims, the default of report.claims (params.yaml: `claims: theses`), read by posereg.claims.
# Each entry is a paired comparison of methods a and b (variants of params.yaml `models:`, or the
# baselines retrieve, localize) on the same test images (README "Claims and several seeds", docs/claims.md),
# tested in the statistic its thesis states its result in:
#   metric:   position_within_2cm | position_within_1cm | rotation_within_10deg (% of test images within the
#             bound: the ultrasound PoseNet thesis's Table 3.2; higher is better; a failure is outside) |
#             position_error_mean | rotation_error_deg_mean (where the thesis compares means) |
#             position_error_median | rotation_error_deg_median (where it reports medians: the PoseCap
#             thesis's Shop Facade errors, as PoseNet reports them) | azimuth_elevation_mse (the PoseCap
#             thesis's small-NORB MSE of azimuth and elevation). Angles are geodesic, the ultrasound
#             thesis's own Euler-angle distance is printed beside them (DESIGN.md "Conventions").
#   statistic_source: where the thesis states the result in that statistic, with the line of its text file.
#   kind:     better   (a has the better statistic);
#             tie      (a and b within the margin of each other: the thesis reports no difference that matters);
#             no_worse (a is not worse than b by more than the margin).
#   margin:   fixed here in advance, in the statistic's units (pp: percentage points; a length in m, cm or
#             mm, converted to the run's units; deg; deg2), never estimated from the data it judges;
#             margin_reason says where it comes from (the labels' error, a gap the thesis calls no difference).
#   settings: the capture kinds the claim was made on: ultrasound (Ultrasound PoseNet thesis, forearm),
#             robot (SpaceYNet thesis, RGB-D Scenes v2 / LaSER robot frames), handheld (PoseCap thesis and
#             Sattler et al. 2019, Shop Facade / Cambridge hand-held cameras), turntable (PoseCap thesis,
#             small NORB).
#   source:   the thesis (Ultrasound PoseNet thesis = seeds/000, SpaceYNet thesis = seeds/001, PoseCap
#             thesis = seeds/002), then table / figure / section.
#   statement: the claim in the thesis's words, with its numbers.
# --- Ultrasound PoseNet thesis: PoseNet/GoogLeNet on a forearm ultrasound capture, Table 3.2 and Chapter 3 ---
- a: posenet_bn
  b: posenet
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.2.1"
  statistic_source: "Table 3.2 (l. 243, 248-249): % within 2 cm 16.34 vs 5.52; §3.2.1 (l. 284-286) words it as accuracy"
  statement: >-
    Position: batch norm after every conv instead of LRN improves PoseNet: within 2 cm 16.34% vs 5.52%, mean
    distance 4.02 cm vs 6.00 ("around 2x more accurate in terms of position").
- a: posenet_bn
  b: posenet
  metric: rotation_error_deg_mean
  kind: better
  margin: "1 deg"
  margin_reason: "the thesis reads 1.23 deg between its best two mean angles (13.19 vs 14.42 deg, l. 284 and 320) as 'slightly' (l. 322)"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.2.1"
  statistic_source: "§3.2.1 (l. 284, 286): mean angle 13.19 vs 19.95 deg (l. 263), 'around 1.5x more accurate in rotation' = 19.95 / 13.19, a ratio of means"
  statement: >-
    Rotation: batch norm instead of LRN improves PoseNet: within 10° 49.75% vs 29.98%, mean angle 13.19° vs
    19.95° ("around 1.5x more accurate in rotation").
- a: posenet_bn_l1
  b: posenet
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.1.1, §3.4.1, §3.7, §5.1, §5.3"
  statistic_source: "§5.1 (l. 431): 'percent accuracy within 1 cm of 10.65% (34.75% within 2 cm)'; Table 3.2 (l. 248, 251): 34.75 vs 5.52"
  statement: >-
    Position: the final model (batch norm and L1 loss, 256 px) "performed much better than the baseline, which
    was the original PoseNet implementation": within 1 cm 10.65% vs 1.91%, within 2 cm 34.75% vs 5.52%, mean
    distance 4.00 cm vs 6.00.
- a: posenet_bn_l1
  b: posenet
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.1.1, §3.4.1, §5.1, §5.3"
  statistic_source: "§5.1 (l. 431): 'percent angle accuracy within 10 degrees of 50.92%'; Table 3.2 (l. 248, 251): 50.92 vs 29.98"
  statement: >-
    Rotation: the final model (batch norm and L1 loss) is better than the PoseNet baseline: within 10° 50.92%
    vs 29.98%, mean angle 14.42° vs 19.95°.
- a: posenet_bn_l1
  b: posenet_bn
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.4.1"
  statistic_source: "§3.4.1 (l. 320-322): within 2 cm 34.75 vs 16.34 (l. 284), 'the positional accuracy more than doubled'"
  statement: >-
    Position: L1 loss instead of L2 (with batch norm) improves position: within 1 cm 10.65% vs 3.47%, within 2
    cm 34.75% vs 16.34% ("the positional accuracy more than doubled"); mean 4.00 cm vs 4.02.
- a: posenet_bn_l1
  b: posenet_bn
  metric: rotation_within_10deg
  kind: tie
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.4.1"
  statistic_source: "§3.4.1 (l. 320-322): within 10 deg 50.92 vs 49.75 (l. 284), 'angle accuracy slightly improved'"
  statement: >-
    Rotation: with L1 loss "angle accuracy slightly improved": within 10° 50.92% vs 49.75%, but the thesis's
    mean angle is worse, 14.42° vs 13.19°. Its own metrics disagree in direction, so the claim is read as a
    near-tie.
- a: posenet_bn
  b: posenet_bn_scaled_l2
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.3.1"
  statistic_source: "§3.3.1 (l. 302-304): within 2 cm 6.90 vs 16.34 (l. 284), 'scaling the loss function was detrimental'"
  statement: >-
    Position: weighting each pose element by 1/range in the L2 loss hurts ("scaling the loss function was
    detrimental", confirmed by two retrainings): within 1 cm 0.53% vs 3.47%, within 2 cm 6.90% vs 16.34%, mean
    5.13 cm vs 4.02.
- a: posenet_bn
  b: posenet_bn_scaled_l2
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.3.1"
  statistic_source: "§3.3.1 (l. 302): within 10 deg 44.83 vs 49.75 (l. 284), angle accuracy 'unexpectedly decreased'"
  statement: >-
    Rotation: the scaled L2 loss hurts rotation too: within 10° 44.83% vs 49.75%, mean 14.06° vs 13.19°.
- a: posenet_bn_l1
  b: posenet_bn_scaled_l1
  metric: position_within_2cm
  kind: tie
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.4.2"
  statistic_source: "§3.4.2 (l. 332): within 2 cm 35.56 vs 34.75 (l. 320), 'more or less the same'"
  statement: >-
    Position: the scaled L1 loss is "more or less the same" as unscaled L1 and "slightly went down": within 1
    cm 10.65% both, within 2 cm 35.56% vs 34.75%, mean 4.09 cm vs 4.00; scaling "did not contribute
    significantly to the network".
- a: posenet_bn_l1
  b: posenet_bn_scaled_l1
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.4.2"
  statistic_source: "§3.4.2 (l. 332): within 10 deg 45.08 vs 50.92 (l. 320), accuracy 'slightly went down'"
  statement: >-
    Rotation: the scaled L1 loss is slightly worse than unscaled L1: within 10° 45.08% vs 50.92%, mean 15.63°
    vs 14.42°.
- a: posenet_bn_large
  b: posenet_bn
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.5.1"
  statistic_source: "§3.5.1 (l. 340-342): within 2 cm 28.13 vs 16.34 (l. 284), 'Angle and position accuracy increased'"
  statement: >-
    Position: a larger input (512 vs 256 px) increased the L2 model's accuracy ("Angle and position accuracy
    increased"): within 2 cm 28.13% vs 16.34%, within 1 cm 5.13% vs 3.47% (its mean distance is worse, 4.16 cm
    vs 4.02, but the thesis words and judges accuracy).
- a: posenet_bn_large
  b: posenet_bn
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.5.1"
  statistic_source: "§3.5.1 (l. 340-342): within 10 deg 52.87 vs 49.75 (l. 284)"
  statement: >-
    Rotation: a larger input improves the L2 model: within 10° 52.87% vs 49.75%, mean 12.72° vs 13.19°.
- a: posenet_bn_l1
  b: posenet_bn_l1_large
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.5.2 and §3.7"
  statistic_source: "§3.5.2 (l. 348-350): within 2 cm 8.92 vs 34.75 (l. 320), 'unexpectedly poor'"
  statement: >-
    Position: with L1 loss the larger input (512 px) is much worse ("unexpectedly poor", blamed on the curse
    of dimensionality): within 1 cm 2.37% vs 10.65%, within 2 cm 8.92% vs 34.75%, mean 5.49 cm vs 4.00.
- a: posenet_bn_l1
  b: posenet_bn_l1_large
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2, §3.5.2 and §3.7"
  statistic_source: "§3.5.2 (l. 348): within 10 deg 25.80 vs 50.92 (l. 320)"
  statement: >-
    Rotation: with L1 loss the larger input (512 px) is much worse ("Both angle and position accuracy ...
    unexpectedly decreased"): within 10° 25.80% vs 50.92%, mean angle 23.57° vs 14.42°.
- a: posenet_bn
  b: posenet_bn_nodropout
  metric: position_within_2cm
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2"
  statistic_source: "Table 3.2 (l. 249, 255): within 2 cm 8.95 vs 16.34, no text"
  statement: >-
    Position: dropping dropout hurts (Table 3.2 only, no text): within 1 cm 1.78% vs 3.47%, within 2 cm 8.95%
    vs 16.34%.
- a: posenet_bn
  b: posenet_bn_nodropout
  metric: rotation_within_10deg
  kind: better
  margin: "2 pp"
  margin_reason: "the ultrasound PoseNet thesis reads gaps of 0.81 pp (l. 332, 'more or less the same') and 1.17 pp (l. 322, 'slightly improved') as no real difference; 2 pp is the first whole step above both"
  settings: [ultrasound]
  source: "Ultrasound PoseNet thesis, Table 3.2"
  statistic_source: "Table 3.2 (l. 249, 255): within 10 deg 22.04 vs 49.75, no text"
  statement: >-
    Rotation: dropping dropout hurts (Table 3.2 only, no text): within 10° 22.04% vs 49.75%.
# --- SpaceYNet thesis: SpaceYNet, ContextualNet and PoseNet on robot frames (RGB-D Scenes v2, LaSER) ---
- a: spaceynet_v1
  b: posenet
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [robot]
  source: "SpaceYNet thesis, Fig 5.2 (§5.1.2.1), Fig 5.8 (§5.1.3.1), Abstract"
  statistic_source: "the thesis counts the test frames on which a is closer to the truth, axis by axis (l. 1710-1720, 1985), not an error statistic; the median position error is the statistic tested here (docs/claims.md)"
  statement: >-
    Position: SpaceYNet v.1 is closer to the ground truth than PoseNet on most test frames: RGB-D Scenes v2 X
    59.55%, Y 69.60%, Z 56.36%, 61.83% on average; LaSER 57.55% (Abstract: 58.42% and 56.06%). The thesis
    counts per-axis wins, not error statistics; on yaw PoseNet was better on RGB-D, SpaceYNet on LaSER.
- a: spaceynet_v2
  b: spaceynet_v1
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [robot]
  source: "SpaceYNet thesis, Fig 5.19, §5.1.3.2, Abstract"
  statistic_source: "the thesis counts the test frames on which a is closer to the truth, axis by axis (l. 1710-1720, 1985), not an error statistic; the median position error is the statistic tested here (docs/claims.md)"
  statement: >-
    Position: two LSTMs before the pose regression (v.2) beat v.1 on LaSER: v.2 closer 67.5% of the time, Y
    axis 72.45% vs 27.55% (yaw 51.44% vs 48.56%, close to a tie).
- a: spaceynet_v2
  b: contextualnet
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [robot]
  source: "SpaceYNet thesis, Abstract, §5.1.3.2 (Figs 5.17, 5.18, 5.21), §5.2, Chapter 6"
  statistic_source: "the thesis counts the test frames on which a is closer to the truth, axis by axis (l. 1710-1720, 1985), not an error statistic; the median position error is the statistic tested here (docs/claims.md)"
  statement: >-
    Position: "When compared to SpaceYNet v.2 to the ContextualNet network, it also presented advantage of
    accuracy" (Abstract); "higher accuracy compared to the state-of-art PoseNet and ContextualNet" (Chapter
    6). The thesis gives no number for this pair: its LaSER route-regression figure (Fig 5.21) "shows not
    being too far", and the spectra (Figs 5.17-5.18) compare the x/y/z and yaw traces.
- a: contextualnet
  b: posenet
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [robot]
  source: "SpaceYNet thesis, §5.1.3.2, Figs 5.17-5.18"
  statistic_source: "the thesis counts the test frames on which a is closer to the truth, axis by axis (l. 1710-1720, 1985), not an error statistic; the median position error is the statistic tested here (docs/claims.md)"
  statement: >-
    Position: recurrent layers on PoseNet features (ContextualNet) give "less noise", "enhancing ... the old
    PoseNet's (now called ContextualNet) performance" on LaSER; the thesis gives no number for this pair.
# --- PoseCap thesis: capsule networks for camera pose (small NORB turntable, Shop Facade hand-held camera) ---
- a: posecap
  b: posenet
  metric: azimuth_elevation_mse
  kind: better
  margin: "1 deg2"
  margin_reason: "a 1 deg error in both azimuth and elevation, (1^2 + 1^2) / 2; small NORB's own grid steps are 5 deg of elevation and 20 deg of azimuth (PoseCap thesis l. 307)"
  settings: [turntable]
  source: "PoseCap thesis, Tables 4.1-4.3, §4.1.1"
  statistic_source: "Table 4.3 (l. 414-417): MSE loss 5.45 vs 44.67; §4.1.1 (l. 412)"
  statement: >-
    Small NORB (camera azimuth and elevation): "PoseCap outperformed CNNs on small NORB by achieving a lower
    test error rate": MSE 5.45 vs 44.67 (PoseNet at its best learning rate, 1e-4).
- a: emposecap
  b: posenet
  metric: azimuth_elevation_mse
  kind: better
  margin: "1 deg2"
  margin_reason: "a 1 deg error in both azimuth and elevation, (1^2 + 1^2) / 2; small NORB's own grid steps are 5 deg of elevation and 20 deg of azimuth (PoseCap thesis l. 307)"
  settings: [turntable]
  source: "PoseCap thesis, Appendix A.3, Tables A.2-A.3"
  statistic_source: "Table A.3 (l. 752-755): MSE 16.26 vs 44.67; §A.3 (l. 732)"
  statement: >-
    Small NORB: "DRPoseCap performed the best on small NORB, followed by EMPOSECap, and finally PoseNet":
    EM-routing PoseCap MSE 16.26 vs PoseNet 44.67.
- a: posecap
  b: emposecap
  metric: azimuth_elevation_mse
  kind: better
  margin: "1 deg2"
  margin_reason: "a 1 deg error in both azimuth and elevation, (1^2 + 1^2) / 2; small NORB's own grid steps are 5 deg of elevation and 20 deg of azimuth (PoseCap thesis l. 307)"
  settings: [turntable]
  source: "PoseCap thesis, Appendix A.3, Table A.3"
  statistic_source: "Table A.3 (l. 752-755): MSE 5.45 vs 16.26; §A.3 (l. 732)"
  statement: >-
    Small NORB (camera azimuth/elevation): dynamic routing beats EM routing, MSE 5.45 vs 16.26 (PoseNet
    44.67); the thesis blames EM's untuned ("sub-optimal") hyperparameters.
- a: posenet
  b: posecap
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, Table 4.7, §4.1.2"
  statistic_source: "Table 4.7 (l. 511-516): position / orientation error as PoseNet reports it on Cambridge (medians, Kendall et al. 2015); l. 509"
  statement: >-
    Position: PoseCap "fell short in accuracy which was achieved by PoseNet, on Shop Facade": 6.49 vs 1.25
    (m). (On small NORB PoseCap was better: see the turntable claims.)
- a: posenet
  b: posecap
  metric: rotation_error_deg_median
  kind: better
  margin: "0.25 deg"
  margin_reason: "the room's SfM labels' own median rotation error, 0.22 deg (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, Table 4.7, §4.1.2"
  statistic_source: "Table 4.7 (l. 511-516): position / orientation error as PoseNet reports it on Cambridge (medians, Kendall et al. 2015); l. 509"
  statement: >-
    Rotation: PoseCap is worse than PoseNet on Shop Facade: 12.91° vs 7.33°.
- a: posecap_split
  b: posecap
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, Tables 4.5-4.7, §4.1.2"
  statistic_source: "Table 4.7 (l. 511-516): position / orientation error as PoseNet reports it on Cambridge (medians, Kendall et al. 2015); l. 509"
  statement: >-
    Position: separate capsule networks for position and orientation (Caps-Pos-Net + Caps-Ori-Net) beat the
    joint PoseCap on Shop Facade: 4.77 vs 6.49 (m).
- a: posecap_split
  b: posecap
  metric: rotation_error_deg_median
  kind: better
  margin: "0.25 deg"
  margin_reason: "the room's SfM labels' own median rotation error, 0.22 deg (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, Tables 4.5-4.7, §4.1.2"
  statistic_source: "Table 4.7 (l. 511-516): position / orientation error as PoseNet reports it on Cambridge (medians, Kendall et al. 2015); l. 509"
  statement: >-
    Rotation: the split networks beat the joint PoseCap on Shop Facade, 5.45° vs 12.91°.
- a: posecap_split
  b: posenet
  metric: rotation_error_deg_median
  kind: better
  margin: "0.25 deg"
  margin_reason: "the room's SfM labels' own median rotation error, 0.22 deg (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, Tables 4.4-4.7, §4.1.2"
  statistic_source: "Table 4.7 (l. 511-516): position / orientation error as PoseNet reports it on Cambridge (medians, Kendall et al. 2015); l. 509"
  statement: >-
    Rotation: "Individual networks for estimating camera position and orientation - Cap-Pos-Net and
    Cap-Ori-Net gave a better accuracy for orientation than PoseNet" on Shop Facade: 5.45° vs 7.33° (in
    position they stay behind PoseNet, 4.77 vs 1.25 m).
# --- baselines: Sattler et al. 2019, as cited in the PoseCap thesis §1.2.2 and Table 1.1 (Shop Facade) ---
- a: retrieve
  b: posenet_bn
  metric: position_error_median
  kind: no_worse
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, §1.2.2, Table 1.1 (Sattler et al. 2019)"
  statistic_source: "Table 1.1 (l. 95-101), Sattler et al. 2019's median errors on Shop Facade; l. 93"
  statement: >-
    Position: APR methods "did not consistently outperform a handcrafted image retrieval baseline", i.e.
    retrieval is at least as good. Table 1.1 (Shop Facade): DenseVLAD 0.98 m vs PoseNet 1.19 m (in orientation
    DenseVLAD is worse, 7.90° vs 6.88°).
- a: localize
  b: posenet_bn
  metric: position_error_median
  kind: better
  margin: "5 mm"
  margin_reason: "the room's SfM labels' own median position error, 4.4 mm (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, §1.2.2, Table 1.1 (Sattler et al. 2019)"
  statistic_source: "Table 1.1 (l. 95-101), Sattler et al. 2019's median errors on Shop Facade; l. 93"
  statement: >-
    Position: APR methods are "significantly less accurate than structure-based methods"; Table 1.1 (Shop
    Facade): Active Search 0.01 m vs PoseNet 1.19 m.
- a: localize
  b: posenet_bn
  metric: rotation_error_deg_median
  kind: better
  margin: "0.25 deg"
  margin_reason: "the room's SfM labels' own median rotation error, 0.22 deg (bench/results/scale.json): a smaller difference is inside the labels' error"
  settings: [handheld]
  source: "PoseCap thesis, §1.2.2, Table 1.1 (Sattler et al. 2019)"
  statistic_source: "Table 1.1 (l. 95-101), Sattler et al. 2019's median errors on Shop Facade; l. 93"
  statement: >-
    Rotation: structure-based localization is more accurate than APR; Table 1.1 (Shop Facade): Active Search
    0.04° vs PoseNet 6.88°.
