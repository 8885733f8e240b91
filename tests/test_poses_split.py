"""z-score standardisation (zero-spread axis included) and both split strategies."""

import numpy as np
import pandas as pd
import pytest

from posereg import io
from posereg.data import split_indices, split_table
from posereg.errors import PoseregError
from posereg.poses import PoseStats, axis_noise, rotation_spread_deg, standardize_table
from posereg.settings import Split, Standardize

PLAIN = Standardize("zscore", 0.0, 0.0)  # a plain z-score: no axis flagged but one with no spread at all


def robot_table(n=20, seed=0):
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"image": [f"{i:03d}.png" for i in range(n)], "sequence": 0, "t": np.arange(n)})
    df[io.POSITION] = np.c_[rng.uniform(-3, 3, n), rng.uniform(0, 2, n), np.full(n, 0.4)]
    df[io.QUATERNION] = -2.0 * np.c_[np.ones(n), np.zeros((n, 3))]  # not unit, qw < 0
    df["registered"] = True
    return df


def yaw_quats(n=20, degrees=30.0):
    """A turn about z from 0 to ``degrees``: (n, 4) w x y z."""
    half = np.radians(np.linspace(0.0, degrees, n)) / 2
    return np.c_[np.cos(half), np.zeros((n, 2)), np.sin(half)]


def test_zscore_round_trip_with_a_zero_spread_axis():
    table = robot_table()
    out, stats = standardize_table(table, "m", PLAIN, None)
    assert stats.zero_spread == [False, False, True]
    z = out[io.POSITION].to_numpy()
    assert np.all(np.isfinite(z))
    np.testing.assert_allclose(z[:, :2].mean(0), 0, atol=1e-12)
    np.testing.assert_allclose(z[:, :2].std(0), 1, atol=1e-12)
    np.testing.assert_allclose(z[:, 2], 0, atol=1e-12)
    back = PoseStats.from_dict(stats.to_dict()).destandardize(z)
    np.testing.assert_allclose(back, table[io.POSITION].to_numpy(), atol=1e-12)
    np.testing.assert_allclose(out[io.QUATERNION].to_numpy(), np.c_[np.ones(20), np.zeros((20, 3))])


def test_a_noise_level_axis_is_centred_not_scaled():
    # A planar robot's height as SfM labels it: 7.5 mm of noise on a 0.4 m plane, against metres of x and y.
    table = robot_table()
    noise = np.random.default_rng(1).normal(0.0, 0.0075, len(table))
    table["tz"] = 0.4 + noise
    _, plain = standardize_table(table, "m", PLAIN, None)
    assert plain.zero_spread == [False, False, False]
    out, stats = standardize_table(table, "m", Standardize("zscore", 0.05, 0.0), None)
    assert stats.zero_spread == [False, False, True] and stats.std[2] == 1.0
    np.testing.assert_allclose(out["tz"].to_numpy(), noise - noise.mean(), atol=1e-12)  # centred, in metres
    np.testing.assert_allclose(out[["tx", "ty"]].to_numpy().std(0), 1, atol=1e-12)
    # y's spread (0.58 m) is well above 5 % of x's (1.7 m): scaled as before.
    assert stats.std[1] == plain.std[1]


def test_axis_noise_inverts_the_median_error_of_isotropic_gaussian_noise():
    # independent of chi2: the median length of simulated N(0, 0.1^2) errors in 3-D, mapped back to 0.1
    errors = np.random.default_rng(2).normal(0.0, 0.1, (200_000, 3))
    sigma = axis_noise({"position_median": float(np.median(np.linalg.norm(errors, axis=1)))})
    assert sigma == pytest.approx(0.1, rel=0.01)
    assert axis_noise(None) is None and axis_noise({"rotation_median_deg": 1.0}) is None


def test_the_median_norm_constant_is_the_root_of_chi2_3s_median():
    from scipy.stats import chi2

    from posereg.poses import MEDIAN_NORM_3D

    assert MEDIAN_NORM_3D == float(np.sqrt(chi2.ppf(0.5, 3)))


