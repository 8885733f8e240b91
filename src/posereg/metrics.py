"""Pose error metrics in the data's own units (DESIGN.md, Conventions)."""

from __future__ import annotations

import numpy as np

from posereg.geometry import rotation_error_deg

UNIT_IN_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def position_error(pred: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Euclidean distance between predicted and reference positions (N, 3)."""
    return np.linalg.norm(np.asarray(pred, dtype=np.float64) - np.asarray(ref, dtype=np.float64), axis=-1)


def threshold_name(position: float | None, angle: float | None, unit: str) -> str:
    parts = []
    if position is not None:
        parts.append(f"{position:g}{unit}")
    if angle is not None:
        parts.append(f"{angle:g}deg")
    return "within_" + "_".join(parts)


def summarize(pos_err: np.ndarray, rot_err: np.ndarray, thresholds: list, unit: str) -> dict:
    """Means, medians, percentiles and % of images within each (position, angle) threshold pair.

    A failed image carries an infinite (or NaN) error: it counts as outside every threshold.
    """
    pos_err = np.where(np.isfinite(pos_err), pos_err, np.inf)
    rot_err = np.where(np.isfinite(rot_err), rot_err, np.inf)
    out: dict = {"count": int(len(pos_err)), "failed": int(np.sum(~np.isfinite(pos_err) | ~np.isfinite(rot_err)))}
    for name, err in (("position_error", pos_err), ("rotation_error_deg", rot_err)):
        out[f"{name}_mean"] = float(np.mean(err))
        for p in (50, 75, 90):
            key = f"{name}_median" if p == 50 else f"{name}_p{p}"
            with np.errstate(invalid="ignore"):  # inf - inf while interpolating between failures
                value = float(np.percentile(err, p))
            out[key] = np.inf if np.isnan(value) else value
    for position, angle in thresholds:
        ok = np.ones(len(pos_err), dtype=bool)
        if position is not None:
            ok &= pos_err <= position
        if angle is not None:
            ok &= rot_err <= angle
        out[threshold_name(position, angle, unit)] = 100.0 * float(np.mean(ok))
    return out


def pose_errors(pred_pos, pred_q, ref_pos, ref_q) -> tuple[np.ndarray, np.ndarray]:
    return position_error(pred_pos, ref_pos), rotation_error_deg(pred_q, ref_q)


def read_thresholds(cfg, unit: str) -> list[tuple[float | None, float | None]]:
    """The (position, angle) pairs listed under ``evaluate.thresholds.<unit>``; null = no bound."""
    table = cfg.section("thresholds")
    pairs = table.get(unit, None)
    if not isinstance(pairs, list) or not pairs:
        raise table.fail(unit, pairs, f"a list of [position_{unit}, angle_deg] pairs for data in {unit}")
    out = []
    for pair in pairs:
        ok = isinstance(pair, list) and len(pair) == 2 and pair != [None, None] and all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0) for v in pair
        )
        if not ok:
            raise table.fail(unit, pair, "a pair [position or null, angle_deg or null] of positive numbers")
        out.append((None if pair[0] is None else float(pair[0]), None if pair[1] is None else float(pair[1])))
    return out
