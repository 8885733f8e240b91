"""Capsule pose regressors of the PoseCap thesis: PoseCap and Caps-Pos/Ori-Net (dynamic routing), EMPoseCap (EM routing)."""

import math

import pytest
from conftest import falls_tenfold
import torch
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import available_models, create_model
from posereg.models.emposecap import EPS, VARIANCE_FLOOR, em_routing
from posereg.models.posecap import dynamic_routing, squash

# Narrow versions for a 2-core CPU; the thesis's sizes are checked by parameter count only.
SMALL = {
    "posecap": dict(conv_channels=16, primary_types=4, input_size=32),
    "posecap_split": dict(conv_channels=16, primary_types=4, input_size=32),
    "emposecap": dict(conv_channels=16, primary_types=4, convcaps1_types=4, convcaps2_types=4),
}
SIZE = {"posecap": 32, "posecap_split": 32, "emposecap": 24}
ARCHS = tuple(SMALL)


def _images(batch=2, size=32, channels=3):
    """Distinct low-frequency images: unlike i.i.d. noise, their statistics differ as real views' do."""
    g = torch.Generator().manual_seed(batch * 1000 + size)
    coarse = torch.rand(batch, channels, 4, 4, generator=g)
    return F.interpolate(coarse, size=size, mode="bilinear", align_corners=False)


def _poses(batch=8):
    g = torch.Generator().manual_seed(7)
    q = F.normalize(torch.randn(batch, 4, generator=g), dim=1)
    return torch.cat([torch.randn(batch, 3, generator=g), q * q[:, :1].sign()], dim=1)


def _small(arch, **cfg):
    torch.manual_seed(0)
    return create_model(arch, **{**SMALL[arch], **cfg})


def test_registered_single_image_models():
    assert set(ARCHS) <= set(available_models())
    for arch in ARCHS:
        model = _small(arch)
        assert model.predicts_depth is False and model.sequence_window == 1


@pytest.mark.parametrize("arch", ARCHS)
def test_output_shape(arch):
    out = _small(arch)(_images(size=SIZE[arch]))
    assert set(out) == {"pose"} and out["pose"].shape == (2, 7)


def test_emposecap_takes_any_size_from_13_px():
    model = _small("emposecap")
    assert model(_images(size=13))["pose"].shape == (2, 7)
    assert model(torch.rand(2, 3, 40, 29))["pose"].shape == (2, 7)  # training batch norm needs two
    with pytest.raises(PoseregError, match="12x12"):
        model(_images(size=12))


def test_posecap_input_size():
    assert _small("posecap", input_size=17)(torch.rand(1, 3, 17, 17))["pose"].shape == (1, 7)
    assert _small("posecap", input_size=[40, 24])(torch.rand(1, 3, 40, 24))["pose"].shape == (1, 7)
    with pytest.raises(PoseregError, match="input_size.*16"):
        create_model("posecap", input_size=16)  # a 9x9 conv leaves 8x8, too small for the primary 9x9
    with pytest.raises(PoseregError, match="32x32.*got 48x48"):
        _small("posecap")(_images(size=48))


def test_bad_settings_name_the_key():
    with pytest.raises(PoseregError, match="output_scale"):
        create_model("posecap", output_scale=[1, 2])
    with pytest.raises(PoseregError, match="orientation_output_scale"):
        create_model("posecap_split", orientation_output_scale=0)
    with pytest.raises(PoseregError, match="convcaps1_types"):
        create_model("emposecap", convcaps1_types=0)
    with pytest.raises(PoseregError, match="bad settings"):
        create_model("emposecap", routing="em")


def test_squash_bounds_length_below_one():
    s = torch.randn(100, 7) * torch.logspace(-3, 3, 100).unsqueeze(1)
    v = squash(s)
    n = s.norm(dim=1)
    assert (v.norm(dim=1) < 1).all()
    assert torch.allclose(v.norm(dim=1), n**2 / (1 + n**2), rtol=1e-4, atol=1e-6)
    assert torch.allclose(F.normalize(v, dim=1), F.normalize(s, dim=1), atol=1e-5)
    zero = torch.zeros(1, 7, requires_grad=True)
    squash(zero).sum().backward()
    assert torch.isfinite(zero.grad).all()


