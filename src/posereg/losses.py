"""Pose losses on (B, 7) vectors: standardised position (3) then quaternion (4, w x y z).

- ``l2`` / ``l1``: PoseNet's least squares and the ultrasound PoseNet thesis's least absolute deviations (§2.3,
  Table 3.2), summed over the seven elements, quaternion elements weighted by ``beta``.
- ``beta: auto`` (an option; :func:`balanced_beta`): the weight that makes the rotation term as large as
  the position term for the constant prediction at the training mean, each term measured by the loss's
  own function (squares, absolute values, norms) on the training targets. Measured, it is not the
  default: on real tracked ultrasound (PLUS NwirePhantom, rotations within about 2°, so the quaternion
  elements' variance 1/7000 of the z-scored positions') it gave beta 7206 and posenet_bn's rotation
  0.86° against the mean pose's 2.15°, but its position only 0.82x the mean's; on the default room it
  gave beta 6 and posenet_bn 0.093 m against 0.069 m at beta 1. What kept that rotation from being
  learned was the heads' step size, not the balance (models.layers.PoseHead).
- ``scaled_l2`` / ``scaled_l1``: the same with each element weighted by 1/range, the range
  taken from the training targets only (the ultrasound PoseNet thesis §3.3). Departure: each range counts as at least
  ``train.scaled_range_floor`` (0.05) x the widest element's. Where the probe barely turns
  (forearm_1axis: quaternion parts spanning 0.03 from hand jitter, against 3.5 for the z-scored x)
  the thesis's weights are 100x larger on the jitter than on the motion, and the L1 gradient, whose
  size does not shrink with the error, then trains the network on jitter alone: 2.20 cm against
  chance's 4.13 cm, 0.34 cm with the floor.
- ``posenet``: ``||x̂ - x|| + beta ||q̂ - q/||q|| ||`` (Kendall et al. 2015; the PoseCap thesis §3.3).
- ``homoscedastic``: ``L_x exp(-s_x) + s_x + L_q exp(-s_q) + s_q`` with learned ``s_x, s_q``
  starting at 0 and -3 (Kendall & Cipolla 2017); the total can go negative, so both terms
  are reported separately.
- ``reprojection``: mean pixel distance between the SfM 3-D points seen in a training image
  projected under the predicted and under the labelled pose (the PoseCap thesis §5.2.2).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from posereg.errors import PoseregError
from posereg.settings import LOSSES


def element_weights(kind: str, beta: float, train_targets: torch.Tensor | None = None, mask=None,
                    range_floor: float | None = None) -> torch.Tensor:
    """Per-element weights (7,) of the element-wise losses; scaled kinds use 1/range of the training targets,
    each range taken as at least ``range_floor`` (``train.scaled_range_floor``) x the widest counted element's;
    ``mask`` (7,) zeroes the outputs a target leaves idle and the position axes with nothing to learn
    (targets.PoseTarget.element_mask)."""
    weights = torch.tensor([1.0, 1.0, 1.0, beta, beta, beta, beta])
    if mask is not None:
        weights = weights * torch.tensor(mask, dtype=weights.dtype)
    if kind.startswith("scaled_"):
        if train_targets is None or range_floor is None:
            raise ValueError("scaled losses need the training targets and train.scaled_range_floor")
        span = train_targets.amax(0) - train_targets.amin(0)
        counted = weights > 0
        if counted.any():  # no element's range below range_floor x the widest counted one's
            span = torch.maximum(span, range_floor * span[counted].max())
        weights = weights / torch.where(span > 1e-12, span, torch.ones_like(span))
    return weights


def balanced_beta(kind: str, train_targets: torch.Tensor, mask=None, range_floor: float | None = None) -> float:
    """``beta`` for ``beta: auto``: the loss of the constant prediction at the training mean on the position
    elements over that on the quaternion elements, both under ``kind``'s own weights (mask, 1/range) and its
    own function of the error (squared or absolute elements, or the two norms of ``posenet``). 1 where
    either term has nothing to weigh (a rotation-only capture, a target whose rotation outputs are idle) and
    for the losses that take no beta (``homoscedastic`` learns its balance, ``reprojection`` has none)."""
    if kind in ("homoscedastic", "reprojection"):
        return 1.0
    diff = train_targets.double() - train_targets.double().mean(0)
    weights = element_weights(kind, 1.0, train_targets, mask, range_floor).double()
    if kind == "posenet":
        position = (diff[:, :3] * (weights[:3] > 0)).norm(dim=-1).mean()
        rotation = (diff[:, 3:] * (weights[3:] > 0)).norm(dim=-1).mean()
    else:
        error = diff.square() if kind.endswith("l2") else diff.abs()
        per_element = (error * weights).mean(0)
        position, rotation = per_element[:3].sum(), per_element[3:].sum()
    if position <= 1e-12 or rotation <= 1e-12:
        return 1.0
    return float(position / rotation)


class PoseLoss(nn.Module):
    """The configured pose loss; ``forward(pred, target, index)`` returns (loss, logged parts)."""

    def __init__(self, kind: str, beta: float | str, train_targets: torch.Tensor | None = None,
                 reprojection: "ReprojectionTargets | None" = None, mask=None, range_floor: float | None = None):
        super().__init__()
        if kind not in LOSSES:
            raise PoseregError(f"loss: expected one of {list(LOSSES)}, got {kind!r}")
        if kind == "reprojection" and reprojection is None:
            raise PoseregError("loss: 'reprojection' needs the SfM model of the sfm stage (labels from sfm)")
        if beta == "auto":
            if train_targets is None:
                raise ValueError("beta 'auto' needs the training targets")
            beta = balanced_beta(kind, train_targets, mask, range_floor)
        self.kind, self.beta = kind, float(beta)
        self.register_buffer("weights", element_weights(kind, beta, train_targets, mask, range_floor))
        if kind == "homoscedastic":
            self.s_x = nn.Parameter(torch.tensor(0.0))
            self.s_q = nn.Parameter(torch.tensor(-3.0))
        self.reprojection = reprojection

    def forward(self, pred: torch.Tensor, target: torch.Tensor, index: torch.Tensor | None = None):
        pred, target = pred.float().reshape(-1, 7), target.float().reshape(-1, 7)
        diff = pred - target
        if self.kind in ("l2", "scaled_l2"):
            return (diff.square() * self.weights).sum(-1).mean(), {}
        if self.kind in ("l1", "scaled_l1"):
            return (diff.abs() * self.weights).sum(-1).mean(), {}
        l_x = (diff[:, :3] * (self.weights[:3] > 0)).norm(dim=-1).mean()  # a masked axis (element_mask) not counted
        q_ref = target[:, 3:] / target[:, 3:].norm(dim=-1, keepdim=True)
        l_q = (pred[:, 3:] - q_ref).norm(dim=-1).mean()
        if self.kind == "posenet":
            return l_x + self.beta * l_q, {"position": l_x.item(), "rotation": l_q.item()}
        if self.kind == "homoscedastic":
            term_x = l_x * torch.exp(-self.s_x) + self.s_x
            term_q = l_q * torch.exp(-self.s_q) + self.s_q
            return term_x + term_q, {"position_term": term_x.item(), "rotation_term": term_q.item(),
                                     "s_x": self.s_x.item(), "s_q": self.s_q.item()}
        if index is None:
            raise ValueError("the reprojection loss needs the training indices of the batch")
        return self.reprojection(pred, index.reshape(-1)), {}


class ReprojectionTargets(nn.Module):
    """Per training image: up to M SfM points (world, real units) and their labelled pixels."""

    def __init__(self, points: torch.Tensor, mask: torch.Tensor, K: torch.Tensor, labels: torch.Tensor,
                 mean: torch.Tensor, std: torch.Tensor, clip_px: float = 100.0):
        super().__init__()
        self.register_buffer("points", points.float())  # (N, M, 3)
        self.register_buffer("mask", mask.float())  # (N, M)
        self.register_buffer("K", K.float())
        self.register_buffer("mean", mean.float())
        self.register_buffer("std", std.float())
        self.clip_px = clip_px
        with torch.no_grad():
            self.register_buffer("label_uv", self.project(labels.float(), torch.arange(len(points))))

    def project(self, pose: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        """Pixels (B, M, 2) of image ``index``'s points under standardised poses (B, 7)."""
        centre = pose[:, :3] * self.std + self.mean
        R_wc = quat_to_rotmat_torch(pose[:, 3:])
        cam = torch.einsum("bji,bmj->bmi", R_wc, self.points[index] - centre[:, None])  # R_wc^T (X - C)
        z = cam[..., 2:].clamp_min(1e-3)
        uv = cam[..., :2] / z
        return uv * self.K.diagonal()[:2] + self.K[:2, 2]

    def forward(self, pred: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        err = (self.project(pred, index) - self.label_uv[index]).norm(dim=-1).clamp_max(self.clip_px)
        mask = self.mask[index]
        return (err * mask).sum() / mask.sum().clamp_min(1.0)


def quat_to_rotmat_torch(q: torch.Tensor) -> torch.Tensor:
    """Differentiable rotation matrices (B, 3, 3) of (B, 4) quaternions (w, x, y, z), normalised first."""
    w, x, y, z = (q / q.norm(dim=-1, keepdim=True).clamp_min(1e-8)).unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], -1).reshape(q.shape[:-1] + (3, 3))


def depth_loss(pred_depth: torch.Tensor, target_depth: torch.Tensor,
               valid_mask: torch.Tensor | None = None) -> torch.Tensor:
    """Eq. 4.2 without its weight α: ``(1/n) Σ_i |d̂_i − d_i|²`` over the n valid pixels of the batch.

    ``valid_mask`` (bool, broadcastable to the depth maps) marks the pixels that have a reference
    depth (the Kinect leaves holes); ``None`` counts every pixel. A batch without a valid pixel
    gives 0. The training loss is ``spaceynet_pose_loss + α · depth_loss`` (§4.3.1: α brings the
    depth term to the magnitude of the pose terms).
    """
    if pred_depth.shape != target_depth.shape:
        raise ValueError(
            f"depth shapes differ: predicted {tuple(pred_depth.shape)}, reference {tuple(target_depth.shape)}"
        )
    sq = (pred_depth.float() - target_depth.float()).square()
    if valid_mask is None:
        return sq.mean()
    mask = valid_mask.expand_as(sq).to(sq.dtype)
    return (sq * mask).sum() / mask.sum().clamp_min(1.0)
