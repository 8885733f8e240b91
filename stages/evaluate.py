"""evaluate: every variant x training seed predicts the test split, de-standardised and scored."""

import argparse

from posereg import io
from posereg.evaluation import TestSplit, combine_runs, evaluate_run, write_run
from posereg.metrics import Scoring
from posereg.params import read_seeds, run_dir
from posereg.poses import PoseStats
from posereg.settings import load_params, variant_names
from posereg.stage import atomic_dir, atomic_file, run_stage
from posereg.variants import read_combinations


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml", help="its models (the variants), combine and seeds")
    ap.add_argument("--models", required=True, help="models/<variant>/seed<s>/model.pt (the train stages)")
    ap.add_argument("--test", required=True)
    ap.add_argument("--scoring", required=True, help="the thresholds (the scoring stage)")
    ap.add_argument("--frames", required=True)
    ap.add_argument("--stats", required=True)
    ap.add_argument("--capture", required=True)
    ap.add_argument("--out", required=True, help="<out>/<variant>/seed<s>/")
    ap.add_argument("--summary", required=True,
                    help="every run's metrics in one file, {variant: {seed<s>: metrics}} (the DVC metrics file)")
    args = ap.parse_args()
    params = load_params(args.params)
    variants, seeds = variant_names(params), read_seeds(params)
    stats = PoseStats.from_dict(io.read_json(args.stats))
    split = TestSplit.read(args.test, args.frames, stats, Scoring.read(args.scoring, args.capture))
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
