"""Blocks shared by several model families."""

from __future__ import annotations

import torch
import torch.nn as nn

from posereg.params import Section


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
