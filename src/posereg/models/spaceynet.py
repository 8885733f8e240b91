"""SpaceYNet: a U-Net depth path and an inception pose path on one shared encoder.

The SpaceYNet thesis (``001_e209dc5d0f27c904.txt``) §4.3 (Figs 4.6–4.11, Eqs 4.2 and 4.3), with U-Net as the thesis
describes it in §2.2.6.1:

- encoder (shared, ten convolutions): four partitions conv 3x3 → dropout → conv 3x3 → max pool
  2x2/2 (Fig 4.8), channels doubled at every down-sampling step, then a fifth partition
  conv 3x3 → dropout → conv 3x3 without the pool (Fig 4.9);
- depth path (eight convolutions): four partitions transposed conv 2x2/2 → concatenation with
  the encoder map of the same width → conv 3x3 → dropout → conv 3x3 (Fig 4.10), then a 1x1
  convolution with a sigmoid, the depth map at input resolution;
- pose path: five inception modules on the encoder's last map, average pool → flatten →
  dropout 30% → a dense position (3) and a dense quaternion (4) output (Fig 4.11);
- v2 (Fig 4.7): two LSTM layers between the dropout and the dense outputs.

Every convolution is "same"-padded with a ReLU and no normalisation (§4.3: "43 convolutions with
the same paddings and ReLU activation").

Where the thesis is silent or cannot be followed literally, we chose:

- widths: "U-Net with less than half neurons number"; ``base_width`` 32 halves U-Net's
  64..1024 to 32..512 (half the filters and a quarter of U-Net's parameters in the depth path).
- dropout inside the encoder and decoder partitions: the thesis gives one rate, 30% (§4.3), so
  ``dropout`` serves every dropout layer unless ``partition_dropout`` sets the partitions' own.
  Measured (240-frame room, 64 px, 120 Adam steps): with 30% after every partition's first conv
  the 48 unnormalised layers pass almost no signal (median position error 0.94x the chance
  baseline's, rotation 0.98x); with ``partition_dropout: 0`` and the head's 30% kept, 0.30x and
  0.16x. The CPU default in params.yaml sets 0; the thesis's protocol keeps 0.3.
- the transposed convolutions halve the channels and have no activation (U-Net's up-convolution);
  the thesis's 43 convolutions do not count them.
- the pose path branches off the fifth encoder partition (after all ten shared convolutions),
  at H/16 with 16·``base_width`` channels; its five modules are GoogLeNet's inception 4a–4e, the
  five modules GoogLeNet runs at H/16 (widths scaled by ``base_width``/32). The thesis counts 25
  pose convolutions, five per module, but GoogLeNet's module (which the thesis names) has six:
  ours has 30, so the network has 48 convolutions (besides the 1x1 depth output), not 43.
- Fig 4.11's "AveragePool 7x7 s:1" is PoseNet's pool, which covers PoseNet's whole 7x7 map; our
  map is H/16 (16x16 for the thesis's 256 px input, 4x4 for 64 px), so we pool globally, which is
  what PoseNet's pool does and keeps the dense layers independent of the image size.
- v2's LSTMs: the thesis says that two LSTM layers are inserted before the pose regression, calls
  v2 "similar to ContextualNet" (§4.4) and credits it with smoothing the route (Figs 5.17–5.20);
  it also calls the input "monocular image RGB" (§5.1.3.2). Both readings are built:

  - ``sequence_window`` > 1 (the SpaceYNet thesis's protocol): as ContextualNet, the LSTMs run over the
    feature vectors of that many consecutive frames (B, T, C, H, W), one pose (and depth map)
    per frame, each window from a zero state. A (B, C, H, W) input is a window of one frame
    (what the depth figure feeds).
  - ``sequence_window`` 1 (the CPU default): one image; the feature vector is read as a
    sequence, as PoseLSTM (Walch et al. 2017) does with its 2048-vector (32 steps of 32): it is
    cut into ``lstm_steps`` equal chunks (zero-padded at the front when the length does not
    divide), the LSTMs run over the chunks, and the last output of the second regresses the pose.

  The sizes default to ContextualNet's 512 and 50 (§2.2.5.2).
- v2 additions the thesis does not have, both needed to train it: a LayerNorm on the feature vector
  before the LSTMs (``lstm_layer_norm``; the unnormalised ReLU features grow during training and
  saturate the LSTM gates, after which every image gets the same output), and PyTorch's default
  init for the dense outputs instead of PoseNet's near-zero one (see ``SpaceYNet.__init__``).
  With neither, or only one, eight images do not overfit tenfold in 200 Adam steps at lr 1e-4
  to 1e-3; with both they do in 100 to 250.

Losses: :func:`spaceynet_pose_loss` (Eq. 4.3) + α · :func:`posereg.losses.depth_loss` (Eq. 4.2).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import ClassVar

import torch
import torch.nn as nn
import torch.nn.functional as F

from posereg.errors import PoseregError
from posereg.losses import PoseLoss
from posereg.models import SPACEYNET_FAMILY, register_model
from posereg.models.layers import INCEPTION_TABLE, ConvUnit, Inception, LSTMStack, PoseHead, frames, init_weights
from posereg.params import Section

THESIS_BASE_WIDTH = 32  # half of U-Net's 64
DOWNSAMPLING = 16  # four 2x2 max pools
POSE_INCEPTIONS = ("4a", "4b", "4c", "4d", "4e")
PLAIN = "none"  # ConvUnit adds batch norm only for "batch": conv → ReLU, as in the thesis


@dataclass
class SpaceYNetConfig:
    """Settings of ``spaceynet_v1`` (the keys of a ``models.<variant>`` entry)."""

    arch: ClassVar[str] = "spaceynet_v1"  # names the model in error messages
    in_channels: int = 3
    base_width: int = THESIS_BASE_WIDTH
    dropout: float = 0.3
    partition_dropout: float | None = None  # None: ``dropout``, as the thesis gives one rate for all

    def __post_init__(self):
        keys = Section(asdict(self), self.arch)
        keys.integer("in_channels", min=1)
        keys.integer("base_width", min=1)
        if self.partition_dropout is None:
            self.partition_dropout = self.dropout
        for key in ("dropout", "partition_dropout"):
            d = getattr(self, key)
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not 0 <= d < 1:
                raise keys.fail(key, d, "a number in [0, 1)")


@dataclass
class SpaceYNetV2Config(SpaceYNetConfig):
    """Settings of ``spaceynet_v2``: v1's plus the two LSTM layers."""

    arch: ClassVar[str] = "spaceynet_v2"
    lstm_hidden: tuple[int, int] = (512, 50)
    lstm_steps: int = 32
    lstm_layer_norm: bool = True
    sequence_window: int = 1  # > 1: the LSTMs run over this many consecutive frames (as ContextualNet)

    def __post_init__(self):
        super().__post_init__()
        keys = Section(asdict(self), self.arch)
        hidden = self.lstm_hidden
        if (not isinstance(hidden, (list, tuple)) or len(hidden) != 2
                or any(isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in hidden)):
            raise keys.fail("lstm_hidden", hidden, "two integers >= 1 (the sizes of the two LSTM layers)")
        self.lstm_hidden = tuple(hidden)
        keys.integer("lstm_steps", min=1)
        keys.boolean("lstm_layer_norm")
        keys.integer("sequence_window", min=1)


