"""The report's formatting (numbers, the theses' names) and its tables of results (markdown)."""

from __future__ import annotations

import numpy as np

from posereg import io
from posereg.metrics import AXES, head_to_head
from posereg.report.load import Method, method_axis_errors
from posereg.published import THESES, thesis_title  # noqa: F401 (the report's names)
from posereg.text import fmt, markdown_table

def within_words(key: str) -> str:
    """``% within 0.25 m and 2°`` for ``within_0.25m_2deg``, ``% within 5 % of the extent`` for
    ``within_5pct_extent`` (an ``_euler`` suffix: the Euler-angle distance), a metric key's column header."""
    euler = key.endswith("_euler")
    parts = key.removeprefix("within_").removesuffix("_euler").split("_")
    words = []
    for i, part in enumerate(parts):
        if part.endswith("pct") and parts[i + 1:i + 2] == ["extent"]:
            words.append(f"{part.removesuffix('pct')} % of the extent")
        elif part == "extent":
            continue
        elif part.endswith("deg"):
            words.append(f"{part.removesuffix('deg')}°" + (" (Euler)" if euler else ""))
        else:
            number = part.rstrip("abcdefghijklmnopqrstuvwxyz")
            words.append(f"{number} {part[len(number):]}")
    return "% within " + " and ".join(words)


METRIC_WORDS = {
    "position_error_lag1": "position error, lag-1 autocorrelation", "rotation_error_deg_lag1":
    "rotation error, lag-1 autocorrelation", "position_error_std": "position error SD ({u})",
    "rotation_error_deg_std": "rotation error SD (°)", "position_error_p75": "position error, 75th pct ({u})",
    "position_error_p90": "position error, 90th pct ({u})", "rotation_error_deg_p75": "rotation error, 75th pct (°)",
    "rotation_error_deg_p90": "rotation error, 90th pct (°)", "euler_distance_deg_mean": "Euler distance, mean (°)",
    "euler_distance_deg_median": "Euler distance, median (°)", "pose_mse": "pose MSE (PoseCap thesis)",
    "axis_x_error_mean": "mean absolute x error ({u})", "axis_y_error_mean": "mean absolute y error ({u})",
    "axis_z_error_mean": "mean absolute z error ({u})", "axis_yaw_error_mean": "mean absolute yaw error (°)",
    "position_error_mean": "mean position error ({u})", "position_error_median": "median position error ({u})",
    "rotation_error_deg_mean": "mean rotation error (°)", "rotation_error_deg_median": "median rotation error (°)",
    "depth_rmse_mm": "depth RMSE (mm)", "depth_abs_rel": "depth, mean absolute error / true depth",
    "depth_delta_1.25": "depth, % of pixels within 1.25x of the truth",
}


def metric_words(key: str, units: str) -> str:
    """A metric key as a column header in words with its unit (never a ``|``: it would split a markdown table's
    cell); a key not listed stays as it is, its underscores turned to spaces (``pose_mse`` -> ``pose mse``)."""
    if key.startswith("within_"):
        return within_words(key)
    return METRIC_WORDS.get(key, key.replace("_", " ")).format(u=units)


def threshold_table(methods: list[Method], units: str, within: list[str]) -> str:
    cols = ["position_error_mean", "position_error_median", "rotation_error_deg_mean", "rotation_error_deg_median"]
    header = ["method", "test images", "failed", *[metric_words(k, units) for k in [*within, *cols]]]
    rows = [[m.name, m.metrics.get("count"), m.metrics.get("failed"), *[m.metrics.get(k) for k in within],
             *[m.metrics.get(c) for c in cols]] for m in methods]
    return markdown_table(header, rows)


EXTRA = ["position_error_lag1", "rotation_error_deg_lag1", "position_error_std", "rotation_error_deg_std",
         "position_error_p75", "position_error_p90",
         "rotation_error_deg_p75", "rotation_error_deg_p90",
         "euler_distance_deg_mean", "euler_distance_deg_median", "pose_mse",
         "axis_x_error_mean", "axis_y_error_mean", "axis_z_error_mean", "axis_yaw_error_mean"]


