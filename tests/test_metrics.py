"""Metrics against hand-computed cases."""

import numpy as np
import pytest

from posereg.errors import PoseregError
from posereg.metrics import Scoring, position_error, read_thresholds, summarize, threshold_name
from posereg.params import Section
from posereg.settings import Evaluate


def evaluate(thresholds: dict, relative: list | None = None) -> Evaluate:
    """The ``evaluate`` settings with these thresholds, read as params.yaml's are."""
    return Evaluate.read(Section({"thresholds": thresholds, "relative": relative or [], "angle_error": "geodesic"},
                                 "evaluate"))


def named(pairs, unit="m"):
    """(position, angle) pairs as read_thresholds gives them: with their metric names."""
    return [(p, a, threshold_name(p, a, unit)) for p, a in pairs]


def test_summary_by_hand():
    pos = np.array([0.1, 0.3, 0.6, np.inf])
    rot = np.array([1.0, 4.0, 1.0, 0.0])
    s = summarize(pos, rot, named([(0.25, 2.0), (0.5, 5.0), (None, 2.0)]))
    assert s["count"] == 4 and s["failed"] == 1
    assert s["within_0.25m_2deg"] == 25.0
    assert s["within_0.5m_5deg"] == 50.0
    assert s["within_2deg"] == 75.0
    assert s["position_error_median"] == pytest.approx(0.45)
    assert s["rotation_error_deg_mean"] == pytest.approx(1.5)
    # the ultrasound PoseNet thesis's "avg ± sd"
    assert s["rotation_error_deg_std"] == pytest.approx(np.std([1.0, 4.0, 1.0, 0.0], ddof=1))
    assert s["position_error_std"] == np.inf  # a failed image: no finite spread, as no finite mean


def test_position_error_is_euclidean():
    assert position_error([[0, 0, 0]], [[3, 4, 12]])[0] == pytest.approx(13)


def test_thresholds_follow_the_data_unit():
    cfg = evaluate({"cm": [[1, None], [None, 10], [1, 10]]})
    assert read_thresholds(cfg, "cm") == named([(1.0, None), (None, 10.0), (1.0, 10.0)], "cm")
    with pytest.raises(PoseregError, match="evaluate.thresholds.m"):
        read_thresholds(cfg, "m")
    with pytest.raises(PoseregError, match="positive numbers"):
        read_thresholds(evaluate({"cm": [[-1, 2]]}), "cm")


def test_euler_distance_and_yaw_by_hand():
    from posereg.geometry import axis_angle_quat, look_at_rotation, rotmat_to_quat
    from posereg.metrics import euler_distance_deg, yaw_deg

    ident = np.array([[1.0, 0, 0, 0]])
    q = axis_angle_quat([0, 0, 1], np.radians(30))[None]
    assert euler_distance_deg(q, ident)[0] == pytest.approx(30)
    # camera looking along world +y has yaw 90
    assert yaw_deg(rotmat_to_quat(look_at_rotation([0.0, 1.0, 0.0]))[None])[0] == pytest.approx(90)


def test_pose_mse_ignores_quaternion_sign():
    from posereg.metrics import pose_mse

    q = np.array([[0.0, 1.0, 0.0, 0.0]])
    assert pose_mse([[1.0, 0, 0]], -q, [[0.0, 0, 0]], q) == pytest.approx(1 / 7)


def test_depth_metrics_by_hand():
    from posereg.metrics import depth_metrics

    ref = np.array([[1000.0, 2000.0], [0.0, 4000.0]])
    pred = np.array([[1100.0, 2000.0], [5.0, 6000.0]])
    d = depth_metrics(pred, ref)
    assert d["depth_rmse_mm"] == pytest.approx(np.sqrt((100**2 + 0 + 2000**2) / 3))
    assert d["depth_abs_rel"] == pytest.approx((0.1 + 0 + 0.5) / 3)
    assert d["depth_delta_1.25"] == pytest.approx(200 / 3)


def test_head_to_head_counts_strict_wins():
    from posereg.metrics import head_to_head

    a = {k: np.array([1.0, 2.0, 3.0, np.nan]) for k in ("x", "y", "z", "yaw")}
    b = {k: np.array([2.0, 2.0, 1.0, 5.0]) for k in ("x", "y", "z", "yaw")}
    assert head_to_head(a, b)["x"] == 25.0 and head_to_head(b, a)["x"] == 50.0


def test_viewing_sphere_errors_by_hand():
    import pandas as pd

    from posereg.metrics import score

    # reference on the sphere at azimuth 350, elevation 30; prediction at azimuth 10, elevation 40
    def on_sphere(az, el):
        a, e = np.radians(az), np.radians(el)
        return [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]

    row = {"image": "a.png", "position_error": 0.1, "rotation_error_deg": 1.0}
    for prefix, pos in (("pred", on_sphere(10, 40)), ("ref", on_sphere(350, 30))):
        row.update({f"{prefix}_t{k}": v for k, v in zip("xyz", pos)})
        row.update({f"{prefix}_qw": 1.0, f"{prefix}_qx": 0.0, f"{prefix}_qy": 0.0, f"{prefix}_qz": 0.0})
    s = score(pd.DataFrame([row]), Scoring(named([(0.5, 5.0)]), [0, 0, 0], None), "m")
    assert s["azimuth_error_deg_mean"] == pytest.approx(20)
    assert s["elevation_error_deg_median"] == pytest.approx(10)
    assert s["azimuth_elevation_mse_deg2"] == pytest.approx((20**2 + 10**2) / 2)  # Keras' MSE of the two outputs


