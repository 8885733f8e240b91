"""PoseNet: GoogLeNet v1 (Szegedy et al. 2014) turned into a 6-DoF pose regressor (Kendall et al. 2015).

The ultrasound PoseNet thesis (``000_61db34d65fb79272.txt``) §2.3 lists the changes to GoogLeNet: the three softmax
classifiers become linear pose regressors (position 3 + quaternion 4), an FC layer of 2048
features is inserted before the final one, and, in the ultrasound variant, local response
normalisation is dropped in favour of batch normalisation after every convolution. §3 (Table 3.2)
compares these variants: ``norm: lrn`` is the "Baseline (PoseNet)" row, ``norm: batch`` the
"Batch Norm" rows, ``dropout: 0`` the "No Dropout" row, ``in_channels: 1`` the grayscale B-mode
input. Layer sizes follow GoogLeNet's Table 1 (5x5 convolutions in the third branch, as in the
paper); the heads follow Kendall's PoseNet: FC 2048 → ReLU → dropout 0.5 → pose, and two
auxiliary regressors after inception 4a and 4d weighted 0.3 each.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.models import POSENET_FAMILY, register_model
from posereg.models.layers import INCEPTION_TABLE, ConvUnit, Inception, LocalResponseNorm, PoseHead, init_weights

NORMS = ("lrn", "batch")
TRUNK_CHANNELS = 1024  # inception 5b output
AUX_TAPS = ("4a", "4d")
AUX_CHANNELS = 128
AUX_GRID = 4  # GoogLeNet's 5x5/3 average pool leaves 4x4 of a 14x14 map (224 px input)
AUX_FEATURES = 1024


@dataclass
class PoseNetConfig:
    """Settings of the ``posenet`` architecture (the keys of a ``models.<variant>`` entry)."""

    norm: str = "lrn"
    dropout: float = 0.5
    aux_weights: tuple[float, ...] | None = (0.3, 0.3)
    aux_dropout: float = 0.7
    in_channels: int = 3
    feature_dim: int = 2048

    def __post_init__(self):
        weights = tuple(self.aux_weights or ())
        if any(isinstance(w, bool) or not isinstance(w, (int, float)) for w in weights):
            raise PoseregError(f"aux_weights: expected a list of numbers, got {self.aux_weights!r}")
        self.aux_weights = tuple(float(w) for w in weights)
        validate_backbone(self.norm, self.dropout, self.in_channels, self.feature_dim)
        _check_probability("aux_dropout", self.aux_dropout)
        if len(self.aux_weights) not in (0, len(AUX_TAPS)):
            raise PoseregError(
                f"aux_weights: expected {len(AUX_TAPS)} weights (after inception {', '.join(AUX_TAPS)}) "
                f"or none, got {list(self.aux_weights)!r}"
            )
        if any(w < 0 for w in self.aux_weights):
            raise PoseregError(f"aux_weights: expected weights >= 0, got {list(self.aux_weights)!r}")


def validate_backbone(norm: str, dropout: float, in_channels: int, feature_dim: int) -> None:
    """Check the settings that every PoseNet-based architecture shares."""
    if norm not in NORMS:
        raise PoseregError(f"norm: expected one of {list(NORMS)}, got {norm!r}")
    _check_probability("dropout", dropout)
    for key, value in (("in_channels", in_channels), ("feature_dim", feature_dim)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise PoseregError(f"{key}: expected an integer >= 1, got {value!r}")


def _check_probability(key: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
        raise PoseregError(f"{key}: expected a number in [0, 1), got {value!r}")


def _lrn(norm: str) -> nn.Module:
    # GoogLeNet's Caffe settings; PyTorch, like Caffe, divides alpha by the window size.
    return LocalResponseNorm(5, alpha=1e-4, beta=0.75, k=1.0) if norm == "lrn" else nn.Identity()


def _maxpool() -> nn.MaxPool2d:
    return nn.MaxPool2d(3, stride=2, ceil_mode=True)  # Caffe rounds pooled sizes up


class GoogLeNet(nn.Module):
    """GoogLeNet's convolutional trunk; returns the 4a and 4d maps (for the auxiliary heads) and 5b."""

    def __init__(self, norm: str = "lrn", in_channels: int = 3):
        super().__init__()
        self.conv1 = ConvUnit(in_channels, 64, 7, norm, stride=2)
        self.pool1 = _maxpool()
        self.norm1 = _lrn(norm)
        self.conv2_reduce = ConvUnit(64, 64, 1, norm)
        self.conv2 = ConvUnit(64, 192, 3, norm)
        self.norm2 = _lrn(norm)
        self.pool2 = _maxpool()
        self.pool3 = _maxpool()
        self.pool4 = _maxpool()
        self.inception = nn.ModuleDict()
        channels = 192
        for name, row in INCEPTION_TABLE.items():
            self.inception[name] = Inception(channels, row, norm)
            channels = self.inception[name].out_channels
        self.tap_channels = {tap: self.inception[tap].out_channels for tap in AUX_TAPS}

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        inc = self.inception
        x = self.conv1(x)  # (B, 64, H/2, W/2)
        x = self.pool1(x)  # (B, 64, H/4, W/4)
        x = self.norm1(x)
        x = self.conv2_reduce(x)  # (B, 64, H/4, W/4)
        x = self.conv2(x)  # (B, 192, H/4, W/4)
        x = self.norm2(x)
        x = self.pool2(x)  # (B, 192, H/8, W/8)
        x = inc["3b"](inc["3a"](x))  # (B, 480, H/8, W/8)
        x = self.pool3(x)  # (B, 480, H/16, W/16)
        x4a = inc["4a"](x)  # (B, 512, H/16, W/16)
        x = inc["4c"](inc["4b"](x4a))  # (B, 512, H/16, W/16)
        x4d = inc["4d"](x)  # (B, 528, H/16, W/16)
        x = inc["4e"](x4d)  # (B, 832, H/16, W/16)
        x = self.pool4(x)  # (B, 832, H/32, W/32)
        x = inc["5b"](inc["5a"](x))  # (B, 1024, H/32, W/32)
        return x4a, x4d, x


