"""What the shared training seed does to a claim's seeds' part (issue 41): common random numbers.

A training seed fixes a variant's data order and augmentation draws (their own generator, the same for
every variant with as many training samples) and its initial weights (torch's global generator: the same
weights wherever two variants build the same layers, e.g. the loss rows of one architecture). A claim
pairs seed i of a with seed i of b, so what the seed shares cancels in the per-seed differences. This
reads a finished run's predictions and prints, per claim pair in it, the variance over seeds of the paired
differences against that of unpaired seeds (var a + var b), and the pooled ratio over every pair:

    python bench/common_random_numbers.py /tmp/proto_ultrasound_posenet [more runs]

A ratio under 1 is what pairing the seeds gains; about 1, the seed shares nothing that matters.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from posereg.claims import METRICS, read_claims

def per_seed_medians(run: Path, variant: str, column: str) -> np.ndarray | None:
    """The median of ``column`` over the test images of each training seed of ``variant`` in ``run``."""
    tables = [pd.read_csv(t) for t in sorted((run / "results" / "variants" / variant).glob("seed*/predictions.csv"))]
    if len(tables) < 2 or column not in tables[0].columns:  # one seed, or an error the report derives (small NORB's)
        return None
    return np.array([float(np.median(t[column])) for t in tables])


def pairs(run: Path) -> list[tuple[str, str, str, float, float]]:
    """(a, b, column, variance of the paired per-seed differences, var a + var b) of each claim pair in ``run``."""
    seen, out = set(), []
    for claim in read_claims("theses"):
        column = METRICS[claim["metric"]].column
        key = (claim["a"], claim["b"], column)
        if key in seen:
            continue
        seen.add(key)
        a, b = (per_seed_medians(run, m, column) for m in key[:2])
        if a is None or b is None or len(a) != len(b):
            continue
        out.append((*key, float(np.var(a - b, ddof=1)), float(np.var(a, ddof=1) + np.var(b, ddof=1))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="checkouts whose results/ hold a finished run")
    args = parser.parse_args()
    for run in args.runs:
        rows = pairs(run)
        print(f"{run}: {len(rows)} claim pairs with several seeds")
        print("| a | b | error | var(paired a - b) | var a + var b | ratio |")
        print("|---|---|---|---|---|---|")
        for a, b, column, paired, unpaired in rows:
            ratio = paired / unpaired if unpaired > 0 else float("nan")
            print(f"| {a} | {b} | {column} | {paired:.4g} | {unpaired:.4g} | {ratio:.2f} |")
        if rows:
            pooled = sum(r[3] for r in rows) / sum(r[4] for r in rows)
            print(f"pooled ratio {pooled:.2f} over {len(rows)} pairs")


if __name__ == "__main__":
    main()