def test_medians_and_within_figures_carry_intervals_that_count_the_trajectory():
    from scipy import stats as sps

    from posereg.metrics import summarize

    rng = np.random.default_rng(0)
    pos = rng.exponential(1.0, 100)
    inside = np.array([True, False, False] * 33 + [True])[:100]  # 34 % inside 10 degrees, never two in a row
    rot = np.where(inside, 1.0, 50.0)
    out = summarize(pos, rot, named([(None, 10.0)]))
    assert out["position_error_median_ci_low"] < out["position_error_median"] < out["position_error_median_ci_high"]
    # no positive correlation: Clopper-Pearson over the 100 images
    exact = sps.binomtest(34, 100).proportion_ci(0.95, method="exact")
    assert out["within_10deg"] == 34.0
    assert (out["within_10deg_ci_low"], out["within_10deg_ci_high"]) == pytest.approx((100 * exact.low, 100 * exact.high))
    assert out["rotation_error_deg_median_ci_low"] == out["rotation_error_deg_median_ci_high"] == 50.0
    assert out["rotation_error_deg_lag1"] < 0
    # the same share in one run of frames along the trajectory: far fewer independent images, a wider interval
    run = summarize(pos, np.sort(rot), named([(None, 10.0)]))
    assert run["rotation_error_deg_lag1"] > 0.9 and run["within_10deg"] == 34.0
    assert run["within_10deg_ci_high"] - run["within_10deg_ci_low"] > 2 * (100 * (exact.high - exact.low))


def test_several_seeds_average_each_seeds_statistic():
    from posereg.metrics import across_seeds

    rng = np.random.default_rng(1)
    pos, rot = rng.exponential(0.3, (50, 3)), rng.exponential(5.0, (50, 3))
    pos[0, 2] = np.inf  # seed 2 failed one image
    thresholds = named([(0.25, 2.0), (None, 10.0)])
    per_seed = [summarize(pos[:, k], rot[:, k], thresholds) | {"pose_mse": float(k), "units": "m"}
                for k in range(3)]
    out = across_seeds(per_seed, pos, rot, thresholds)
    assert out["seeds"] == 3 and out["units"] == "m" and out["pose_mse"] == pytest.approx(1.0)
    assert out["failed"] == pytest.approx(1 / 3) and out["count"] == 50
    for key in ("position_error_median", "rotation_error_deg_p90", "within_0.25m_2deg", "within_10deg"):
        assert out[key] == pytest.approx(np.mean([m[key] for m in per_seed])), key
    assert out["position_error_mean"] == np.inf  # a failure makes a mean inf, as in one seed's
    # the t interval over seeds, by the textbook formula (scipy's t quantile, sample sd / sqrt(n))
    from scipy import stats as sps

    medians = np.array([m["rotation_error_deg_median"] for m in per_seed])
    half = sps.t.ppf(0.975, 2) * medians.std(ddof=1) / np.sqrt(3)
    assert out["rotation_error_deg_median_t_low"] == pytest.approx(medians.mean() - half)
    assert out["rotation_error_deg_median_t_high"] == pytest.approx(medians.mean() + half)
    assert np.isnan(out["position_error_mean_t_low"])  # no spread to speak of when a seed's mean is inf
    # the bootstrap resamples images jointly for the seeds, around the seed-averaged median
    assert out["rotation_error_deg_median_ci_low"] < out["rotation_error_deg_median"] < out["rotation_error_deg_median_ci_high"]
    # one column is one run: the same numbers as the 1-D call
    one = summarize(pos[:, :1], rot[:, :1], thresholds)
    assert one == summarize(pos[:, 0], rot[:, 0], thresholds) and isinstance(one["failed"], int)


def test_t_intervals_over_seeds_cover_the_true_mean():
    """Planted: 4 seeds whose median errors scatter around 0.3; the 95 % interval covers 0.3 about 95 % of the time."""
    from posereg.metrics import across_seeds

    rng = np.random.default_rng(7)
    covered = 0
    trials = 300
    for _ in range(trials):
        offsets = rng.normal(0.0, 0.05, 4)  # seed-to-seed variation of the whole run
        pos = 0.3 + offsets[None, :] + rng.normal(0.0, 0.001, (21, 4))
        per_seed = [summarize(pos[:, k], np.ones(21), []) for k in range(4)]
        out = across_seeds(per_seed, pos, np.ones((21, 4)), [])
        covered += out["position_error_median_t_low"] <= 0.3 <= out["position_error_median_t_high"]
    assert 0.91 <= covered / trials <= 0.99, covered / trials


