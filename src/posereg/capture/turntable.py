"""The ``synthetic_turntable`` source: a seeded toy on a turntable seen from a viewing sphere.

The PoseCap thesis (§3.4.1, Table 3.2) regresses camera azimuth and elevation on small NORB: one toy
photographed at 9 elevations (30 to 70 degrees every 5) x 18 azimuths (0 to 340 every 20) x
6 lightings, 96 x 96 grey images. This module renders the same layout of a seeded object.

The world frame is the turntable's: z up along its axis, the origin at the object's centre
(the point every camera looks at), lengths in metres. The object is 3 to 5 textured
primitives (boxes, ellipsoids, cylinders) that intersect or touch, each with its own pattern
(stripes, checks, dots or rings) and colours, standing on a disc whose sectors, rings and
spokes differ round it, so that every azimuth looks different.

A camera at azimuth ``az`` and elevation ``el`` (degrees) sits at
``distance * (cos el cos az, cos el sin az, sin el)``: azimuth anticlockwise about +z from
+x, elevation above the disc's plane; :func:`azimuth_elevation` recovers both from camera
centres. It looks at the origin with the image's up towards +z (``look_at_rotation``), so
the origin projects to the principal point, the image centre. Poses follow DESIGN.md
(centre and ``R_wc`` quaternion, qw >= 0; x right, y down, z forward). Depth is the z-depth
at pixel centres in mm (0 where the ray meets nothing); colours average 2 x 2 rays a pixel.

Lighting follows NORB, where the lamps stand in the room and the turntable turns: light
``k`` of :data:`LIGHTINGS` has a fixed elevation and an azimuth relative to the camera's,
and casts shadows.
"""

from __future__ import annotations

import colorsys
import logging
import math
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from posereg.capture.layout import Capture
from posereg.capture.room import intrinsics
from posereg.errors import PoseregError
from posereg.geometry import axis_angle_quat, look_at_rotation, quat_to_rotmat, rotmat_to_quat, sphere_direction
from posereg.settings import CaptureSettings, Turntable

log = logging.getLogger(__name__)

ELEVATIONS = tuple(range(30, 75, 5))  # degrees, small NORB
AZIMUTHS = tuple(range(0, 360, 20))
# Each lighting: ambient, then lamps (azimuth relative to the camera's, elevation, intensity).
LIGHTINGS = (
    (0.30, ((-40.0, 50.0, 0.85),)),
    (0.30, ((60.0, 35.0, 0.85),)),
    (0.30, ((-40.0, 50.0, 0.5), (60.0, 35.0, 0.5))),
    (0.35, ((180.0, 60.0, 0.8),)),
    (0.30, ((0.0, 85.0, 0.8),)),
    (0.25, ((-100.0, 20.0, 1.0),)),
)
DISC_RADIUS = 0.15  # metres
DISC_THICKNESS = 0.02
BACKGROUND = (0.62, 0.62, 0.60)  # linear RGB of rays that miss everything
_EPS = 1e-6
_PATTERNS = ("stripes", "checks", "dots", "rings")


@dataclass(frozen=True)
class Primitive:
    """A box (half-sizes), ellipsoid (semi-axes) or z-axis cylinder (radius, radius, half-height)
    at ``centre`` with axes ``R`` (local to world), painted with ``pattern`` in two colours."""

    kind: str
    centre: np.ndarray  # (3,)
    R: np.ndarray  # (3, 3)
    size: np.ndarray  # (3,)
    pattern: str  # one of _PATTERNS, or "disc"
    colours: np.ndarray  # (2, 3) linear RGB in [0, 1]
    period: float  # metres between pattern repeats
    direction: np.ndarray  # (3,) local direction of stripes


