"""The report's machine-readable outputs: reports/headline.json (the DVC metrics file: what the run found),
reports/metrics.csv (every metric), reports/metrics.json (per method the headline numbers with their
intervals) and reports/plots/ (the error CDFs and per-axis errors as DVC plots)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from posereg import io
from posereg.metrics import AXES, headline_keys
from posereg.report.audit import PART_KEYS
from posereg.report.conclusion import best_variant
from posereg.report.load import Method, Run, method_axis_errors
from posereg.report.sections import Findings
from posereg.settings import Evaluate


def write_metrics_json(run: Run, path: Path) -> None:
    """reports/metrics.json: per method its headline numbers with their bootstrap and (several seeds) t
    intervals."""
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


def headline_metrics(run: Run, found: Findings) -> dict:
    """reports/headline.json, the pipeline's DVC metrics file: a dozen numbers that say what a run found, so that
    ``dvc exp show --only-changed`` compares experiments at a glance (every number per method stays in
    metrics.json and metrics.csv)."""
    pos, rot = PART_KEYS["position"], PART_KEYS["rotation"]
    out: dict = {}
    if found.lead is not None:
        m = found.lead.method.metrics
        out["headline"] = {"variant": found.lead.method.name, "position_median": m.get(pos),
                           "position_ci_low": m.get(f"{pos}_ci_low"), "position_ci_high": m.get(f"{pos}_ci_high"),
                           "rotation_median": m.get(rot)}
    variants = [m for m in run.methods if m.kind == "variant"]
    for part, key in PART_KEYS.items():
        best = best_variant(variants, key)
        if best is not None:
            out[f"best_{part}"] = {"variant": best.name, "median": best.metrics[key]}
    for m in run.methods:
        if m.kind == "baseline":
            out[m.name] = {"position_median": m.metrics.get(pos), "rotation_median": m.metrics.get(rot)}
    out["variants"] = {"trained": len(variants), "learned": sum(s == "learned" for s in found.status.values())}
    out["claims"] = {k: found.verdicts.get(k, 0) for k in ("supported", "reversed", "not supported", "inconclusive")}
    return out


def write_headline_json(run: Run, found: Findings, path: Path) -> None:
    io.write_json(headline_metrics(run, found), path)


CDF_POINTS = 200  # points of the common error grid of the CDF plots


def _roles(run: Run, found: Findings) -> dict[str, Method]:
    """The methods the DVC plots draw, by a role name that is the same in every experiment: the headline
    variant and each baseline."""
    roles = {"headline": found.lead.method} if found.lead is not None else {}
    return roles | {m.name: m for m in run.methods if m.kind == "baseline"}


def cdf_table(run: Run, found: Findings, column: str) -> pd.DataFrame:
    """The share of test images within each error of a common grid (0 to the largest finite error), per role:
    the error CDFs as a DVC plot (``dvc plots diff`` overlays two experiments' headline curves)."""
    roles = _roles(run, found)
    errors = {name: m.predictions[column].to_numpy(float) for name, m in roles.items()}
    finite = np.concatenate([e[np.isfinite(e)] for e in errors.values()] or [np.zeros(1)])
    grid = np.linspace(0.0, float(finite.max()) if finite.size else 1.0, CDF_POINTS)
    shares = {name: [float(np.mean(np.nan_to_num(e, nan=np.inf) <= x)) for x in grid] for name, e in errors.items()}
    return pd.DataFrame({column: grid, **shares})


def axis_table(run: Run, found: Findings) -> pd.DataFrame:
    """Each role's mean absolute error per position axis (data units): the per-axis errors as a DVC plot."""
    rows = []
    for axis in AXES[:3]:
        row = {"axis": axis}
        for name, m in _roles(run, found).items():
            row[name] = float(np.nanmean(np.abs(method_axis_errors(m)[axis])))
        rows.append(row)
    return pd.DataFrame(rows)


def write_plots(run: Run, found: Findings, folder: Path) -> None:
    """reports/plots/: position_cdf.csv, rotation_cdf.csv, axis_errors.csv (dvc.yaml's ``plots``)."""
    folder.mkdir(parents=True, exist_ok=True)
    for column, name in ((io.ERRORS[0], "position_cdf.csv"), (io.ERRORS[1], "rotation_cdf.csv")):
        io.write_table(cdf_table(run, found, column), folder / name)
    io.write_table(axis_table(run, found), folder / "axis_errors.csv")
