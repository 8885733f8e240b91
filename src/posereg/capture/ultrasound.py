"""The ``synthetic_ultrasound`` source: tracked freehand B-mode frames of a tissue volume drawn from a random seed.

The ultrasound PoseNet thesis (``000_61db34d65fb79272.txt`` §2.1, Figs 2-1 to 2-3; §4.1, §4.2) collected
B-mode frames of a forearm and of a CIRS 054GS phantom with a GE LOGIQ 9 and a linear probe tracked
by an OptiTrack: 850x649 machine screens whose 555x555 image region is cropped and resized to 256,
poses in cm. This module makes such data with known geometry.

Frames (all right-handed, lengths in cm):

- **tissue frame**: where the volume is defined. Forearm: x along the arm (0 at the wrist,
  18 at the elbow), y up, out of the inner (ventral) skin, z across the arm; the skin's top
  line is y = 0. Phantom: the 17.8 x 12.7 cm scanning surface is y = 0 over x in [0, 17.8],
  z in [0, 12.7], the phantom below it.
- **tracker frame**: the OptiTrack's, y up like Fig 2-3; the tissue frame shifted by
  :data:`TRACKER_OFFSET_CM` (the arm lies on a table, not at the tracker's origin).
- **probe frame**: origin at the centre of the transducer face; x lateral (image columns,
  to the right), y axial (image rows, depth into tissue), z = x × y elevational, the normal
  of the image plane. Like a camera frame, the image is x right, y down. The pose reported
  is this frame in the tracker frame (DESIGN.md's convention: centre and ``R_wc`` quaternion,
  qw >= 0), as if the marker-to-face calibration had been applied.

The image plane shows ``FOV_CM`` x ``FOV_CM`` (lateral x depth) of tissue; in the screen the
image region is ``CROP_BOX`` = [x, y, w, h] = [150, 62, 555, 555] pixels, so pixel (u, v) of
the crop (pixel centres at +0.5) is the probe-frame point
``((u + 0.5) * PIXEL_CM - FOV_CM / 2, (v + 0.5) * PIXEL_CM, 0)``. Everything outside the box
is screen (background, text, grey bar, depth scale); nothing is drawn within 4 px of it.

B-mode formation (:func:`bmode`), on a ``_GRID`` x ``_GRID`` grid of the image plane: the
tissue model gives backscatter (echogenicity), one-way attenuation (Np/cm) and acoustic
impedance at each sample; scatterers are a complex white field fixed to the tissue (hashed
from 0.1 mm voxels, so nearby poses see the same speckle), weighted by sqrt(echogenicity);
interfaces add a coherent specular echo equal to the reflection coefficient of the impedance
step along the beam (so boundaries facing the probe are bright and side walls are not);
wires add coherent point echoes. The field is attenuated by the round-trip path above each
sample (bone and air attenuate so strongly that everything deeper is dark: the acoustic
shadow), blurred by a point-spread function that is narrowest at the focus, its envelope
taken (Rayleigh speckle where scatterers dominate), amplified by time-gain compensation
and a little electronic noise, log-compressed to the preset's dynamic range and resized to
555 x 555.

Presets (:data:`PRESETS`): ``forearm`` is hand-held 6-DoF scanning on the skin, cross-section
and longitudinal sweeps, rotations, fanning and rocking, little motion along y (the thesis's
§2.1); ``forearm_1axis`` slides a cross-section probe along the arm's x axis at constant
orientation with hand jitter (§4.2); ``forearm_fan`` holds the probe face at one point of the
skin and only turns it (fanning, rocking, a turn about its axis: a rotation-only tracked sweep,
as for a 3-D fan acquisition; not in the theses); ``phantom`` rasters a flat phantom with wires and cysts,
probe kept upright and turned about its axis (§4.1). Each path is a fixed list of keyframes for a
random seed, sampled at ``frames`` evenly spaced times, so any frame count covers the same motion.
``passes`` performs the preset's scanning pattern that many times in one recording, with fresh
keyframes and tremor as fast per pass: more passes at the same frame count move the probe farther
between frames, so that neighbouring test frames are less alike (more independent test images).
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np
from scipy import ndimage
from tqdm import tqdm

from posereg.capture.layout import Capture
from posereg.errors import PoseregError
from posereg.geometry import normalize_quat, quat_multiply, quat_to_rotmat, rotation_error_deg, rotmat_to_quat
from posereg.settings import CaptureSettings, Ultrasound

log = logging.getLogger(__name__)

PRESETS = ("forearm", "forearm_1axis", "forearm_fan", "phantom")

SCREEN_SIZE = (850, 649)  # width, height of the machine screen (the thesis's §2.1.1)
CROP_BOX = (150, 62, 555, 555)  # x, y, width, height of the image region in the screen
FOV_CM = 4.0  # lateral width and depth of the image region
PIXEL_CM = FOV_CM / CROP_BOX[2]
ANGULAR_NOISE_LEVER_MM = 100.0  # tracker angular noise = position noise / this lever arm (rad)

# Per-preset scanning: tissue, motion, and the machine settings shown on screen and used in
# B-mode formation. ``alpha0`` is the attenuation (Np/cm, one way) the TGC compensates.
PRESET_SETTINGS = {
    "forearm": {"tissue": "forearm", "motion": "freehand", "focus_cm": 1.5, "freq_mhz": 10.0,
                "gain_db": 18.0, "range_db": 50.0, "alpha0": 0.15, "exam": "MSK  L FOREARM"},
    "forearm_1axis": {"tissue": "forearm", "motion": "one_axis", "focus_cm": 1.5, "freq_mhz": 10.0,
                      "gain_db": 18.0, "range_db": 50.0, "alpha0": 0.15, "exam": "MSK  L FOREARM"},
    "forearm_fan": {"tissue": "forearm", "motion": "fan", "focus_cm": 1.5, "freq_mhz": 10.0,
                    "gain_db": 18.0, "range_db": 50.0, "alpha0": 0.15, "exam": "MSK  L FOREARM"},
    "phantom": {"tissue": "phantom", "motion": "raster", "focus_cm": 2.0, "freq_mhz": 8.0,
                "gain_db": 26.0, "range_db": 55.0, "alpha0": 0.30, "exam": "QA  CIRS 054GS"},
}
TRACKER_OFFSET_CM = {"forearm": (-24.0, 86.0, 31.0), "phantom": (-30.0, 84.0, 22.0)}

_GRID = 320  # B-mode samples per side before resizing to 555 (0.125 mm)
_VOXEL_CM = 0.01  # scatterer voxels
_GEL_CM = 0.4  # coupling gel fills gaps under the probe up to this; beyond it, air
_SCREEN_BG = 18
_K_SPECULAR = 24.0  # coherent amplitude of a reflection coefficient of 1, relative to speckle
_K_SCATTER = 5.5  # speckle amplitude of echogenicity 1 after the PSF is about 1 (0 dB)
_NOISE_DB = -44.0  # electronic noise before TGC, relative to speckle of echogenicity 1

# Tissue properties: backscatter (echogenicity, intensity), one-way attenuation (Np/cm),
# acoustic impedance (MRayl).
_GEL = (0.0, 0.0, 1.50)
_AIR = (0.0, 1e3, 0.0004)
_SKIN = (3.0, 0.25, 1.65)
_FAT = (0.02, 0.10, 1.38)
_SEPTUM = (1.4, 0.15, 1.55)
_FASCIA = (5.0, 0.20, 1.75)
_MUSCLE = (0.04, 0.16, 1.70)
_BLOOD = (0.003, 0.02, 1.61)
_WALL = (1.8, 0.20, 1.75)
_TENDON = (1.3, 0.25, 1.80)
_BONE = (0.5, 25.0, 7.80)
_PHANTOM = (1.0, 0.32, 1.54)
_CYST = (0.002, 0.02, 1.53)


def render_ultrasound(preset: str, frames: int, seed: int, noise_mm: float, passes: int) -> Capture:
    """``frames`` machine screens of ``preset`` with tracker poses in cm; see the module doc."""
    check_preset(preset)
    Ultrasound.check(frames=frames, passes=passes, noise_mm=noise_mm)
    CaptureSettings.check(seed=seed)
    settings = PRESET_SETTINGS[preset]
    tissue = _Forearm(seed) if settings["tissue"] == "forearm" else _Phantom()
    centres_true, quats_true = probe_path(preset, frames, seed, passes)
    offset = np.array(TRACKER_OFFSET_CM[settings["tissue"]])
    rotations = quat_to_rotmat(quats_true)  # render the very poses the tracker measures
    screen = _Screen(settings)
    key = _hash_key(seed)
    images = []
    for i, (centre, R) in enumerate(tqdm(zip(centres_true - offset, rotations), total=frames,
                                         desc="ultrasound", leave=False)):
        images.append(screen.frame(bmode(tissue, centre, R, settings, key), i, frames))
    centres, quats = tracker_readings(centres_true, quats_true, noise_mm, seed)
    log.debug("rendered %d ultrasound frames (%s, seed %d)", frames, preset, seed)
    # what the labels themselves are off by: a perfect predictor's median errors against them
    label_error = {"position_median": float(np.median(np.linalg.norm(centres - centres_true, axis=1))),
                   "rotation_median_deg": float(np.median(rotation_error_deg(quats, quats_true)))}
    info = {"source": "synthetic_ultrasound", "preset": preset, "units": "cm", "labels": "known",
            "pose_origin": "the simulated optical tracker", "crop_box": list(CROP_BOX), "label_error": label_error}
    return Capture(images=images, centres=centres, quats=quats, info=info, K=None)


# --- probe motion ------------------------------------------------------------------------


def probe_path(preset: str, frames: int, seed: int, passes: int) -> tuple[np.ndarray, np.ndarray]:
    """True probe poses (tracker frame, cm): centres (N, 3) and quaternions (N, 4), qw >= 0."""
    states = probe_states(preset, frames, seed, passes)
    tissue = PRESET_SETTINGS[preset]["tissue"]
    centres, rotations = _place_probe(tissue, states)
    return centres + np.array(TRACKER_OFFSET_CM[tissue]), rotmat_to_quat(rotations)


def probe_states(preset: str, frames: int, seed: int, passes: int) -> np.ndarray:
    """The path's hand-held parameters (N, 6): x, z (cm, tissue frame), yaw, fan, rock (deg), press (mm),
    the preset's pattern performed ``passes`` times."""
    check_preset(preset)
    Ultrasound.check(frames=frames, passes=passes)
    motion = {"freehand": _freehand, "one_axis": _one_axis, "fan": _fan, "raster": _raster}[PRESET_SETTINGS[preset]["motion"]]
    return motion(np.random.default_rng((seed, 1)), np.linspace(0.0, 1.0, frames), passes)


