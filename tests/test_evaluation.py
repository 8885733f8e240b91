"""The evaluate stage's combinations (the PoseCap thesis, Table 4.5): one variant's positions with another's rotations."""

from __future__ import annotations

import numpy as np
import pytest

from posereg.errors import PoseregError
from posereg.evaluation import RunResult, combine_runs
from posereg.evaluation import TestSplit as Split  # not a pytest class
from posereg.geometry import axis_angle_quat, quat_multiply
from posereg.metrics import Scoring, predictions_table, score
from posereg.poses import PoseStats
from posereg.variants import read_combinations

SCORING = Scoring([(0.25, 2.0, "0.25m_2deg"), (0.5, None, "0.5m")], None, None)


def split_of(n: int = 5) -> Split:
    rng = np.random.default_rng(0)
    ref_q = np.stack([axis_angle_quat([0, 0, 1], a) for a in rng.uniform(-1, 1, n)])
    stats = PoseStats([0.0] * 3, [1.0] * 3, [False] * 3, "m")
    return Split([f"{i}.png" for i in range(n)], np.zeros(n, int), rng.normal(size=(n, 3)), ref_q, None, stats,
                     SCORING)


def run_of(split: Split, dp: float, angle_deg: float) -> RunResult:
    """Every position off by ``dp`` along x, every rotation by ``angle_deg`` about y."""
    pos = split.ref_pos + [dp, 0, 0]
    q = quat_multiply(split.ref_quat, axis_angle_quat([0, 1, 0], np.radians(angle_deg)))
    table = predictions_table(split.names, pos, q, split.ref_pos, split.ref_quat)
    return RunResult(table, score(table, SCORING, "m"), [])


def test_the_combination_takes_position_and_rotation_from_its_parts():
    split = split_of()
    good_pos, good_rot = run_of(split, 0.1, 40.0), run_of(split, 2.0, 1.5)
    both = combine_runs(good_pos, good_rot, split)
    np.testing.assert_allclose(both.table["position_error"], 0.1, atol=1e-12)
    np.testing.assert_allclose(both.table["rotation_error_deg"], 1.5, atol=1e-6)
    assert both.metrics["position_error_median"] == pytest.approx(0.1)
    assert both.metrics["rotation_error_deg_median"] == pytest.approx(1.5, abs=1e-6)
    assert both.metrics["0.25m_2deg"] == 100.0 and good_pos.metrics["0.25m_2deg"] == good_rot.metrics["0.25m_2deg"] == 0.0
    shuffled = RunResult(good_pos.table.iloc[::-1].reset_index(drop=True), {}, [])
    with pytest.raises(PoseregError, match="same images"):
        combine_runs(shuffled, good_rot, split)


def params_with(combine) -> dict:
    return {"models": {"caps_pos": {"arch": "posecap_split"}, "caps_ori": {"arch": "posecap_split"}}, "combine": combine}


def test_combinations_read_and_checked():
    assert read_combinations({"models": {}}) == {}
    assert read_combinations(params_with({"both": {"position": "caps_pos", "rotation": "caps_ori"}})) == {
        "both": ("caps_pos", "caps_ori")}
    bad = [
        ([1], "combine: expected a mapping"),
        ({"caps_pos": {"position": "caps_pos", "rotation": "caps_ori"}}, "combine.caps_pos: a models entry has that name"),
        ({"both": {"position": "caps_pos"}}, r"combine.both: expected \{position"),
        ({"both": {"position": "caps_pos", "rotation": "nope"}}, "combine.both.rotation: expected one of"),
    ]
    for combine, message in bad:
        with pytest.raises(PoseregError, match=message):
            read_combinations(params_with(combine))