def test_posecap_scales_the_squashed_capsule():
    x = _images()
    model = _small("posecap")
    capsule = model.net.capsule(x)
    assert (capsule.norm(dim=1) < 1).all()
    assert torch.allclose(model(x)["pose"], torch.tensor([3.0, 3, 3, 2, 2, 2, 2]) * capsule)  # the default output_scale
    seed_scales = [100, 100, 100, 1, 1, 1, 1]  # §4.1's joint net: only the position multiplied
    model = _small("posecap", output_scale=seed_scales)
    assert torch.allclose(model(x)["pose"], model.net.capsule(x) * torch.tensor(seed_scales, dtype=torch.float32))


def test_posecap_split_runs_two_capsule_nets():
    x = _images()
    model = _small("posecap_split", position_output_scale=100, orientation_output_scale=1.5)
    position, orientation = model.position.capsule(x), model.orientation.capsule(x)
    assert position.shape == (2, 3) and orientation.shape == (2, 4)
    assert (position.norm(dim=1) < 1).all() and (orientation.norm(dim=1) < 1).all()
    pose = model(x)["pose"]
    assert torch.allclose(pose[:, :3], 100 * position) and torch.allclose(pose[:, 3:], 1.5 * orientation)



@pytest.mark.parametrize("part, trained, fixed", [("position", slice(0, 3), slice(3, 7)), ("rotation", slice(3, 7), slice(0, 3))])
def test_posecap_split_one_part_trains_alone(part, trained, fixed):
    """Table 4.5: Caps-Pos-Net or Caps-Ori-Net alone; the other outputs stay at the start pose, untouched by training."""
    from posereg.models.layers import start_at

    torch.manual_seed(0)
    model = _small("posecap_split", part=part)
    assert hasattr(model, "position") == (part == "position") and hasattr(model, "orientation") == (part == "rotation")
    rest = torch.tensor([0.1, -0.2, 0.3, 0.9, 0.1, 0.0, 0.1])
    start_at(model, rest)
    x = _images()
    pose = model(x)["pose"]
    assert pose.shape == (2, 7)
    assert torch.equal(pose[:, fixed], rest[fixed].expand(2, -1))
    net = model.position if part == "position" else model.orientation
    assert torch.allclose(pose[:, trained], net(x))
    pose.square().sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())
    assert not model.rest.requires_grad
    both = _small("posecap_split")
    assert sum(p.numel() for p in model.parameters()) < sum(p.numel() for p in both.parameters())
    with pytest.raises(PoseregError, match="part"):
        _small("posecap_split", part="orientation")

def test_dynamic_routing_couplings_sum_to_one_over_parents():
    torch.manual_seed(0)
    votes = torch.randn(2, 50, 5, 7)  # (B, children, parents, D)
    parents, coupling = dynamic_routing(votes, 1)
    assert torch.allclose(coupling, torch.full((2, 50, 5), 0.2))  # b_ij = 0 before the first iteration
    parents, coupling = dynamic_routing(votes, 3)
    assert parents.shape == (2, 5, 7) and coupling.shape == (2, 50, 5)
    assert torch.allclose(coupling.sum(-1), torch.ones(2, 50))
    assert (parents.norm(dim=-1) < 1).all()


def test_dynamic_routing_couples_children_to_the_parent_they_agree_on():
    torch.manual_seed(0)
    votes = 0.1 * torch.randn(1, 40, 3, 4)
    votes[:, :, 0] = torch.tensor([0.5, -0.5, 0.5, 0.5])  # every child votes alike for parent 0
    _, coupling = dynamic_routing(votes, 3)
    assert (coupling[..., 0] > 0.5).all()