def tracker_readings(
    centres: np.ndarray, quats: np.ndarray, noise_mm: float, seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """What the tracker reports for true poses: each axis off by N(0, noise_mm) in mm, the
    rotation off by a random rotation vector of N(0, noise_mm / ANGULAR_NOISE_LEVER_MM) rad per axis."""
    rng = np.random.default_rng((seed, 2))
    n = len(centres)
    position = rng.normal(0.0, noise_mm / 10.0, (n, 3))
    rotvec = rng.normal(0.0, noise_mm / ANGULAR_NOISE_LEVER_MM, (n, 3))
    return centres + position, normalize_quat(quat_multiply(quats, _rotvec_quat(rotvec)))


def _rotvec_quat(rotvec: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) of rotation vectors (N, 3) in radians."""
    angle = np.linalg.norm(rotvec, axis=1, keepdims=True)
    scale = np.where(angle > 0, np.sin(angle / 2) / np.where(angle > 0, angle, 1.0), 0.5)
    return np.concatenate([np.cos(angle / 2), scale * rotvec], axis=1)


def _ease(keys: np.ndarray, times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Keyframe states (K, D) at ``times`` (K,), eased (zero velocity at each key), at ``t``."""
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    u = np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)
    w = (0.5 - 0.5 * np.cos(np.pi * u))[:, None]
    return (1 - w) * keys[i] + w * keys[i + 1]


