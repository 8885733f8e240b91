"""What a network regresses (``train.target``), and the way back to our pose convention.

Every network outputs 7 numbers per image; the first three are the position as the standardize
stage left it (z-scored, or raw under ``standardize.method: none``). The other four are:

- ``quaternion`` (the default): the unit quaternion, signed towards the training split's chordal
  mean (geometry.align_hemisphere). Under the stored ``qw >= 0`` a capture turned ~180 degrees
  from the identity (the ultrasound presets) has neighbouring frames at +q and -q, which a
  regressor averages to nothing.
- ``euler_xyz_deg``: seed 000 §2.1's target, x, y, z Euler angles in degrees (scipy's extrinsic
  ``xyz``) of the rotation relative to the training split's mean, ``mean^-1 q``: the probe's turns
  about its usual pose. Of the tracker's own axes they would be degenerate here: the simulated
  forearm probe sits at a pitch of -90 deg, the xyz singularity, where two poses a degree apart can
  have x and z angles 180 deg apart. The seventh output is idle (weight 0 in every loss), so the
  head is the seed's six-output regressor plus one unit that nothing trains.

Evaluation always decodes to a unit quaternion first (:meth:`PoseTarget.decode_rotation`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from posereg.chance import chordal_mean_quaternion
from posereg.geometry import (align_hemisphere, euler_xyz_deg, normalize_quat, quat_conjugate, quat_from_euler_xyz_deg,
                              quat_multiply)

TARGETS = ("quaternion", "euler_xyz_deg")
QUATERNION_LOSSES = ("posenet", "homoscedastic", "reprojection")  # they read the output as a quaternion


@dataclass(frozen=True)
class PoseTarget:
    kind: str
    reference: list[float]  # the training split's chordal mean rotation (w, x, y, z)

    @classmethod
    def fit(cls, kind: str, train_quats: np.ndarray) -> PoseTarget:
        """The target of ``kind`` with its reference from the training split's unit quaternions (n, 4)."""
        if kind not in TARGETS:
            raise ValueError(f"unknown target {kind!r}; expected one of {TARGETS}")
        return cls(kind, chordal_mean_quaternion(train_quats).tolist())

    @classmethod
    def from_dict(cls, d: dict | None) -> PoseTarget:
        """From a checkpoint's ``target``; a checkpoint without one regressed the quaternion."""
        return cls(d["kind"], list(d["reference"])) if d else cls("quaternion", [1.0, 0.0, 0.0, 0.0])

    def to_dict(self) -> dict:
        return asdict(self)

    def encode_rotation(self, quats: np.ndarray) -> np.ndarray:
        """(n, 4) network targets of unit quaternions (n, 4)."""
        if self.kind == "quaternion":
            return align_hemisphere(quats, np.asarray(self.reference))
        angles = euler_xyz_deg(quat_multiply(quat_conjugate(self.reference), quats))
        return np.column_stack([angles, np.zeros(len(angles))])

    def decode_rotation(self, raw: np.ndarray) -> np.ndarray:
        """Unit quaternions (n, 4; ``qw >= 0``) of the network's rotation outputs (n, 4)."""
        raw = np.asarray(raw, dtype=np.float64)
        if self.kind == "quaternion":
            return normalize_quat(raw)
        return normalize_quat(quat_multiply(np.asarray(self.reference), quat_from_euler_xyz_deg(raw[:, :3])))

    def start(self) -> np.ndarray:
        """(4,) the rotation outputs a pose head starts at: the training split's mean rotation."""
        return np.asarray(self.reference if self.kind == "quaternion" else [0.0] * 4, dtype=np.float64)

    def element_mask(self) -> list[float]:
        """Per output (7,): 1 where the loss counts it, 0 for the idle seventh output of the Euler target."""
        return [1.0] * 7 if self.kind == "quaternion" else [1.0] * 6 + [0.0]