def render_turntable(
    frames: int | None, width: int, height: int, seed: int, lightings: int, distance: float, rgb: bool,
    fov_deg: float, elevations=ELEVATIONS, azimuths=AZIMUTHS,
) -> Capture:
    """The viewing-sphere grid (lighting, then elevation, then azimuth fastest) of the object that
    ``seed`` builds, or ``frames`` views spread evenly over it; see the module doc."""
    Turntable.check(frames=frames, width=width, height=height, lightings=lightings, distance=distance, rgb=rgb,
                    fov_deg=fov_deg)
    CaptureSettings.check(seed=seed)
    elevations = _angles("elevations", elevations, -89.0, 89.0, "[-89, 89]")
    azimuths = _angles("azimuths", azimuths, 0.0, np.nextafter(360.0, 0.0), "[0, 360)")
    scene = turntable_scene(seed)
    reach = max(np.linalg.norm(p.centre) + np.max(p.size) * math.sqrt(3) for p in scene)
    if not distance > reach + 0.05:  # the camera outside the object
        raise PoseregError(f"capture.turntable.distance: expected a number > {reach + 0.05:.2f} (metres), got {distance!r}")

    grid = np.array([(k, el, az) for k in range(lightings) for el in elevations for az in azimuths])
    total = len(grid)
    if frames is not None:
        if frames > total:
            raise PoseregError(f"capture.turntable.frames: expected null or at most the grid's {total} views, got {frames!r}")
        grid = grid[np.rint(np.linspace(0, total - 1, frames)).astype(int)]
    lighting, el, az = grid[:, 0].astype(int), grid[:, 1], grid[:, 2]
    centres = distance * sphere_direction(az, el)
    rotations = np.stack([look_at_rotation(-c) for c in centres])
    K = intrinsics(width, height, fov_deg)
    images, depths = [], []
    for centre, R_wc, k, a in tqdm(zip(centres, rotations, lighting, az), total=len(grid), desc="turntable",
                                   leave=False):
        colour, depth = _render_view(scene, K, width, height, centre, R_wc, LIGHTINGS[k], a)
        images.append(_to_uint8(colour, rgb))
        depths.append(depth)
    log.debug("rendered %d turntable views of %dx%d (seed %d)", len(grid), width, height, seed)
    info = {"source": "synthetic_turntable", "units": "m", "labels": "known",
            "pose_origin": "the renderer (exact)", "viewing_sphere": True,
            "distance": float(distance), "target": [0.0, 0.0, 0.0]}
    return Capture(images=images, centres=centres, quats=rotmat_to_quat(rotations), info=info, K=K,
                   depths_mm=depths,
                   extra_columns={"azimuth": az.astype(float), "elevation": el.astype(float), "lighting": lighting})


# --- scene -------------------------------------------------------------------------------


