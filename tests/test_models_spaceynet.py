import pytest
from conftest import falls_tenfold
import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import available_models, create_model
from posereg.losses import depth_loss
from posereg.models.spaceynet import spaceynet_pose_loss

VARIANTS = ("spaceynet_v1", "spaceynet_v2")
SMALL = {"spaceynet_v1": {"base_width": 4}, "spaceynet_v2": {"base_width": 4, "lstm_hidden": (16, 8)}}

# U-Net (Ronneberger et al. 2015) with "same" padding, one input channel and one 1x1 output:
# its 23 convolutions and 4 up-convolutions, counted by hand (the 31,031,685 of the widely used
# Keras U-Net, less that model's extra 3x3 64→2 and 1x1 2→1 convolutions, plus our 1x1 64→1).
UNET_PARAMS = 31_030_528 + 65

# At the thesis's widths (base_width 32). The thesis gives no parameter count to check them against.
DEFAULT_PARAMS = {"spaceynet_v1": 10_586_872, "spaceynet_v2": 11_801_782}


def _images(batch=2, size=64, channels=3):
    # Smooth random patterns: images that differ in more than noise, so eight of them can be told apart.
    return F.interpolate(torch.rand(batch, channels, 4, 4), size=(size, size), mode="bilinear", align_corners=False)


