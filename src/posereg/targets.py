"""What a network regresses (``train.target``), and the way back to our pose convention.

Every network outputs 7 numbers per image; the first three are the position as the standardize
stage left it (z-scored, or raw under ``standardize.method: none``). The other four are:

- ``quaternion`` (the default): the unit quaternion, signed towards the training split's chordal
  mean (geometry.align_hemisphere). Under the stored ``qw >= 0`` a capture turned ~180 degrees
  from the identity (the ultrasound presets) has neighbouring frames at +q and -q, which a
  regressor averages to nothing.
- ``euler_xyz_deg``: the target of the ultrasound PoseNet thesis (§2.1), x, y, z Euler angles in
  degrees (scipy's extrinsic ``xyz``) of the rotation relative to the training split's mean,
  ``mean^-1 q``: the probe's turns about its usual pose. Of the tracker's own axes they would be
  degenerate here: the simulated forearm probe sits at a pitch of -90 deg, the xyz singularity,
  where two poses a degree apart can have x and z angles 180 deg apart. The seventh output is idle
  (weight 0 in every loss), so the head is the thesis's six-output regressor plus one unit that
  nothing trains.
- ``azimuth_elevation_deg``: the PoseCap thesis's small-NORB task (§3.4.1, Tables 4.1–4.3), for a
  capture whose cameras orbit one point and look at it (the turntable): the first two outputs are
  the camera's azimuth and elevation in degrees (:func:`posereg.geometry.azimuth_elevation`) about
  the point, the other five idle. The point is the one nearest every training camera's optical axis
  (least squares) and the radius the training cameras' mean distance from it (:func:`fit_orbit`),
  so no capture metadata is needed; the pose decodes to the camera on that sphere looking at the
  point, image up towards +z (:func:`orbit_poses`).

Evaluation always decodes to our pose convention first (:meth:`PoseTarget.decode`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from posereg.chance import chordal_mean_quaternion
from posereg.errors import PoseregError
from posereg.geometry import (align_hemisphere, azimuth_elevation, euler_xyz_deg, look_at_rotation, normalize_quat,
                              quat_conjugate, quat_from_euler_xyz_deg, quat_multiply, quat_to_rotmat, rotmat_to_quat,
                              sphere_direction)
from posereg.poses import PoseStats

TARGETS = ("quaternion", "euler_xyz_deg", "azimuth_elevation_deg")
QUATERNION_LOSSES = ("posenet", "homoscedastic", "reprojection")  # they read the output as a quaternion
ORBIT = "azimuth_elevation_deg"


@dataclass(frozen=True)
class PoseTarget:
    kind: str
    reference: list[float]  # the training split's chordal mean rotation (w, x, y, z)
    orbit: list[float] | None = None  # azimuth_elevation_deg: the orbited point (x, y, z) and the radius

    @classmethod
    def fit(cls, kind: str, train_quats: np.ndarray, train_positions: np.ndarray | None = None,
            stats: PoseStats | None = None) -> PoseTarget:
        """The target of ``kind`` from the training split's unit quaternions (n, 4) and, for the orbit
        target, its standardised positions (n, 3) with the ``stats`` that standardised them."""
        if kind not in TARGETS:
            raise ValueError(f"unknown target {kind!r}; expected one of {TARGETS}")
        orbit = None
        if kind == ORBIT:
            if stats is None or train_positions is None:
                raise PoseregError(f"train.target {ORBIT}: needs the training positions and their statistics "
                                   "(the standardize stage's stats.json)")
            orbit = fit_orbit(stats.destandardize(train_positions), train_quats)
        return cls(kind, chordal_mean_quaternion(train_quats).tolist(), orbit)

    @classmethod
    def from_dict(cls, d: dict | None) -> PoseTarget:
        """From a checkpoint's ``target``; a checkpoint without one regressed the quaternion."""
        if not d:
            return cls("quaternion", [1.0, 0.0, 0.0, 0.0])
        return cls(d["kind"], list(d["reference"]), d.get("orbit"))

    def encode(self, positions: np.ndarray, quats: np.ndarray, stats: PoseStats) -> np.ndarray:
        """(n, 7) network targets of standardised positions (n, 3) and unit quaternions (n, 4)."""
        if self.kind == ORBIT:
            az, el = azimuth_elevation(stats.destandardize(positions), self.orbit[:3])
            return np.column_stack([az, el, np.zeros((len(az), 5))])
        return np.column_stack([positions, self.encode_rotation(quats)])

    def decode(self, raw: np.ndarray, stats: PoseStats) -> tuple[np.ndarray, np.ndarray]:
        """Positions in real units and unit quaternions (``qw >= 0``) of raw network outputs (n, 7)."""
        raw = np.asarray(raw, dtype=np.float64)
        if self.kind != ORBIT:
            # an axis of zero or noise-level spread is not learned (element_mask): the training mean
            standardized = np.where(np.asarray(stats.zero_spread, dtype=bool), 0.0, raw[:, :3])
            return stats.destandardize(standardized), self.decode_rotation(raw[:, 3:7])
        return orbit_poses(self.orbit, raw[:, 0], raw[:, 1])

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

    def start(self, train_targets: np.ndarray) -> np.ndarray:
        """(7,) the outputs a pose head starts at, from the encoded training targets (n, 7): their mean, with the
        training split's mean rotation for the quaternion."""
        start = np.asarray(train_targets, dtype=np.float64).mean(axis=0) * self.element_mask()
        if self.kind == "quaternion":
            start[3:] = self.reference
        return start

    def spread(self, train_targets: np.ndarray, stats: PoseStats | None = None) -> np.ndarray:
        """(7,) each output's spread over the encoded training targets (n, 7): its standard deviation, 1 for
        an output the loss does not count (:meth:`element_mask`) or one that does not vary."""
        std = np.asarray(train_targets, dtype=np.float64).std(axis=0)
        return np.where((self.element_mask(stats) > 0) & (std > 1e-12), std, 1.0)

    def element_mask(self, stats: PoseStats | None = None) -> np.ndarray:
        """Per output (7,): 1 where the loss counts it, 0 for an idle output (the Euler target's seventh, the
        orbit target's last five) and for a position axis of zero or noise-level spread (``stats.zero_spread``:
        nothing to learn there, the output stays at the training mean it starts at)."""
        idle = {"quaternion": 0, "euler_xyz_deg": 1, ORBIT: 5}[self.kind]
        mask = np.array([1.0] * (7 - idle) + [0.0] * idle)
        if stats is not None and self.kind != ORBIT:
            mask[:3] *= ~np.asarray(stats.zero_spread, dtype=bool)
        return mask