def test_relative_thresholds_scale_with_the_scene():
    cfg = evaluate({"mm": [[10, None]]}, [[0.05, None], [0.1, 10]])
    assert read_thresholds(cfg, "mm", extent=40.0) == [
        (10.0, None, "within_10mm"), (2.0, None, "within_5pct_extent"), (4.0, 10.0, "within_10pct_extent_10deg")]
    assert read_thresholds(cfg, "mm") == [(10.0, None, "within_10mm")]  # no extent known: absolute only
    s = summarize(np.array([1.0, 3.0, 30.0]), np.array([1.0, 20.0, 1.0]), read_thresholds(cfg, "mm", 40.0))
    assert s["within_10mm"] == pytest.approx(200 / 3) and s["within_5pct_extent"] == pytest.approx(100 / 3)
    assert s["within_10pct_extent_10deg"] == pytest.approx(100 / 3)
    with pytest.raises(PoseregError, match="evaluate.relative"):
        read_thresholds(evaluate({"m": [[1, None]]}, [[0, None]]), "m", 1.0)


def test_euler_within_counts_the_ultrasound_posenet_thesiss_euler_distance_beside_the_geodesic():
    """Near gimbal lock (pitch 85°) a small rotation moves the xyz Euler angles a lot: the geodesic and the
    Euler % within 10° differ, each equal to scipy's own count, and 'euler' selects the _euler keys."""
    from scipy.spatial.transform import Rotation

    from posereg.metrics import predictions_table, score, shown_within

    rng = np.random.default_rng(4)
    n = 60
    ref = Rotation.from_euler("xyz", np.column_stack([rng.uniform(-20, 20, n), np.full(n, 85.0),
                                                     rng.uniform(-20, 20, n)]), degrees=True)
    pred = Rotation.from_rotvec(rng.normal(0, np.radians(4), (n, 3))) * ref
    wxyz = lambda r: r.as_quat()[:, [3, 0, 1, 2]]  # noqa: E731
    pred_q = wxyz(pred)
    pred_q[0] = np.nan  # a failure is outside both
    thresholds = [(None, 10.0, "within_10deg"), (1.0, None, "within_1m")]
    table = predictions_table([f"{i}.png" for i in range(n)], np.zeros((n, 3)), pred_q, np.zeros((n, 3)), wxyz(ref))
    m = score(table, Scoring(thresholds, None, None), "m")
    geodesic = np.degrees((pred * ref.inv()).magnitude())
    diff = (pred.as_euler("xyz", degrees=True) - ref.as_euler("xyz", degrees=True) + 180) % 360 - 180
    euler = np.linalg.norm(diff, axis=1)
    geodesic[0] = euler[0] = np.inf
    assert m["within_10deg"] == pytest.approx(100 * np.mean(geodesic <= 10))
    assert m["within_10deg_euler"] == pytest.approx(100 * np.mean(euler <= 10))
    assert m["within_10deg"] - m["within_10deg_euler"] > 10  # the point of reporting both
    assert "within_1m_euler" not in m  # a bound on position only has no angle to swap
    assert shown_within(thresholds, "euler") == ["within_10deg_euler", "within_1m"]
    assert shown_within(thresholds, "geodesic") == ["within_10deg", "within_1m"]


def test_resolved_thresholds_round_trip_through_the_scoring_file(tmp_path):
    from posereg import io
    from posereg.metrics import read_thresholds, resolve_thresholds

    cfg = evaluate({"m": [[0.25, 2], [None, 10]]}, [[0.05, None]])
    frame = [0.5, 0.5, 0.5, 0.5]
    io.write_json(resolve_thresholds(cfg, "m", 4.0, frame), tmp_path / "scoring.json")
    io.write_json({"viewing_sphere": True, "target": [0.0, 0.0, 0.1]}, tmp_path / "capture.json")
    scoring = Scoring.read(tmp_path / "scoring.json", tmp_path / "capture.json")
    got = scoring.thresholds
    assert scoring.sphere_target == [0.0, 0.0, 0.1] and scoring.euler_frame.tolist() == frame
    assert got == read_thresholds(cfg, "m", 4.0)
    assert got == [(0.25, 2, "within_0.25m_2deg"), (None, 10, "within_10deg"), (0.2, None, "within_5pct_extent")]


def test_euler_distance_in_a_frame_is_the_turn_not_the_trackers_axes():
    from posereg.geometry import quat_from_euler_xyz_deg, quat_multiply
    from posereg.metrics import euler_distance_deg

    base = quat_from_euler_xyz_deg(np.array([[0.0, -90.0, 0.0]]))  # the forearm probe's pose: the xyz singularity
    a = quat_multiply(base, quat_from_euler_xyz_deg(np.array([[0.0, 1.0, 0.0]])))  # pitch -89 and -91: across it
    b = quat_multiply(base, quat_from_euler_xyz_deg(np.array([[0.0, -1.0, 0.0]])))
    assert euler_distance_deg(a, b, base[0])[0] == pytest.approx(2.0, abs=1e-6)
    assert euler_distance_deg(a, b)[0] > 10.0  # about the tracker's own axes: degenerate
    identity = np.array([1.0, 0, 0, 0])
    np.testing.assert_allclose(euler_distance_deg(a, b, identity), euler_distance_deg(a, b))
