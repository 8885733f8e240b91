"""Pose error metrics in the data's own units (DESIGN.md, Conventions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from posereg import io, stats
from posereg.geometry import (azimuth_elevation, euler_xyz_deg, normalize_quat, quat_conjugate, quat_multiply,
                              quat_to_rotmat, rotation_error_deg, wrap_deg)
from posereg.settings import Evaluate


UNIT_IN_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}
# Both angle errors (settings.ANGLE_ERRORS) are always in metrics.json; the Euler one's keys end in
# EULER_SUFFIX; evaluate.angle_error picks what the report shows.
EULER_SUFFIX = "_euler"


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


def summarize(pos_err: np.ndarray, rot_err: np.ndarray, thresholds: list) -> dict:
    """Means, medians, percentiles and % of images within each (position, angle) threshold pair.

    Errors are (n_images,) for one run, or (n_images, n_seeds) for a method trained with several
    seeds (row i the same test image in every column): each statistic is then the mean over seeds
    of the per-seed statistic, and ``failed`` the mean count of failed images per seed.
    Each median has a 95 % bootstrap interval over the test images widened for the trajectory's
    correlation, each % within a Clopper-Pearson interval on the effective number of images
    (``<key>_ci_low``, ``<key>_ci_high``; :func:`posereg.stats.bootstrap_ci`, :func:`~posereg.stats.proportion_ci`),
    and ``<error>_lag1`` is the lag-1 autocorrelation of the errors' ranks in capture order
    (:func:`posereg.stats.lag1`). A failed image carries an infinite (or NaN) error: it counts as
    outside every threshold.
    """
    pos_err, rot_err = stats.as_errors(pos_err), stats.as_errors(rot_err)
    pos_err, rot_err = pos_err.reshape(len(pos_err), -1), rot_err.reshape(len(rot_err), -1)
    failed = np.sum(~np.isfinite(pos_err) | ~np.isfinite(rot_err), axis=0)
    out: dict = {"count": int(len(pos_err)), "failed": int(failed[0]) if len(failed) == 1 else float(np.mean(failed))}
    for name, err in (("position_error", pos_err), ("rotation_error_deg", rot_err)):
        out[f"{name}_mean"] = float(np.mean(err))
        with np.errstate(invalid="ignore"):  # a failure (inf) makes the spread inf, like the mean
            spread = np.std(err, axis=0, ddof=1) if len(err) > 1 else np.zeros(err.shape[1])
        out[f"{name}_std"] = float(np.mean(np.where(np.isnan(spread), np.inf, spread)))  # the ultrasound thesis's "avg ± sd"
        for p in (50, 75, 90):
            key = f"{name}_median" if p == 50 else f"{name}_p{p}"
            with np.errstate(invalid="ignore"):  # inf - inf while interpolating between failures
                value = np.percentile(err, p, axis=0)
            out[key] = float(np.mean(np.where(np.isnan(value), np.inf, value)))
        _interval(out, f"{name}_median", err, "median", 180.0 if name == "rotation_error_deg" else None)
        out[f"{name}_lag1"] = stats.lag1(np.mean(err, axis=1))  # neighbouring test frames' likeness (stats)
    _within(out, pos_err, rot_err, thresholds)
    return out


def _within(out: dict, pos_err: np.ndarray, angle_err: np.ndarray, thresholds: list) -> None:
    """% of images inside both bounds of each threshold, with its interval at the effective number of images of
    the errors it thresholds (:func:`posereg.stats.proportion_ci`); errors (n_images, n_seeds)."""
    for position, angle, name in thresholds:
        ok = np.ones(pos_err.shape, dtype=bool)
        if position is not None:
            ok &= pos_err <= position
        if angle is not None:
            ok &= angle_err <= angle
        bounded = [e for e, bound in ((pos_err, position), (angle_err, angle)) if bound is not None]
        out[name], out[f"{name}_ci_low"], out[f"{name}_ci_high"] = stats.proportion_ci(ok, errors=bounded)


def shown_within(thresholds: list, angle_error: str) -> list[str]:
    """The % within keys that stand for ``thresholds`` when angles are ``angle_error``: a bound on an
    angle is on the Euler distance (``<name>_euler``) under ``euler``; position-only ones are the same."""
    Evaluate.check(angle_error=angle_error)
    euler = angle_error == "euler"
    return [name + EULER_SUFFIX if euler and angle is not None else name for _, angle, name in thresholds]


def headline_keys(thresholds: list, angle_error: str) -> list[str]:
    """The numbers a method is compared by: mean and median errors, and each % within figure."""
    return ["position_error_mean", "position_error_median", "rotation_error_deg_mean", "rotation_error_deg_median",
            *shown_within(thresholds, angle_error)]


def across_seeds(per_seed: list[dict], pos_err: np.ndarray, rot_err: np.ndarray, thresholds: list) -> dict:
    """One method's metrics over its training seeds, from each seed's metrics and the per-image errors.

    ``pos_err``, ``rot_err``: (n_images, n_seeds), column j from the run whose metrics are ``per_seed[j]``.
    Every number is the mean over seeds (every other metric of the seeds' files too, e.g. ``pose_mse``),
    with the bootstrap intervals over images of :func:`summarize`, and for each headline number
    (:func:`headline_keys`) a 95 % Student t interval over seeds (``<key>_t_low``, ``<key>_t_high``;
    NaN with one seed). ``seeds`` counts them.
    """
    out: dict = {}
    for key, value in per_seed[0].items():
        values = [m.get(key) for m in per_seed]
        if not key.endswith(("_ci_low", "_ci_high")) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            out[key] = float(np.mean(values))
        elif all(v == value for v in values):
            out[key] = value
    out.update(summarize(pos_err, rot_err, thresholds))
    out["seeds"] = len(per_seed)
    euler = [k for k in shown_within(thresholds, "euler") if k.endswith(EULER_SUFFIX) and k in per_seed[0]]
    for key in [*headline_keys(thresholds, "geodesic"), *euler]:
        _, out[f"{key}_t_low"], out[f"{key}_t_high"] = stats.t_interval([m[key] for m in per_seed])
    return out


def _interval(out: dict, key: str, values: np.ndarray, statistic, upper_bound: float | None) -> None:
    if len(values):
        out[f"{key}_ci_low"], out[f"{key}_ci_high"] = stats.bootstrap_ci(values, statistic, upper_bound=upper_bound)


def pose_errors(pred_pos, pred_q, ref_pos, ref_q) -> tuple[np.ndarray, np.ndarray]:
    """Position and geodesic rotation errors; a prediction that is not finite (a failed image) gets inf."""
    pred_pos, pred_q = np.asarray(pred_pos, dtype=np.float64), np.asarray(pred_q, dtype=np.float64)
    ok = np.isfinite(pred_pos).all(axis=1) & np.isfinite(pred_q).all(axis=1)
    pos, rot = np.full(len(ok), np.inf), np.full(len(ok), np.inf)
    pos[ok] = position_error(pred_pos[ok], np.asarray(ref_pos, dtype=np.float64)[ok])
    rot[ok] = rotation_error_deg(pred_q[ok], np.asarray(ref_q, dtype=np.float64)[ok])
    return pos, rot


def predictions_table(names, pred_pos, pred_q, ref_pos, ref_q) -> pd.DataFrame:
    """predictions.csv: per test image, predicted and reference pose and both errors (inf for a failure)."""
    pos_err, rot_err = pose_errors(pred_pos, pred_q, ref_pos, ref_q)
    df = pd.DataFrame({"image": list(names)})
    df[io.PRED_POSITION + io.PRED_QUATERNION] = np.hstack([pred_pos, pred_q])
    df[io.REF_POSITION + io.REF_QUATERNION] = np.hstack([ref_pos, ref_q])
    df[io.ERRORS] = np.column_stack([pos_err, rot_err])
    return df[io.PREDICTION_COLUMNS]


def _pairs(section, key: str, what: str) -> list[tuple[float | None, float | None]]:
    pairs = section.get(key, None)
    if not isinstance(pairs, list):
        raise section.fail(key, pairs, f"a list of [{what}, angle_deg] pairs")
    out = []
    for pair in pairs:
        ok = isinstance(pair, list) and len(pair) == 2 and pair != [None, None] and all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0) for v in pair
        )
        if not ok:
            raise section.fail(key, pair, f"a pair [{what} or null, angle_deg or null] of positive numbers")
        out.append((None if pair[0] is None else float(pair[0]), None if pair[1] is None else float(pair[1])))
    return out


def read_thresholds(cfg: Evaluate, unit: str, extent: float | None = None) -> list[tuple[float | None, float | None, str]]:
    """(position, angle, metric name) of each threshold of ``cfg`` (the ``evaluate`` settings); null = no bound.

    First the absolute pairs under ``evaluate.thresholds.<unit>`` (``within_0.25m_2deg``), then, given the
    scene's extent (split.json), each ``evaluate.relative`` pair [fraction of the extent, angle]
    (``within_5pct_extent``): room-sized metres mean nothing on a 0.66 m object, nor millimetres on a
    sweep that moves 2 mm.
    """
    section = cfg.view()
    table = section.section("thresholds")
    absolute = _pairs(table, unit, f"position_{unit}")
    if not absolute:
        raise table.fail(unit, [], f"at least one [position_{unit}, angle_deg] pair for data in {unit}")
    out = [(p, a, threshold_name(p, a, unit)) for p, a in absolute]
    if extent is not None and extent > 0:
        for fraction, angle in _pairs(section, "relative", "fraction_of_extent"):
            name = f"within_{100 * fraction:g}pct_extent" if fraction is not None else threshold_name(None, angle, unit)
            if fraction is not None and angle is not None:
                name += f"_{angle:g}deg"
            out.append((None if fraction is None else fraction * extent, angle, name))
    return out


def resolve_thresholds(cfg: Evaluate, unit: str, extent: float | None, euler_frame=None) -> dict:
    """The thresholds of ``cfg`` (the ``evaluate`` settings) in the data's units, as the scoring stage writes
    them to data/scoring.json.

    Every stage that scores (evaluate, mean, localize, retrieve) reads that one file
    (:meth:`Scoring.read`) instead of params.yaml, so they apply the same bounds and a
    no-op ``dvc repro`` does not parse params.yaml once per evaluate stage.
    """
    return {"units": unit, "extent": extent, "euler_frame": None if euler_frame is None else list(euler_frame),
            "thresholds": [[p, a, name] for p, a, name in read_thresholds(cfg, unit, extent)]}


@dataclass(frozen=True)
class Scoring:
    """What every method is scored with, built once per scoring stage (:meth:`read`) and passed to :func:`score`.

    ``thresholds``: the (position, angle, metric name) triples in the data's units (data/scoring.json,
    :func:`resolve_thresholds`); ``sphere_target``: the point a viewing-sphere capture orbits
    (:func:`sphere_target`), None for other captures; ``euler_frame``: the rotation (w, x, y, z) the
    ultrasound PoseNet thesis's Euler distance is taken in, None for the identity.
    """

    thresholds: list
    sphere_target: object
    euler_frame: np.ndarray | None

    @classmethod
    def read(cls, scoring_json, capture_json) -> "Scoring":
        """The scoring stage's data/scoring.json and the capture's capture.json."""
        resolved = io.read_json(scoring_json)
        frame = resolved.get("euler_frame")
        return cls([(p, a, name) for p, a, name in resolved["thresholds"]], sphere_target(io.read_json(capture_json)),
                   None if frame is None else np.asarray(frame, dtype=np.float64))


AXES = ("x", "y", "z", "yaw")


def yaw_deg(q: np.ndarray) -> np.ndarray:
    """Heading of the camera's forward (z) axis in the world xy-plane, degrees in (-180, 180]."""
    fwd = quat_to_rotmat(q)[..., :, 2]
    return np.degrees(np.arctan2(fwd[..., 1], fwd[..., 0]))