def _tremor(rng: np.random.Generator, t: np.ndarray, amplitude: np.ndarray, passes: int) -> np.ndarray:
    """Smooth hand tremor (N, D): per column, four sinusoids of 3 to 40 cycles per pass, RMS ~ amplitude."""
    amplitude = np.asarray(amplitude, dtype=np.float64)
    freq = rng.uniform(3.0 * passes, 40.0 * passes, (4, len(amplitude)))
    phase = rng.uniform(0, 2 * np.pi, (4, len(amplitude)))
    waves = np.sin(2 * np.pi * freq[None] * t[:, None, None] + phase[None]).sum(1)  # (N, D)
    return waves * amplitude / math.sqrt(2.0)


_X, _Z, _YAW, _FAN, _ROCK, _PRESS = range(6)


def _freehand(rng: np.random.Generator, t: np.ndarray, passes: int) -> np.ndarray:
    """6-DoF forearm scanning (the thesis's §2.1): per pass three cycles of six moves (19 keyframes in one pass).

    Each move sets a few of (x, z, yaw, fan, rock, press) and keeps the rest: a sweep along
    the arm in cross-section (yaw ~ 0; oblique in the last cycle), fanning (tilt about the
    lateral axis) one way and back while sliding across, a turn to longitudinal, a
    longitudinal sweep over a bone while rocking (in-plane tilt), and rocking back.
    """
    x_lo, x_hi = 3.0, 15.0
    s = np.array([rng.uniform(x_lo, x_lo + 2), rng.uniform(-0.5, 0.5), 0.0, 0.0, 0.0, 1.0])
    keys = [s.copy()]

    def sign() -> float:
        return 1.0 if rng.uniform() < 0.5 else -1.0

    def other_end() -> float:
        return x_hi - rng.uniform(0, 2) if s[_X] < 9 else x_lo + rng.uniform(0, 2)

    def opposite(k: int, lo: float, hi: float) -> float:
        return -math.copysign(rng.uniform(lo, hi), s[k])

    for cycle in range(3 * passes):
        yaw = sign() * rng.uniform(30, 60) if cycle % 3 == 2 else rng.uniform(-12, 12)
        moves = (
            lambda: {_X: other_end(), _YAW: yaw},
            lambda: {_FAN: sign() * rng.uniform(15, 25), _ROCK: rng.uniform(-4, 4)},
            lambda: {_FAN: opposite(_FAN, 10, 20), _Z: rng.uniform(-1.0, 1.0)},
            lambda: {_YAW: yaw + sign() * rng.uniform(75, 100), _FAN: 0.0, _PRESS: rng.uniform(0.5, 2.0)},
            lambda: {_X: other_end(), _Z: sign() * rng.uniform(0.6, 1.2), _ROCK: sign() * rng.uniform(5, 10)},
            lambda: {_ROCK: opposite(_ROCK, 5, 10), _FAN: sign() * rng.uniform(5, 12)},
        )
        for move in moves:
            for k, v in move().items():
                s[k] = v
            keys.append(s.copy())
    keys = np.array(keys)
    states = _ease(keys, np.linspace(0.0, 1.0, len(keys)), t)
    states += _tremor(rng, t, np.array([0.05, 0.05, 1.5, 1.5, 1.0, 0.2]), passes)
    return states


def _one_axis(rng: np.random.Generator, t: np.ndarray, passes: int) -> np.ndarray:
    """The thesis's §4.2: a cross-section probe slid along x and back (once per pass), orientation held,
    jitter only."""
    z0 = rng.uniform(-0.3, 0.3)
    x0, x1 = rng.uniform(3.0, 4.0), rng.uniform(14.0, 15.0)
    keys = np.array([[x0, z0, 0, 0, 0, 1.0]] + [[x1, z0, 0, 0, 0, 1.0], [x0, z0, 0, 0, 0, 1.0]] * passes)
    states = _ease(keys, np.linspace(0.0, 1.0, len(keys)), t)
    states += _tremor(rng, t, np.array([0.03, 0.03, 0.5, 0.5, 0.5, 0.1]), passes)
    return states


def _fan(rng: np.random.Generator, t: np.ndarray, passes: int) -> np.ndarray:
    """A rotation-only sweep: the probe face held at one point (x, z, press fixed), fanned one way
    and the other, rocked, turned about its axis and back; angular jitter only, so the centre
    does not move (the probe centre depends on x, z and press alone)."""
    x0, z0 = rng.uniform(8.0, 10.0), rng.uniform(-0.3, 0.3)
    fan, rock, yaw = rng.uniform(20, 28), rng.uniform(6, 10), rng.uniform(25, 40)
    sweep = [[0, fan, 0], [0, -fan, 0], [yaw, -0.4 * fan, rock], [-yaw, 0.4 * fan, -rock], [0, 0, 0]]
    keys = np.array([[0, 0, 0]] + sweep * passes, dtype=np.float64)
    angles = _ease(keys, np.linspace(0.0, 1.0, len(keys)), t) + _tremor(rng, t, np.array([0.5, 0.5, 0.5]), passes)
    n = len(t)
    return np.column_stack([np.full(n, x0), np.full(n, z0), angles, np.ones(n)])  # press 1 mm


