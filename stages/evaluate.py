"""evaluate: every variant x training seed predicts the test split, de-standardised and scored."""

import argparse

from posereg import io
from posereg.evaluation import TestSplit, combine_runs, evaluate_run, read_combinations, write_run
from posereg.metrics import read_euler_frame, read_resolved_thresholds, sphere_target
from posereg.params import Section, load_params, read_seeds, run_dir
from posereg.poses import PoseStats
from posereg.stage import atomic_dir, atomic_file, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml", help="its models (the variants), combine and seeds")
    ap.add_argument("--models", default="models", help="models/<variant>/seed<s>/model.pt (the train stages)")
    ap.add_argument("--test", default="data/split/test.csv")
    ap.add_argument("--scoring", default="data/scoring.json", help="the thresholds (the scoring stage)")
    ap.add_argument("--frames", default="data/frames")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--out", default="results/variants", help="<out>/<variant>/seed<s>/")
    ap.add_argument("--summary", default="results/variants.json",
                    help="every run's metrics in one file, {variant: {seed<s>: metrics}} (the DVC metrics file)")
    args = ap.parse_args()
    params = load_params(args.params)
    variants, seeds = list(Section.of(params, "models").data), read_seeds(params)
    stats = PoseStats.from_dict(io.read_json(args.stats))
    split = TestSplit.read(args.test, args.frames, stats, read_resolved_thresholds(args.scoring),
                           sphere_target(io.read_json(args.capture)), read_euler_frame(args.scoring))
    combinations = read_combinations(params)
    summary = {}
    with atomic_dir(args.out) as tmp:
        for seed in seeds:
            results = {v: evaluate_run(run_dir(args.models, v, seed) / "model.pt", v, split) for v in variants}
            results |= {name: combine_runs(results[pos], results[rot], split)
                        for name, (pos, rot) in combinations.items()}
            for name, result in results.items():
                write_run(result, run_dir(tmp, name, seed))
                summary.setdefault(name, {})[f"seed{seed}"] = m = result.metrics
                print(f"evaluate {name} seed {seed}: median {m['position_error_median']:.3f} {stats.units}, "
                      f"{m['rotation_error_deg_median']:.2f} deg over {m['count']} test images")
        with atomic_file(args.summary) as f:
            io.write_json(summary, f)


if __name__ == "__main__":
    run_stage(main)
