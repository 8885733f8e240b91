"""Real tracked freehand ultrasound (PLUS toolkit's NwirePhantom sequence in ../shared/data): with the default
params, posenet_bn learns the rotation of a sweep that turns by about 2° (≤ 0.5x the mean pose's median error),
not only its position (models.layers.PoseHead: each output's steps scaled by its spread)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, dvc_checkout, run

NWIRE = ROOT.parent / "shared" / "data" / "plus" / "NwirePhantomFreehand.igs.mha"


@pytest.mark.slow
@pytest.mark.skipif(not NWIRE.is_file(), reason=f"{NWIRE} is absent (only the development checkout has ../shared)")
def test_posenet_bn_learns_the_rotation_of_real_tracked_ultrasound(tmp_path: Path):
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"].update(source="folder")
    params["capture"]["folder"].update(format="plus", path=str(NWIRE))
    params["models"] = {"posenet_bn": params["models"]["posenet_bn"]}
    params["report"].update(headline="posenet_bn",
                            visualize=[v for v in params["report"]["visualize"] if v["variant"] == "posenet_bn"])
    repo = dvc_checkout(tmp_path / "repo", params)
    run(["dvc", "repro", "evaluate", "mean"], repo)
    model = json.loads((repo / "results/variants/posenet_bn/seed0/metrics.json").read_text())
    chance = json.loads((repo / "results/mean/metrics.json").read_text())
    # measured: 0.45° against 2.15° and 0.69 mm against 6.1 mm (97 frames, 68 to train on)
    assert model["rotation_error_deg_median"] <= 0.5 * chance["rotation_error_deg_median"]
    assert model["position_error_median"] <= 0.5 * chance["position_error_median"]