def _raster(rng: np.random.Generator, t: np.ndarray, passes: int) -> np.ndarray:
    """The thesis's §4.1: lanes across the phantom along x, stepped in z, the probe kept perpendicular
    to the surface with "minimal variation in rotation" and "minimal fanning": turned about its
    axis by up to 2 degrees either way, fanned and rocked by up to 1.5. A wider turn cannot be
    seen in the image: every wire and cyst runs within 7 degrees of z, so a plane turned by +15
    and one turned by -15 degrees cut them at the same places (blurred to their structure, the two
    frames differ by less than a 1 mm slide in x does). Turned by up to 30 degrees, chance's
    median rotation error was 9.6 degrees and seven of fourteen networks did not halve it; only
    the speckle of the nearest training frame told the turn (retrieval, 0.31x chance). Each pass rasters
    the lanes afresh."""
    lanes = 5
    keys = []
    for _ in range(passes):
        zs = np.linspace(3.0, 9.7, lanes) + rng.uniform(-0.3, 0.3, lanes)
        for i, z in enumerate(zs):
            xs = (3.5, 14.3) if i % 2 == 0 else (14.3, 3.5)
            for x in xs:
                keys.append([x + rng.uniform(-0.4, 0.4), z, rng.uniform(-2, 2), rng.uniform(-1.5, 1.5),
                             rng.uniform(-1.5, 1.5), rng.uniform(0.3, 0.8)])
    keys = np.array(keys)
    states = _ease(keys, np.linspace(0.0, 1.0, len(keys)), t)
    states += _tremor(rng, t, np.array([0.03, 0.03, 0.5, 0.3, 0.3, 0.05]), passes)
    return states


