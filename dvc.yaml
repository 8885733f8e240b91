# The pipeline (DESIGN.md, The DAG). The sources stage writes, per stage script, the posereg files
# it imports with their md5 (data/sources/<script>.json); each stage depends on its own manifest,
# so a code change re-runs exactly the stages it can affect (tests/test_lineage.py).
stages:
  sources:                 # also checks every setting, before any other stage writes anything
    cmd: python stages/sources.py --root . --out data/sources
    deps:
      - stages
      - src/posereg
    params:
      - seeds
      - loss
      - capture
      - crop
      - image
      - sfm
      - standardize
      - split
      - train
      - models
      - combine
      - localize
      - retrieve
      - evaluate
      - report
    outs:
      - data/sources

  capture:
    cmd: python stages/capture.py --out data/raw
    deps:
      - data/sources/capture.json
    params:
      - capture
    outs:                  # the md5 of every file written, in place of the folder (DESIGN.md); capture.json for its readers
      - data/raw/manifest.json
      - data/raw/capture.json

  crop_resize:
    cmd: python stages/crop_resize.py --raw data/raw --out data/frames --sfm-out data/sfm_frames
    deps:
      - data/sources/crop_resize.json
      - data/raw/manifest.json
    params:
      - crop
      - image
      - sfm.max_image_size
    outs:
      - data/frames/manifest.json
      - data/sfm_frames/manifest.json  # the crops at their own resolution (up to sfm.max_image_size): SfM's input

  sfm:
    cmd: python stages/sfm.py --frames data/sfm_frames --capture data/raw/capture.json --out data/labels
    deps:
      - data/sources/sfm.json
      - data/sfm_frames/manifest.json
      - data/raw/capture.json
    params:
      - sfm
    outs:
      - data/labels

  standardize:
    cmd: python stages/standardize.py --labels data/labels --out data/standardized
    deps:
      - data/sources/standardize.json
      - data/labels
    params:
      - standardize
    outs:
      - data/standardized

  split:
    cmd: python stages/split.py --poses data/standardized/poses.csv --stats data/standardized/stats.json --out data/split
    deps:
      - data/sources/split.json
      - data/standardized/poses.csv
      - data/standardized/stats.json
    params:
      - split
    outs:
      - data/split

  scoring:                 # the evaluate thresholds in the data's units; every scoring stage reads this file, not params
    cmd: >-
      python stages/scoring.py --stats data/standardized/stats.json --split-info data/split/split.json
      --train data/split/train.csv --out data/scoring.json
    deps:
      - data/sources/scoring.json
      - data/standardized/stats.json
      - data/split/split.json
      - data/split/train.csv
    params:
      - evaluate
    outs:
      - data/scoring.json

  variants:                # every variant's resolved settings; each train depends on its own file only
    cmd: python stages/variants.py --out data/variants
    deps:
      - data/sources/variants.json
    params:
      - loss
      - train
      - models
      - combine
      - report.headline      # checked here, before any training: the report leads with one of the variants
    outs:
      - data/variants

  train:
    matrix:                # every variant x every training seed: train@<variant>-<seed>
      variant: ${models}
      seed: ${seeds}
    cmd: >-
      python stages/train.py --variant ${item.variant} --seed ${item.seed} --settings data/variants/${item.variant}.json
      --split data/split --frames data/frames --labels data/labels --stats data/standardized/stats.json
      --resume-dir .resume --out models/${item.variant}/seed${item.seed} --live dvclive/${item.variant}/seed${item.seed}
    deps:
      - data/sources/train.json
      - data/split/train.csv
      - data/frames/manifest.json
      - data/labels
      - data/standardized/stats.json
      - data/variants/${item.variant}.json
    outs:
      - models/${item.variant}/seed${item.seed}
      - dvclive/${item.variant}/seed${item.seed}/metrics.json   # the training summary (steps, device, precision)
    plots:
      - dvclive/${item.variant}/seed${item.seed}/plots/metrics:
          x: step
          x_label: epoch          # dvclive's step is one epoch here

  evaluate:                # every variant x every training seed in one process: the start-up (torch) paid once
    cmd: >-
      python stages/evaluate.py --models models --test data/split/test.csv --scoring data/scoring.json
      --frames data/frames --stats data/standardized/stats.json --capture data/raw/capture.json
      --out results/variants --summary results/variants.json
    deps:
      - data/sources/evaluate.json
      - models
      - data/split/test.csv
      - data/scoring.json
      - data/frames/manifest.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - models
      - combine
      - seeds
    outs:
      - results/variants
      - results/variants.json   # {variant: {seed<s>: metrics}}, every run's metrics (not a DVC metric: reports/headline.json is)

  mean:
    cmd: >-
      python stages/mean.py --train data/split/train.csv --test data/split/test.csv
      --stats data/standardized/stats.json --capture data/raw/capture.json --scoring data/scoring.json --out results/mean
    deps:
      - data/sources/mean.json
      - data/split/train.csv
      - data/split/test.csv
      - data/scoring.json
      - data/standardized/stats.json
      - data/raw/capture.json
    outs:
      - results/mean/predictions.csv
      - results/mean/metrics.json

  localize:
    cmd: >-
      python stages/localize.py --frames data/sfm_frames --labels data/labels
      --train data/split/train.csv --test data/split/test.csv --stats data/standardized/stats.json
      --capture data/raw/capture.json --scoring data/scoring.json --out results/localize
    deps:
      - data/sources/localize.json
      - data/sfm_frames/manifest.json
      - data/labels
      - data/split/train.csv
      - data/split/test.csv
      - data/scoring.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - localize
      - sfm
    outs:
      - results/localize/predictions.csv
      - results/localize/metrics.json

  retrieve:
    cmd: >-
      python stages/retrieve.py --frames data/frames --train data/split/train.csv --test data/split/test.csv
      --stats data/standardized/stats.json --capture data/raw/capture.json --scoring data/scoring.json
      --out results/retrieve
    deps:
      - data/sources/retrieve.json
      - data/frames/manifest.json
      - data/split/train.csv
      - data/split/test.csv
      - data/scoring.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - retrieve
    outs:
      - results/retrieve/predictions.csv
      - results/retrieve/metrics.json

  report:
    cmd: >-
      python stages/report.py --results results --live dvclive --models models --capture data/raw/capture.json
      --sfm data/labels/sfm.json --split data/split/split.json --frames data/frames --variants data/variants --out reports
    deps:
      - data/sources/report.json
      - protocols
      - data/raw/capture.json
      - data/labels/sfm.json
      - data/split/split.json
      - data/variants
      - data/frames/manifest.json
      - results
      - dvclive
      - models
    params:
      - seeds
      - models
      - combine
      - report
      - evaluate
    outs:
      - reports/report.md
      - reports/report.html
      - reports/figures
      - reports/metrics.csv
      - reports/metrics.json   # per method: headline numbers, bootstrap intervals, t-intervals over seeds
      - reports/plots
    metrics:
      - reports/headline.json  # what the run found in about a dozen numbers: the columns of dvc exp show

# The accuracy of a run as DVC plots, so that `dvc plots diff <exp>` overlays two experiments' error CDFs
# (the report's roles: the headline variant, report.headline, and each baseline).
plots:
  - position error CDF:
      template: linear
      x: position_error
      y:
        reports/plots/position_cdf.csv: [headline, retrieve, mean]
      x_label: position error (data units)
      y_label: share of test images
  - rotation error CDF:
      template: linear
      x: rotation_error_deg
      y:
        reports/plots/rotation_cdf.csv: [headline, retrieve, mean]
      x_label: rotation error (deg)
      y_label: share of test images
  - per-axis position error:
      template: bar_horizontal
      x: headline
      y:
        reports/plots/axis_errors.csv: axis
      x_label: mean absolute error of the headline variant (data units)
      y_label: axis
