import pytest
from conftest import falls_tenfold
import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import available_models, create_model
from posereg.models.posenet import aux_pool
from posereg.models.layers import LocalResponseNorm

NORMS = ("lrn", "batch")

# torchvision's googlenet without aux heads has 6,624,904 parameters; less its FC 1000
# (1024*1000 + 1000) that is a 5,599,904 trunk with BatchNorm. torchvision uses 3x3 convs where
# GoogLeNet's Table 1 has 5x5, so the paper's trunk has 16*reduce*out more per inception:
# 16 * (16*32 + 32*96 + 16*48 + 24*64 + 24*64 + 32*64 + 32*128 + 32*128 + 48*128) = 380,928.
GOOGLENET_BN_TRUNK_PARAMS = 5_599_904 + 380_928


def _images(batch=2, channels=3, size=64):
    return torch.rand(batch, channels, size, size)


def _loss(out, target):
    """MSE on the main head plus the weighted auxiliary heads, as training will weigh them."""
    loss = F.mse_loss(out["pose"].float(), target)
    for weight, pose in out.get("aux", []):
        loss = loss + weight * F.mse_loss(pose.float(), target)
    return loss


def _count(model, kind):
    return sum(isinstance(m, kind) for m in model.modules())


def test_registered():
    assert {"posenet", "contextualnet"} <= set(available_models())


@pytest.mark.parametrize("norm", NORMS)
def test_posenet_shapes_and_aux(norm):
    torch.manual_seed(0)
    model = create_model("posenet", norm=norm)
    assert model.predicts_depth is False and model.sequence_window == 1
    out = model(_images(size=96))
    assert out["pose"].shape == (2, 7)
    assert [w for w, _ in out["aux"]] == [0.3, 0.3]
    assert all(pose.shape == (2, 7) for _, pose in out["aux"])
    assert model.features(_images(size=96)).shape == (2, 2048)

    no_aux = create_model("posenet", norm=norm, aux_weights=[])
    assert "aux" not in no_aux(_images())
    assert _count(no_aux, nn.Linear) == 3  # FC 2048, position, quaternion


def test_initial_predictions_near_zero():
    torch.manual_seed(0)
    for norm in NORMS:
        model = create_model("posenet", norm=norm).eval()
        with torch.no_grad():
            out = model(_images(size=96))
        assert out["pose"].abs().max() < 0.5
        assert all(pose.abs().max() < 0.5 for _, pose in out["aux"])


def test_grayscale_input():
    torch.manual_seed(0)
    model = create_model("posenet", norm="batch", in_channels=1)
    assert model(_images(channels=1))["pose"].shape == (2, 7)


@pytest.mark.parametrize("norm", NORMS)
def test_every_parameter_gets_a_gradient(norm):
    torch.manual_seed(0)
    model = create_model("posenet", norm=norm)
    _loss(model(_images()), torch.randn(2, 7)).backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name


def test_dropout_zero_disables_main_head_dropout():
    torch.manual_seed(0)
    x = _images()
    for dropout, same in ((0.0, True), (0.5, False)):
        model = create_model("posenet", norm="batch", dropout=dropout).train()
        assert torch.equal(model(x)["pose"], model(x)["pose"]) is same


@pytest.mark.parametrize("norm, max_steps", [("batch", 60), ("lrn", 250)])
def test_overfits_eight_images(norm, max_steps):
    # norm=batch gets there in ~10 steps, the LRN baseline (the ultrasound PoseNet thesis's first row) in ~80-150:
    # why the default 70-step run leaves that row near chance while the BN rows learn.
    torch.manual_seed(0)
    model = create_model("posenet", norm=norm, dropout=0.0, aux_dropout=0.0)
    images, target = _images(batch=8), torch.randn(8, 7)
    assert falls_tenfold(model, lambda m: _loss(m(images), target), lr=3e-4, max_steps=max_steps)


def test_trunk_parameter_count_matches_googlenet():
    batch = create_model("posenet", norm="batch")
    lrn = create_model("posenet", norm="lrn")
    def trunk(m):
        return sum(p.numel() for p in m.encoder.trunk.parameters())
    assert trunk(batch) == GOOGLENET_BN_TRUNK_PARAMS
    # LRN variant: conv biases instead of BatchNorm's scale and shift, one parameter per channel fewer.
    assert abs(trunk(lrn) - GOOGLENET_BN_TRUNK_PARAMS) / GOOGLENET_BN_TRUNK_PARAMS < 0.05


def test_norm_layers():
    lrn = create_model("posenet", norm="lrn")
    assert _count(lrn, nn.BatchNorm2d) == 0
    assert _count(lrn, LocalResponseNorm) == 2  # PyTorch's formula, computed faster (tests/test_models_layers.py)
    batch = create_model("posenet", norm="batch")
    assert _count(batch, LocalResponseNorm) == 0
    assert _count(batch, nn.BatchNorm2d) == _count(batch, nn.Conv2d) == 3 + 9 * 6 + 2  # stem, inceptions, aux
    assert all(m.bias is None for m in batch.modules() if isinstance(m, nn.Conv2d))


