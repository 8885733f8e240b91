"""PoseCap: dynamic-routing capsules (Sabour et al. 2017) that regress the camera pose.

The PoseCap thesis (``002_51661b95ac548bb7.txt``) §3.1, Table 3.1: a 9x9 convolution of 256 filters (ReLU),
then primary capsules, "seven structurally similar convolutional layers" (32 filters, 9x9,
stride 2) whose outputs stack into 7-D capsules (8192 of them for the thesis's 48 px input:
16 x 16 x 32), then one 7-D pose capsule, "FC with dynamic routing: 8192 x 7", after three
routing iterations; its first three entries are the position, the last four the quaternion.
Routing follows the thesis's Fig. 2.5 (Sabour's procedure); squash (§2.3.1) keeps every capsule
shorter than 1, so, as in §4.1, the pose capsule is multiplied by a constant, ``output_scale``.
The thesis used 360 and 90 (azimuth, elevation on small NORB) and 100 for positions in metres
("greater than the maximum output expected"); positions here are standardised (about ±2), so the
default is ``[3, 3, 3, 2, 2, 2, 2]``: the capsule then has length 0.5 to 0.8, where squash responds,
and a unit quaternion stays inside its reach. A single number scales all seven (the thesis's joint
Shop Facade net scaled only the position: ``[100, 100, 100, 1, 1, 1, 1]``). Measured on the
200-frame room, 40 epochs: all seven at 10 (the capsule under 0.25 long, in squash's flat region),
the default run gave median errors of 0.28x / 0.37x the chance baseline's; ``[3, 3, 3, 2, 2, 2, 2]``
gave 0.16x / 0.16x on the same frames with their ground-truth labels.

``posecap_split`` is §4.1's Caps-Pos-Net and Caps-Ori-Net (Table 4.5): two such networks, one
with a 3-D pose capsule for the position and one with a 4-D capsule for the quaternion, each
with its own output scale, run side by side and concatenated to the (B, 7) pose. By default the
two train together with one loss; ``part: position`` or ``part: rotation`` builds one of them, so
that each trains in its own stage with its own beta and epochs, as the thesis did, and params.yaml's
``combine`` joins the two at evaluation. The thesis
multiplied Caps-Pos-Net by 100 and names no constant for Caps-Ori-Net (so 1); at 1 a unit
quaternion lies on squash's unreachable bound, hence the default 2 here. Caps-Pos-Net's default is 3:
standardised positions within about ±2 then need capsules of length 0.2 to 0.7, where squash is
responsive; at 10 they stay under 0.2, in its flat region near 0 (v ≈ |s| s), and generalised far
worse (200-frame room, 40 epochs: median position error 0.63x the chance baseline's at 10, 0.21x at 3).

With one pose capsule, Sabour's softmax over parent capsules makes every coupling
coefficient 1, so the routing iterations all give the same capsule; the routing is kept as
the thesis describes it (and works for any number of parents, see :func:`dynamic_routing`).
The pose capsule has one transformation matrix per primary capsule, so the network is built
for one input size (``input_size``, the thesis's 48 px "fineSize" by default; a variant's is its image_size).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import CAPSULE_FAMILY, register_model
from posereg.models.layers import init_weights, output_scales
from posereg.params import Section

SQUASH_EPS = 1e-8  # keeps the capsule length differentiable at s = 0
# With He-initialised convolutions the primary capsules start long, and votes scaled by this
# gain over sqrt(N) put the pose capsule's |s| near 0.5: predictions of the order of
# standardised targets, and outside squash's flat region near 0 (v ≈ |s| s), where a capsule
# that has shrunk gets almost no gradient (the thesis's "position error did not decrease").
TRANSFORM_INIT_GAIN = 0.25


def squash(s: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Sabour's non-linearity ``|s|^2 / (1 + |s|^2) * s / |s|``: direction kept, length below 1."""
    n2 = s.square().sum(dim, keepdim=True)
    return s * (n2 / (1 + n2)) / torch.sqrt(n2 + SQUASH_EPS)