def _em_reference(votes, a_in, beta_u, beta_a, iterations, lambda_start, lambda_step, relative_cost=True):
    """Fig. 2.7 written out directly: Gaussian densities and (V - μ)² terms, no matrix products; the raw
    cost of Eq A.5 in the logistic, or (``relative_cost``) that cost standardised across parents."""
    j = votes.shape[-3]
    r = torch.full(votes.shape[:-1], 1.0 / j, dtype=votes.dtype)
    for t in range(iterations):
        weights = (r * a_in.unsqueeze(-2)).unsqueeze(-1)  # (..., J, N, 1)
        mass = weights.sum(-2)
        mu = (weights * votes).sum(-2) / (mass + EPS)
        var = (weights * (votes - mu.unsqueeze(-2)) ** 2).sum(-2) / (mass + EPS) + VARIANCE_FLOOR
        cost = ((beta_u.unsqueeze(-1) + var.sqrt().log()) * mass).sum(-1)
        if relative_cost:
            cost = (cost - cost.mean(-1, keepdim=True)) / cost.std(-1, unbiased=False, keepdim=True)
        a_out = torch.sigmoid((lambda_start + lambda_step * t) * (beta_a - cost))
        if t < iterations - 1:
            density = torch.exp(-((votes - mu.unsqueeze(-2)) ** 2 / (2 * var.unsqueeze(-2))).sum(-1))
            p = density / (2 * math.pi * var).prod(-1).sqrt().unsqueeze(-1)  # (..., J, N)
            r = a_out.unsqueeze(-1) * p / (a_out.unsqueeze(-1) * p).sum(-2, keepdim=True)
    return mu, a_out


def test_em_routing_matches_the_direct_formulas():
    torch.manual_seed(0)
    votes = 0.3 * torch.randn(2, 5, 4, 30, 16, dtype=torch.float64)  # (B, L, J, N, 16)
    a_in = torch.rand(2, 5, 30, dtype=torch.float64)
    beta_u, beta_a = 0.1 * torch.randn(4, dtype=torch.float64), 0.1 * torch.randn(4, dtype=torch.float64)
    for relative in (True, False):  # the standardised cost (the default) and Eq A.5 as written
        expected = _em_reference(votes, a_in, beta_u, beta_a, 3, 1.0, 1.0, relative)
        for dtype, tol in ((torch.float64, 1e-6), (torch.float32, 1e-4)):
            got = em_routing(votes.to(dtype), a_in.to(dtype), beta_u.to(dtype), beta_a.to(dtype), 3, 1.0, 1.0,
                             relative_cost=relative)
            for g, e in zip(got, expected):
                assert torch.allclose(g.double(), e, atol=tol), (relative, dtype, (g.double() - e).abs().max())
    # why the default standardises: the raw cost (30 children, log σ < 0) drives every logistic to 1
    raw = em_routing(votes, a_in, beta_u, beta_a, 3, 1.0, 1.0, relative_cost=False)[1]
    standardised = em_routing(votes, a_in, beta_u, beta_a, 3, 1.0, 1.0)[1]
    assert raw.min() > 0.999 and standardised.std() > 0.1


def _em_grads(votes, a_in):
    votes, a_in = votes.clone().requires_grad_(), a_in.clone().requires_grad_()
    beta_u, beta_a = torch.zeros(3, requires_grad=True), torch.zeros(3, requires_grad=True)
    mu, a_out = em_routing(votes, a_in, beta_u, beta_a, 3, 1.0, 1.0)
    (mu.square().sum() + a_out.sum()).backward()
    return mu, a_out, [votes.grad, a_in.grad, beta_u.grad, beta_a.grad]


def test_em_routing_finite_when_votes_agree_exactly():
    vote = torch.randn(1, 1, 1, 1, 16)
    mu, a_out, grads = _em_grads(vote.expand(2, 4, 3, 20, 16), torch.rand(2, 4, 20))  # σ = 0 for every parent
    assert torch.allclose(mu, vote[:, :, :, 0].expand_as(mu), atol=1e-5)
    assert torch.isfinite(a_out).all() and all(torch.isfinite(g).all() for g in grads)


def test_em_routing_finite_when_no_child_is_active():
    mu, a_out, grads = _em_grads(torch.randn(2, 4, 3, 20, 16), torch.zeros(2, 4, 20))
    assert torch.equal(mu, torch.zeros_like(mu))
    assert torch.isfinite(a_out).all() and all(torch.isfinite(g).all() for g in grads)