@pytest.mark.parametrize("norm", NORMS)
def test_bf16_autocast_channels_last(norm):
    torch.manual_seed(0)
    model = create_model("posenet", norm=norm).to(memory_format=torch.channels_last).eval()
    x = _images(size=96).to(memory_format=torch.channels_last)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        out = model(x)
    assert torch.isfinite(out["pose"].float()).all()
    assert all(torch.isfinite(pose.float()).all() for _, pose in out["aux"])


def test_aux_pool_is_googlenets_at_224_px():
    x = torch.randn(2, 512, 14, 14)  # inception 4a at 224 px input
    assert torch.allclose(aux_pool(x), F.avg_pool2d(x, 5, stride=3))
    assert aux_pool(torch.randn(1, 8, 16, 16)).shape[-2:] == (4, 4)  # 256 px
    assert aux_pool(torch.randn(1, 8, 4, 4)).shape[-2:] == (4, 4)  # 64 px


def test_contextualnet():
    torch.manual_seed(0)
    model = create_model("contextualnet", norm="batch", sequence_window=3)
    assert model.sequence_window == 3 and model.predicts_depth is False
    assert [lstm.hidden_size for lstm in model.lstms] == [512, 50]
    frames = torch.rand(2, 3, 3, 64, 64)
    out = model(frames)
    assert out["pose"].shape == (2, 3, 7) and "aux" not in out
    _loss(out, torch.randn(2, 3, 7)).backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in model.parameters())
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        assert torch.isfinite(model.eval()(frames)["pose"].float()).all()
    with pytest.raises(ValueError):
        model(frames[0])


def test_contextualnet_loads_posenet_encoder():
    posenet = create_model("posenet", norm="lrn")
    contextual = create_model("contextualnet", norm="lrn", in_channels=3)
    contextual.encoder.load_state_dict(posenet.encoder.state_dict())
    assert create_model("contextualnet").sequence_window == type(contextual).sequence_window == 4


@pytest.mark.parametrize(
    "name, cfg",
    [
        ("posenet", {"norm": "group"}),
        ("posenet", {"dropout": 1.0}),
        ("posenet", {"aux_weights": [0.3]}),
        ("posenet", {"aux_weights": ["a", "b"]}),
        ("posenet", {"in_channels": 0}),
        ("posenet", {"colour": True}),
        ("contextualnet", {"sequence_window": 0}),
        ("contextualnet", {"lstm_sizes": []}),
    ],
)
def test_bad_settings_are_user_errors(name, cfg):
    with pytest.raises(PoseregError):
        create_model(name, **cfg)


def test_contextualnet_overfits_eight_windows():
    torch.manual_seed(0)
    model = create_model("contextualnet", norm="batch", dropout=0.0, sequence_window=2)
    windows = torch.rand(8, 2, 3, 64, 64)
    target = torch.randn(8, 2, 7)
    assert falls_tenfold(model, lambda m: (m(windows)["pose"] - target).square().mean(), lr=1e-3, max_steps=150)


def test_the_smallest_input_is_the_one_the_params_check_states():
    from posereg.models import input_size_problem
    from posereg.models.posenet import MIN_INPUT

    model = create_model("posenet", norm="batch").eval()
    with torch.no_grad():
        assert model(_images(size=MIN_INPUT))["pose"].shape == (2, 7)
        with pytest.raises(RuntimeError, match="too small"):
            model(_images(size=MIN_INPUT - 1))
    assert input_size_problem("posenet", {}, MIN_INPUT) is None
    assert f"at least {MIN_INPUT} px" in input_size_problem("contextualnet", {}, MIN_INPUT - 1)
    assert "multiple of 16" in input_size_problem("spaceynet_v2", {}, 40)
    assert input_size_problem("posecap", {}, 64) is None  # built for the image size it is given (models.sized)
    assert "at least 17 px for kernel 9" in input_size_problem("posecap_split", {}, 16)
    assert "at least 9 px for kernel 5" in input_size_problem("posecap", {"kernel": 5}, 8)
    assert "at least 13 px" in input_size_problem("emposecap", {}, 12)


def test_the_no_dropout_variant_has_no_dropout_in_any_head():
    from pathlib import Path

    import yaml

    params = yaml.safe_load((Path(__file__).resolve().parents[1] / "params.yaml").read_text())
    options = {k: v for k, v in params["models"]["posenet_bn_nodropout"].items() if k != "arch"}
    model = create_model("posenet", **options)
    rates = [m.p for m in model.modules() if isinstance(m, nn.Dropout)]
    assert rates and all(p == 0.0 for p in rates), rates
