"""End to end on tracked ultrasound sweeps that leave a part of the pose still: `dvc repro` on a
rotation-only sweep (the probe turned about one point of the skin) and a translation-only one (slid
along the arm), each trained, scored and reported on what varies, with localize not applicable."""

from __future__ import annotations

import json

import pytest
import yaml
from conftest import ROOT, dvc_checkout, run

from posereg.text import fmt


def sweep_params(preset: str) -> dict:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"].update(source="synthetic_ultrasound")
    params["capture"]["ultrasound"].update(preset=preset)
    # the fan keeps the tracker's 1 mm of noise, so its still centre is flagged against the labels' own error
    params["capture"]["ultrasound"].update(frames=20, noise_mm=1.0 if preset == "forearm_fan" else 0.0)
    params["image"].update(resize="square", size=64)
    params["train"].update(epochs=1, batch_size=4, image_size=64)
    params["models"] = {"posenet_bn": {"arch": "posenet", "norm": "batch"}}
    params["report"]["headline"] = "posenet_bn"
    params["report"].update(visualize=[], claims=[])
    return params


@pytest.fixture(scope="module", params=["forearm_fan", "forearm_1axis"])
def sweep(request, tmp_path_factory):
    dest = dvc_checkout(tmp_path_factory.mktemp(request.param) / "repo", sweep_params(request.param))
    run(["dvc", "repro"], dest)
    return request.param, dest


def test_a_sweep_that_leaves_part_of_the_pose_still_runs_end_to_end(sweep):
    preset, repo = sweep
    split = json.loads((repo / "data/split/split.json").read_text())
    chance = json.loads((repo / "results/mean/metrics.json").read_text())
    model = json.loads((repo / "results/variants/posenet_bn/seed0/metrics.json").read_text())
    assert model["count"] == split["test"] == chance["count"] and model["failed"] == 0
    report = (repo / "reports/report.md").read_text()
    if preset == "forearm_fan":  # rotation-only: every axis is tracker noise (min_spread_over_noise), centred
        assert split["constant_position_axes"] == ["x", "y", "z"]
        stats = json.loads((repo / "data/standardized/stats.json").read_text())
        noise = json.loads((repo / "data/labels/sfm.json").read_text())["label_error"]["position_median"]
        assert stats["std"] == [1.0] * 3 and 0.05 < noise < 0.3  # cm: the tracker's 1 mm per axis
        # chance (the mean centre) is off the labels by their noise only, under the floor: position not judged
        assert chance["position_error_median"] < 2 * noise and chance["rotation_error_deg_median"] > 5
        assert "the position does not vary (a rotation-only sweep)" in report
        assert f"position under {fmt(noise / 0.5)} cm" in report  # report.chance_factor 0.5
    else:  # translation-only: the orientation moves by hand jitter only, below the rotation floor of the audit;
        # so do y and z, under 5 % of x's spread (standardize.min_relative_spread): centred, not regressed
        assert split["constant_position_axes"] == ["y", "z"] and chance["rotation_error_deg_median"] < 2.0
        assert "the position does not vary along y, z beyond a noise-level spread" in report
        assert chance["position_error_median"] > 1.0  # cm
    localize = json.loads((repo / "results/localize/metrics.json").read_text())
    assert localize["applicable"] is False
    assert "`localize` is not applicable here" in report
    assert "Labels are the capture's own poses, from the simulated optical tracker" in report
    results = report[:report.index("## Lineage")]  # the lineage lists the stage that ran, as it should
    assert not any(line.startswith("| localize |") for line in results.splitlines())  # in no results table
    assert json.loads((repo / "reports/metrics.json").read_text()).keys() == {"posenet_bn", "mean", "retrieve"}