def test_em_routing_finite_for_far_apart_votes():
    votes = torch.randn(2, 4, 3, 20, 16)
    votes[..., :10, :] += 1e3  # densities of the far votes underflow outside the log domain
    mu, a_out, grads = _em_grads(votes, torch.rand(2, 4, 20))
    assert torch.isfinite(mu).all() and torch.isfinite(a_out).all() and all(torch.isfinite(g).all() for g in grads)


def test_emposecap_finite_on_a_blank_image():
    model = _small("emposecap")
    loss = model(torch.zeros(2, 3, 24, 24))["pose"].square().sum()  # every patch votes alike: σ = 0
    loss.backward()
    assert torch.isfinite(loss) and all(torch.isfinite(p.grad).all() for p in model.parameters())


@pytest.mark.parametrize("arch", ARCHS)
def test_every_parameter_gets_a_finite_gradient(arch):
    model = _small(arch)
    F.mse_loss(model(_images(size=SIZE[arch]))["pose"], _poses(2)).backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name


@pytest.mark.parametrize("arch", ARCHS)
def test_bf16_autocast_channels_last(arch):
    model = _small(arch).to(memory_format=torch.channels_last)
    x = _images(size=SIZE[arch]).contiguous(memory_format=torch.channels_last)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        pose = model(x)["pose"]
    pose.float().square().sum().backward()
    assert pose.dtype == torch.float32  # the capsule layers run in fp32
    assert torch.isfinite(pose).all() and all(torch.isfinite(p.grad).all() for p in model.parameters())


# Steps needed over torch seeds 0-4: posecap 19-41, posecap_split 14-38, emposecap 38-47.
@pytest.mark.parametrize(
    "arch, lr, max_steps", [("posecap", 1e-3, 80), ("posecap_split", 1e-3, 80), ("emposecap", 1e-2, 100)]
)
def test_overfits_eight_images(arch, lr, max_steps):
    model = _small(arch)
    images, target = _images(batch=8, size=SIZE[arch]), _poses(8)
    # Tenfold below both the first loss and the targets' spread: each image fitted, not just the mean.
    spread = target.var(0, unbiased=False).mean().item()
    assert falls_tenfold(model, lambda m: F.mse_loss(m(images)["pose"], target), lr, max_steps, floor=spread)


def _numel(module):
    return sum(p.numel() for p in module.parameters())


def test_posecap_at_table_3_1_sizes():
    model = create_model("posecap")  # conv 256 k9, 7 x 32 primary k9 s2, 48 px: the thesis's defaults
    net = model.net
    assert net.transforms.shape == (8192, 7, 7)  # "8192 - 7D capsule outputs", "FC ... 8192 x 7"
    assert _numel(net.conv) == 256 * 3 * 9 * 9 + 256
    assert _numel(net.primary) == 7 * (32 * 256 * 9 * 9 + 32)  # seven convolutions of 32 filters
    assert _numel(model) == 5_108_960
    split = create_model("posecap_split")
    assert split.position.transforms.shape == (8192, 3, 3) and split.orientation.transforms.shape == (8192, 4, 4)


def test_emposecap_at_table_a_1_sizes():
    model = create_model("emposecap")  # A = B = C = D = 32
    def weights(m):
        return sum(p.numel() for n, p in m.named_parameters() if not n.endswith("bias"))
    assert weights(model.primary) == 32 * 32 * (4 * 4 + 1)  # "Requiring 32x32x(4x4+1) parameters"
    assert model.convcaps1.transforms.numel() == 3 * 3 * 32 * 32 * 4 * 4  # "3x3x32x32x4x4"
    assert model.convcaps2.transforms.numel() == 3 * 3 * 32 * 32 * 4 * 4
    assert model.pose_capsule.transforms.numel() == 32 * 1 * 4 * 4  # "32x1x4x4"
    assert _numel(model) == 316_055 + 2 * 16  # + the batch norm on the final capsule (head_norm)