def _forearm_skin(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Skin height y of the forearm at (x, z): a superellipse across the arm, top at y = 0, wider
    and deeper towards the elbow; -inf beyond its sides."""
    a = 3.8 + 0.05 * x
    b = 2.2 + 0.03 * x
    q = 1.0 - np.abs(z / a) ** 4  # a superellipse: flat over the inner forearm, round at the sides
    return np.where(q > 0, b * (np.maximum(q, 0.0) ** 0.25 - 1.0), -np.inf)


def _skin_height(tissue: str, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    return _forearm_skin(x, z) if tissue == "forearm" else np.zeros_like(np.asarray(x, dtype=np.float64))


_BASE = {  # probe axes (columns x, y, z) in the tissue frame at zero yaw, fan and rock
    "forearm": np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]),  # cross-section
    "phantom": np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),  # across the wires
}


def _place_probe(tissue: str, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Probe centres (N, 3) and R (N, 3, 3) in the tissue frame: face centre on the skin, pushed
    in by ``press`` along the normal, the probe turned by yaw (about its axial y), fanned (about
    its lateral x) and rocked (about its normal z) from the skin normal."""
    x, z = states[:, 0], states[:, 1]
    h = 1e-4
    y = _skin_height(tissue, x, z)
    dydx = (_skin_height(tissue, x + h, z) - _skin_height(tissue, x - h, z)) / (2 * h)
    dydz = (_skin_height(tissue, x, z + h) - _skin_height(tissue, x, z - h)) / (2 * h)
    normal = np.column_stack([-dydx, np.ones_like(x), -dydz])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    centres = np.column_stack([x, y, z]) - normal * (states[:, 5:6] / 10.0)
    # The tilt from straight up to the normal, as the quaternion half-way between them.
    tilt = normalize_quat(np.column_stack([1.0 + normal[:, 1], normal[:, 2], np.zeros_like(x), -normal[:, 0]]))
    yaw, fan, rock = (np.radians(states[:, k])[:, None] * np.eye(3)[axis] for k, axis in ((2, 1), (3, 0), (4, 2)))
    q = quat_multiply(tilt, rotmat_to_quat(_BASE[tissue]))
    for turn in (yaw, fan, rock):
        q = quat_multiply(q, _rotvec_quat(turn))
    return centres, quat_to_rotmat(q)


# --- tissue ------------------------------------------------------------------------------


class _Plane:
    """The image plane's samples in the tissue frame, at full and at coarse resolution.

    Tissue models evaluate what varies slowly (skin height, layer thickness, the centre
    lines of bones and vessels) on the coarse grid and :meth:`up` it, then draw the sharp
    boundaries at full resolution; the coarse samples sit where ``cv2.resize`` puts them.
    """

    COARSE = 8

    def __init__(self, centre: np.ndarray, R: np.ndarray, n: int):
        self.n = n
        self.points = self._grid(centre, R, n)  # (3, depth, lateral) float32
        self.coarse = self._grid(centre, R, n // self.COARSE)

    @staticmethod
    def _grid(centre: np.ndarray, R: np.ndarray, n: int) -> np.ndarray:
        step = FOV_CM / n
        lateral = (np.arange(n) + 0.5) * step - FOV_CM / 2
        depth = (np.arange(n) + 0.5) * step
        P = (centre[:, None, None] + R[:, 0, None, None] * lateral[None, None, :]
             + R[:, 1, None, None] * depth[None, :, None])
        return P.astype(np.float32)

    def up(self, coarse: np.ndarray) -> np.ndarray:
        return cv2.resize(np.asarray(coarse, np.float32), (self.n, self.n), interpolation=cv2.INTER_LINEAR)


class _Texture:
    """A smooth random 2-D field of unit spread over (u, v) in [lo, hi] cm, sampled bilinearly."""

    def __init__(self, rng: np.random.Generator, lo, hi, step, sigma=(1.0, 1.0)):
        self.lo, self.step = np.asarray(lo, np.float32), np.asarray(step, np.float32)
        shape = tuple(int(math.ceil((h - low) / s)) + 1 for low, h, s in zip(lo, hi, step))  # (u, v)
        grid = ndimage.gaussian_filter(rng.standard_normal(shape[::-1]), sigma[::-1], mode="wrap")
        self.grid = (grid / grid.std()).astype(np.float32)  # rows v, columns u

    def __call__(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return cv2.remap(self.grid, (u - self.lo[0]) / self.step[0], (v - self.lo[1]) / self.step[1],
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


class _Tissue:
    """Acoustic properties (echogenicity, attenuation, impedance) on an image plane."""

    def properties(self, plane: _Plane) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def point_targets(self, centre: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Point reflectors crossing the image plane: (M, 3) lateral cm, depth cm, amplitude."""
        return np.zeros((0, 3))


def _assign(props: list[np.ndarray], mask: np.ndarray, value: tuple) -> None:
    for arr, v in zip(props, value):
        arr[mask] = v


_CROSS = ((-5.0, -6.0), (5.0, 1.0))  # (z, y) box of the forearm's cross-section fields, cm


class _Layers:
    """Skin and subcutaneous fat over the muscle, their thickness undulating over the skin."""

    def __init__(self, rng: np.random.Generator):
        self.waves = rng.uniform(0, 2 * np.pi, (2, 3))  # phases of the layer undulations
        self.freqs = rng.uniform(0.15, 0.6, (2, 2))  # rad/cm along x and z

    def _wave(self, k: int, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Smooth undulation in [-1, 1] number ``k`` over the skin."""
        (fx, fz), (p0, p1, p2) = self.freqs[k], self.waves[k]
        return 0.6 * np.sin(fx * x + p0) * np.cos(fz * z + p1) + 0.4 * np.sin(0.5 * fx * x - 1.3 * fz * z + p2)

    def draw(self, props: list[np.ndarray], plane: _Plane, d: np.ndarray, mottle: np.ndarray) -> np.ndarray:
        """Fascia, fat with its septa and skin at depth ``d`` below the skin; returns the skin's thickness."""
        xc, _, zc = plane.coarse
        t_skin = plane.up(0.15 + 0.03 * self._wave(0, xc, zc))
        t_fat = t_skin + plane.up(0.38 + 0.15 * self._wave(1, xc, zc))
        _assign(props, d < t_fat + 0.05, _FASCIA)
        fat = d < t_fat
        _assign(props, fat, _FAT)
        lamellae = np.abs(np.sin(np.float32(2 * np.pi / 0.12) * d + 2.5 * mottle)) < 0.12  # septa along the skin
        _assign(props, fat & lamellae, _SEPTUM)
        skin = d < t_skin
        _assign(props, skin, _SKIN)
        props[0][skin] *= np.exp(0.4 * mottle[skin])
        return t_skin


class _Bones:
    """Radius and ulna, thickening towards the elbow."""

    def __init__(self, rng: np.random.Generator):
        # radius then ulna: (z at the wrist, z slope, top depth at the wrist, depth slope, half-height,
        # half-width, wobble phase)
        self.bones = [
            (sgn * rng.uniform(1.0, 1.4), -sgn * rng.uniform(0.0, 0.02), rng.uniform(1.5, 1.9),
             rng.uniform(0.02, 0.05), rng.uniform(0.5, 0.65), rng.uniform(0.6, 0.8), rng.uniform(0, 2 * np.pi))
            for sgn in (1.0, -1.0)
        ]

    def draw(self, props: list[np.ndarray], plane: _Plane, d: np.ndarray) -> None:
        xc, z = plane.coarse[0], plane.points[2]
        for z0, zs, top0, tops, ry, rz, phase in self.bones:
            grow = 1.0 + 0.012 * xc  # bones thicken towards the elbow
            cz = plane.up(z0 + zs * xc + 0.1 * np.sin(0.35 * xc + phase))
            cd = plane.up(top0 + tops * xc + ry * grow + 0.08 * np.sin(0.4 * xc + phase))
            grow = plane.up(grow)
            _assign(props, ((d - cd) / (ry * grow)) ** 2 + ((z - cz) / (rz * grow)) ** 2 < 1.0, _BONE)


class _Vessels:
    """Two arteries and two veins in the fat, wandering along the arm."""

    def __init__(self, rng: np.random.Generator):
        # (z, depth below the skin, radius, z wobble, depth wobble)
        self.vessels = [
            (rng.uniform(0.9, 1.4), rng.uniform(0.5, 0.8), rng.uniform(0.10, 0.13), 0.2, 0.1),  # radial artery
            (rng.uniform(-1.4, -0.9), rng.uniform(0.8, 1.1), rng.uniform(0.10, 0.13), 0.2, 0.1),  # ulnar artery
            (rng.uniform(-0.3, 0.5), rng.uniform(0.25, 0.35), rng.uniform(0.10, 0.16), 0.5, 0.04),  # vein in fat
            (rng.uniform(-2.0, -1.5), rng.uniform(0.25, 0.4), rng.uniform(0.08, 0.12), 0.4, 0.04),  # vein in fat
        ]
        self.phase = rng.uniform(0, 2 * np.pi, (len(self.vessels), 2))
        self.freq = rng.uniform(0.2, 0.5, (len(self.vessels), 2))

    def draw(self, props: list[np.ndarray], plane: _Plane, d: np.ndarray, below_skin: np.ndarray) -> None:
        xc, z, up = plane.coarse[0], plane.points[2], plane.up
        for (zv, dv, r, az, ad), (p0, p1), (f0, f1) in zip(self.vessels, self.phase, self.freq):
            rr = (z - up(zv + az * np.sin(f0 * xc + p0))) ** 2 + (d - up(dv + ad * np.sin(f1 * xc + p1))) ** 2
            _assign(props, (rr < (r + 0.025) ** 2) & below_skin, _WALL)
            _assign(props, (rr < r * r) & below_skin, _BLOOD)


class _Tendons:
    """The tendons of the distal third."""

    def __init__(self, rng: np.random.Generator):
        # (z, depth, half-height, half-width)
        self.tendons = [(rng.uniform(-1.2, 1.2), rng.uniform(0.8, 1.3), rng.uniform(0.08, 0.12),
                         rng.uniform(0.15, 0.3)) for _ in range(3)]

    def draw(self, props: list[np.ndarray], plane: _Plane, d: np.ndarray) -> None:
        x, _, z = plane.points
        for zt, dt, hy, hz in self.tendons:
            cz = plane.up(zt + 0.1 * np.sin(0.3 * plane.coarse[0]))
            _assign(props, (((d - dt) / hy) ** 2 + ((z - cz) / hz) ** 2 < 1.0) & (x < 7.0), _TENDON)


class _Muscle:
    """Muscle bellies of their own brightness, with fibres (perimysium) and septa between them."""

    def __init__(self, rng: np.random.Generator):
        # Bellies: seeds (z, depth) in the cross-section, drifting along x
        k = 7
        self.bellies = np.column_stack([rng.uniform(-3.0, 3.0, k), rng.uniform(0.6, 3.2, k)])
        self.belly_phase = rng.uniform(0, 2 * np.pi, (k, 2))
        self.belly_echo = rng.uniform(0.6, 1.6, k)
        # Fibres run along x: two cross-section fields blended slowly along the arm.
        self.fibres = [_Texture(rng, *_CROSS, (0.04, 0.03), (2.0, 2.0)) for _ in range(2)]

    def draw(self, props: list[np.ndarray], plane: _Plane, dc: np.ndarray, mottle: np.ndarray) -> None:
        """Bellies, fibres and septa from ``dc``, the depth below the skin on the coarse grid."""
        _, y, z = plane.points
        xc, _, zc = plane.coarse
        turn = plane.up(0.6 * xc)
        fibre = np.cos(turn) * self.fibres[0](z, y) + np.sin(turn) * self.fibres[1](z, y)
        seed_z, seed_d = self.bellies.T[:, :, None, None]
        phase_z, phase_d = self.belly_phase.T[:, :, None, None]
        dz = zc[None] - (seed_z + 0.3 * np.sin(0.25 * xc[None] + phase_z))
        dd = dc[None] - (seed_d + 0.2 * np.sin(0.3 * xc[None] + phase_d))
        dist = np.sqrt(dz**2 + (1.6 * dd) ** 2)  # (bellies, coarse depth, coarse lateral)
        belly = plane.up(self.belly_echo[np.argmin(dist, axis=0)])
        dist = np.sort(dist, axis=0)
        gap = plane.up(dist[1] - dist[0])
        props[0] *= belly * (1.0 + 9.0 * np.exp(-((fibre / 0.3) ** 2))) * np.exp(0.3 * mottle)
        _assign(props, gap < 0.05, _SEPTUM)


class _Forearm(_Tissue):
    """A forearm drawn from a random seed: skin, fat with septa, fascia, muscle bellies with fibres and
    septa, tendons, two arteries and two veins, radius and ulna. Structures run along x and wander."""

    def __init__(self, seed: int):
        rng = np.random.default_rng((seed, 0))  # the parts draw from it in this order
        self.layers = _Layers(rng)
        self.bones = _Bones(rng)
        self.vessels = _Vessels(rng)
        self.tendons = _Tendons(rng)
        self.muscle = _Muscle(rng)
        # Mottle, the sum of three orthogonal 2-D fields: (x, z), (x, y), (z, y).
        self.mottle = [_Texture(rng, (-1.0, -5.0), (19.0, 5.0), (0.1, 0.1), (1.5, 1.5)),
                       _Texture(rng, (-1.0, -6.0), (19.0, 1.0), (0.1, 0.1), (1.5, 1.5)),
                       _Texture(rng, *_CROSS, (0.1, 0.1), (1.5, 1.5))]

    def properties(self, plane):
        x, y, z = plane.points
        xc, yc, zc = plane.coarse
        skin_c = _forearm_skin(xc, zc)
        dc = np.where(np.isfinite(skin_c), skin_c, -10.0) - yc  # depth below the skin, vertically (coarse)
        d = plane.up(dc)
        props = [np.full(x.shape, v, np.float32) for v in _MUSCLE]  # echo, alpha, impedance
        mottle = (self.mottle[0](x, z) + self.mottle[1](x, y) + self.mottle[2](z, y)) / np.float32(math.sqrt(3))
        # Each structure paints over the ones before it.
        self.muscle.draw(props, plane, dc, mottle)
        self.tendons.draw(props, plane, d)
        t_skin = self.layers.draw(props, plane, d, mottle)
        self.vessels.draw(props, plane, d, d > t_skin)
        self.bones.draw(props, plane, d)
        _assign(props, d < 0, _GEL)
        _assign(props, d < -_GEL_CM, _AIR)
        return tuple(props)


class _Phantom(_Tissue):
    """A CIRS 054GS-like phantom (the thesis's §4.1): uniform speckle with nylon wires (bright
    dots) and anechoic and grey-scale targets, in a fixed layout. Unlike the real phantom,
    whose targets run straight through it, wires here run slightly obliquely and the
    cylinders are capsules of finite length, so the image changes as the probe moves along
    them (z) as well as across them (x). Like a manufactured phantom, the layout does not
    depend on the seed; the seed changes the speckle and the scan path."""

    def __init__(self):
        wires = []  # (x at z = 6.35, depth, dx/dz, d depth/dz, z from, z to)
        for x, slope in ((4.5, 0.06), (12.5, -0.05)):  # vertical groups, 0.5 to 3.5 cm deep
            wires += [(x, depth, slope, 0.0, 0.5, 12.2) for depth in np.arange(0.5, 3.6, 0.5)]
        wires += [(x, 1.0, -0.08, 0.01, 0.5, 12.2) for x in (2.0, 6.5, 8.5, 10.5, 14.5, 16.0)]  # horizontal
        wires += [(x, 3.0, 0.1, -0.01, 1.0, 11.5) for x in (2.5, 6.0, 7.5, 9.5, 11.0, 14.0, 15.5)]
        for i, gap in enumerate((0.0, 0.4, 0.7, 0.9, 1.0)):  # axial-lateral resolution staircase
            wires.append((8.0 + gap, 2.0 + gap / 2, -0.12, 0.0, 2.0, 10.5))
        self.wires = np.array(wires)
        # Capsules along z: (x, depth, z from, z to, radius, kind); kind 0 anechoic, 1 +6 dB, 2 -6 dB
        self.capsules = np.array([
            (2.8, 1.8, 1.0, 6.0, 0.10, 0), (5.5, 1.8, 3.0, 8.5, 0.15, 0), (8.0, 1.6, 5.0, 11.0, 0.20, 0),
            (10.5, 1.8, 2.0, 7.0, 0.30, 0), (14.0, 1.7, 6.5, 11.5, 0.40, 0), (15.5, 2.0, 1.0, 5.0, 0.25, 0),
            (3.5, 3.4, 6.0, 11.0, 0.30, 0), (7.0, 3.5, 1.5, 5.5, 0.20, 0), (11.0, 3.4, 4.0, 9.5, 0.40, 0),
            (15.0, 3.3, 7.0, 12.0, 0.15, 0), (12.5, 3.3, 1.0, 3.5, 0.20, 0),
            (6.0, 2.5, 1.0, 5.5, 0.40, 1), (9.5, 2.5, 6.0, 11.5, 0.40, 2), (14.0, 2.6, 2.0, 9.0, 0.35, 1),
            (3.0, 2.6, 3.0, 9.0, 0.35, 2),
        ])

    def properties(self, plane):
        P = plane.points
        x, y, z = P
        d = -y
        echo, alpha, imp = (np.full(x.shape, v, np.float32) for v in _PHANTOM)
        props = [echo, alpha, imp]
        lo, hi = P.reshape(3, -1).min(1), P.reshape(3, -1).max(1)
        for cx, cd, z0, z1, r, kind in self.capsules:
            if cx + r < lo[0] or cx - r > hi[0] or z1 + r < lo[2] or z0 - r > hi[2]:
                continue  # cannot reach the image plane
            dz = np.maximum(np.maximum(z0 - z, z - z1), 0.0)
            inside = (x - cx) ** 2 + (d - cd) ** 2 + dz**2 < r * r
            if kind == 0:
                _assign(props, inside, _CYST)
            else:
                echo[inside] = 4.0 if kind == 1 else 0.25
        _assign(props, d < 0, _GEL)
        _assign(props, d < -_GEL_CM, _AIR)
        return echo, alpha, imp

    def point_targets(self, centre, R):
        x0, d0, sx, sd, z_from, z_to = self.wires.T
        zm = 6.35
        p0 = np.column_stack([x0 - sx * zm, -d0 + sd * zm, np.zeros_like(x0)])  # points at z = 0
        direction = np.column_stack([sx, -sd, np.ones_like(x0)])
        normal = R[:, 2]
        along = direction @ normal
        ok = np.abs(along) > 0.2  # wires nearly in the plane are not drawn as dots
        s = np.where(ok, ((centre - p0) @ normal) / np.where(ok, along, 1.0), 0.0)
        hit = p0 + s[:, None] * direction
        ok &= (hit[:, 2] >= z_from) & (hit[:, 2] <= z_to)
        rel = hit[ok] - centre
        return np.column_stack([rel @ R[:, 0], rel @ R[:, 1], np.full(int(ok.sum()), 6.0)])


# --- B-mode ------------------------------------------------------------------------------


def _hash_key(seed: int) -> np.uint64:
    return np.uint64((seed * 0x2545F4914F6CDD1D + 0x632BE59BD9B4E019) % 2**64)


def _white(P: np.ndarray, key: np.uint64) -> list[np.ndarray]:
    """Four independent uniform [-1, 1) float32 fields, hashed from the 0.1 mm voxel of each point:
    the real and imaginary scatterer amplitudes and two for electronic noise."""
    ijk = np.floor(P * np.float32(1.0 / _VOXEL_CM)).astype(np.int64).view(np.uint64)
    h = (ijk[0] * np.uint64(0x9E3779B97F4A7C15)) ^ (ijk[1] * np.uint64(0xC2B2AE3D27D4EB4F)) \
        ^ (ijk[2] * np.uint64(0x165667B19E3779F9)) ^ key
    h ^= h >> np.uint64(30)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(27)
    h *= np.uint64(0x94D049BB133111EB)
    h ^= h >> np.uint64(31)
    scale = np.float32(2.0 / 2**16)
    return [((h >> np.uint64(shift)) & np.uint64(0xFFFF)).astype(np.float32) * scale - np.float32(1.0)
            for shift in (0, 16, 32, 48)]


def bmode(tissue: _Tissue, centre: np.ndarray, R: np.ndarray, settings: dict, key: np.uint64) -> np.ndarray:
    """The 555 x 555 uint8 B-mode image of the probe at ``centre`` (tissue frame, cm), axes ``R``."""
    n = _GRID
    step = FOV_CM / n
    depth = ((np.arange(n) + 0.5) * step).astype(np.float32)
    plane = _Plane(centre, R, n)
    P = plane.points  # (3, depth, lateral)
    echo, alpha, imp = tissue.properties(plane)

    # Specular echo of each impedance step along the beam, and what crosses it.
    refl = np.zeros_like(imp)
    refl[1:] = np.abs(imp[1:] - imp[:-1]) / (imp[1:] + imp[:-1])
    loss = alpha * step - np.log1p(-np.minimum(refl, 0.999) ** 2) / 2  # Np, one way, per sample
    through = np.exp(-2.0 * (np.cumsum(loss, axis=0) - loss))  # round-trip amplitude to the sample

    coherent = _K_SPECULAR * refl
    coherent += 1.5 * np.exp(-depth / 0.025)[:, None] * (1 + 0.3 * np.cos(depth / 0.004))[:, None]  # lens ring-down
    for u, v, amp in tissue.point_targets(centre, R):
        j, i = (u + FOV_CM / 2) / step - 0.5, v / step - 0.5
        j0, i0 = int(math.floor(j)), int(math.floor(i))
        for di, wi in ((0, 1 - (i - i0)), (1, i - i0)):
            for dj, wj in ((0, 1 - (j - j0)), (1, j - j0)):
                if 0 <= i0 + di < n and 0 <= j0 + dj < n:
                    coherent[i0 + di, j0 + dj] += amp * _K_SPECULAR * wi * wj
    scatter_re, scatter_im, noise_re, noise_im = _white(P, key)
    amplitude = np.sqrt(echo) * np.float32(_K_SCATTER)
    re = ((amplitude * scatter_re + coherent) * through).astype(np.float32)
    im = (amplitude * scatter_im * through).astype(np.float32)

    # PSF (sigma): axial 0.12 mm, lateral 0.25 mm at the focus, 0.5 mm 2 cm from it (blended).
    axial_sigma = 0.012 / step
    near = [cv2.GaussianBlur(c, (0, 0), sigmaX=0.025 / step, sigmaY=axial_sigma) for c in (re, im)]
    far = [cv2.GaussianBlur(c, (0, 0), sigmaX=0.05 / step, sigmaY=axial_sigma) for c in (re, im)]
    w = np.clip(np.abs(depth - settings["focus_cm"]) / 2.0, 0.0, 1.0)[:, None].astype(np.float32)
    env = np.hypot((1 - w) * near[0] + w * far[0], (1 - w) * near[1] + w * far[1])

    tgc = np.exp(2.0 * settings["alpha0"] * depth)[:, None].astype(np.float32)
    noise = np.hypot(noise_re, noise_im) * np.float32(10 ** (_NOISE_DB / 20) * 1.2)
    db = 20.0 * np.log10(np.hypot(env, noise) * tgc + 1e-9)
    top = settings["gain_db"]
    grey = (db - (top - settings["range_db"])) * (255.0 / settings["range_db"])
    grey = cv2.resize(grey.astype(np.float32), (CROP_BOX[2], CROP_BOX[3]), interpolation=cv2.INTER_LINEAR)
    return np.clip(np.rint(grey), 0, 255).astype(np.uint8)


# --- the machine screen ------------------------------------------------------------------


class _Screen:
    """The 850 x 649 screen around the image: settings text, grey bar, depth scale, frame counter."""

    def __init__(self, settings: dict):
        w, h = SCREEN_SIZE
        x0, y0, cw, ch = CROP_BOX
        font, white, dim = cv2.FONT_HERSHEY_SIMPLEX, 215, 150
        img = np.full((h, w), _SCREEN_BG, np.uint8)
        cv2.rectangle(img, (0, 0), (w - 1, 40), 34, -1)  # title bar
        cv2.putText(img, "SONARA LX9", (10, 28), cv2.FONT_HERSHEY_DUPLEX, 0.8, white, 1, cv2.LINE_AA)
        cv2.putText(img, settings["exam"], (210, 27), font, 0.55, white, 1, cv2.LINE_AA)
        cv2.putText(img, "IMES LAB", (470, 27), font, 0.55, dim, 1, cv2.LINE_AA)
        cv2.putText(img, "MI 0.9  TIs 0.2", (690, 27), font, 0.45, white, 1, cv2.LINE_AA)
        lines = ["L12-5", f"Frq {settings['freq_mhz']:.1f}", f"Gn {settings['gain_db']:.0f}",
                 "E/A 2/3", "Map G/0", f"D {FOV_CM:.1f}", f"DR {settings['range_db']:.0f}", "FR 23",
                 "AO 100%", "CHI OFF"]
        for i, line in enumerate(lines):
            cv2.putText(img, line, (12, 90 + 24 * i), font, 0.5, white if i < 3 else dim, 1, cv2.LINE_AA)
        for i in range(128):  # grey bar
            cv2.line(img, (20, 400 + 128 - i), (34, 400 + 128 - i), 2 * i, 1)
        cv2.rectangle(img, (19, 399), (35, 529), 120, 1)
        # Depth scale right of the image: a tick every 0.5 cm, labelled every cm, and the focus.
        sx = x0 + cw + 8
        cv2.line(img, (sx, y0), (sx, y0 + ch - 1), dim, 1)
        for k in range(int(round(FOV_CM * 2)) + 1):
            yy = min(y0 + int(round(k * 0.5 / PIXEL_CM)), y0 + ch - 1)
            length = 10 if k % 2 == 0 else 5
            cv2.line(img, (sx, yy), (sx + length, yy), white, 1)
            if k % 2 == 0 and k > 0:
                cv2.putText(img, f"{k // 2}", (sx + 14, yy + 5), font, 0.45, white, 1, cv2.LINE_AA)
        fy = y0 + int(round(settings["focus_cm"] / PIXEL_CM))
        cv2.fillPoly(img, [np.array([[sx + 3, fy], [sx + 11, fy - 5], [sx + 11, fy + 5]], np.int32)], 235)
        cv2.putText(img, "cm", (sx + 14, y0 + ch + 16), font, 0.4, dim, 1, cv2.LINE_AA)
        self.static = img

    def frame(self, image: np.ndarray, index: int, frames: int) -> np.ndarray:
        x0, y0, cw, ch = CROP_BOX
        out = self.static.copy()
        out[y0:y0 + ch, x0:x0 + cw] = image
        font = cv2.FONT_HERSHEY_SIMPLEX
        seconds = index / 23.0
        clock = f"10:{21 + int(seconds // 60) % 39:02d}:{seconds % 60:05.2f}"
        cv2.putText(out, f"Frame {index + 1:4d}/{frames}", (x0, SCREEN_SIZE[1] - 10), font, 0.5, 215, 1, cv2.LINE_AA)
        cv2.putText(out, clock, (x0 + cw - 120, SCREEN_SIZE[1] - 10), font, 0.5, 150, 1, cv2.LINE_AA)
        return out


def check_preset(preset) -> None:
    """``capture.ultrasound.preset``: one of :data:`PRESETS` (also checked by the sources stage)."""
    if preset not in PRESETS:
        raise PoseregError(f"capture.ultrasound.preset: expected one of {list(PRESETS)}, got {preset!r}")