def fit_orbit(centres: np.ndarray, quats: np.ndarray) -> list[float]:
    """[x, y, z, radius] of cameras that look at one point: the point (:func:`orbit_point`), their mean distance from it."""
    point = orbit_point(centres, quats)
    return [*point.tolist(), float(np.linalg.norm(centres - point, axis=1).mean())]


def orbit_poses(orbit: list[float], azimuth: np.ndarray, elevation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (n, 3) and unit quaternions (n, 4) of cameras on the sphere of ``orbit`` ([x, y, z, radius]) at
    ``azimuth`` and ``elevation`` (degrees), each looking at the point, image up towards +z."""
    point, radius = np.asarray(orbit[:3]), orbit[3]
    centres = point + radius * sphere_direction(azimuth, elevation)
    quats = rotmat_to_quat(np.stack([look_at_rotation(point - c) for c in centres]))
    return centres, normalize_quat(quats)


def orbit_point(centres: np.ndarray, quats: np.ndarray) -> np.ndarray:
    """(3,) the point nearest every camera's optical axis (the line through its centre along its +z), least squares:
    ``sum_i (I - d_i d_i^T) p = sum_i (I - d_i d_i^T) c_i``."""
    forward = quat_to_rotmat(np.asarray(quats, dtype=np.float64))[:, :, 2]  # (n, 3)
    proj = np.eye(3) - forward[:, :, None] * forward[:, None, :]  # (n, 3, 3)
    a, b = proj.sum(axis=0), np.einsum("nij,nj->i", proj, np.asarray(centres, dtype=np.float64))
    if np.linalg.cond(a) > 1e8:
        raise PoseregError("train.target azimuth_elevation_deg: the training cameras' optical axes are (near) parallel; "
                           "expected cameras that look at one point from around it (a turntable or viewing sphere)")
    return np.linalg.solve(a, b)
