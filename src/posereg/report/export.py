"""The report's machine-readable outputs: reports/metrics.csv (every metric) and reports/metrics.json
(a DVC metrics file: the headline numbers)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from posereg import io
from posereg.metrics import headline_keys
from posereg.report.load import Run
from posereg.settings import Evaluate


def write_metrics_json(run: Run, path: Path) -> None:
    """reports/metrics.json, a DVC metrics file: per method its headline numbers with their bootstrap and
    (several seeds) t intervals, so that ``dvc exp show`` lists them per experiment."""
    keys = headline_keys(run.thresholds, Evaluate.of(run.params).angle_error)
    suffixes = ("", "_ci_low", "_ci_high", "_t_low", "_t_high")
    out = {m.name: {"seeds": len(m.seeds) or 1, **{k + x: m.metrics[k + x] for k in keys for x in suffixes
                                                    if k + x in m.metrics}} for m in run.methods}
    io.write_json(out, path)


def write_metrics_csv(run: Run, path: Path) -> None:
    """One row per method, every metric a column: reports/metrics.csv."""
    rows = [{"method": m.name, "kind": m.kind, **{k: v for k, v in m.metrics.items() if not isinstance(v, (dict, list))}}
            for m in run.methods]
    io.write_table(pd.DataFrame(rows), path)
