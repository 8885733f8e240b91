"""EMPoseCap: matrix capsules with EM routing (Hinton et al. 2018) that regress the camera pose.

The PoseCap thesis (``002_51661b95ac548bb7.txt``) Appendix A, Table A.1 (and §2.3.2, Fig. 2.7 for the routing):
ReLU Conv1 (5x5, stride 2, padded, A = 32 channels) → PrimaryCaps (1x1, B = 32 capsule types,
each a 4x4 pose matrix and a logistic activation: 32 x 32 x (16 + 1) weights) → ConvCaps1 (3x3,
stride 2, unpadded, C = 32 types: 3 x 3 x 32 x 32 x 4 x 4 weights) → ConvCaps2 (3x3, stride 1,
D = 32 types) → one capsule with a 1x1 kernel shared over positions (32 x 1 x 4 x 4 weights),
whose 16 pose entries a linear layer regresses to the pose ("we then regress the final 16D
pose matrix", §A.2). Votes are ``V_ij = M_i W_ij``; EM routing runs ``routing_iterations`` (3)
times with the inverse temperature λ raised by ``lambda_step`` (1) after each iteration (§A.1).

Numerical guards (§A.3, after Gritzman 2019): the variance has a floor, so ``log σ`` stays
finite when a parent gathers identical votes (σ = 0); sums of assignments get an epsilon, so
inactive children (a = 0) give zeros rather than 0/0; the E-step works in the log domain
(``log a_j`` as ``logsigmoid``, never ``log 0``), so the Gaussian densities cannot underflow;
and each parent's activation cost is taken relative to the other parents' at that position
(centred and scaled to unit spread, as in Suofei Zhang's implementation), since the raw cost
grows with the number of children and with ``-log σ`` and would otherwise drive the logistic
to exactly 0 or 1, where it has no gradient. ``relative_cost: false`` is Eq A.5 exactly,
a_j = logistic(λ(β_a − Σ_h cost_j^h)), as the thesis wrote it.

Guesses where the thesis is silent: each 3x3 patch is routed on its own (the common
simplification; a child shared by overlapping patches is normalised per patch), the final
capsule adds the scaled coordinates of each child's position to its vote (Hinton's
coordinate addition, ``coordinate_addition``), and, having one parent, its assignments are
all 1, so it is the activation-weighted mean of the votes and has no β of its own (its
activation would feed nothing). Transformations start near the identity, convolutions and
the regressor get He init. Routing runs in fp32 under autocast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import CAPSULE_FAMILY, register_model
from posereg.models.layers import PoseHead, init_weights
from posereg.params import Section

POSE = 16  # entries of a 4x4 pose matrix
VARIANCE_FLOOR = 1e-4  # σ² floor: log σ >= -4.6 however tightly the votes agree
EPS = 1e-8  # guards sums of assignments of inactive children
STD_EPS = 1e-6  # parents with equal costs: their spread is 0
CONV1_KERNEL, CAPS_KERNEL = 5, 3
TRANSFORM_INIT_STD = 0.5
MIN_INPUT = 13  # conv1 halves it to 7, ConvCaps1 (3x3 stride 2) to 3, ConvCaps2 (3x3) to 1


@dataclass
class EMPoseCapConfig:
    """Settings of ``emposecap``; capsule counts A, B, C, D of Table A.1 by default."""

    in_channels: int = 3
    conv_channels: int = 32  # A
    primary_types: int = 32  # B
    convcaps1_types: int = 32  # C
    convcaps2_types: int = 32  # D
    routing_iterations: int = 3
    lambda_start: float = 1.0  # inverse temperature of the first iteration
    lambda_step: float = 1.0  # added after each iteration (§A.1)
    coordinate_addition: bool = True
    head_norm: bool = True  # batch norm on the final capsule's 16 entries before the regressor (not in the thesis)
    relative_cost: bool = True  # activation costs centred and scaled across parents (false: Eq A.5 as written)

    def __post_init__(self):
        s = Section(vars(self), "emposecap")
        for key in ("in_channels", "conv_channels", "primary_types", "convcaps1_types", "convcaps2_types",
                    "routing_iterations"):
            s.integer(key, min=1)
        s.number("lambda_start", min=0, exclusive=True)
        s.number("lambda_step", min=0)
        s.boolean("coordinate_addition")
        s.boolean("head_norm")
        s.boolean("relative_cost")


def weighted_mean(values: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean over children of values (..., N, F) weighted by (..., N) → (..., F), and the weights' sum (...)."""
    mass = weights.sum(-1)  # (...)
    w = weights / (mass.unsqueeze(-1) + EPS)  # sums to 1 over children, or to 0 when none is active
    return (w.unsqueeze(-2) @ values).squeeze(-2), mass


