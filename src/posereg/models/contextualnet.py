"""ContextualNet: PoseNet features of each frame fed through two LSTM layers (Kendall and Cipolla 2017).

The SpaceYNet thesis (``001_e209dc5d0f27c904.txt``) §2.2.5.2: the final regressor of PoseNet is replaced by two
LSTM layers for temporal analysis; LSTM₁ (512 cells) reads the 2048-vector of PoseNet's dense
layer after the last inception module, LSTM₂ (50 cells) reads LSTM₁, and a linear layer
regresses the pose of every frame. The PoseNet encoder is shared with
:mod:`posereg.models.posenet` (same module names, so PoseNet weights load into it); the
auxiliary heads are not used. Each window of ``sequence_window`` frames starts from a zero
LSTM state.

Two additions the thesis does not have, the same two SpaceYNet v2 needs (see
:mod:`posereg.models.spaceynet`): a LayerNorm on the feature vectors before LSTM₁
(``lstm_layer_norm``), and PyTorch's default init for the pose layer instead of PoseNet's
near-zero one. Measured without them (300-frame room, 64 px, 10 epochs): the unnormalised ReLU
features saturate the LSTM gates and the near-zero head cannot scale LSTM₂'s output (bounded by
1) up to the standardised targets, so the network stays near the mean pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn

from posereg.errors import PoseregError
from posereg.models import SPACEYNET_FAMILY, register_model
from posereg.models.layers import LSTMStack, PoseHead, frames
from posereg.models.posenet import PoseNetEncoder, googlenet_input_problem, validate_backbone


@dataclass
class ContextualNetConfig:
    """Settings of the ``contextualnet`` architecture."""

    norm: str = "lrn"
    dropout: float = 0.5
    in_channels: int = 3
    feature_dim: int = 2048
    sequence_window: int = 4
    lstm_sizes: tuple[int, ...] = (512, 50)
    lstm_layer_norm: bool = True

    def __post_init__(self):
        validate_backbone(self.norm, self.dropout, self.in_channels, self.feature_dim)
        w = self.sequence_window
        if isinstance(w, bool) or not isinstance(w, int) or w < 1:
            raise PoseregError(f"sequence_window: expected an integer >= 1, got {w!r}")
        self.lstm_sizes = tuple(self.lstm_sizes)
        if not self.lstm_sizes or any(isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.lstm_sizes):
            raise PoseregError(f"lstm_sizes: expected a list of integers >= 1, got {list(self.lstm_sizes)!r}")
        if not isinstance(self.lstm_layer_norm, bool):
            raise PoseregError(f"lstm_layer_norm: expected true or false, got {self.lstm_layer_norm!r}")


class ContextualNet(nn.Module):
    predicts_depth = False
    sequence_window = ContextualNetConfig.sequence_window  # each instance sets its configured window

    def __init__(self, cfg: ContextualNetConfig):
        super().__init__()
        self.cfg = cfg
        self.sequence_window = cfg.sequence_window
        self.encoder = PoseNetEncoder(cfg.norm, cfg.in_channels, cfg.feature_dim)
        self.dropout = nn.Dropout(cfg.dropout)
        self.lstm_norm = nn.LayerNorm(cfg.feature_dim) if cfg.lstm_layer_norm else nn.Identity()
        sizes = (cfg.feature_dim, *cfg.lstm_sizes)
        self.lstms = LSTMStack(sizes)
        self.head = PoseHead(sizes[-1], small_init=False)  # see the module doc

    def forward(self, x: torch.Tensor) -> dict:
        if x.dim() != 5:
            raise ValueError(f"ContextualNet expects (B, T, C, H, W) frames, got shape {tuple(x.shape)}")
        b, t = x.shape[:2]
        features = self.encoder(frames(x))[0]  # (B*T, 2048)
        h = self.lstms(self.dropout(self.lstm_norm(features)).unflatten(0, (b, t)))  # (B, T, 2048) -> 512 -> 50
        pose = self.head(h.flatten(0, 1))  # (B*T, 7)
        return {"pose": pose.unflatten(0, (b, t))}  # (B, T, 7)


@register_model(family=SPACEYNET_FAMILY, order=1, predicts_depth=ContextualNet.predicts_depth,
                input_rule=googlenet_input_problem, config=ContextualNetConfig)
def contextualnet(**cfg) -> ContextualNet:
    """ContextualNet; keys of :class:`ContextualNetConfig`."""
    return ContextualNet(ContextualNetConfig(**cfg))
