# The pipeline (DESIGN.md, The DAG). Each stage declares its script and the posereg modules
# it imports (tests/test_lineage.py checks this), so a code change re-runs what it affects.
stages:
  capture:
    cmd: python stages/capture.py --out data/raw
    deps:
      - stages/capture.py
      - src/posereg/__init__.py
      - src/posereg/capture
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/stage.py
    params:
      - capture
    outs:
      - data/raw

  crop_resize:
    cmd: python stages/crop_resize.py --raw data/raw --out data/frames
    deps:
      - stages/crop_resize.py
      - src/posereg/__init__.py
      - src/posereg/errors.py
      - src/posereg/images.py
      - src/posereg/io.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/stage.py
      - data/raw
    params:
      - crop
      - image
    outs:
      - data/frames

  sfm:
    cmd: python stages/sfm.py --frames data/frames --capture data/raw/capture.json --out data/labels
    deps:
      - stages/sfm.py
      - src/posereg/__init__.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - data/frames
      - data/raw/capture.json
    params:
      - sfm
    outs:
      - data/labels

  standardize:
    cmd: python stages/standardize.py --labels data/labels --out data/standardized
    deps:
      - stages/standardize.py
      - src/posereg/__init__.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/poses.py
      - src/posereg/stage.py
      - data/labels
    outs:
      - data/standardized

  split:
    cmd: python stages/split.py --poses data/standardized/poses.csv --stats data/standardized/stats.json --out data/split
    deps:
      - stages/split.py
      - src/posereg/__init__.py
      - src/posereg/data.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/stage.py
      - data/standardized/poses.csv
      - data/standardized/stats.json
    params:
      - split
    outs:
      - data/split

  variants:                # every variant's resolved settings; each train depends on its own file only
    cmd: python stages/variants.py --out data/variants
    deps:
      - stages/variants.py
      - src/posereg/__init__.py
      - src/posereg/chance.py
      - src/posereg/data.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/keys.py
      - src/posereg/losses.py
      - src/posereg/models
      - src/posereg/params.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - src/posereg/training.py
    params:
      - loss
      - train
      - models
    outs:
      - data/variants

  train:
    matrix:                # every variant x every training seed: train@<variant>-<seed>
      variant: ${models}
      seed: ${seeds}
    cmd: >-
      python stages/train.py --variant ${item.variant} --seed ${item.seed} --settings data/variants/${item.variant}.json
      --out models/${item.variant}/seed${item.seed} --live dvclive/${item.variant}/seed${item.seed}
    deps:
      - stages/train.py
      - src/posereg/__init__.py
      - src/posereg/chance.py
      - src/posereg/data.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/losses.py
      - src/posereg/models
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - src/posereg/training.py
      - data/split/train.csv
      - data/frames
      - data/labels
      - data/standardized/stats.json
      - data/variants/${item.variant}.json
    outs:
      - models/${item.variant}/seed${item.seed}
    plots:
      - dvclive/${item.variant}/seed${item.seed}/plots/metrics
    metrics:
      - dvclive/${item.variant}/seed${item.seed}/metrics.json

  evaluate:
    matrix:                # every variant x every training seed: evaluate@<variant>-<seed>
      variant: ${models}
      seed: ${seeds}
    cmd: >-
      python stages/evaluate.py --variant ${item.variant} --seed ${item.seed}
      --model models/${item.variant}/seed${item.seed}/model.pt --out results/${item.variant}/seed${item.seed}
    deps:
      - stages/evaluate.py
      - src/posereg/__init__.py
      - src/posereg/data.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/inference.py
      - src/posereg/io.py
      - src/posereg/losses.py
      - src/posereg/metrics.py
      - src/posereg/stats.py
      - src/posereg/models
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/stage.py
      - models/${item.variant}/seed${item.seed}/model.pt
      - data/split/test.csv
      - data/split/split.json
      - data/frames
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - evaluate
    outs:
      - results/${item.variant}/seed${item.seed}/predictions.csv
      - results/${item.variant}/seed${item.seed}/depth
    metrics:
      - results/${item.variant}/seed${item.seed}/metrics.json

  mean:
    cmd: >-
      python stages/mean.py --train data/split/train.csv --test data/split/test.csv
      --stats data/standardized/stats.json --capture data/raw/capture.json --out results/mean
    deps:
      - stages/mean.py
      - src/posereg/__init__.py
      - src/posereg/baselines/__init__.py
      - src/posereg/chance.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/metrics.py
      - src/posereg/stats.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - data/split/train.csv
      - data/split/test.csv
      - data/split/split.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - evaluate
    outs:
      - results/mean/predictions.csv
    metrics:
      - results/mean/metrics.json

  localize:
    cmd: >-
      python stages/localize.py --frames data/frames --labels data/labels
      --train data/split/train.csv --test data/split/test.csv --stats data/standardized/stats.json
      --capture data/raw/capture.json --out results/localize
    deps:
      - stages/localize.py
      - src/posereg/__init__.py
      - src/posereg/baselines/__init__.py
      - src/posereg/baselines/localization.py
      - src/posereg/chance.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/metrics.py
      - src/posereg/stats.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - data/frames
      - data/labels
      - data/split/train.csv
      - data/split/test.csv
      - data/split/split.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - localize
      - sfm
      - evaluate
    outs:
      - results/localize/predictions.csv
    metrics:
      - results/localize/metrics.json

  retrieve:
    cmd: >-
      python stages/retrieve.py --frames data/frames --train data/split/train.csv --test data/split/test.csv
      --stats data/standardized/stats.json --capture data/raw/capture.json --out results/retrieve
    deps:
      - stages/retrieve.py
      - src/posereg/__init__.py
      - src/posereg/baselines/__init__.py
      - src/posereg/baselines/retrieval.py
      - src/posereg/chance.py
      - src/posereg/errors.py
      - src/posereg/geometry.py
      - src/posereg/io.py
      - src/posereg/metrics.py
      - src/posereg/stats.py
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/sfm.py
      - src/posereg/stage.py
      - data/frames/frames
      - data/split/train.csv
      - data/split/test.csv
      - data/split/split.json
      - data/standardized/stats.json
      - data/raw/capture.json
    params:
      - retrieve
      - evaluate
    outs:
      - results/retrieve/predictions.csv
    metrics:
      - results/retrieve/metrics.json

  report:
    cmd: >-
      python stages/report.py --results results --live dvclive --models models --capture data/raw/capture.json
      --sfm data/labels/sfm.json --split data/split/split.json --frames data/frames --out reports
    deps:
      - stages/report.py
      - src/posereg/__init__.py
      - src/posereg/chance.py
      - src/posereg/data.py
      - src/posereg/errors.py
      - src/posereg/figures.py
      - src/posereg/geometry.py
      - src/posereg/inference.py
      - src/posereg/io.py
      - src/posereg/losses.py
      - src/posereg/metrics.py
      - src/posereg/stats.py
      - src/posereg/models
      - src/posereg/keys.py
      - src/posereg/params.py
      - src/posereg/poses.py
      - src/posereg/report.py
      - src/posereg/claims.py
      - src/posereg/published.py
      - src/posereg/published.yaml
      - src/posereg/stage.py
      - src/posereg/visualize.py
      - data/raw/capture.json
      - data/labels/sfm.json
      - data/split/split.json
      - data/variants
      - data/frames
      - results
      - dvclive
      - models
    params:
      - seeds
      - models
      - report
      - evaluate
    outs:
      - reports/report.md
      - reports/report.html
      - reports/figures
      - reports/metrics.csv
    metrics:
      - reports/metrics.json   # per method: headline numbers, bootstrap intervals, t-intervals over seeds