def m_step(moments: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Gaussian of each parent from the votes' moments [V, V²] (..., J, N, 32) and weights R_ij a_i (..., J, N).

    Returns μ and σ² (..., J, 16) and the data assigned to each parent, Σ_i R_ij a_i (..., J).
    """
    moment, mass = weighted_mean(moments, weights)  # (..., J, 32), (..., J)
    mean, mean_sq = moment.split(POSE, dim=-1)  # E[V], E[V²] (..., J, 16)
    var = (mean_sq - mean.square()).clamp_min(0) + VARIANCE_FLOOR  # (..., J, 16)
    return mean, var, mass


def em_routing(votes: torch.Tensor, a_in: torch.Tensor, beta_u: torch.Tensor, beta_a: torch.Tensor,
               iterations: int, lambda_start: float, lambda_step: float,
               relative_cost: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """EM routing (the thesis's Fig. 2.7) of votes (..., J, N, 16) from children with activations (..., N).

    Returns the parents' poses μ (..., J, 16) and activations (..., J). ``beta_u`` and ``beta_a``
    are (J,); leading dimensions (batch, positions) are routed independently. ``relative_cost``:
    each parent's cost relative to the other parents' (centred, unit spread); else the raw cost of Eq A.5.
    Sums over children are matrix products with [V, V²], so no (J, N, 16) temporary is built per iteration.
    """
    j = votes.shape[-3]
    moments = torch.cat([votes, votes.square()], dim=-1)  # [V, V²] (..., J, N, 32)
    r = votes.new_full(votes.shape[:-1], 1.0 / j)  # R_ij (..., J, N)
    for t in range(iterations):
        inverse_temperature = lambda_start + lambda_step * t
        mu, var, mass = m_step(moments, r * a_in.unsqueeze(-2))  # (..., J, 16), (..., J, 16), (..., J)
        cost = ((beta_u.unsqueeze(-1) + 0.5 * var.log()) * mass.unsqueeze(-1)).sum(-1)  # Σ_h cost_j^h (..., J)
        if relative_cost:  # relative to the other parents': how many children and how small σ is scale freely
            centred = cost - cost.mean(-1, keepdim=True)
            cost = centred / (centred.square().mean(-1, keepdim=True) + STD_EPS).sqrt()  # (..., J)
        logit = inverse_temperature * (beta_a - cost)  # a_j = logistic(logit)
        if t == iterations - 1:
            break
        # E-step: R_ij ∝ a_j p_j(V_ij), normalised over parents, all in logs;
        # Σ_h (V - μ)² / σ² = [V, V²] · [-2μ/σ², 1/σ²] + Σ_h μ²/σ².
        coeffs = torch.cat([-2 * mu / var, 1 / var], dim=-1).unsqueeze(-1)  # (..., J, 32, 1)
        distance = (moments @ coeffs).squeeze(-1) + (mu.square() / var).sum(-1, keepdim=True)  # (..., J, N)
        log_p = -0.5 * (distance + torch.log(2 * math.pi * var).sum(-1, keepdim=True))  # (..., J, N)
        r = torch.softmax(F.logsigmoid(logit).unsqueeze(-1) + log_p, dim=-2)  # (..., J, N)
    return mu, torch.sigmoid(logit)


def near_identity(*shape: int) -> torch.Tensor:
    """Part-whole transformations (*shape, 4, 4) that start near the identity.

    Random matrices would shrink the poses at every layer (a parent's mean of N unrelated
    votes is ~1/sqrt(N) of them); near-identity ones pass the poses on.
    """
    return torch.eye(4) + TRANSFORM_INIT_STD * torch.randn(*shape, 4, 4)


class PrimaryCaps(nn.Module):
    """1x1 convolutions to a 4x4 pose matrix and a logistic activation per capsule type."""

    def __init__(self, in_channels: int, types: int):
        super().__init__()
        self.pose = nn.Conv2d(in_channels, types * POSE, 1)
        self.activation = nn.Conv2d(in_channels, types, 1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.pose(x), torch.sigmoid(self.activation(x))  # (B, T*16, H, W), (B, T, H, W)


class ConvCaps(nn.Module):
    """Capsule convolution: every k x k patch of child capsules votes for ``out_types`` parents by EM routing."""

    def __init__(self, in_types: int, out_types: int, kernel: int, stride: int, cfg: EMPoseCapConfig):
        super().__init__()
        self.kernel, self.stride, self.cfg = kernel, stride, cfg
        self.in_types, self.out_types = in_types, out_types
        # One 4x4 transformation per (kernel position, child type, parent type): 3x3x32x32x4x4.
        self.transforms = nn.Parameter(near_identity(kernel * kernel * in_types, out_types))
        self.beta_u = nn.Parameter(torch.zeros(out_types))
        self.beta_a = nn.Parameter(torch.zeros(out_types))

    def votes(self, m: torch.Tensor) -> torch.Tensor:
        """V_ij = M_i W_ij: child poses (B, L, N, 4, 4) to votes (B, L, T_out, N, 16).

        One batched product over the N children, (B·L·4, 4) rows by (4, T_out·4), rather than an
        einsum that broadcasts W over B·L (whose backward summed the broadcast: 4x slower per step).
        """
        b, locs, n = m.shape[:3]
        c = self.out_types
        rows = m.permute(2, 0, 1, 3, 4).reshape(n, b * locs * 4, 4)  # (N, B·L·x, y)
        w = self.transforms.permute(0, 2, 1, 3).reshape(n, 4, c * 4)  # (N, y, C·z)
        v = torch.bmm(rows, w).view(n, b, locs, 4, c, 4)  # (N, B, L, x, C, z)
        return v.permute(1, 2, 4, 0, 3, 5).reshape(b, locs, c, n, POSE)

    def forward(self, pose: torch.Tensor, act: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, _, h, w = act.shape
        k, s, t_in = self.kernel, self.stride, self.in_types
        oh, ow = (h - k) // s + 1, (w - k) // s + 1
        # unfold orders channels (type, entry, ky, kx); patches become N = k*k*T_in children.
        m = F.unfold(pose, k, stride=s).view(b, t_in, POSE, k * k, oh * ow)  # (B, T_in, 16, kk, L)
        m = m.permute(0, 4, 3, 1, 2).reshape(b, oh * ow, k * k * t_in, 4, 4)  # (B, L, N, 4, 4)
        a = F.unfold(act, k, stride=s).view(b, t_in, k * k, oh * ow)  # (B, T_in, kk, L)
        a = a.permute(0, 3, 2, 1).reshape(b, oh * ow, k * k * t_in)  # (B, L, N)
        votes = self.votes(m)  # (B, L, T_out, N, 16)
        mu, a_out = em_routing(votes, a, self.beta_u, self.beta_a, self.cfg.routing_iterations,
                               self.cfg.lambda_start, self.cfg.lambda_step,
                               self.cfg.relative_cost)  # (B, L, T_out, 16), (B, L, T_out)
        pose = mu.permute(0, 2, 3, 1).reshape(b, self.out_types * POSE, oh, ow)  # (B, T_out*16, H', W')
        return pose, a_out.transpose(1, 2).reshape(b, self.out_types, oh, ow)  # (B, T_out, H', W')


class PoseCapsule(nn.Module):
    """Every child capsule, through one 4x4 matrix per type shared over positions, votes for one capsule."""

    def __init__(self, in_types: int, coordinate_addition: bool):
        super().__init__()
        self.in_types, self.coordinate_addition = in_types, coordinate_addition
        self.transforms = nn.Parameter(near_identity(in_types))  # 32 x 1 x 4 x 4, the 1 squeezed

    def forward(self, pose: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        b, t, h, w = act.shape
        m = pose.view(b, t, 4, 4, h, w).permute(0, 4, 5, 1, 2, 3)  # (B, H, W, T, 4, 4)
        votes = m @ self.transforms  # (B, H, W, T, 4, 4)
        if self.coordinate_addition:
            # Hinton's coordinate addition: the child's scaled (row, column) joins the vote's
            # translation column, so the capsule keeps where in the image its parts are.
            rows = (torch.arange(h, device=pose.device, dtype=votes.dtype) + 0.5) / h
            cols = (torch.arange(w, device=pose.device, dtype=votes.dtype) + 0.5) / w
            offset = torch.zeros(h, w, 1, 4, 4, device=pose.device, dtype=votes.dtype)
            offset[..., 0, 3] = rows.view(h, 1, 1)
            offset[..., 1, 3] = cols.view(1, w, 1)
            votes = votes + offset
        votes = votes.reshape(b, 1, h * w * t, POSE)  # (B, 1, N, 16)
        # One parent: every R_ij is 1, so EM routing gives the activation-weighted mean of the votes.
        mu, _ = weighted_mean(votes, act.permute(0, 2, 3, 1).reshape(b, 1, h * w * t))  # (B, 1, 16)
        return mu[:, 0]  # (B, 16)


class EMPoseCap(nn.Module):
    predicts_depth = False
    sequence_window = 1

    def __init__(self, cfg: EMPoseCapConfig):
        super().__init__()
        self.cfg = cfg
        self.conv1 = nn.Conv2d(cfg.in_channels, cfg.conv_channels, CONV1_KERNEL, stride=2, padding=CONV1_KERNEL // 2)
        self.primary = PrimaryCaps(cfg.conv_channels, cfg.primary_types)
        self.convcaps1 = ConvCaps(cfg.primary_types, cfg.convcaps1_types, CAPS_KERNEL, 2, cfg)
        self.convcaps2 = ConvCaps(cfg.convcaps1_types, cfg.convcaps2_types, CAPS_KERNEL, 1, cfg)
        self.pose_capsule = PoseCapsule(cfg.convcaps2_types, cfg.coordinate_addition)
        self.head_norm = nn.BatchNorm1d(POSE) if cfg.head_norm else nn.Identity()
        self.head = PoseHead(POSE, small_init=False)  # the 16 pose entries to position 3 + quaternion 4
        init_weights(self)

    def forward(self, x: torch.Tensor) -> dict:
        if min(x.shape[-2:]) < MIN_INPUT:
            raise PoseregError(
                f"emposecap needs images of at least {MIN_INPUT}x{MIN_INPUT} px, "
                f"got {x.shape[-2]}x{x.shape[-1]}"
            )
        x = F.relu(self.conv1(x))  # (B, A, H/2, W/2): 24x24 at 48 px
        pose, act = self.primary(x)  # (B, B*16, H/2, W/2), (B, B, H/2, W/2)
        with torch.autocast(x.device.type, enabled=False):  # EM routing: logs, variances, softmaxes in fp32
            pose, act = pose.float(), act.float()
            pose, act = self.convcaps1(pose, act)  # (B, C*16, 11, 11), (B, C, 11, 11) at 48 px
            pose, act = self.convcaps2(pose, act)  # (B, D*16, 9, 9), (B, D, 9, 9)
            capsule = self.pose_capsule(pose, act)  # (B, 16): the final capsule's pose matrix
            return {"pose": self.head(self.head_norm(capsule))}  # (B, 7)


@register_model(family=CAPSULE_FAMILY, order=6, predicts_depth=EMPoseCap.predicts_depth,
                input_rule=lambda options, size: None if size >= MIN_INPUT else f"at least {MIN_INPUT} px",
                config=EMPoseCapConfig)
def emposecap(**cfg) -> EMPoseCap:
    """EMPoseCap (the PoseCap thesis, Appendix A, Table A.1); keys of :class:`EMPoseCapConfig`."""
    return EMPoseCap(EMPoseCapConfig(**cfg))
