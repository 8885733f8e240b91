"""The report: dataset summary, SfM label quality and one table of every method's metrics."""

from __future__ import annotations

from pathlib import Path

from posereg import io
from posereg.errors import PoseregError


def _fmt(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def load_results(results_dir: Path, methods: list[str]) -> dict[str, dict]:
    out = {}
    for name in methods:
        path = results_dir / name / "metrics.json"
        if not path.exists():
            raise PoseregError(f"{path}: missing; expected metrics for method {name!r}")
        out[name] = io.read_json(path)
    return out


def metric_columns(results: dict[str, dict]) -> list[str]:
    """The metrics every method reports, in a stable order: errors first, then thresholds."""
    first = next(iter(results.values()))
    keys = [k for k in first if isinstance(first[k], (int, float)) and k not in ("count", "failed")]
    errors = [k for k in keys if not k.startswith("within_")]
    within = [k for k in keys if k.startswith("within_")]
    return ["count", "failed", *errors, *within]


def build_report(capture: dict, sfm: dict, split: dict, results: dict[str, dict]) -> str:
    units = capture["units"]
    lines = ["# posereg report", "", "## Dataset", ""]
    lines.append(markdown_table(
        ["source", "frames", "image size", "units", "labels", "train", "test", "split"],
        [[capture["source"], capture["frames"], f"{capture['width']}x{capture['height']}", units,
          sfm["source"], split["train"], split["test"], split["strategy"]]],
    ))
    lines += ["", "## Labels", ""]
    if sfm["source"] == "sfm":
        rows = [["registered", f"{sfm['registered']} / {sfm['total']}"],
                ["unregistered images", ", ".join(sfm["unregistered"]) or "none"],
                ["3-D points", sfm["points"]],
                ["mean reprojection error (px)", sfm["mean_reprojection_error"]]]
        err = sfm.get("label_error")
        if err:
            rows += [[f"position RMSE vs ground truth ({units})", err["position_rmse"]],
                     [f"median position error ({units})", err["position_median"]],
                     ["median rotation error (deg)", err["rotation_median_deg"]],
                     ["max rotation error (deg)", err["rotation_max_deg"]]]
        lines.append(markdown_table(["SfM label quality", "value"], rows))
    else:
        lines.append(f"Labels come from the {sfm['source']} ({sfm['total']} frames), not from SfM.")
    lines += ["", "## Results", "",
              f"Test-split errors in {units} and degrees (geodesic rotation error); "
              "`within_*` columns are % of test images inside both bounds.", ""]
    columns = metric_columns(results)
    lines.append(markdown_table(["method", *columns], [[name, *[r.get(c) for c in columns]] for name, r in results.items()]))
    return "\n".join(lines) + "\n"