def aux_pool(x: torch.Tensor) -> torch.Tensor:
    """GoogLeNet's 5x5/3 average pool, then adaptive pooling to 4x4 for inputs other than 224 px."""
    if min(x.shape[-2:]) >= 5:
        x = F.avg_pool2d(x, 5, stride=3)
    return F.adaptive_avg_pool2d(x, AUX_GRID)


class AuxRegressor(nn.Module):
    """Kendall's auxiliary pose regressor: pool → conv 1x1 128 → FC 1024 → dropout → pose."""

    def __init__(self, in_channels: int, norm: str, dropout: float):
        super().__init__()
        self.conv = ConvUnit(in_channels, AUX_CHANNELS, 1, norm)
        self.fc = nn.Linear(AUX_CHANNELS * AUX_GRID**2, AUX_FEATURES)
        self.dropout = nn.Dropout(dropout)
        self.head = PoseHead(AUX_FEATURES)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = aux_pool(x)  # (B, C, 4, 4)
        x = self.conv(x)  # (B, 128, 4, 4)
        x = F.relu(self.fc(torch.flatten(x, 1)))  # (B, 1024)
        return self.head(self.dropout(x))  # (B, 7)


class PoseNetEncoder(nn.Module):
    """GoogLeNet trunk, global average pool and FC → ReLU: one image to PoseNet's feature vector."""

    def __init__(self, norm: str, in_channels: int, feature_dim: int):
        super().__init__()
        self.trunk = GoogLeNet(norm, in_channels)
        self.fc = nn.Linear(TRUNK_CHANNELS, feature_dim)
        init_weights(self)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        x4a, x4d, x = self.trunk(x)  # taps (B, 512|528, H/16, W/16); x (B, 1024, H/32, W/32)
        x = F.adaptive_avg_pool2d(x, 1).flatten(1)  # (B, 1024)
        features = F.relu(self.fc(x))  # (B, feature_dim)
        return features, (x4a, x4d)


class PoseNet(nn.Module):
    predicts_depth = False
    sequence_window = 1

    def __init__(self, cfg: PoseNetConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = PoseNetEncoder(cfg.norm, cfg.in_channels, cfg.feature_dim)
        self.dropout = nn.Dropout(cfg.dropout)
        self.head = PoseHead(cfg.feature_dim)
        self.aux_weights = cfg.aux_weights
        self.aux_heads = nn.ModuleList(
            AuxRegressor(self.encoder.trunk.tap_channels[tap], cfg.norm, cfg.aux_dropout)
            for tap in (AUX_TAPS if cfg.aux_weights else ())
        )
        init_weights(self.aux_heads)  # the encoder initialises itself

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """The FC-2048 feature vector of each image: (B, C, H, W) → (B, feature_dim)."""
        return self.encoder(x)[0]

    def forward(self, x: torch.Tensor) -> dict:
        features, taps = self.encoder(x)  # (B, 2048); 4a and 4d maps
        out = {"pose": self.head(self.dropout(features))}  # (B, 7)
        if self.aux_heads:
            out["aux"] = [(w, head(t)) for w, head, t in zip(self.aux_weights, self.aux_heads, taps)]
        return out


# The smallest square input GoogLeNet takes: conv1 and the max pools halve it five times before
# inception 5a, whose input must still be 1x1 (31 -> 16 -> 8 -> 4 -> 2 -> 1); tests/test_models_posenet.py
# builds the network at this size and one below.
MIN_INPUT = 31


def googlenet_input_problem(options: dict, size: int) -> str | None:
    return None if size >= MIN_INPUT else f"at least {MIN_INPUT} px (GoogLeNet halves its input five times)"


@register_model(family=POSENET_FAMILY, order=0, predicts_depth=PoseNet.predicts_depth, input_rule=googlenet_input_problem,
                config=PoseNetConfig)
def posenet(**cfg) -> PoseNet:
    """PoseNet on GoogLeNet; keys of :class:`PoseNetConfig` (e.g. ``norm: batch`` for the ultrasound PoseNet thesis's variant)."""
    return PoseNet(PoseNetConfig(**cfg))
