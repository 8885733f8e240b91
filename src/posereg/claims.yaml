# The seeds' claims, the default of report.claims (params.yaml: `claims: seeds`), read by posereg.claims.
# Each a paired comparison of a and b on the same test images, a claimed better (lower error) than b
# (README "Claims"). Every metric is a median over test images: the seeds
# report means and "% within" figures, but a mean is inf as soon as one image fails, and a median is the
# statistic the seeds' own baseline papers use. ``margin`` (an equivalence margin, in the data's units:
# cm for the ultrasound capture, m for the room captures) is left out: set it where a tie is the claim.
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