def test_a_rotation_only_sweep_has_every_axis_flagged_by_its_label_noise():
    # A fan sweep: the probe turns in place, so all three axes are the tracker's 1 mm noise. None is narrower
    # than the others (the relative rule flags none); against the labels' known error all three are noise.
    table = robot_table()
    table[io.QUATERNION] = yaw_quats()
    rng = np.random.default_rng(3)
    table[io.POSITION] = np.array([-14.0, 86.0, 31.0]) + rng.normal(0.0, 0.1, (len(table), 3))
    noise = 0.1
    _, relative = standardize_table(table, "cm", Standardize("zscore", 0.05, 0.0), None)
    assert relative.zero_spread == [False, False, False]
    out, stats = standardize_table(table, "cm", Standardize("zscore", 0.05, 2.0), noise)
    assert stats.zero_spread == [True, True, True] and stats.std == [1.0] * 3
    np.testing.assert_allclose(out[io.POSITION].to_numpy().mean(0), 0.0, atol=1e-12)
    # a real motion (x across 4 cm) beside the same noise keeps its scale; unknown noise flags nothing more
    table["tx"] = rng.uniform(-7.0, 7.0, len(table))
    _, moving = standardize_table(table, "cm", Standardize("zscore", 0.0, 2.0), noise)
    assert moving.zero_spread == [False, True, True] and moving.std[0] == pytest.approx(table["tx"].std(ddof=0))
    _, unknown = standardize_table(table, "cm", Standardize("zscore", 0.0, 2.0), None)
    assert unknown.zero_spread == [False, False, False]


def test_standardize_none_keeps_the_positions_raw_and_centres_a_flagged_axis():
    # the flagged axis is predicted at its mean (PoseTarget.decode), so its mean must be the stats' mean
    table = robot_table()
    out, stats = standardize_table(table, "cm", Standardize("none", 0.0, 0.0), None)
    assert stats.mean == pytest.approx([0.0, 0.0, 0.4]) and (stats.std, stats.zero_spread) == ([1.0] * 3, [False, False, True])
    np.testing.assert_array_equal(out[["tx", "ty"]].to_numpy(), table[["tx", "ty"]].to_numpy())
    np.testing.assert_allclose(out["tz"].to_numpy(), 0.0, atol=1e-12)
    np.testing.assert_allclose(stats.destandardize(out[io.POSITION].to_numpy()), table[io.POSITION].to_numpy())


def test_unregistered_rows_are_kept_and_ignored_by_the_statistics():
    table = robot_table()
    table.loc[3, io.POSE_COLUMNS] = np.nan
    table.loc[3, "registered"] = False
    out, stats = standardize_table(table, "m", PLAIN, None)
    assert len(out) == 20 and out.loc[3, "image"] == "003.png" and not out.loc[3, "registered"]
    assert np.all(np.isfinite(stats.mean))


def test_a_rotation_only_capture_is_centred_and_flagged(caplog):
    table = robot_table()
    table[io.POSITION] = [1.0, 2.0, 0.4]
    table[io.QUATERNION] = yaw_quats()
    with caplog.at_level("WARNING"):
        out, stats = standardize_table(table, "m", PLAIN, None)
    assert "rotation-only capture" in caplog.text and stats.zero_spread == [True, True, True]
    assert np.allclose(out[io.POSITION].to_numpy(), 0.0, atol=1e-12) and stats.std == [1.0, 1.0, 1.0]
    np.testing.assert_allclose(stats.destandardize(np.zeros((1, 3))), [[1.0, 2.0, 0.4]])


def test_a_capture_with_nothing_to_learn_is_refused_with_its_name():
    table = robot_table()
    table[io.POSITION] = [1.0, 2.0, 0.4]
    table[io.QUATERNION] = table.loc[0, io.QUATERNION].to_numpy()
    with pytest.raises(PoseregError, match=r"capture cap.csv: all 20 labelled frames have the same position .*"
                                           r"nothing to learn"):
        standardize_table(table, "m", PLAIN, None, capture="cap.csv")