def axis_errors(pred_pos, pred_q, ref_pos, ref_q) -> dict[str, np.ndarray]:
    """Absolute error per axis: x, y, z (data units) and yaw (degrees, wrapped)."""
    diff = np.abs(np.asarray(pred_pos, float) - np.asarray(ref_pos, float))
    out = {a: diff[:, i] for i, a in enumerate("xyz")}
    out["yaw"] = np.abs(wrap_deg(yaw_deg(pred_q) - yaw_deg(ref_q)))
    return out


def euler_distance_deg(q_pred: np.ndarray, q_ref: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
    """The ultrasound PoseNet thesis's "Euclidean angle distance": norm of the wrapped difference of xyz Euler angles.

    Not a rotation metric (it depends on the axes and has singularities); reported beside the
    geodesic error, never instead of it. ``frame`` (a unit quaternion): both rotations are first
    expressed relative to it, ``frame^-1 q``. The scoring stage passes the training split's mean
    rotation, so that the angles are the probe's turns about its usual pose rather than about the
    tracker's axes: the simulated forearm probe sits at a pitch of -90 deg in the tracker frame, the
    xyz singularity, where the distance of two poses 2 deg apart can be anything up to 360 deg.
    """
    if frame is not None:
        inverse = quat_conjugate(frame)
        q_pred, q_ref = quat_multiply(inverse, q_pred), quat_multiply(inverse, q_ref)
    return np.linalg.norm(wrap_deg(euler_xyz_deg(q_pred) - euler_xyz_deg(q_ref)), axis=-1)


def pose_mse(pred_pos, pred_q, ref_pos, ref_q) -> float:
    """Mean squared error over the 7 pose elements (the PoseCap thesis), quaternion signs aligned first."""
    pq, rq = normalize_quat(pred_q), normalize_quat(ref_q)
    pq = np.where(np.sum(pq * rq, axis=-1, keepdims=True) < 0, -pq, pq)
    diff = np.hstack([np.asarray(pred_pos, float) - ref_pos, pq - rq])
    return float(np.mean(diff ** 2))


def depth_metrics(pred_mm: np.ndarray, ref_mm: np.ndarray) -> dict:
    """RMSE (mm), absolute relative error and the share of pixels with max(p/r, r/p) < 1.25, over pixels with depth."""
    valid = ref_mm > 0
    p = np.maximum(pred_mm[valid].astype(np.float64), 1e-6)
    r = ref_mm[valid].astype(np.float64)
    return {
        "depth_rmse_mm": float(np.sqrt(np.mean((p - r) ** 2))),
        "depth_abs_rel": float(np.mean(np.abs(p - r) / r)),
        "depth_delta_1.25": 100.0 * float(np.mean(np.maximum(p / r, r / p) < 1.25)),
    }


def head_to_head(errors_a: dict[str, np.ndarray], errors_b: dict[str, np.ndarray]) -> dict[str, float]:
    """Per axis, the % of test images where A is strictly closer to the reference than B (the SpaceYNet thesis Fig 5.2)."""
    return {a: 100.0 * float(np.mean(np.nan_to_num(errors_a[a], nan=np.inf) < np.nan_to_num(errors_b[a], nan=np.inf)))
            for a in AXES}


def sphere_target(capture: dict):
    """The point a viewing-sphere capture orbits (capture.json ``target``), or None for other captures."""
    return capture.get("target") if capture.get("viewing_sphere") else None


AZEL_MSE = "azimuth_elevation_mse_deg2"


def score(predictions, scoring: Scoring, unit: str) -> dict:
    """Every pose metric of a predictions table (inference.predictions_table layout).

    Each of ``scoring``'s thresholds with an angle bound also gets ``<name>_euler``: the same % within
    with the ultrasound PoseNet thesis's Euler distance as the angle (in ``scoring.euler_frame``,
    :func:`euler_distance_deg`). For viewing-sphere data (``scoring.sphere_target``: the point the
    cameras orbit, e.g. a turntable's centre) also the azimuth and elevation errors of the PoseCap
    thesis's small-NORB task, in degrees.
    """
    thresholds, target = scoring.thresholds, scoring.sphere_target
    pred_pos, pred_q = (predictions[c].to_numpy(float) for c in (io.PRED_POSITION, io.PRED_QUATERNION))
    ref_pos, ref_q = (predictions[c].to_numpy(float) for c in (io.REF_POSITION, io.REF_QUATERNION))
    pos_err, rot_err = (stats.as_errors(predictions[c].to_numpy(float)) for c in io.ERRORS)
    out = summarize(pos_err, rot_err, thresholds)
    ok = np.isfinite(pred_pos).all(axis=1) & np.isfinite(pred_q).all(axis=1)
    out["units"] = unit
    euler = np.full(len(ok), np.inf)  # a failed image is outside every bound, as in summarize
    if ok.any():
        euler[ok] = euler_distance_deg(pred_q[ok], ref_q[ok], scoring.euler_frame)
        out["euler_distance_deg_mean"] = float(np.mean(euler[ok]))
        out["euler_distance_deg_median"] = float(np.median(euler[ok]))
        out["pose_mse"] = pose_mse(pred_pos[ok], pred_q[ok], ref_pos[ok], ref_q[ok])
        for axis, err in axis_errors(pred_pos[ok], pred_q[ok], ref_pos[ok], ref_q[ok]).items():
            out[f"axis_{axis}_error_mean"] = float(np.mean(err))
    angled = [(p, a, name + EULER_SUFFIX) for p, a, name in thresholds if a is not None]
    _within(out, pos_err[:, None], euler[:, None], angled)
    if target is not None:
        errs = azimuth_elevation_errors(pred_pos, ref_pos, target)
        for name, err in errs.items():
            out[f"{name}_error_deg_mean"] = float(np.mean(err))
            out[f"{name}_error_deg_median"] = float(np.median(err))
        out[AZEL_MSE] = float(np.mean(azimuth_elevation_squared(errs)))
    return out


def azimuth_elevation_errors(pred_pos, ref_pos, sphere_target) -> dict[str, np.ndarray]:
    """Per image, the absolute azimuth (wrapped) and elevation errors in degrees about ``sphere_target``;
    inf where the prediction failed (a failed image counts, as everywhere)."""
    pred_pos, ref_pos = np.asarray(pred_pos, dtype=np.float64), np.asarray(ref_pos, dtype=np.float64)
    ok = np.isfinite(pred_pos).all(axis=1)
    pa, pe = azimuth_elevation(np.where(ok[:, None], pred_pos, 0.0), sphere_target)
    ra, re = azimuth_elevation(ref_pos, sphere_target)
    return {"azimuth": np.where(ok, np.abs(wrap_deg(pa - ra)), np.inf), "elevation": np.where(ok, np.abs(pe - re), np.inf)}


def azimuth_elevation_squared(errors: dict[str, np.ndarray]) -> np.ndarray:
    """Per image, the PoseCap thesis's small-NORB loss (Tables 4.1-4.3): the mean of the squared azimuth and
    elevation errors in deg² (Keras' mean over both outputs), azimuth wrapped; its mean is ``AZEL_MSE``."""
    return (errors["azimuth"] ** 2 + errors["elevation"] ** 2) / 2