def turntable_scene(seed: int) -> list[Primitive]:
    """The object of ``seed`` centred on the origin, and last the disc it stands on."""
    rng = np.random.default_rng((seed, 0))
    kinds = ("box", "ellipsoid", "cylinder")
    patterns = list(rng.permutation(_PATTERNS))
    hues = rng.permutation(8) / 8.0 + rng.uniform(0, 0.125)
    parts: list[Primitive] = []

    def part(kind, centre, R, size):
        i = len(parts)
        # A light and a dark colour, far apart in luminance too, so patterns survive in grey.
        colours = np.array([_tint(hues[i % 8], rng.uniform(0.4, 0.8), rng.uniform(0.4, 0.75)),
                            _tint(hues[i % 8] + 0.5, rng.uniform(0.1, 0.5), rng.uniform(0.03, 0.12))])
        direction = rng.normal(size=3)
        parts.append(Primitive(kind, np.asarray(centre, float), R, np.asarray(size, float), patterns[i % 4],
                               colours, rng.uniform(0.012, 0.03), direction / np.linalg.norm(direction)))

    # A body lying along a random heading, then parts stuck onto it: a tall one, and others.
    yaw = rng.uniform(0, 2 * np.pi)
    body = np.array([rng.uniform(0.08, 0.11), rng.uniform(0.04, 0.06), rng.uniform(0.035, 0.05)])
    body_kind = kinds[int(rng.integers(2))]
    part(body_kind, (0.0, 0.0, body[2]), _rot_z(yaw), body)
    for j in range(int(rng.integers(2, 5))):
        kind = kinds[int(rng.integers(3))]
        size = rng.uniform(0.02, 0.045, 3)
        if j == 0:
            size[2] = rng.uniform(0.06, 0.085)  # tall: a tower, neck or mast
            kind = "cylinder" if kind == "ellipsoid" else kind
        if kind == "cylinder":
            size[1] = size[0]
        side = np.array([rng.uniform(-1, 1) * body[0], rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0) * body[1]])
        if j == 0:
            side = np.array([rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 0.9) * body[0], 0.0])
        xy = _rot_z(yaw)[:2, :2] @ side
        z = size[2] if j == 0 else body[2] + rng.uniform(-0.5, 1.0) * body[2]
        tilt = _rot_x(rng.uniform(-0.4, 0.4)) if kind != "cylinder" or j > 0 else np.eye(3)
        part(kind, (xy[0], xy[1], z), _rot_z(rng.uniform(0, 2 * np.pi)) @ tilt, size)

    # Centre what stands above the disc (z >= 0, the body's underside) on the origin.
    lo = np.min([p.centre - _half_extent(p) for p in parts], axis=0)
    hi = np.max([p.centre + _half_extent(p) for p in parts], axis=0)
    lo[2] = max(lo[2], 0.0)
    shift = -(lo + hi) / 2
    parts = [Primitive(p.kind, p.centre + shift, p.R, p.size, p.pattern, p.colours, p.period, p.direction)
             for p in parts]
    disc_top = shift[2]
    levels = rng.permutation(np.linspace(0.1, 0.8, 12))  # every sector its own luminance
    sectors = np.array([_tint(rng.uniform(), rng.uniform(0.1, 0.4), level) for level in levels])
    disc = Primitive("cylinder", np.array([0.0, 0.0, disc_top - DISC_THICKNESS / 2]), np.eye(3),
                     np.array([DISC_RADIUS, DISC_RADIUS, DISC_THICKNESS / 2]), "disc", sectors, 0.03,
                     np.array([1.0, 0.0, 0.0]))
    return parts + [disc]


_LUMA = np.array([0.2126, 0.7152, 0.0722])  # linear RGB to luminance


def _tint(hue: float, saturation: float, luminance: float) -> np.ndarray:
    """Linear RGB of ``hue`` and ``saturation`` scaled to ``luminance`` (as far as it fits in [0, 1])."""
    rgb = np.array(colorsys.hsv_to_rgb(hue % 1.0, saturation, 1.0))
    return np.clip(rgb * luminance / (rgb @ _LUMA), 0.0, 1.0)


def _half_extent(p: Primitive) -> np.ndarray:
    """Half-size of ``p``'s world-axis bounding box."""
    if p.kind == "ellipsoid":
        return np.sqrt(((p.R * p.size) ** 2).sum(axis=1))
    return np.abs(p.R) @ p.size


def _rot_z(a: float) -> np.ndarray:
    return quat_to_rotmat(axis_angle_quat((0.0, 0.0, 1.0), a))


def _rot_x(a: float) -> np.ndarray:
    return quat_to_rotmat(axis_angle_quat((1.0, 0.0, 0.0), a))


# --- ray casting -------------------------------------------------------------------------


