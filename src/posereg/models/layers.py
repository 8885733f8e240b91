"""Blocks shared by several model families: GoogLeNet's inception block (PoseNet, SpaceYNet), the pose
head and weight init of every family, LSTM stacks, local response norm, capsule output scales."""

from __future__ import annotations

import torch
import torch.nn as nn

from posereg.params import Section

# GoogLeNet Table 1: #1x1, #3x3 reduce, #3x3, #5x5 reduce, #5x5, pool proj.
INCEPTION_TABLE: dict[str, tuple[int, int, int, int, int, int]] = {
    "3a": (64, 96, 128, 16, 32, 32),
    "3b": (128, 128, 192, 32, 96, 64),
    "4a": (192, 96, 208, 16, 48, 64),
    "4b": (160, 112, 224, 24, 64, 64),
    "4c": (128, 128, 256, 24, 64, 64),
    "4d": (112, 144, 288, 32, 64, 64),
    "4e": (256, 160, 320, 32, 128, 128),
    "5a": (256, 160, 320, 32, 128, 128),
    "5b": (384, 192, 384, 48, 128, 128),
}
POSE_INIT_STD = 1e-3  # keeps initial predictions near 0 (standardised targets are ~N(0, 1))


class ConvUnit(nn.Sequential):
    """Conv → [BatchNorm] → ReLU; with batch norm the conv bias is redundant and left out."""

    def __init__(self, cin: int, cout: int, kernel: int, norm: str, stride: int = 1):
        batch = norm == "batch"
        layers: list[nn.Module] = [nn.Conv2d(cin, cout, kernel, stride, kernel // 2, bias=not batch)]
        if batch:
            layers.append(nn.BatchNorm2d(cout))
        layers.append(nn.ReLU(inplace=True))
        super().__init__(*layers)


class Inception(nn.Module):
    """Four parallel branches (1x1; 1x1 → 3x3; 1x1 → 5x5; maxpool 3x3 → 1x1), concatenated."""

    def __init__(self, cin: int, row: tuple[int, int, int, int, int, int], norm: str):
        super().__init__()
        c1, r3, c3, r5, c5, cp = row
        self.branch1 = ConvUnit(cin, c1, 1, norm)
        self.branch3 = nn.Sequential(ConvUnit(cin, r3, 1, norm), ConvUnit(r3, c3, 3, norm))
        self.branch5 = nn.Sequential(ConvUnit(cin, r5, 1, norm), ConvUnit(r5, c5, 5, norm))
        self.branch_pool = nn.Sequential(
            nn.MaxPool2d(3, stride=1, padding=1, ceil_mode=True), ConvUnit(cin, cp, 1, norm)
        )
        self.out_channels = c1 + c3 + c5 + cp

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        branches = (self.branch1, self.branch3, self.branch5, self.branch_pool)
        return torch.cat([branch(x) for branch in branches], dim=1)


class PoseHead(nn.Module):
    """Linear position (3) and quaternion (4) regressors, concatenated to a (B, 7) pose ``b + s * (W x)``.

    ``small_init``: weights ~ N(0, POSE_INIT_STD) (PoseNet's heads, fed 1024-2048 large ReLU
    features); otherwise PyTorch's default init, which heads on few or bounded features (an LSTM's
    50 outputs, a capsule's 16 entries) need to pass any gradient back. Biases start at zero; the
    trainer moves them to the training split's mean pose (:meth:`start_at`) and sets ``s``, each
    output's scale, to its target's spread over the training split (:meth:`scale_to`; 1 until then).

    Why ``s``: Adam moves every weight by about the learning rate a step, whatever its gradient's size,
    so without it every output moves by about the same amount a step. z-scored positions spread by 1;
    the quaternion of real tracked ultrasound (PLUS NwirePhantom) by 0.004-0.018 per element, less than
    the steps' own jitter, and posenet_bn's rotation came out worse than the mean pose (2.53° against
    2.15°) while its position was learned. Scaled, each output moves in steps in proportion to its spread
    (0.44°). A departure from PoseNet and every thesis, whose heads are plain linear layers; the loss
    and its weights are unchanged.
    """

    def __init__(self, in_features: int, small_init: bool = True):
        super().__init__()
        self.small_init = small_init
        self.position = nn.Linear(in_features, 3)
        self.orientation = nn.Linear(in_features, 4)
        self.register_buffer("scale", torch.ones(7))  # saved with the weights: inference needs it
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for fc in (self.position, self.orientation):
            if self.small_init:
                nn.init.normal_(fc.weight, std=POSE_INIT_STD)
            else:
                fc.reset_parameters()
            nn.init.zeros_(fc.bias)

    @torch.no_grad()
    def start_at(self, pose: torch.Tensor) -> None:
        """Make the head's output, before any training, ``pose`` (7,) plus what the weights add.

        A zero quaternion output has no rotation at all (its error is arbitrary), and a head
        whose bias must travel to the mean quaternion under Adam's per-step bound takes hundreds
        of steps to get there; starting at the mean pose, the network learns the residual.
        """
        self.position.bias.copy_(pose[:3].to(self.position.bias))
        self.orientation.bias.copy_(pose[3:].to(self.orientation.bias))

    @torch.no_grad()
    def scale_to(self, spread: torch.Tensor) -> None:
        """Each output's ``W x`` multiplied by ``spread`` (7,), its target's spread (:meth:`PoseTarget.spread`)."""
        self.scale.copy_(spread.to(self.scale))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        bias = torch.cat([self.position.bias, self.orientation.bias])
        moves = torch.cat([self.position(x), self.orientation(x)], dim=1) - bias
        return bias + moves * self.scale


def init_weights(module: nn.Module) -> None:
    """He init for convs and hidden FCs (ReLU everywhere); pose heads get their small init back."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.Linear)):
            nn.init.kaiming_normal_(m.weight, mode="fan_in", nonlinearity="relu")
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)
    for m in module.modules():
        if isinstance(m, PoseHead):
            m.reset_parameters()


def start_at(model: nn.Module, pose: torch.Tensor) -> None:
    """``start_at(pose)`` on every part of ``model`` that has one: each :class:`PoseHead`, and a capsule
    net's fixed outputs (``posecap_split`` with one ``part``)."""
    for part in model.modules():
        if callable(getattr(part, "start_at", None)):
            part.start_at(pose.float())


def scale_heads(model: nn.Module, spread: torch.Tensor) -> None:
    """:meth:`PoseHead.scale_to` on every pose head of ``model``."""
    for part in model.modules():
        if isinstance(part, PoseHead):
            part.scale_to(spread.float())


def frames(windows: torch.Tensor) -> torch.Tensor:
    """(B, T, C, H, W) windows -> (B*T, C, H, W) frames, channels-last: a 5-D tensor cannot be, and in
    NCHW a CPU's bf16 max pools took 7x as long (ContextualNet: 427 of a 2540 ms step)."""
    return windows.flatten(0, 1).contiguous(memory_format=torch.channels_last)


class LSTMStack(nn.ModuleList):
    """LSTM layers of the given widths read in turn (``sizes[0]`` in, ``sizes[-1]`` out), batch first.

    Separate layers rather than ``nn.LSTM(num_layers=...)``: the theses' layers differ in width
    (512 then 50). They run in fp32 under any autocast: a bf16 recurrent state rounds at every
    step of the sequence, and SpaceYNet v2 trained under bf16 LSTMs stayed at 0.76x chance in
    position on one CPU while the same run in fp32 reached 0.21x (the LSTMs are a small part
    of either network's step).
    """

    def __init__(self, sizes: tuple[int, ...]):
        super().__init__(nn.LSTM(cin, cout, batch_first=True) for cin, cout in zip(sizes, sizes[1:]))

    def forward(self, seq: torch.Tensor) -> torch.Tensor:
        """(B, T, sizes[0]) -> (B, T, sizes[-1]), in fp32."""
        with torch.autocast(seq.device.type, enabled=False):
            seq = seq.float()
            for lstm in self:
                seq, _ = lstm(seq)
        return seq


class LocalResponseNorm(nn.Module):
    """``nn.LocalResponseNorm`` (AlexNet's, GoogLeNet's stem), the same formula computed by a 1x1 conv.

    b_c = a_c (k + alpha / n * sum of a_j^2 over channels j in [c - n//2, c + (n-1)//2])^-beta, as
    PyTorch's. The window sum is a 1x1 convolution of the squares with a banded 0/1 matrix (one small
    GEMM) where PyTorch pads a 5-D copy and average-pools it, which on a CPU cost about 6x as much
    (64 and 192 channels at 16x16, batch 32, forward and backward). In fp32 under any autocast, as
    PyTorch runs its own.
    """

    def __init__(self, size: int, alpha: float = 1e-4, beta: float = 0.75, k: float = 1.0):
        super().__init__()
        self.size, self.alpha, self.beta, self.k = size, alpha, beta, k

    def band(self, channels: int, device: torch.device) -> torch.Tensor:
        """(C, C, 1, 1): 1 where input channel j is in output channel i's window."""
        offset = torch.arange(channels, device=device)[None, :] - torch.arange(channels, device=device)[:, None]
        inside = (offset >= -(self.size // 2)) & (offset <= (self.size - 1) // 2)
        return inside.float()[:, :, None, None]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        with torch.autocast(x.device.type, enabled=False):
            x = x.float()
            window = nn.functional.conv2d(x.square(), self.band(x.shape[1], x.device))
            return x * (self.k + self.alpha / self.size * window).pow(-self.beta)

    def extra_repr(self) -> str:
        return f"{self.size}, alpha={self.alpha}, beta={self.beta}, k={self.k}"


def output_scales(section: Section, key: str = "output_scale") -> tuple[float, ...]:
    """A capsule head's output multipliers: a number > 0 or a list of 7, as 7 floats."""
    value = section.get(key)
    scales = value if isinstance(value, (list, tuple)) else [value] * 7
    bad = lambda v: isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0  # noqa: E731
    if len(scales) != 7 or any(map(bad, scales)):
        raise section.fail(key, value, "a number > 0 or a list of 7 numbers > 0")
    return tuple(float(v) for v in scales)
