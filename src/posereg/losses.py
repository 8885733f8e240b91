"""Pose losses on (B, 7) vectors: standardised position (3) then quaternion (4).

``l2`` is PoseNet's least-squares loss and ``l1`` seed 000's least absolute deviations
(§2.3, Table 3.2); both weight the quaternion elements by ``beta`` (Kendall et al. 2015).
"""

from __future__ import annotations

import torch

from posereg.errors import PoseregError

LOSSES = ("l2", "l1")


def pose_loss(pred: torch.Tensor, target: torch.Tensor, kind: str, beta: float = 1.0) -> torch.Tensor:
    """Mean over the batch of the element-wise loss summed over the 7 pose elements."""
    weights = pred.new_tensor([1.0, 1.0, 1.0, beta, beta, beta, beta])
    diff = pred.float() - target.float()
    if kind == "l2":
        per = diff.square()
    elif kind == "l1":
        per = diff.abs()
    else:
        raise PoseregError(f"loss: expected one of {list(LOSSES)}, got {kind!r}")
    return (per * weights).sum(dim=-1).mean()