def _depth_targets(batch, size):
    """Tilted planes in [0.1, 0.9] and a mask with the top rows missing, like a Kinect's holes."""
    yy, xx = torch.meshgrid(torch.linspace(0, 1, size), torch.linspace(0, 1, size), indexing="ij")
    a = torch.rand(batch, 1, 1, 1)
    depth = 0.1 + 0.8 * (a * xx + (1 - a) * yy)
    mask = torch.ones_like(depth, dtype=torch.bool)
    mask[..., : size // 8, :] = False
    return depth, mask


def _total_loss(out, pose, depth, mask, alpha=1.0, beta=1.0):
    return spaceynet_pose_loss(out["pose"], pose, beta) + alpha * depth_loss(out["depth"], depth, mask)


def test_registered():
    assert set(VARIANTS) <= set(available_models())


@pytest.mark.parametrize("name", VARIANTS)
def test_shapes(name):
    torch.manual_seed(0)
    model = create_model(name, **SMALL[name])
    assert model.predicts_depth is True and model.sequence_window == 1
    out = model(_images(batch=3, size=64)[..., :48])  # H 64, W 48: both multiples of 16
    assert out["pose"].shape == (3, 7)
    assert out["depth"].shape == (3, 1, 64, 48)
    assert 0 <= out["depth"].min() and out["depth"].max() <= 1


@pytest.mark.parametrize("name", VARIANTS)
def test_channels_last_bf16_autocast(name):
    torch.manual_seed(0)
    model = create_model(name, **SMALL[name]).to(memory_format=torch.channels_last)
    x = _images(batch=2, size=32).contiguous(memory_format=torch.channels_last)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = model(x)
    assert out["pose"].shape == (2, 7) and out["depth"].shape == (2, 1, 32, 32)
    assert torch.isfinite(out["pose"].float()).all()
    assert 0 <= out["depth"].float().min() and out["depth"].float().max() <= 1


@pytest.mark.parametrize("size", [(60, 64), (64, 40), (8, 8)])
def test_image_size_not_divisible_by_16(size):
    model = create_model("spaceynet_v1", base_width=2)
    with pytest.raises(PoseregError, match=f"image size {size[1]}x{size[0]}"):
        model(torch.rand(1, 3, *size))


def test_bad_settings():
    for bad in ({"base_width": 0}, {"dropout": 1.0}, {"dropout": True}, {"in_channels": 2.5}):
        with pytest.raises(PoseregError, match=next(iter(bad))):
            create_model("spaceynet_v1", **bad)
    for bad in ({"lstm_hidden": (8,)}, {"lstm_hidden": (8, 0)}, {"lstm_steps": 0}, {"lstm_layer_norm": "yes"}):
        with pytest.raises(PoseregError, match=next(iter(bad))):
            create_model("spaceynet_v2", base_width=2, **bad)
    with pytest.raises(PoseregError, match="lstm_hidden"):
        create_model("spaceynet_v1", lstm_hidden=(8, 8))  # v1 has no LSTMs


@pytest.mark.parametrize("name", VARIANTS)
def test_every_parameter_gets_a_gradient(name):
    torch.manual_seed(0)
    model = create_model(name, **SMALL[name])
    depth, mask = _depth_targets(2, 32)
    _total_loss(model(_images(batch=2, size=32)), torch.randn(2, 7), depth, mask).backward()
    for pname, p in model.named_parameters():
        assert p.grad is not None, pname
        assert torch.isfinite(p.grad).all(), pname
        assert p.grad.abs().sum() > 0, pname


# Steps to the tenfold fall, measured over seeds 0-3: 43 to 121 (v1), 88 to 101 (v2); seed 0
# takes 91 and 88. Without batch norm the scale of the features at init varies with the seed.
@pytest.mark.parametrize("name, options, lr, max_steps", [
    ("spaceynet_v1", {}, 1e-3, 250),
    ("spaceynet_v2", {"lstm_hidden": (32, 16), "lstm_steps": 8}, 1e-3, 250),
])
def test_overfits_eight_images(name, options, lr, max_steps):
    torch.manual_seed(0)
    model = create_model(name, base_width=8, dropout=0.0, **options)
    images, pose = _images(batch=8, size=32), torch.randn(8, 7)
    depth, mask = _depth_targets(8, 32)
    assert falls_tenfold(model, lambda m: _total_loss(m(images), pose, depth, mask), lr, max_steps)


TEMPORAL = {"base_width": 4, "lstm_hidden": (16, 8), "sequence_window": 3, "dropout": 0.0}


def test_temporal_v2_shapes():
    torch.manual_seed(0)
    model = create_model("spaceynet_v2", **TEMPORAL).eval()
    assert model.sequence_window == 3 and model.predicts_depth is True
    frames = _images(batch=6, size=32).unflatten(0, (2, 3))  # two windows of three frames
    out = model(frames)
    assert out["pose"].shape == (2, 3, 7) and out["depth"].shape == (2, 3, 1, 32, 32)
    one = model(frames[:, 0])  # a (B, C, H, W) input is a window of one frame
    assert one["pose"].shape == (2, 7) and one["depth"].shape == (2, 1, 32, 32)
    # the first frame of a window has seen nothing before it: the same pose as alone
    torch.testing.assert_close(one["pose"], out["pose"][:, 0])
    with pytest.raises(ValueError, match="B, T, C, H, W"):
        model(frames[None])


def test_temporal_v2_pose_reads_earlier_frames_and_depth_does_not():
    torch.manual_seed(0)
    model = create_model("spaceynet_v2", **TEMPORAL).eval()
    frames = _images(batch=3, size=32)[None]  # (1, 3, C, H, W)
    changed = frames.clone()
    changed[0, 0] = _images(batch=1, size=32)[0]  # a different first frame
    a, b = model(frames), model(changed)
    # The LSTMs carry the first frame into the third frame's pose ...
    assert not torch.allclose(a["pose"][0, 2], b["pose"][0, 2])
    # ... but run forward only: a later frame never changes an earlier pose.
    later = frames.clone()
    later[0, 2] = changed[0, 0]
    torch.testing.assert_close(model(later)["pose"][0, :2], a["pose"][0, :2])
    # Depth is per frame: the third frame's map is the same whatever came before it.
    torch.testing.assert_close(a["depth"][0, 2], b["depth"][0, 2])


def test_temporal_v2_every_parameter_gets_a_gradient():
    torch.manual_seed(0)
    model = create_model("spaceynet_v2", **TEMPORAL)
    depth, mask = _depth_targets(6, 32)
    out = model(_images(batch=6, size=32).unflatten(0, (2, 3)))
    loss = (spaceynet_pose_loss(out["pose"].flatten(0, 1), torch.randn(6, 7), 1.0)
            + depth_loss(out["depth"].flatten(0, 1), depth, mask))
    loss.backward()
    for pname, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, pname


def test_temporal_v2_bad_window():
    for bad in (0, 2.5, True):
        with pytest.raises(PoseregError, match="sequence_window"):
            create_model("spaceynet_v2", base_width=2, sequence_window=bad)

def test_depth_loss_by_hand():
    pred = torch.tensor([[[[0.2, 0.5], [0.9, 0.0]]]])
    target = torch.tensor([[[[0.0, 0.5], [0.6, 1.0]]]])
    mask = torch.tensor([[[[True, True], [True, False]]]])
    # squared errors 0.04, 0, 0.09, 1.0; the masked pixel is left out of the sum and of n
    assert depth_loss(pred, target, mask).item() == pytest.approx(0.13 / 3)
    assert depth_loss(pred, target).item() == pytest.approx(1.13 / 4)
    assert depth_loss(pred, target, torch.zeros_like(mask)).item() == 0.0
    with pytest.raises(ValueError, match="depth shapes differ"):
        depth_loss(pred, target[..., :1])


def test_pose_loss_by_hand():
    pred = torch.tensor([[1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    target = torch.tensor([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]])
    # positions: (1 + 4 + 9 + 3) / 2; quaternions: beta * (0 + 1 + 1) / 2
    assert spaceynet_pose_loss(pred, target, beta=10.0).item() == pytest.approx(17 / 2 + 10 * 2 / 2)
    assert spaceynet_pose_loss(pred, target, beta=0.0).item() == pytest.approx(8.5)


def _count(module):
    return sum(p.numel() for p in module.parameters())


def test_depth_path_is_a_unet():
    with torch.device("meta"):
        model = create_model("spaceynet_v1", in_channels=1, base_width=64)
    pose_path = _count(model.inception) + _count(model.head)
    assert _count(model) - pose_path == UNET_PARAMS
    convs = [m for m in model.modules() if isinstance(m, nn.Conv2d)]
    inception_convs = [m for m in model.inception.modules() if isinstance(m, nn.Conv2d)]
    assert sum(m.kernel_size == (3, 3) for m in convs) - sum(m.kernel_size == (3, 3) for m in inception_convs) == 18
    assert sum(isinstance(m, nn.ConvTranspose2d) for m in model.modules()) == 4
    assert len(model.inception) == 5


@pytest.mark.parametrize("name", VARIANTS)
def test_parameter_count_at_seed_widths(name):
    with torch.device("meta"):
        model = create_model(name)
    n = _count(model)
    print(f"{name}: {n:,} parameters at base_width 32")
    assert n == DEFAULT_PARAMS[name]
