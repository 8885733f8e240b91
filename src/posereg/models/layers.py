"""Blocks shared by several model families."""

from __future__ import annotations

import torch
import torch.nn as nn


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