class Partition(nn.Sequential):
    """Conv 3x3 → dropout → conv 3x3: the body of every encoder and decoder partition (Figs 4.8–4.10)."""

    def __init__(self, cin: int, cout: int, dropout: float):
        super().__init__(ConvUnit(cin, cout, 3, PLAIN), nn.Dropout(dropout), ConvUnit(cout, cout, 3, PLAIN))


class UpPartition(nn.Module):
    """Transposed conv 2x2/2 → concatenation with the encoder map → :class:`Partition` (Fig 4.10)."""

    def __init__(self, cin: int, cout: int, dropout: float):
        super().__init__()
        self.up = nn.ConvTranspose2d(cin, cout, 2, stride=2)
        self.convs = Partition(2 * cout, cout, dropout)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.convs(torch.cat([self.up(x), skip], dim=1))


def scaled_row(name: str, base_width: int) -> tuple[int, ...]:
    """GoogLeNet's inception ``name`` with every width scaled by ``base_width``/32."""
    return tuple(max(1, round(c * base_width / THESIS_BASE_WIDTH)) for c in INCEPTION_TABLE[name])


class SpaceYNet(nn.Module):
    predicts_depth = True
    sequence_window = 1

    def __init__(self, cfg: SpaceYNetConfig):
        super().__init__()
        self.cfg = cfg
        w = [cfg.base_width * 2**k for k in range(5)]  # 32, 64, 128, 256, 512 at the thesis's width
        self.down1 = Partition(cfg.in_channels, w[0], cfg.partition_dropout)
        self.down2 = Partition(w[0], w[1], cfg.partition_dropout)
        self.down3 = Partition(w[1], w[2], cfg.partition_dropout)
        self.down4 = Partition(w[2], w[3], cfg.partition_dropout)
        self.bottom = Partition(w[3], w[4], cfg.partition_dropout)
        self.up4 = UpPartition(w[4], w[3], cfg.partition_dropout)
        self.up3 = UpPartition(w[3], w[2], cfg.partition_dropout)
        self.up2 = UpPartition(w[2], w[1], cfg.partition_dropout)
        self.up1 = UpPartition(w[1], w[0], cfg.partition_dropout)
        self.depth_out = nn.Conv2d(w[0], 1, 1)

        modules, channels = [], w[4]
        for name in POSE_INCEPTIONS:
            modules.append(Inception(channels, scaled_row(name, cfg.base_width), PLAIN))
            channels = modules[-1].out_channels
        self.inception = nn.Sequential(*modules)
        self.feature_dim = channels  # 832 at the thesis's width
        self.dropout = nn.Dropout(cfg.dropout)

        self.lstms = LSTMStack(())
        head_features = channels
        if isinstance(cfg, SpaceYNetV2Config):
            self.sequence_window = cfg.sequence_window
            self.lstm_steps = cfg.lstm_steps
            step_size = channels if self.temporal else math.ceil(channels / cfg.lstm_steps)
            sizes = (step_size, *cfg.lstm_hidden)
            self.lstms = LSTMStack(sizes)
            head_features = sizes[-1]
            self.lstm_norm = nn.LayerNorm(channels) if cfg.lstm_layer_norm else nn.Identity()
        # The LSTM's output is bounded by 1, so a near-zero head can only reach the targets by
        # saturating the LSTM, which then gives every image the same output; the default init
        # (|w| < 1/sqrt(50)) lets the head scale the output itself.
        self.head = PoseHead(head_features, small_init=not self.lstms)
        init_weights(self)  # He init for the ReLU convs; the pose head keeps its own init

    @property
    def temporal(self) -> bool:
        """v2 over windows of consecutive frames (``sequence_window`` > 1)."""
        return self.sequence_window > 1

    def forward(self, x: torch.Tensor) -> dict:
        if not self.temporal:
            return self.frame_outputs(x)
        if x.dim() == 4:  # one frame: a window of one
            out = self.forward(x[:, None])
            return {"pose": out["pose"][:, 0], "depth": out["depth"][:, 0]}
        if x.dim() != 5:
            raise ValueError(f"temporal SpaceYNet v2 expects (B, T, C, H, W) frames, got shape {tuple(x.shape)}")
        b, t = x.shape[:2]
        out = self.frame_outputs(frames(x))  # per frame: depth and the pooled features
        h = self.lstms(out["features"].unflatten(0, (b, t)))  # (B, T, 832) -> (B, T, 512) -> (B, T, 50)
        pose = self.head(h.flatten(0, 1)).unflatten(0, (b, t))  # (B, T, 7)
        return {"pose": pose, "depth": out["depth"].unflatten(0, (b, t))}  # (B, T, 7), (B, T, 1, H, W)

    def frame_outputs(self, x: torch.Tensor) -> dict:
        """Depth and pose of single frames (B, C, H, W); for the temporal v2, in place of the pose, the
        normalised, dropped-out feature vectors that its LSTMs read across frames."""
        h, w = x.shape[-2:]
        if h % DOWNSAMPLING or w % DOWNSAMPLING:
            raise PoseregError(
                f"SpaceYNet: image size {w}x{h} (width x height) is not divisible by {DOWNSAMPLING}; "
                f"expected both sides to be multiples of {DOWNSAMPLING} (four 2x2 poolings and their "
                "up-sampling); resize the images (image.size and image.resize in params.yaml)"
            )
        # Shared encoder; shapes at the thesis's widths (base_width 32).
        s1 = self.down1(x)  # (B, 32, H, W)
        s2 = self.down2(F.max_pool2d(s1, 2))  # (B, 64, H/2, W/2)
        s3 = self.down3(F.max_pool2d(s2, 2))  # (B, 128, H/4, W/4)
        s4 = self.down4(F.max_pool2d(s3, 2))  # (B, 256, H/8, W/8)
        code = self.bottom(F.max_pool2d(s4, 2))  # (B, 512, H/16, W/16)

        # Depth path: up-sample and concatenate the encoder map of the same width.
        d = self.up4(code, s4)  # (B, 256, H/8, W/8)
        d = self.up3(d, s3)  # (B, 128, H/4, W/4)
        d = self.up2(d, s2)  # (B, 64, H/2, W/2)
        d = self.up1(d, s1)  # (B, 32, H, W)
        depth = torch.sigmoid(self.depth_out(d))  # (B, 1, H, W) in [0, 1]

        # Pose path.
        p = self.inception(code)  # (B, 832, H/16, W/16)
        p = F.adaptive_avg_pool2d(p, 1).flatten(1)  # (B, 832)
        if self.temporal:
            return {"features": self.dropout(self.lstm_norm(p)), "depth": depth}
        if self.lstms:  # v2 on one image
            p = self.recur(self.dropout(self.lstm_norm(p)))  # (B, 50)
        else:
            p = self.dropout(p)
        return {"pose": self.head(p), "depth": depth}  # (B, 7), (B, 1, H, W)

    def recur(self, features: torch.Tensor) -> torch.Tensor:
        """v2: the feature vector read as ``lstm_steps`` chunks through the two LSTMs; the last output."""
        b, n = features.shape
        step = math.ceil(n / self.lstm_steps)
        seq = F.pad(features, (self.lstm_steps * step - n, 0)).view(b, self.lstm_steps, step)  # (B, 32, 26)
        return self.lstms(seq)[:, -1]  # (B, 32, 512), (B, 32, 50), the last step (B, 50)


