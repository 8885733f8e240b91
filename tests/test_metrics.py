"""Metrics against hand-computed cases."""

import numpy as np
import pytest

from posereg.errors import PoseregError
from posereg.metrics import position_error, read_thresholds, summarize
from posereg.params import Section


def test_summary_by_hand():
    pos = np.array([0.1, 0.3, 0.6, np.inf])
    rot = np.array([1.0, 4.0, 1.0, 0.0])
    s = summarize(pos, rot, [(0.25, 2.0), (0.5, 5.0), (None, 2.0)], "m")
    assert s["count"] == 4 and s["failed"] == 1
    assert s["within_0.25m_2deg"] == 25.0
    assert s["within_0.5m_5deg"] == 50.0
    assert s["within_2deg"] == 75.0
    assert s["position_error_median"] == pytest.approx(0.45)
    assert s["rotation_error_deg_mean"] == pytest.approx(1.5)


def test_position_error_is_euclidean():
    assert position_error([[0, 0, 0]], [[3, 4, 12]])[0] == pytest.approx(13)


def test_thresholds_follow_the_data_unit():
    cfg = Section({"thresholds": {"cm": [[1, None], [None, 10], [1, 10]]}}, "evaluate")
    assert read_thresholds(cfg, "cm") == [(1.0, None), (None, 10.0), (1.0, 10.0)]
    with pytest.raises(PoseregError, match="evaluate.thresholds.m"):
        read_thresholds(cfg, "m")
    with pytest.raises(PoseregError, match="positive numbers"):
        read_thresholds(Section({"thresholds": {"cm": [[-1, 2]]}}, "evaluate"), "cm")