def test_rotation_noise_alone_is_nothing_to_learn_but_a_real_turn_is_something():
    """Rotations within min_spread_over_noise x the labels' own rotation error are noise, not motion."""
    table = robot_table()
    table[io.POSITION] = [1.0, 2.0, 0.4]
    table[io.QUATERNION] = yaw_quats()
    turn = rotation_spread_deg(table[io.QUATERNION].to_numpy())
    assert turn > 1.0
    noisy = Standardize("zscore", 0.0, 2.0)
    with pytest.raises(PoseregError, match="nothing to learn"):
        standardize_table(table, "m", noisy, None, capture="c", rotation_noise_deg=turn / 2)
    _, stats = standardize_table(table, "m", noisy, None, capture="c", rotation_noise_deg=turn / 4)
    assert stats.zero_spread == [True, True, True]


def test_a_translation_only_capture_is_kept():
    table = robot_table()
    table[io.QUATERNION] = table.loc[0, io.QUATERNION].to_numpy()
    _, stats = standardize_table(table, "m", PLAIN, None, capture="c")
    assert not all(stats.zero_spread)


def test_rotation_spread_is_the_largest_angle_to_the_first_frame():
    q = np.array([[1.0, 0, 0, 0], [np.cos(np.radians(5)), np.sin(np.radians(5)), 0, 0],
                  [np.cos(np.radians(10)), 0, 0, np.sin(np.radians(10))]])
    assert rotation_spread_deg(q) == pytest.approx(20.0)


def test_random_split_is_seeded_and_complete():
    tr, te = split_indices(100, Split("random", 0.7, 10, seed=3))
    assert len(tr) == 70 and len(te) == 30
    assert sorted(np.r_[tr, te].tolist()) == list(range(100))
    tr2, _ = split_indices(100, Split("random", 0.7, 10, seed=3))
    tr3, _ = split_indices(100, Split("random", 0.7, 10, seed=4))
    assert np.array_equal(tr, tr2) and not np.array_equal(tr, tr3)


def test_block_split_keeps_runs_together():
    tr, te = split_indices(100, Split("blocks", 0.7, 10, seed=1))
    assert len(tr) == 70 and len(te) == 30
    assert set(tr).isdisjoint(te)
    # whole blocks: every test frame's block-mates are test frames
    for block in set(i // 10 for i in te):
        assert set(range(block * 10, block * 10 + 10)) <= set(te)
    # far fewer train/test neighbours than a random split
    def boundaries(test):
        s = set(test)
        return sum((i in s) != (i + 1 in s) for i in range(99))
    assert boundaries(te) <= 6 < boundaries(split_indices(100, Split("random", 0.7, 10, seed=1))[1])


def test_split_that_leaves_a_side_empty_is_refused():
    with pytest.raises(PoseregError, match="expected both sides non-empty"):
        split_indices(3, Split("random", 0.9, 10, seed=0))


def test_split_table_excludes_unregistered_and_says_so():
    table = robot_table()
    table.loc[[2, 5], "registered"] = False
    train, test, summary = split_table(table, Split("random", 0.7, 10, seed=0))
    assert len(train) + len(test) == 18
    assert summary["excluded_unregistered"] == ["002.png", "005.png"]


def test_split_closeness_by_hand():
    from posereg.poses import split_closeness

    train_pos = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    test_pos = np.array([[1.0, 0, 0], [7.0, 0, 0], [10.0, 4, 0]])
    ident = np.tile([1.0, 0, 0, 0], (2, 1))
    turned = np.array([[np.cos(np.radians(5)), np.sin(np.radians(5)), 0, 0],   # 10 deg about x
                       [np.cos(np.radians(10)), 0, np.sin(np.radians(10)), 0],  # 20 deg about y
                       [-np.cos(np.radians(15)), 0, 0, -np.sin(np.radians(15))]])  # 30 deg, the other sign
    out = split_closeness(train_pos, ident, test_pos, turned)
    assert out["extent"] == pytest.approx(np.hypot(10, 4))
    assert out["nearest_train_position_median"] == pytest.approx(3.0)  # 1, 3, 4
    assert out["nearest_train_rotation_deg_median"] == pytest.approx(20.0)