def extra_table(methods: list[Method], units: str) -> str:
    """The further metrics, transposed (a row per metric, a column per method) so that it fits the page's
    column where the methods are few, and scrolls sideways in its box where they are many."""
    keys = [k for k in EXTRA if any(k in m.metrics for m in methods)]
    keys += sorted({k for m in methods for k in m.metrics if k.startswith(("depth_", "azimuth_", "elevation_"))})
    return markdown_table(["metric", *[m.name for m in methods]],
                          [[metric_words(k, units), *[m.metrics.get(k) for m in methods]] for k in keys])


def with_interval(metrics: dict, key: str) -> str:
    """``value [bootstrap low, high]``, then ``; seeds [t low, high]`` where the value is a mean over seeds."""
    text = fmt(metrics.get(key))
    if metrics.get(f"{key}_ci_low") is not None:
        text += f" [{fmt(metrics[f'{key}_ci_low'])}, {fmt(metrics[f'{key}_ci_high'])}]"
    if metrics.get(f"{key}_t_low") is not None:
        text += f"; seeds [{fmt(metrics[f'{key}_t_low'])}, {fmt(metrics[f'{key}_t_high'])}]"
    return text


def seed_count_text(methods: list[Method]) -> str:
    n = max((len(m.seeds) for m in methods), default=1)
    return "one training seed" if n <= 1 else f"{n} training seeds"


def seeds_table(methods: list[Method], keys: list[str], units: str = "") -> str:
    """Each variant's headline numbers as means over its seeds with 95 % t-intervals over seeds."""
    rows = [[m.name, len(m.seeds), *[f"{fmt(m.metrics.get(k))} [{fmt(m.metrics.get(f'{k}_t_low'))}, "
                                     f"{fmt(m.metrics.get(f'{k}_t_high'))}]" for k in keys]]
            for m in methods if len(m.seeds) > 1]
    return markdown_table(["variant", "seeds", *[metric_words(k, units) for k in keys]], rows)


def head_to_head_tables(methods: list[Method]) -> str:
    """Per axis, the % of test images where each method is closer to the reference than each other one."""
    errors = {m.name: method_axis_errors(m) for m in methods}
    for m in methods:  # failures lose on every axis
        fail = ~np.isfinite(m.predictions[io.PRED_POSITION].to_numpy(float)).all(axis=1)
        for a in AXES:
            errors[m.name][a] = np.where(fail, np.inf, errors[m.name][a])
    names = [m.name for m in methods]
    parts = []
    for axis in AXES:
        rows = [[a, *[None if a == b else head_to_head(errors[a], errors[b])[axis] for b in names]] for a in names]
        parts += [f"**{axis}**: % of test images where the row method is closer to the reference than the column method.",
                  "", markdown_table(["row beats column", *names], rows), ""]
    return "\n".join(parts)


BUDGET_KEYS = {"steps": ("steps", 0.1), "epochs": ("ep", 0.0), "parameters": ("M", 0.1), "image_size": ("px", 0.0)}


def _budget_value(key: str, value) -> str:
    return f"{value / 1e6:.3g} M" if key == "parameters" else f"{value} {BUDGET_KEYS[key][0]}"


def budget_text(b: dict) -> str:
    """``1260 steps, 42 ep, 12.3 M, 64 px`` (what is known of it); ``–`` for a baseline."""
    return ", ".join(_budget_value(k, b[k]) for k in BUDGET_KEYS if b.get(k)) or "–"


def budget_differences(a: dict, b: dict) -> list[str]:
    """What differs between two variants' budgets: steps or parameters by over 10 %, epochs, input size."""
    return [f"{_budget_value(k, a[k])} vs {_budget_value(k, b[k])}" for k, (_, rel) in BUDGET_KEYS.items()
            if a.get(k) and b.get(k) and abs(a[k] - b[k]) > rel * max(a[k], b[k])]