def _hit(p: Primitive, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rays ``o + t d`` (o (3, N) or (3, 1), d (3, N), world) that hit ``p``: their indices (M,),
    ray parameters (M,), local hit points (3, M) and local normals (3, M)."""
    # Only rays that pass through the bounding sphere are tested against the primitive.
    oc = o - p.centre[:, None]
    radius = float(np.linalg.norm(p.size)) if p.kind != "cylinder" else math.hypot(p.size[0], p.size[2])
    b_s, c_s = (oc * d).sum(0), (oc * oc).sum(0) - radius * radius
    near_sphere = np.flatnonzero((b_s * b_s - (d * d).sum(0) * c_s >= 0) & ((b_s < 0) | (c_s < 0)))
    lo = p.R.T @ (oc if oc.shape[1] == 1 else oc[:, near_sphere])
    ld = p.R.T @ d[:, near_sphere]
    n = ld.shape[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        if p.kind == "box":
            inv = 1.0 / ld
            t1, t2 = (-p.size[:, None] - lo) * inv, (p.size[:, None] - lo) * inv
            near = np.fmin(t1, t2)
            t_near, t_far = near.max(axis=0), np.fmax(t1, t2).min(axis=0)
            t = np.where((t_near <= t_far) & (t_near > _EPS), t_near, np.inf)
            axis = np.argmax(near, axis=0)
            normal = np.zeros((3, n))
            normal[axis, np.arange(n)] = -np.sign(ld[axis, np.arange(n)])
        elif p.kind == "ellipsoid":
            so, sd = lo / p.size[:, None], ld / p.size[:, None]
            a, b, c = (sd * sd).sum(0), 2 * (so * sd).sum(0), (so * so).sum(0) - 1.0
            disc = b * b - 4 * a * c
            t = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
            t = np.where((disc >= 0) & (t > _EPS), t, np.inf)
            normal = (lo + np.where(np.isfinite(t), t, 0.0) * ld) / p.size[:, None] ** 2
        else:  # cylinder about local z
            r, hh = p.size[0], p.size[2]
            a = ld[0] ** 2 + ld[1] ** 2
            b = 2 * (lo[0] * ld[0] + lo[1] * ld[1])
            c = lo[0] ** 2 + lo[1] ** 2 - r * r
            disc = b * b - 4 * a * c
            t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
            ok = (disc >= 0) & (t_side > _EPS) & (np.abs(lo[2] + t_side * ld[2]) <= hh)
            t_side = np.where(ok, t_side, np.inf)
            t_cap = (-np.sign(ld[2]) * hh - lo[2]) / ld[2]
            px, py = lo[0] + t_cap * ld[0], lo[1] + t_cap * ld[1]
            t_cap = np.where((t_cap > _EPS) & (px * px + py * py <= r * r), t_cap, np.inf)
            t = np.fmin(t_side, t_cap)
            hit = lo + np.where(np.isfinite(t), t, 0.0) * ld
            normal = np.where(t_side <= t_cap, np.stack([hit[0], hit[1], np.zeros(n)]),
                              np.stack([np.zeros(n), np.zeros(n), -np.sign(ld[2])]))
    keep = np.isfinite(t) & (t > 0)
    t, lo, ld, normal = t[keep], lo[:, keep] if lo.shape[1] > 1 else lo, ld[:, keep], normal[:, keep]
    return near_sphere[keep], t, lo + t * ld, normal


def _trace(scene: list[Primitive], o: np.ndarray, d: np.ndarray):
    """Nearest hit over the scene: t (N,, inf for none), primitive index (N,, -1 for none),
    local points and unit world normals (3, N)."""
    n = d.shape[1]
    best = np.full(n, np.inf)
    index = np.full(n, -1)
    local = np.zeros((3, n))
    normal = np.zeros((3, n))
    for i, p in enumerate(scene):
        rays, t, lp, ln = _hit(p, o, d)
        closer = t < best[rays]
        rays = rays[closer]
        best[rays] = t[closer]
        index[rays] = i
        local[:, rays] = lp[:, closer]
        normal[:, rays] = p.R @ ln[:, closer]
    normal /= np.maximum(np.linalg.norm(normal, axis=0), 1e-12)
    return best, index, local, normal


def _albedo(p: Primitive, local: np.ndarray) -> np.ndarray:
    """Colour (3, N) of ``p``'s pattern at local points (3, N)."""
    if p.pattern == "disc":
        r = np.hypot(local[0], local[1])
        theta = np.arctan2(local[1], local[0]) % (2 * np.pi)
        sector = np.minimum((theta / (2 * np.pi) * len(p.colours)).astype(int), len(p.colours) - 1)
        colour = p.colours[sector].T.copy()
        ring = np.abs((r / p.period) % 1.0 - 0.5) > 0.42
        spoke = np.abs((theta * 24 / (2 * np.pi)) % 1.0 - 0.5) > 0.46
        colour = np.where(ring | spoke, 0.15 * colour, colour)
        return np.where(local[2] < p.size[2] - 1e-6, 0.25, colour)  # the disc's side is plain
    if p.pattern == "stripes":
        on = np.sin(2 * np.pi / p.period * (p.direction @ local)) > 0
    elif p.pattern == "checks":
        on = np.floor(local / (0.7 * p.period)).astype(int).sum(0) % 2 == 0
    elif p.pattern == "dots":
        cell = local / p.period
        on = np.linalg.norm(cell - np.round(cell), axis=0) > 0.3
    else:  # rings
        on = np.sin(2 * np.pi / p.period * np.hypot(local[0], local[1] + 0.3 * local[2])) > -0.3
    return np.where(on, p.colours[0][:, None], p.colours[1][:, None])


def _render_view(scene, K, width, height, centre, R_wc, lighting, azimuth_deg):
    """Linear RGB (H, W, 3) in [0, 1] and z-depth (H, W) float32 mm of one camera."""
    ambient, lamps = lighting
    offsets = ((0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75))
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    colour = np.zeros((3, height * width))
    parts = scene[:-1]  # the disc shadows nothing that stands on it
    lights = [(sphere_direction(np.array([azimuth_deg + a]), np.array([e]))[0], i) for a, e, i in lamps]
    for du, dv in offsets:
        rays = np.stack([((u + du) - K[0, 2]) / K[0, 0], ((v + dv) - K[1, 2]) / K[1, 1], np.ones_like(u)])
        d = R_wc @ rays.reshape(3, -1)
        t, index, local, normal = _trace(scene, centre[:, None], d)
        hit = index >= 0
        albedo = np.zeros((3, d.shape[1]))
        for i, p in enumerate(scene):
            m = index == i
            if np.any(m):
                albedo[:, m] = _albedo(p, local[:, m])
        shade = np.full(d.shape[1], ambient)
        points = centre[:, None] + np.where(hit, t, 0.0) * d + 1e-5 * normal
        for direction, intensity in lights:
            lit = np.maximum(direction @ normal, 0.0)
            lit_hits = hit & (lit > 0)
            if np.any(lit_hits):
                blocked, _, _, _ = _trace(parts, points[:, lit_hits], np.repeat(direction[:, None], lit_hits.sum(), 1))
                lit[np.flatnonzero(lit_hits)[np.isfinite(blocked)]] = 0.0
            shade += intensity * lit
        colour += np.where(hit, albedo * shade, np.asarray(BACKGROUND)[:, None])
    colour /= len(offsets)
    rays = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones_like(u)])
    t, _, _, _ = _trace(scene, centre[:, None], R_wc @ rays.reshape(3, -1))  # unit-z rays: t is z-depth
    depth = np.where(np.isfinite(t), t * 1000.0, 0.0).reshape(height, width).astype(np.float32)
    return colour.T.reshape(height, width, 3), depth


def _to_uint8(colour: np.ndarray, rgb: bool) -> np.ndarray:
    """8-bit sRGB-ish (gamma 2.2) RGB, or its luminance as grey."""
    if not rgb:
        colour = colour @ _LUMA
    return np.clip(np.rint(255.0 * np.clip(colour, 0.0, 1.0) ** (1 / 2.2)), 0, 255).astype(np.uint8)


def _angles(name: str, values, lo: float, hi: float, allowed: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    ok = len(arr) > 0 and np.all(np.isfinite(arr)) and np.all((arr >= lo) & (arr <= hi))
    if not ok or len(np.unique(arr)) < len(arr):
        raise PoseregError(f"capture.{name}: expected distinct degrees in {allowed}, got {values!r}")
    return arr