def dynamic_routing(votes: torch.Tensor, iterations: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Routing by agreement (the thesis's Fig. 2.5): votes û_j|i (B, N, J, D) → parents v_j (B, J, D) and c_ij (B, N, J).

    The coupling coefficients of each child are a softmax of its logits over the J parents.
    """
    logits = votes.new_zeros(votes.shape[:-1])  # b_ij (B, N, J)
    for t in range(iterations):
        coupling = logits.softmax(dim=-1)  # c_ij (B, N, J), sums to 1 over parents
        parents = squash((coupling.unsqueeze(-1) * votes).sum(1))  # v_j (B, J, D)
        if t < iterations - 1:
            logits = logits + (votes * parents.unsqueeze(1)).sum(-1)  # b_ij += û_j|i · v_j
    return parents, coupling


@dataclass
class CapsuleNetConfig:
    """Settings shared by ``posecap`` and ``posecap_split`` (Table 3.1 sizes by default)."""

    in_channels: int = 3
    conv_channels: int = 256
    primary_types: int = 32
    routing_iterations: int = 3
    kernel: int = 9
    input_size: int | tuple[int, int] = 48

    arch = "posecap"  # names the model in error messages (not a setting)

    def __post_init__(self):
        s = Section(vars(self), self.arch)
        for key in ("in_channels", "conv_channels", "primary_types", "routing_iterations", "kernel"):
            s.integer(key, min=1)
        size = self.input_size
        is_int = lambda v: isinstance(v, int) and not isinstance(v, bool)  # noqa: E731
        if isinstance(size, (list, tuple)) and len(size) == 2 and all(map(is_int, size)):
            self.input_size = tuple(size)
        elif is_int(size):
            self.input_size = (size, size)
        else:
            raise s.fail("input_size", size, "an integer or [height, width]")
        smallest = 2 * self.kernel - 1  # the conv output must still hold one primary kernel
        if min(self.input_size) < smallest:
            raise s.fail("input_size", size, f"at least {smallest} px for kernel {self.kernel}")

    def primary_grid(self) -> tuple[int, int]:
        """Height and width of the primary capsule grid (valid convs: k, then k stride 2)."""
        return tuple((n - self.kernel + 1 - self.kernel) // 2 + 1 for n in self.input_size)


@dataclass
class PoseCapConfig(CapsuleNetConfig):
    """Settings of ``posecap``: one 7-D pose capsule."""

    capsule_dim: int = 7  # the primary capsules' dimension: how many convolutions are stacked
    output_scale: float | tuple[float, ...] = (3.0, 3.0, 3.0, 2.0, 2.0, 2.0, 2.0)

    def __post_init__(self):
        super().__post_init__()
        s = Section(vars(self), self.arch)
        s.integer("capsule_dim", min=1)
        self.output_scale = output_scales(s)


@dataclass
class PoseCapSplitConfig(CapsuleNetConfig):
    """Settings of ``posecap_split``: Caps-Pos-Net (3-D capsule) beside Caps-Ori-Net (4-D)."""

    position_output_scale: float = 3.0
    orientation_output_scale: float = 2.0  # a unit quaternion is out of squash's reach at scale 1
    part: str = "both"  # both | position (Caps-Pos-Net alone) | rotation (Caps-Ori-Net alone)

    arch = "posecap_split"

    def __post_init__(self):
        super().__post_init__()
        s = Section(vars(self), self.arch)
        s.number("position_output_scale", min=0, exclusive=True)
        s.number("orientation_output_scale", min=0, exclusive=True)
        s.choice("part", PARTS)


PARTS = ("both", "position", "rotation")


class CapsuleRegressor(nn.Module):
    """Conv → primary capsules → one pose capsule by dynamic routing, times its output scale."""

    def __init__(self, cfg: CapsuleNetConfig, capsule_dim: int, pose_dim: int, output_scale: tuple[float, ...]):
        super().__init__()
        self.cfg, self.capsule_dim, self.pose_dim = cfg, capsule_dim, pose_dim
        k = cfg.kernel
        self.conv = nn.Conv2d(cfg.in_channels, cfg.conv_channels, k)
        # The thesis's seven convolutions as one: output channel d * types + t is component d of type t.
        self.primary = nn.Conv2d(cfg.conv_channels, capsule_dim * cfg.primary_types, k, stride=2)
        gh, gw = cfg.primary_grid()
        n_primary = cfg.primary_types * gh * gw
        # One pose_dim x capsule_dim part-whole matrix per primary capsule (8192 x 7 x 7 at the thesis's size).
        transforms = torch.randn(n_primary, pose_dim, capsule_dim) * TRANSFORM_INIT_GAIN / math.sqrt(n_primary)
        self.transforms = nn.Parameter(transforms)
        self.register_buffer("output_scale", torch.tensor(output_scale), persistent=False)
        init_weights(self)  # He init, as PoseNet's convolutions

    def capsule(self, x: torch.Tensor) -> torch.Tensor:
        """The pose capsule before scaling, (B, pose_dim), length below 1."""
        if tuple(x.shape[-2:]) != self.cfg.input_size:
            raise PoseregError(
                f"{self.cfg.arch} was built for {self.cfg.input_size[0]}x{self.cfg.input_size[1]} px input "
                f"(input_size), got {x.shape[-2]}x{x.shape[-1]}; set the model's input_size to the image size"
            )
        b = x.shape[0]
        x = F.relu(self.conv(x))  # (B, 256, H-8, W-8)
        x = self.primary(x)  # (B, 7*32, h, w), h = (H-16)//2 + 1: 16 at 48 px
        with torch.autocast(x.device.type, enabled=False):  # routing sums thousands of votes: fp32
            u = x.float().unflatten(1, (self.capsule_dim, -1))  # (B, 7, 32, h, w)
            u = squash(u.flatten(2).transpose(1, 2))  # (B, N = 32*h*w, 7) primary capsules
            votes = torch.einsum("bnd,npd->bnp", u, self.transforms.float())  # (B, N, pose_dim)
            pose, _ = dynamic_routing(votes.unsqueeze(2), self.cfg.routing_iterations)  # (B, 1, pose_dim)
        return pose.reshape(b, self.pose_dim)  # (B, pose_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.capsule(x) * self.output_scale  # (B, pose_dim)


class PoseCap(nn.Module):
    predicts_depth = False
    sequence_window = 1

    def __init__(self, cfg: PoseCapConfig):
        super().__init__()
        self.cfg = cfg
        self.net = CapsuleRegressor(cfg, cfg.capsule_dim, 7, cfg.output_scale)

    def forward(self, x: torch.Tensor) -> dict:
        return {"pose": self.net(x)}  # (B, 7): position 3, quaternion 4


class PoseCapSplit(nn.Module):
    predicts_depth = False
    sequence_window = 1

    def __init__(self, cfg: PoseCapSplitConfig):
        super().__init__()
        self.cfg = cfg
        # Each net's primary capsules have its pose capsule's dimension (the thesis does not say).
        # ``part`` builds one of the two, trained on its own (Table 4.5: its own beta and epochs) and joined
        # with the other at evaluation (``combine`` in params.yaml); the missing net's outputs stay at
        # ``rest``, the training split's mean pose (:meth:`start_at`), which no gradient moves.
        if cfg.part != "rotation":
            self.position = CapsuleRegressor(cfg, 3, 3, (float(cfg.position_output_scale),) * 3)
        if cfg.part != "position":
            self.orientation = CapsuleRegressor(cfg, 4, 4, (float(cfg.orientation_output_scale),) * 4)
        self.register_buffer("rest", torch.zeros(7))

    def start_at(self, pose: torch.Tensor) -> None:
        """The outputs of the net ``part`` leaves out: ``pose`` (7,), the training split's mean."""
        self.rest.copy_(pose)

    def forward(self, x: torch.Tensor) -> dict:
        b = x.shape[0]
        position = self.position(x) if hasattr(self, "position") else self.rest[:3].expand(b, 3)
        rotation = self.orientation(x) if hasattr(self, "orientation") else self.rest[3:].expand(b, 4)
        return {"pose": torch.cat([position, rotation], dim=1)}  # (B, 3 + 4)


def capsule_input_problem(options: dict, size: int) -> str | None:
    """The capsule grid is built for its input size (the variant's image_size, :func:`posereg.models.sized`):
    the first conv's output must still hold one primary kernel."""
    kernel = options.get("kernel", CapsuleNetConfig.kernel)
    smallest = 2 * kernel - 1 if isinstance(kernel, int) else 1
    return None if size >= smallest else f"at least {smallest} px for kernel {kernel}"


@register_model(family=CAPSULE_FAMILY, order=4, predicts_depth=PoseCap.predicts_depth, input_rule=capsule_input_problem,
                config=PoseCapConfig)
def posecap(**cfg) -> PoseCap:
    """PoseCap (the PoseCap thesis, Table 3.1); keys of :class:`PoseCapConfig`."""
    return PoseCap(PoseCapConfig(**cfg))


@register_model(family=CAPSULE_FAMILY, order=5, predicts_depth=PoseCapSplit.predicts_depth,
                input_rule=capsule_input_problem, config=PoseCapSplitConfig)
def posecap_split(**cfg) -> PoseCapSplit:
    """Caps-Pos-Net beside Caps-Ori-Net (the PoseCap thesis, Table 4.5); keys of :class:`PoseCapSplitConfig`."""
    return PoseCapSplit(PoseCapSplitConfig(**cfg))
