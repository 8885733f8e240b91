# The theses' published result tables, transcribed from ../shared/seeds/*.txt (read by posereg.published).
#
# One entry per table: thesis (its file name), table, caption, data (what it was measured on), columns (name and
# unit), rows (label as printed, the matching posereg variant or null, values in column order) and
# optional notes. Values are the printed digits; units and "%" signs are moved into the column names, and
# null is a cell the thesis leaves empty or that cannot be read. The SpaceYNet thesis is an OCR'd text: its repairs
# (decimal commas, dropped points) are listed under notes.

# ---------------------------------------------------------------- the ultrasound PoseNet thesis
- thesis: 000_61db34d65fb79272.txt
  table: Table 3.2
  caption: Performance Accuracies of Various Ultrasound CNN Models
  data: >-
    real forearm ultrasound (GE LOGIQ 9, left inner forearm), 6DoF unconstrained, poses by OptiTrack (cm,
    degrees); 6592 training / 2826 test images; 20 epochs each
  columns: ["% within 1 cm", "% within 2 cm", "% within 10°", "% within 1 cm and 10°"]
  rows:
    - {label: "Baseline (PoseNet)", variant: posenet, values: [1.91, 5.52, 29.98, 0.39]}
    - {label: "Batch Norm", variant: posenet_bn, values: [3.47, 16.34, 49.75, 3.22]}
    - {label: "Batch Norm, Scaled L2-norm", variant: posenet_bn_scaled_l2, values: [0.53, 6.90, 44.83, 0.28]}
    - {label: "Batch Norm, L1-norm Loss", variant: posenet_bn_l1, values: [10.65, 34.75, 50.92, 9.24]}
    - {label: "Batch Norm, Scaled L1-norm", variant: posenet_bn_scaled_l1, values: [10.65, 35.56, 45.08, 8.00]}
    - {label: "Batch Norm, Size 512", variant: posenet_bn_large, values: [5.13, 28.13, 52.87, 4.74]}
    - {label: "Batch Norm, L1-norm Loss, Size 512", variant: posenet_bn_l1_large, values: [2.37, 8.92, 25.80, 1.10]}
    - {label: "Batch Norm, No Dropout", variant: posenet_bn_nodropout, values: [1.78, 8.95, 22.04, 1.01]}
  notes: >-
    The caption says the best model is in bold (bold is lost in the text; §3.6 names "Batch Norm, L1-norm
    Loss"). §3.4.1 gives 9.20% within 1 cm and 10° for the L1 model where the table has 9.24%.

- thesis: 000_61db34d65fb79272.txt
  table: Chapter 3 text
  caption: Mean errors of the Table 3.2 models, as stated in §3.1.1-§3.5.2 (not in any table)
  data: same as Table 3.2
  columns: ["mean Euclidean distance (cm)", "mean Euclidean angle distance (degrees)"]
  rows:
    - {label: "Baseline (PoseNet)", variant: posenet, values: [6.00, 19.95]}
    - {label: "Batch Norm", variant: posenet_bn, values: [4.02, 13.19]}
    - {label: "Batch Norm, Scaled L2-norm", variant: posenet_bn_scaled_l2, values: [5.13, 14.06]}
    - {label: "Batch Norm, L1-norm Loss", variant: posenet_bn_l1, values: [4.00, 14.42]}
    - {label: "Batch Norm, Scaled L1-norm", variant: posenet_bn_scaled_l1, values: [4.09, 15.63]}
    - {label: "Batch Norm, Size 512", variant: posenet_bn_large, values: [4.16, 12.72]}
    - {label: "Batch Norm, L1-norm Loss, Size 512", variant: posenet_bn_l1_large, values: [5.49, 23.57]}
    - {label: "Batch Norm, No Dropout", variant: posenet_bn_nodropout, values: [null, null]}
  notes: >-
    §3.1.1 gives the baseline's as "6.00" and "19.95" without units. The angle is the thesis's "Euclidean
    angle distance" over Euler angles (posereg.metrics.euler_distance_deg), not a geodesic rotation error.
    The text does not discuss the No Dropout model.

- thesis: 000_61db34d65fb79272.txt
  table: Table 4.1
  caption: Performance Accuracies of Ultrasound CNN on Ultrasound Phantom
  data: >-
    ultrasound phantom (CIRS General Purpose Ultrasound Phantom Model 054GS), OptiTrack poses, minimal
    rotation; 4059 images, 70% training / 30% test
  columns: ["average distance loss (cm)", "average angle loss (degrees)", "% within 1 cm", "% within 2 cm",
            "% within 10°", "% within 1 cm and 10°", "standard deviation of distance (cm)",
            "standard deviation of angle (degrees)"]
  rows:
    - {label: "Ultrasound CNN", variant: posenet_bn_l1,
       values: [0.16, 15.40, 100.00, 100.00, 79.00, 79.00, 0.027, 24.290]}
  notes: The two standard deviations are the table's footnotes 1 and 2.

- thesis: 000_61db34d65fb79272.txt
  table: Table 4.2
  caption: Performance Accuracies of Ultrasound CNN on Constrained Forearm Data
  data: >-
    real forearm ultrasound, movement constrained to one axis along the forearm with no rotation, OptiTrack
    poses; 1686 images (1687 in §2.1), 70% training / 30% test
  columns: ["average distance loss (cm)", "average angle loss (degrees)", "% within 1 cm", "% within 2 cm",
            "% within 10°", "% within 1 cm and 10°", "standard deviation of distance (cm)",
            "standard deviation of angle (degrees)"]
  rows:
    - {label: "Ultrasound CNN", variant: posenet_bn_l1,
       values: [0.45, 6.90, 97.70, 97.70, 95.40, 95.40, 0.293, 14.822]}
  notes: The two standard deviations are the table's footnotes 3 and 4.

# ---------------------------------------------------------------- the SpaceYNet thesis
- thesis: 001_e209dc5d0f27c904.txt
  table: Table 5.1
  caption: >-
    The Adam optimizer converges faster and higher than SGD, Adadelta, and RMSProp, performing with Eq. 5.1
    to regress the robot pose.
  data: >-
    robot pose regression, validation after ten epochs on a reduced training set (§5.1.0.1); the data set
    and network are not named
  columns: ["Eq. 5.1 (%)", "Eq. 5.2 (%)", "Eq. 5.3 (%)"]
  rows:
    - {label: "SGD", variant: null, values: [32.45, 29.63, 27.78]}
    - {label: "Adam", variant: null, values: [38.91, 31.79, 29.42]}
    - {label: "Adadelta", variant: null, values: [26.24, 34.37, 28.56]}
    - {label: "RMSProp", variant: null, values: [30.57, 28.04, 27.96]}
  notes: >-
    Columns are the three loss functions of Eqs. 5.1-5.3 (OCR-damaged).
    What the percentage measures is not stated beyond "obtained better convergence ... being 38.91%".
    Footnotes: SGD with momentum 0.9 and Nesterov, Adam with AMSGrad; their learning rates are unreadable
    (OCR "10~°" and "10~*").
    Eq. 5.1 appears to be a mean squared difference (OCR "1/n sum (d_i - d^_i)^2").

- thesis: 001_e209dc5d0f27c904.txt
  table: Figure 5.2
  caption: >-
    Comparative result of the approximate rate of PoseNet and SpaceYNet to the ground-truth on the RGB-D
    Scenes Dataset v.2 (% of test frames where each network is closer to the ground truth, per axis)
  data: RGB-D Scenes Dataset v.2, poses from VisualSfM; 70% training / 30% test
  columns: ["X-axis (% closer)", "Y-axis (% closer)", "Z-axis (% closer)", "yaw (% closer)", "average (% closer)"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [40.45, 30.40, null, null, null]}
    - {label: "SpaceYNet", variant: spaceynet_v1, values: [59.55, 69.60, 56.36, null, 61.83]}
  notes: >-
    SpaceYNet's values are from the text of §5.1.2.1; PoseNet's X and Y are the bar labels that survive in
    the figure ("40,45%", "30,40%"). The yaw bars are not in the text: "PoseNet was better to predict the
    Yaw camera rotation but not too far". 61.83% is the mean of SpaceYNet's three axes.

- thesis: 001_e209dc5d0f27c904.txt
  table: Figure 5.8
  caption: >-
    Comparative result approximate values of PoseNet and SpaceYNet to the ground-truth on the LaSER Dataset
  data: LaSER dataset (TurtleBot RGB-D frames in the LaSER lab, EKF odometry poses, z constant); 70% / 30%
  columns: ["average (% closer)"]
  rows:
    - {label: "SpaceYNet", variant: spaceynet_v1, values: [57.55]}
  notes: >-
    Only the average is in the text; per axis it says SpaceYNet was better on two position axes and on yaw,
    PoseNet on the Y axis ("but not too far").

- thesis: 001_e209dc5d0f27c904.txt
  table: Figure 5.19
  caption: >-
    Comparative result approximate values of SpaceYNet v.1 and SpaceYNet v.2 to the ground-truth on the
    LaSER Dataset
  data: LaSER dataset
  columns: ["X-axis (% closer)", "Y-axis (% closer)", "yaw (% closer)", "overall (% closer)"]
  rows:
    - {label: "SpaceYNet v.1", variant: spaceynet_v1, values: [null, 27.55, 48.56, null]}
    - {label: "SpaceYNet v.2", variant: spaceynet_v2, values: [null, 72.45, 51.44, 67.5]}
  notes: >-
    Bar labels as OCR'd: "2755%" and "72,45%" (Y), "48,56%" and "5144%" (yaw); the X-axis bars are lost.
    67.5% is from §5.1.3.2 ("SpaceYNet v.2 is 67.5% of times better than SpaceYNet v.1").

- thesis: 001_e209dc5d0f27c904.txt
  table: Abstract
  caption: SpaceYNet (v.1) better than PoseNet "in global percentages"
  data: RGB-D Scenes Dataset v.2 (public) and LaSER dataset (new)
  columns: ["RGB-D Scenes v2 (% better)", "LaSER (% better)"]
  rows:
    - {label: "SpaceYNet vs PoseNet", variant: spaceynet_v1, values: [58.42, 56.06]}
  notes: >-
    Differs from Chapter 5 (61.83% and 57.55%). The abstract also gives 67,5% for v.2 over v.1 and says v.2
    "presented advantage of accuracy" over ContextualNet, with no number.

# ---------------------------------------------------------------- the PoseCap thesis
- thesis: 002_51661b95ac548bb7.txt
  table: Table 1.1
  caption: Result of different models on Shop Facade dataset
  data: Cambridge Landmarks, Shop Facade (results quoted from Sattler et al. 2019, not the thesis's own)
  columns: ["position error (m)", "orientation error (degrees)"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [1.19, 6.88]}
    - {label: "MapNet", variant: null, values: [1.07, 4.70]}
    - {label: "Active Search", variant: null, values: [0.01, 0.04]}
    - {label: "DenseVLAD", variant: null, values: [0.98, 7.90]}
  notes: >-
    Printed as one column "Position/OrientationError" ("1.19 / 6.88"); units not printed. posereg's
    structure-based (localize) and retrieval (retrieve) baselines play the roles of Active Search and
    DenseVLAD, but they are not the same methods.

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.1
  caption: Testing results for different values of learning rate for PoseNet on small NORB
  data: small NORB, one object instance (hippopotamus), one camera; 648 training / 324 test images, 96x96
  columns: ["learning rate", "MSE loss (azimuth, elevation)"]
  rows:
    - {label: "PoseNet, lr 0.0001", variant: posenet, values: [0.0001, 44.67]}
    - {label: "PoseNet, lr 0.0005", variant: posenet, values: [0.0005, 58.47]}
    - {label: "PoseNet, lr 0.001", variant: posenet, values: [0.001, 84.78]}

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.2
  caption: Test result for PoseCap on small NORB
  data: small NORB, as Table 4.1
  columns: ["learning rate", "epochs", "MSE loss (azimuth, elevation)"]
  rows:
    - {label: "PoseCap", variant: posecap, values: [0.001, 1490, 5.45]}
  notes: Capsule outputs multiplied by 360 (azimuth) and 90 (elevation).

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.3
  caption: Results on small NORB
  data: small NORB, as Table 4.1
  columns: ["MSE loss (azimuth, elevation)"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [44.67]}
    - {label: "DRCapsNet", variant: posecap, values: [5.45]}
  notes: Printed transposed (one row, columns PoseNet and DRCapsNet).

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.4
  caption: PoseNet error on Shop Facade
  data: Cambridge Landmarks, Shop Facade; 231 training / 103 test images, 455x256
  columns: ["position error (m)", "orientation error (degrees)", "beta", "learning rate", "epoch"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [1.25, 7.33, 100, 0.0005, 425]}
  notes: Printed "1.25m" and "7.33°".

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.5
  caption: Result of Individual Networks
  data: Cambridge Landmarks, Shop Facade, as Table 4.4
  columns: ["min error (m for position, degrees for orientation)", "learning rate", "beta", "epoch"]
  rows:
    - {label: "Position (Cap-Pos-Net)", variant: posecap_split, values: [4.77, 0.001, 0, 320]}
    - {label: "Orientation (Caps-Ori-Net)", variant: posecap_split, values: [5.45, 0.001, 500, 860]}
  notes: >-
    Printed transposed (rows Min Error, Learning Rate, Beta, Epoch; columns Position, Orientation); units not
    printed. Position outputs multiplied by 100. posecap_split is the two networks evaluated together.

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.6
  caption: Result of PoseCap Network
  data: Cambridge Landmarks, Shop Facade, as Table 4.4
  columns: ["min position error (m)", "min orientation error (degrees)", "learning rate", "beta", "epoch"]
  rows:
    - {label: "PoseCap", variant: posecap, values: [6.49, 12.91, 0.001, 1000, 1110]}
  notes: >-
    The beta sweep: PoseCap was trained with beta = 1, 100, 500 and 1000 (Figs 4.11-4.14), but only the best,
    beta = 1000, is printed; Caps-Ori-Net was shown for beta = 100 and 500 (Fig 4.10), Table 4.5 prints 500.
    The other betas' errors exist only as curves.

- thesis: 002_51661b95ac548bb7.txt
  table: Table 4.7
  caption: Results on Shop Facade
  data: Cambridge Landmarks, Shop Facade, as Table 4.4
  columns: ["position error (m)", "orientation error (degrees)"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [1.25, 7.33]}
    - {label: "PoseCap", variant: posecap, values: [6.49, 12.91]}
    - {label: "Caps-Ori-Net and Caps-Pos-Net", variant: posecap_split, values: [4.77, 5.45]}
  notes: Units not printed (Table 4.4 prints m and °).

- thesis: 002_51661b95ac548bb7.txt
  table: Table A.3
  caption: Results on small NORB
  data: small NORB, as Table 4.1
  columns: ["MSE loss (azimuth, elevation)"]
  rows:
    - {label: "PoseNet", variant: posenet, values: [44.67]}
    - {label: "DRCapsNet", variant: posecap, values: [5.45]}
    - {label: "EMCapsNet", variant: emposecap, values: [16.26]}
  notes: Printed transposed. EMPoseCap's hyperparameters are in Table A.2 (epoch 445, min error 16.26).