def spaceynet_pose_loss(pred_pose: torch.Tensor, target_pose: torch.Tensor, beta: float) -> torch.Tensor:
    """Eq. 4.3: ``(1/n) Σ_i ||p̂_i − p_i||² + (β/n) Σ_i ||q̂_i − q_i||²`` over the n poses of the batch.

    Squared, as the equation is written (the text's "root on the Euclidean function" is not in
    it), with the reference quaternion as given (unit already) and the predicted one not
    normalised. This is the ``l2`` pose loss of :mod:`posereg.losses`, so it is computed there.
    """
    return PoseLoss("l2", beta).to(pred_pose.device)(pred_pose, target_pose)[0]


def spaceynet_input_problem(options: dict, size: int) -> str | None:
    return None if size % DOWNSAMPLING == 0 else (
        f"a multiple of {DOWNSAMPLING} px (four 2x2 poolings and their up-sampling)")


@register_model(family=SPACEYNET_FAMILY, order=2, predicts_depth=SpaceYNet.predicts_depth,
                input_rule=spaceynet_input_problem, config=SpaceYNetConfig)
def spaceynet_v1(**cfg) -> SpaceYNet:
    """SpaceYNet v.1 (the SpaceYNet thesis, Fig 4.6); keys of :class:`SpaceYNetConfig`."""
    return SpaceYNet(SpaceYNetConfig(**cfg))


@register_model(family=SPACEYNET_FAMILY, order=3, predicts_depth=SpaceYNet.predicts_depth,
                input_rule=spaceynet_input_problem, config=SpaceYNetV2Config)
def spaceynet_v2(**cfg) -> SpaceYNet:
    """SpaceYNet v.2 (the SpaceYNet thesis, Fig 4.7), v.1 with two LSTM layers; keys of :class:`SpaceYNetV2Config`."""
    return SpaceYNet(SpaceYNetV2Config(**cfg))
