"""The ``synthetic_room`` source: a seeded, textured indoor scene rendered by ray casting.

A room ``[0, 8] x [0, 6] x [0, 3]`` metres (world z up) holds 3 to 6 axis-aligned boxes of
furniture standing against its walls. Every face has its own tile in one texture atlas,
painted at a constant :data:`PX_PER_M` with multi-scale noise, random shapes, text and, on
the walls, framed posters, so that SIFT finds distinctive features everywhere. Lighting is
baked into the tiles (it does not depend on the viewer), so a surface looks the same from
every frame. The atlas is a mip pyramid sampled trilinearly, which keeps texture aliasing
low and consecutive frames consistent for feature matching.

Each frame casts one ray through every pixel centre: the room's exit distance and a slab
test per box, all pixels at once. Pixel coordinates follow COLMAP: the centre of the top-left
pixel is (0.5, 0.5), so ``cx = width / 2``. Depth is the z-depth (along the camera's optical
axis) in millimetres. Poses follow DESIGN.md: camera centre ``C`` and ``q = R_wc``, qw >= 0.

Trajectories (the SpaceYNet thesis uses both kinds of data): ``handheld`` walks a rounded-rectangle loop
around the room's middle filming the walls, with yaw, pitch, roll and height varying
smoothly; ``robot`` drives a larger loop at a constant 0.4 m, looking where it goes, yaw
only. Both move a few centimetres and turn at most a few degrees per frame, so consecutive
frames overlap strongly and have parallax, as SfM needs.
"""

from __future__ import annotations

import colorsys
import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from posereg.errors import PoseregError
from posereg.geometry import look_at_rotation, quat_to_rotmat, rotmat_to_quat
from posereg.settings import CaptureSettings, Room

log = logging.getLogger(__name__)

TRAJECTORIES = ("handheld", "robot")

ROOM_SIZE = (8.0, 6.0, 3.0)  # metres, x y z; the room is [0, size] on each axis
PX_PER_M = 200  # texels per metre on every face at mip level 0
MIP_LEVELS = 4  # level k holds PX_PER_M / 2**k texels per metre
ROBOT_HEIGHT = 0.4  # metres, the robot camera's constant z

# Camera loops, rounded rectangles about the room's middle: half-sizes and corner radius in
# metres, and the step along the loop in metres per frame. On the corners the camera turns
# by step / radius radians a frame (about 5 degrees); the longest sequences go round once.
_HANDHELD_LOOP = {"half": (1.7, 1.0), "radius": 0.9, "step": 0.08}
_ROBOT_LOOP = {"half": (2.0, 1.3), "radius": 1.1, "step": 0.09}
_CLEARANCE = 0.7  # metres kept free of furniture around either loop

_GUTTER = 16  # texels of replicated edge around each atlas tile (2 at the coarsest level)
_WORDS = (
    "LAB", "EXIT", "ROBOT", "POSE", "CAMERA", "DATA", "NORTH", "ROOM", "SAFETY", "OFFICE",
    "LEVEL", "PUSH", "PULL", "STORE", "CABLE", "POWER", "TEST", "MAP", "SCAN", "GRID",
    "QUIET", "ZONE", "DESK", "PRINT", "MEET", "LOBBY", "KEYS", "BOOKS", "TOOLS", "PARTS",
    "VOLT", "HAZARD", "LENS", "FOCUS", "DEPTH", "OPTIC", "MOTOR", "WHEEL", "SENSOR", "LIDAR",
    "NOTES", "TODO", "DRAFT", "MODEL", "TRAIN", "LOSS", "EPOCH", "BATCH", "ALPHA", "DELTA",
)
_FONTS = (
    cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
    cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_PLAIN,
)
_CAP_HEIGHT = {font: cv2.getTextSize("H", font, 1.0, 1)[0][1] for font in _FONTS}  # px at scale 1


@dataclass
class RoomCapture:
    images: list[np.ndarray]  # (H, W, 3) uint8 RGB
    depths_mm: list[np.ndarray]  # (H, W) float32, z-depth in mm
    centres: np.ndarray  # (N, 3) float64, metres
    quats: np.ndarray  # (N, 4) float64, w x y z, camera-to-world, qw >= 0
    K: np.ndarray  # (3, 3) float64 intrinsics


@dataclass(frozen=True)
class RoomScene:
    """The geometry of one seeded room: its size and its boxes (metres, world frame).

    Faces are numbered ``2 * axis + side``: the room's six inner faces first (side 0 is the
    plane at 0, side 1 the plane at ``size``), then six per box (side 0 its ``lo`` plane).
    """

    size: np.ndarray  # (3,)
    box_lo: np.ndarray  # (B, 3)
    box_hi: np.ndarray  # (B, 3)


def render_room(
    frames: int, width: int, height: int, trajectory: str, seed: int, fov_deg: float,
) -> RoomCapture:
    """Render ``frames`` views of the room of ``seed`` along ``trajectory``; see the module doc."""
    Room.check(frames=frames, width=width, height=height, fov_deg=fov_deg)
    CaptureSettings.check(seed=seed)
    check_trajectory(trajectory)

    scene = room_scene(seed)
    atlas = _Atlas.paint(scene, np.random.default_rng((seed, 1)))
    centres, quats = camera_path(trajectory, frames, seed)
    K = intrinsics(width, height, fov_deg)
    rotations = quat_to_rotmat(quats)  # render the very poses we report
    camera = _Camera.of(K, width, height)
    images, depths = [], []
    for centre, R_wc in zip(centres, rotations):
        image, depth = _render_view(scene, atlas, camera, centre, R_wc)
        images.append(image)
        depths.append(depth)
    log.debug("rendered %d frames of %dx%d (%s, seed %d)", frames, width, height, trajectory, seed)
    return RoomCapture(images=images, depths_mm=depths, centres=centres, quats=quats, K=K)


def intrinsics(width: int, height: int, fov_deg: float) -> np.ndarray:
    """Pinhole K (square pixels) with horizontal field of view ``fov_deg``, COLMAP pixel centres."""
    f = (width / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


# --- scene -------------------------------------------------------------------------------


def room_scene(seed: int) -> RoomScene:
    """The room of ``seed``: 3 to 6 boxes flush against the walls, clear of both camera loops."""
    rng = np.random.default_rng((seed, 0))
    size = np.array(ROOM_SIZE)
    mid = size[:2] / 2
    free = np.maximum(np.array(_HANDHELD_LOOP["half"]), np.array(_ROBOT_LOOP["half"])) + _CLEARANCE
    free_lo, free_hi = mid - free, mid + free
    want = int(rng.integers(3, 7))
    los: list[np.ndarray] = []
    his: list[np.ndarray] = []
    for _ in range(400):
        if len(los) == want:
            break
        wall = int(rng.integers(4))  # 0: x = 0, 1: x = max, 2: y = 0, 3: y = max
        along_axis, across_axis = (1, 0) if wall < 2 else (0, 1)
        length = rng.uniform(0.6, 2.2)
        depth = rng.uniform(0.35, 1.0 if wall < 2 else 0.8)
        lo, hi = np.zeros(3), np.zeros(3)
        start = rng.uniform(0.0, size[along_axis] - length)
        lo[along_axis], hi[along_axis] = start, start + length
        if wall % 2 == 0:
            lo[across_axis], hi[across_axis] = 0.0, depth
        else:
            lo[across_axis], hi[across_axis] = size[across_axis] - depth, size[across_axis]
        hi[2] = rng.uniform(0.45, 2.2)
        # Clear of the camera loops, and 10 cm from every other box.
        if np.all(lo[:2] < free_hi) and np.all(hi[:2] > free_lo):
            continue
        if any(np.all(lo[:2] < h[:2] + 0.1) and np.all(hi[:2] > low[:2] - 0.1) for low, h in zip(los, his)):
            continue
        los.append(lo)
        his.append(hi)
    return RoomScene(size=size, box_lo=np.array(los).reshape(-1, 3), box_hi=np.array(his).reshape(-1, 3))


def intersect(scene: RoomScene, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter ``t`` (N,) of the first hit and the face hit (N,), for rays (N, 3).

    All rays start at ``origin`` (3,), inside the room and outside every box, so every ray
    hits something; the hit point is ``origin + t * dirs``.
    """
    d = np.asarray(dirs, dtype=np.float64).T[:, :, None]  # (3, N, 1)
    t, face = _cast(scene, np.asarray(origin, dtype=np.float64), d, [np.s_[:, :]] * len(scene.box_lo))
    return t[:, 0], face[:, 0]


def _cast(scene: RoomScene, o: np.ndarray, d: np.ndarray, windows: list) -> tuple[np.ndarray, np.ndarray]:
    """:func:`intersect` for rays (3, H, W) from ``o``; box ``b`` is only tested in ``windows[b]``.

    A window is a (rows, columns) pair of slices that holds every ray that can hit the box,
    or None where none can; the renderer finds them by projecting each box's corners.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d  # +-inf along an axis the ray does not move on

        def slabs(inv, lo, hi):  # the ray is between an axis's planes lo and hi for t in [near, far]
            t_lo, t_hi = (lo - o)[:, None, None] * inv, (hi - o)[:, None, None] * inv
            return np.fmin(t_lo, t_hi), np.fmax(t_lo, t_hi)

        # The room: the ray leaves through the far plane of the axis it reaches first.
        _, far = slabs(inv, np.zeros(3), scene.size)
        first_01 = np.minimum(far[0], far[1])
        t = np.minimum(first_01, far[2])
        axis = np.where(far[2] < first_01, 2, (far[1] < far[0]).astype(np.int64))
        face = 2 * axis + (np.take_along_axis(d, axis[None], 0)[0] > 0)
        # Each box: hit where the ray's latest entry into a slab comes before its first exit.
        for b, (lo, hi, window) in enumerate(zip(scene.box_lo, scene.box_hi, windows)):
            if window is None:
                continue
            near, far = slabs(inv[(slice(None),) + window], lo, hi)
            enter = np.maximum(np.maximum(near[0], near[1]), near[2])
            leave = np.minimum(np.minimum(far[0], far[1]), far[2])
            t_win, face_win = t[window], face[window]  # views: updated in place
            hit = (enter <= leave) & (enter > 0) & (enter < t_win)
            if not np.any(hit):
                continue
            axis = np.argmax(near[:, hit], axis=0)
            towards = np.take_along_axis(d[(slice(None),) + window][:, hit], axis[None], 0)[0]
            t_win[hit] = enter[hit]
            face_win[hit] = 6 + 6 * b + 2 * axis + (towards < 0)
    return t, face


@dataclass(frozen=True)
class _Faces:
    """Each face as a rectangle ``origin + u * eu + v * ev``, u in [0, extent[0]], v likewise.

    ``eu`` and ``ev`` are the image x (right) and y (down) of the face seen from its front,
    so text painted on a tile reads the right way round; on walls ``ev`` points down.
    """

    origin: np.ndarray  # (F, 3)
    eu: np.ndarray  # (F, 3)
    ev: np.ndarray  # (F, 3)
    normal: np.ndarray  # (F, 3), pointing to the side the face is seen from
    extent: np.ndarray  # (F, 2) metres
    kind: tuple[str, ...]  # wall, floor, ceiling, box_side, box_top, hidden
    owner: np.ndarray  # (F,) -1 for the room, else the box index

    @classmethod
    def of(cls, scene: RoomScene) -> _Faces:
        rows = []
        size = scene.size
        for axis in range(3):
            for side in range(2):
                kind = "wall" if axis < 2 else ("floor", "ceiling")[side]
                rows.append((np.zeros(3), size, axis, side, 1.0 if side == 0 else -1.0, kind, -1))
        for b, (lo, hi) in enumerate(zip(scene.box_lo, scene.box_hi)):
            for axis in range(3):
                for side in range(2):
                    plane = (lo, hi)[side][axis]
                    against = plane <= 1e-9 or plane >= size[axis] - 1e-9
                    kind = "hidden" if against else ("box_top" if axis == 2 else "box_side")
                    rows.append((lo, hi, axis, side, -1.0 if side == 0 else 1.0, kind, b))
        origin, eu, ev, normal, extent, kinds, owner = [], [], [], [], [], [], []
        for lo, hi, axis, side, sign, kind, b in rows:
            n = np.zeros(3)
            n[axis] = sign
            v = np.array([0.0, -1.0, 0.0]) if axis == 2 else np.array([0.0, 0.0, -1.0])
            u = np.cross(n, v)
            corner = lo + (hi - lo) * ((u < 0) | (v < 0))
            corner[axis] = (lo, hi)[side][axis]
            origin.append(corner)
            eu.append(u)
            ev.append(v)
            normal.append(n)
            extent.append((abs(u @ (hi - lo)), abs(v @ (hi - lo))))
            kinds.append(kind)
            owner.append(b)
        return cls(np.array(origin), np.array(eu), np.array(ev), np.array(normal),
                   np.array(extent), tuple(kinds), np.array(owner))


# --- textures ----------------------------------------------------------------------------


class _Atlas:
    """Every face's tile packed into one image, as a mip pyramid, and where each tile lies."""

    def __init__(self, faces: _Faces, levels: list[np.ndarray], to_texel: np.ndarray, texel_lo: np.ndarray,
                 texel_hi: np.ndarray):
        self.faces = faces
        self.levels = levels  # MIP_LEVELS images (h / 2**k, w / 2**k, 3) uint8
        self.to_texel = to_texel  # (F, 2, 4): level-0 texel (x, y) = to_texel[f] @ (X, Y, Z, 1)
        self.texel_lo = texel_lo  # (F, 2) first and last texel of each tile, so that sampling
        self.texel_hi = texel_hi  # (F, 2) never strays onto a neighbouring tile

    @classmethod
    def paint(cls, scene: RoomScene, rng: np.random.Generator) -> _Atlas:
        faces = _Faces.of(scene)
        box_colours = [_random_colour(rng, sat=(0.25, 0.7), val=(0.35, 0.85)) for _ in scene.box_lo]
        tiles = []
        for f, kind in enumerate(faces.kind):
            if kind == "hidden":  # against a wall or the floor: never seen
                tiles.append(np.full((1, 1, 3), 128, np.uint8))
                continue
            tw, th = (max(int(math.ceil(e * PX_PER_M)), 1) for e in faces.extent[f])
            base = box_colours[faces.owner[f]] if faces.owner[f] >= 0 else None
            grain = 1.0 + 0.06 * _noise(rng, tw, th, 0.04 * PX_PER_M)
            tile = _modulate(_paint_tile(rng, kind, tw, th, base), grain * _shading(faces, f, tw, th))
            tiles.append(cv2.GaussianBlur(tile, (0, 0), 0.6))  # soften the drawn edges before sampling
        corner, shape = _pack([t.shape[:2] for t in tiles])
        level0 = np.zeros(shape + (3,), np.uint8)
        g = _GUTTER
        for (x, y), tile in zip(corner, tiles):
            th, tw = tile.shape[:2]
            level0[y - g:y + th + g, x - g:x + tw + g] = cv2.copyMakeBorder(tile, g, g, g, g, cv2.BORDER_REPLICATE)
        levels = [level0]
        for _ in range(MIP_LEVELS - 1):
            levels.append(cv2.pyrDown(levels[-1]))  # level k texel i sits on level k-1 texel 2i
        corner = np.array(corner, dtype=np.float64)
        size = np.array([t.shape[1::-1] for t in tiles], dtype=np.float64)
        # Texel centres sit half a texel in: texel i spans [i, i + 1) / PX_PER_M metres.
        to_texel = np.zeros((len(tiles), 2, 4))
        for row, axis in enumerate((faces.eu, faces.ev)):
            to_texel[:, row, :3] = axis * PX_PER_M
            to_texel[:, row, 3] = corner[:, row] - 0.5 - PX_PER_M * np.einsum("fi,fi->f", axis, faces.origin)
        return cls(faces, levels, to_texel, corner, corner + size - 1)


def _shading(faces: _Faces, f: int, tw: int, th: int) -> np.ndarray:
    """Light (th, tw) float32 baked into face ``f``'s tile, from :func:`_light` every 8 texels."""
    step = 8
    us = (np.arange(0, tw + step, step) + 0.5) / PX_PER_M
    vs = (np.arange(0, th + step, step) + 0.5) / PX_PER_M
    points = faces.origin[f] + us[None, :, None] * faces.eu[f] + vs[:, None, None] * faces.ev[f]
    normals = np.broadcast_to(faces.normal[f], points.shape)
    coarse = _light(points.reshape(-1, 3).T, normals.reshape(-1, 3).T).reshape(points.shape[:2])
    coarse = coarse.astype(np.float32)
    fine = cv2.resize(coarse, (coarse.shape[1] * step, coarse.shape[0] * step), interpolation=cv2.INTER_LINEAR)
    return fine[:th, :tw]


# Light sources (metres, world frame): two lamps hanging under the ceiling and a fixed sun
# direction; light depends on the surface point only, never on the viewer.
_LAMPS = ((2.7, 3.0, 2.3), (5.3, 3.0, 2.3))
_SUN = (0.35, 0.55, 0.76)


def _light(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Brightness (N,) of surface points (3, N) with normals (3, N): ambient, sun and lamps."""
    sun = _SUN[0] * normals[0] + _SUN[1] * normals[1] + _SUN[2] * normals[2]
    light = 0.5 + 0.25 * np.maximum(sun, 0.0)
    for lamp in _LAMPS:
        to = [lamp[i] - points[i] for i in range(3)]
        dist_sq = to[0] ** 2 + to[1] ** 2 + to[2] ** 2
        facing = (to[0] * normals[0] + to[1] * normals[1] + to[2] * normals[2]) / np.sqrt(dist_sq)
        light += 0.6 * np.maximum(facing, 0.0) / (1.0 + dist_sq / 2.5**2)
    return light


def _pack(shapes: list[tuple[int, int]]) -> tuple[list[tuple[int, int]], tuple[int, int]]:
    """Shelf-pack tiles (h, w) with gutters: their top-left corners and the atlas (h, w).

    Corners are aligned so that every mip level halves them exactly; of a few atlas widths,
    the one with the least area wins.
    """
    g, align = _GUTTER, 2 ** MIP_LEVELS
    spans = [(-(-(h + 2 * g) // align) * align, -(-(w + 2 * g) // align) * align) for h, w in shapes]
    order = sorted(range(len(shapes)), key=lambda i: (-spans[i][0], -spans[i][1], i))
    best = None
    for width in (2048, 3072, 4096, 5120, 6144, 8192):
        width = max(width, max(w for _, w in spans))
        corners: list[tuple[int, int]] = [(0, 0)] * len(shapes)
        x = y = shelf = 0
        for i in order:
            span_h, span_w = spans[i]
            if x + span_w > width:
                x, y, shelf = 0, y + shelf, 0
            corners[i] = (x + g, y + g)
            x += span_w
            shelf = max(shelf, span_h)
        if best is None or width * (y + shelf) < best[1][0] * best[1][1]:
            best = (corners, (y + shelf, width))
    return best


def _random_colour(rng: np.random.Generator, hue=(0.0, 1.0), sat=(0.0, 1.0), val=(0.0, 1.0)) -> np.ndarray:
    rgb = colorsys.hsv_to_rgb(rng.uniform(*hue) % 1.0, rng.uniform(*sat), rng.uniform(*val))
    return np.array(rgb) * 255.0


def _colour_tuple(rng: np.random.Generator, **ranges) -> tuple[float, float, float]:
    return tuple(float(c) for c in _random_colour(rng, **ranges))


def _noise(rng: np.random.Generator, w: int, h: int, cells: float, channels: int = 1) -> np.ndarray:
    """Smooth noise (h, w[, channels]) of about unit spread, blobs about ``cells`` pixels apart."""
    cells = max(cells, 2.0)
    gw, gh = int(w / cells) + 3, int(h / cells) + 3
    grid = rng.standard_normal((gh, gw, channels)).astype(np.float32)
    big = cv2.resize(grid, (int(gw * cells), int(gh * cells)), interpolation=cv2.INTER_CUBIC)
    big = big.reshape(big.shape[0], big.shape[1], channels)
    oy, ox = int(rng.integers(0, int(cells) + 1)), int(rng.integers(0, int(cells) + 1))
    out = big[oy:oy + h, ox:ox + w]
    return out[..., 0] if channels == 1 else out


def _ground(rng: np.random.Generator, w: int, h: int, base: np.ndarray, blotch: float) -> np.ndarray:
    """A base colour (h, w, 3) uint8 with a second colour in blotches and multi-scale shading.

    Made at an eighth of the resolution and upsampled once: the centimetre-scale grain is
    added to the whole tile at the end (:meth:`_Atlas.paint`).
    """
    second = _random_colour(rng, sat=(0.1, 0.5), val=(0.3, 0.9))
    cw, ch, per_m = w // 8 + 2, h // 8 + 2, PX_PER_M / 8
    mix = np.clip(0.5 + 0.6 * _noise(rng, cw, ch, 1.0 * per_m), 0, 1)[..., None] * blotch
    shade = sum(a * _noise(rng, cw, ch, m * per_m) for m, a in ((1.2, 1.0), (0.4, 0.6), (0.15, 0.4)))
    low = (base * (1 - mix) + second * mix) * (1 + 0.08 * shade)[..., None]
    low = np.clip(low + 4.0 * _noise(rng, cw, ch, 0.3 * per_m, channels=3), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(cv2.resize(low, (cw * 8, ch * 8), interpolation=cv2.INTER_CUBIC)[:h, :w])


def _modulate(img: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """``img`` (h, w, 3) uint8 times ``factor`` (h, w), saturated to uint8."""
    f = factor.astype(np.float32)
    return cv2.multiply(img, cv2.merge([f, f, f]), dtype=cv2.CV_8U)


_BASE = {
    "wall": {"sat": (0.03, 0.3), "val": (0.6, 0.9)},
    "floor": {"hue": (0.02, 0.15), "sat": (0.1, 0.5), "val": (0.3, 0.6)},
    "ceiling": {"sat": (0.0, 0.1), "val": (0.75, 0.92)},
}
_DENSITY = {  # per square metre: shapes, texts, panels (posters, rugs, lamps or labels)
    "wall": (14.0, 3.5, 0.5),
    "floor": (12.0, 2.5, 0.08),
    "ceiling": (6.0, 1.5, 0.3),
    "box_side": (16.0, 5.0, 1.5),
    "box_top": (16.0, 5.0, 1.5),
}


def _paint_tile(rng: np.random.Generator, kind: str, tw: int, th: int, base: np.ndarray | None) -> np.ndarray:
    """One face's texture (th, tw, 3) uint8 RGB: ground, then panels, shapes and text on it."""
    if base is None:
        base = _random_colour(rng, **_BASE[kind])
    else:  # the faces of one box share its colour, give or take
        base = np.clip(base * rng.uniform(0.9, 1.1, 3), 0, 255)
    img = _ground(rng, tw, th, base, blotch=rng.uniform(0.05, 0.25))
    area = tw * th / PX_PER_M**2
    n_shapes, n_texts, n_panels = (int(rng.poisson(d * area)) for d in _DENSITY[kind])
    if kind == "wall":
        _place_panels(rng, img, n_panels, (0.3, 1.1), (0.4, 1.2), (_poster, _poster, _whiteboard), (0.6, 2.3))
    elif kind == "floor":
        _place_panels(rng, img, max(n_panels, 1), (0.8, 2.5), (0.8, 2.0), (_rug,), None)
        for _ in range(int(rng.poisson(0.3 * area))):
            _tape_line(rng, img)
    elif kind == "ceiling":
        _place_panels(rng, img, n_panels, (0.3, 1.2), (0.3, 0.6), (_lamp,), None)
    else:
        _place_panels(rng, img, n_panels, (0.1, 0.5), (0.06, 0.35), (_label,), None)
    for _ in range(n_shapes):
        _shape(rng, img)
    for _ in range(n_texts):
        _text(rng, img)
    return img


def _place_panels(
    rng: np.random.Generator, img: np.ndarray, count: int, width_m: tuple[float, float],
    height_m: tuple[float, float], painters: tuple, height_band_m: tuple[float, float] | None,
) -> None:
    """Paste up to ``count`` non-overlapping painted panels; on walls, centred in a height band."""
    th, tw = img.shape[:2]
    placed: list[tuple[int, int, int, int]] = []
    for _ in range(count * 8):
        if len(placed) >= count:
            break
        pw = int(rng.uniform(*width_m) * PX_PER_M)
        ph = int(rng.uniform(*height_m) * PX_PER_M)
        if pw >= tw or ph >= th or pw < 8 or ph < 8:
            continue
        x = int(rng.integers(0, tw - pw))
        if height_band_m is None:
            y = int(rng.integers(0, th - ph))
        else:  # wall tiles run down from the ceiling
            y = int(th - rng.uniform(*height_band_m) * PX_PER_M - ph / 2)
            if y < 0 or y + ph > th:
                continue
        gap = 8  # texels between panels
        if any(x < ax + aw + gap and ax < x + pw + gap and y < ay + ah + gap and ay < y + ph + gap
               for ax, ay, aw, ah in placed):
            continue
        painter = painters[int(rng.integers(len(painters)))]
        img[y:y + ph, x:x + pw] = painter(rng, pw, ph)
        placed.append((x, y, pw, ph))


def _poster(rng: np.random.Generator, pw: int, ph: int) -> np.ndarray:
    """A framed poster: a colourful picture, shapes, a title and lines of small print."""
    img = _ground(rng, pw, ph, _random_colour(rng, sat=(0.2, 0.9), val=(0.3, 1.0)), blotch=0.6)
    for _ in range(int(rng.integers(4, 14))):
        _shape(rng, img, scale=(0.03, 0.25))
    for _ in range(int(rng.integers(1, 4))):
        _text(rng, img, height_m=(0.02, 0.05))
    _text(rng, img, height_m=(0.06, 0.12))
    frame = max(int(rng.uniform(0.01, 0.035) * PX_PER_M), 1)
    colour = (20, 20, 20) if rng.uniform() < 0.5 else (235, 235, 230)
    cv2.rectangle(img, (0, 0), (pw - 1, ph - 1), colour, frame * 2)
    return img


def _whiteboard(rng: np.random.Generator, pw: int, ph: int) -> np.ndarray:
    """A whiteboard: scribbled strokes, boxes and words in marker colours, an aluminium frame."""
    img = _ground(rng, pw, ph, np.array([238.0, 240.0, 236.0]), blotch=0.05)
    markers = ((20, 30, 120), (25, 25, 25), (170, 20, 20), (20, 120, 40))
    for _ in range(int(rng.integers(4, 12))):
        colour = markers[int(rng.integers(len(markers)))]
        steps = rng.normal(0, 0.03 * PX_PER_M, (int(rng.integers(4, 12)), 2)).cumsum(0)
        pts = (steps + [rng.uniform(0, pw), rng.uniform(0, ph)]).astype(np.int32)
        cv2.polylines(img, [pts], False, colour, max(int(0.006 * PX_PER_M), 1), cv2.LINE_AA)
    for _ in range(int(rng.integers(2, 6))):
        _text(rng, img, height_m=(0.03, 0.08), colour=markers[int(rng.integers(len(markers)))])
    for _ in range(int(rng.integers(1, 4))):
        _shape(rng, img, scale=(0.05, 0.2))
    cv2.rectangle(img, (0, 0), (pw - 1, ph - 1), (150, 152, 158), max(int(0.03 * PX_PER_M), 2))
    return img


def _rug(rng: np.random.Generator, pw: int, ph: int) -> np.ndarray:
    """A rug: its own colours, a border and a few motifs."""
    img = _ground(rng, pw, ph, _random_colour(rng, sat=(0.3, 0.8), val=(0.25, 0.8)), blotch=0.4)
    border = max(int(rng.uniform(0.04, 0.12) * PX_PER_M), 2)
    cv2.rectangle(img, (border, border), (pw - border, ph - border), _colour_tuple(rng, val=(0.1, 1.0)),
                  max(border // 2, 1), cv2.LINE_AA)
    for _ in range(int(rng.integers(5, 20))):
        _shape(rng, img, scale=(0.05, 0.4))
    return img


def _lamp(rng: np.random.Generator, pw: int, ph: int) -> np.ndarray:
    """A ceiling lamp or vent: a bright panel with a dark rim and marks on it."""
    img = _ground(rng, pw, ph, np.full(3, rng.uniform(215, 250)), blotch=0.05)
    cv2.rectangle(img, (0, 0), (pw - 1, ph - 1), (60, 60, 65), max(int(0.02 * PX_PER_M), 1) * 2)
    for _ in range(int(rng.integers(2, 7))):
        _shape(rng, img, scale=(0.02, 0.15))
    _text(rng, img, height_m=(0.02, 0.05))
    return img


def _label(rng: np.random.Generator, pw: int, ph: int) -> np.ndarray:
    """A paper label on furniture: a word or number and a barcode-like strip."""
    img = _ground(rng, pw, ph, np.full(3, rng.uniform(200, 250)), blotch=0.05)
    bars = int(rng.integers(5, 25))
    xs = np.sort(rng.uniform(0.05, 0.95, bars)) * pw
    for x, w in zip(xs, rng.uniform(0.5, 3.0, bars)):
        cv2.line(img, (int(x), int(0.65 * ph)), (int(x), int(0.92 * ph)), (15, 15, 15), max(int(w), 1))
    _text(rng, img, height_m=(0.015, 0.05), colour=(20, 20, 20))
    cv2.rectangle(img, (0, 0), (pw - 1, ph - 1), (90, 90, 90), 2)
    return img


def _tape_line(rng: np.random.Generator, img: np.ndarray) -> None:
    """A floor marking: a long taped line in a signal colour."""
    th, tw = img.shape[:2]
    p0 = (int(rng.integers(0, tw)), int(rng.integers(0, th)))
    angle, length = rng.uniform(0, math.pi), rng.uniform(0.5, 2.5) * PX_PER_M
    p1 = (int(p0[0] + length * math.cos(angle)), int(p0[1] + length * math.sin(angle)))
    colour = _colour_tuple(rng, sat=(0.7, 1.0), val=(0.7, 1.0))
    cv2.line(img, p0, p1, colour, max(int(0.05 * PX_PER_M), 1), cv2.LINE_AA)


def _shape(rng: np.random.Generator, img: np.ndarray, scale=(0.02, 0.3)) -> None:
    """One random shape (rectangle, circle, ring, line, polygon or ellipse) in a random colour."""
    th, tw = img.shape[:2]
    size = math.exp(rng.uniform(math.log(scale[0]), math.log(scale[1]))) * PX_PER_M
    cx, cy = rng.uniform(0, tw), rng.uniform(0, th)
    colour = _colour_tuple(rng, sat=(0.0, 1.0), val=(0.05, 1.0))
    thick = max(int(rng.uniform(0.004, 0.02) * PX_PER_M), 1)
    kind = int(rng.integers(6))
    aa = cv2.LINE_AA
    if kind == 0:
        w, h = size * rng.uniform(0.3, 1.0), size * rng.uniform(0.3, 1.0)
        fill = -1 if rng.uniform() < 0.6 else thick
        cv2.rectangle(img, (int(cx - w), int(cy - h)), (int(cx + w), int(cy + h)), colour, fill, aa)
    elif kind == 1:
        cv2.circle(img, (int(cx), int(cy)), max(int(size / 2), 1), colour, -1, aa)
    elif kind == 2:
        cv2.circle(img, (int(cx), int(cy)), max(int(size / 2), 1), colour, thick, aa)
    elif kind == 3:
        a = rng.uniform(0, math.pi)
        dx, dy = size * math.cos(a), size * math.sin(a)
        cv2.line(img, (int(cx - dx), int(cy - dy)), (int(cx + dx), int(cy + dy)), colour, thick, aa)
    elif kind == 4:
        n = int(rng.integers(3, 7))
        angles = np.sort(rng.uniform(0, 2 * math.pi, n))
        radii = size * rng.uniform(0.3, 0.7, n)
        pts = np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], 1).astype(np.int32)
        cv2.fillPoly(img, [pts], colour, aa)
    else:
        axes = (max(int(size * rng.uniform(0.2, 0.6)), 1), max(int(size * rng.uniform(0.1, 0.4)), 1))
        cv2.ellipse(img, (int(cx), int(cy)), axes, rng.uniform(0, 180), 0, 360, colour, -1, aa)


def _text(rng: np.random.Generator, img: np.ndarray, height_m=(0.03, 0.12), colour=None) -> None:
    """A random word, code or number, upright, in a random Hershey font."""
    th, tw = img.shape[:2]
    roll = rng.uniform()
    if roll < 0.45:
        words = str(_WORDS[int(rng.integers(len(_WORDS)))])
    elif roll < 0.75:
        words = f"{_WORDS[int(rng.integers(len(_WORDS)))]}-{int(rng.integers(0, 1000)):03d}"
    else:
        words = f"{rng.uniform(0, 100):.{int(rng.integers(0, 3))}f}"
    font = _FONTS[int(rng.integers(len(_FONTS)))]
    scale = rng.uniform(*height_m) * PX_PER_M / _CAP_HEIGHT[font]
    thickness = max(int(scale * rng.uniform(1.0, 2.5)), 1)
    (w, h), _ = cv2.getTextSize(words, font, scale, thickness)
    x = int(rng.uniform(-0.1 * w, max(tw - 0.9 * w, 1)))
    y = int(rng.uniform(h, max(th, h + 1)))
    if colour is None:
        colour = _colour_tuple(rng, sat=(0.0, 0.9), val=(0.0, 1.0))
    cv2.putText(img, words, (x, y), font, scale, colour, thickness, cv2.LINE_AA)


# --- trajectories ------------------------------------------------------------------------


def camera_path(trajectory: str, frames: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Camera centres (N, 3) and quaternions (N, 4) of ``trajectory`` for the room of ``seed``."""
    check_trajectory(trajectory)
    rng = np.random.default_rng((seed, 2))
    mid = np.array(ROOM_SIZE[:2]) / 2
    loop = _HANDHELD_LOOP if trajectory == "handheld" else _ROBOT_LOOP
    half, radius = np.array(loop["half"]), loop["radius"]
    perimeter = _loop_perimeter(half, radius)
    step = min(loop["step"], perimeter / frames)  # long sequences go round exactly once
    direction = 1.0 if rng.uniform() < 0.5 else -1.0
    s = rng.uniform(0, perimeter) + direction * step * np.arange(frames)
    xy, heading = _rounded_rectangle(s, half, radius)
    if direction < 0:
        heading = heading + math.pi
    t = s / perimeter * 2 * math.pi  # phase of the slow wobbles, one period per loop
    if trajectory == "robot":
        centres = np.column_stack([mid + xy, np.full(frames, ROBOT_HEIGHT)])
        forward = np.column_stack([np.cos(heading), np.sin(heading), np.zeros(frames)])
        rotations = np.stack([look_at_rotation(f) for f in forward])
        return centres, rotmat_to_quat(rotations)

    a = rng.uniform(0, 2 * math.pi, 5)  # phases of the wobbles
    # Facing out of the loop (to its left or right as it runs) films the walls side-on,
    # which gives parallax between the furniture and the walls behind it.
    yaw = heading - direction * math.pi / 2 + math.radians(15) * np.sin(t + a[0])
    pitch = math.radians(-7) + math.radians(7) * np.sin(2 * t + a[1])
    roll = math.radians(8) * np.sin(3 * t + a[2])
    wobble = 0.12 * np.sin(2 * t + a[3])[:, None] * xy / np.linalg.norm(xy, axis=1, keepdims=True)
    z = 1.45 + 0.2 * np.sin(2 * t + a[4])
    centres = np.column_stack([mid + xy + wobble, z])
    forward = np.column_stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    rotations = np.stack([look_at_rotation(f) @ _roll_about_z(r) for f, r in zip(forward, roll)])
    return centres, rotmat_to_quat(rotations)


def _loop_perimeter(half: np.ndarray, radius: float) -> float:
    """Length of the rounded rectangle with half-sizes ``half`` and corner ``radius``."""
    straight = 2 * (half - radius)
    return float(2 * straight.sum() + 2 * math.pi * radius)


def _rounded_rectangle(s: np.ndarray, half: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) at arc length ``s`` anticlockwise round a rounded rectangle, and headings (N,).

    The loop starts at the bottom of its right side; side ``i`` (right, top, left, bottom)
    runs with heading ``(i + 1) * pi / 2`` and is followed by the corner about ``centres[i]``.
    """
    s = np.asarray(s, dtype=np.float64) % _loop_perimeter(half, radius)
    centres = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * (half - radius)
    straight = 2 * (half - radius)
    xy = np.zeros((len(s), 2))
    heading = np.zeros(len(s))
    start = 0.0
    for i in range(4):
        # Later segments overwrite earlier ones, so every s lands on the last that starts before it.
        out = np.array([math.cos(i * math.pi / 2), math.sin(i * math.pi / 2)])
        a, b = centres[i - 1] + radius * out, centres[i] + radius * out
        m = s >= start
        xy[m] = a + (s[m] - start)[:, None] * (b - a) / max(straight[(i + 1) % 2], 1e-12)
        heading[m] = (i + 1) * math.pi / 2
        start += straight[(i + 1) % 2]
        m = s >= start
        phi = i * math.pi / 2 + (s[m] - start) / radius
        xy[m] = centres[i] + radius * np.column_stack([np.cos(phi), np.sin(phi)])
        heading[m] = phi + math.pi / 2
        start += math.pi * radius / 2
    return xy, heading


def _roll_about_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# --- rendering ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Camera:
    """The rays of one pinhole camera through its pixel centres, in the camera frame."""

    K: np.ndarray
    shape: tuple[int, int]  # (H, W)
    rays: np.ndarray  # (3, H, W), scaled to unit z
    length: np.ndarray  # (H, W) their lengths

    @classmethod
    def of(cls, K: np.ndarray, width: int, height: int) -> _Camera:
        u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
        rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)])
        return cls(K, (height, width), rays, np.sqrt((rays**2).sum(0)))

    def windows(self, scene: RoomScene, centre: np.ndarray, R_wc: np.ndarray) -> list:
        """For each box, the pixel rows and columns its image can cover, or None (see :func:`_cast`)."""
        h, w = self.shape
        out = []
        for lo, hi in zip(scene.box_lo, scene.box_hi):
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            cam = (corners - centre) @ R_wc  # rows are R_cw @ (X - C)
            if np.all(cam[:, 2] <= 1e-9):
                out.append(None)  # behind the camera
                continue
            if np.any(cam[:, 2] <= 1e-3):
                out.append(np.s_[:, :])  # straddles the camera plane: no bound from projection
                continue
            uv = cam[:, :2] / cam[:, 2:] * np.diag(self.K)[:2] + self.K[:2, 2]
            c0, r0 = np.maximum(np.floor(uv.min(0) - 0.5).astype(int) - 1, 0)
            c1, r1 = np.minimum(np.ceil(uv.max(0) - 0.5).astype(int) + 2, (w, h))
            out.append(np.s_[r0:r1, c0:c1] if r0 < r1 and c0 < c1 else None)
        return out


def _render_view(
    scene: RoomScene, atlas: _Atlas, camera: _Camera, centre: np.ndarray, R_wc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and z-depth (H, W) float32 mm of one camera pose."""
    r = camera.rays
    d = np.stack([R_wc[i, 0] * r[0] + R_wc[i, 1] * r[1] + R_wc[i, 2] * r[2] for i in range(3)])  # (3, H, W)
    t, face = _cast(scene, centre, d, camera.windows(scene, centre, R_wc))  # t is the z-depth: unit-z rays
    hit = [centre[i] + t * d[i] for i in range(3)]
    x, y = (
        sum(np.take(m[i], face) * hit[i] for i in range(3)) + np.take(m[3], face)
        for m in (atlas.to_texel[:, 0].T, atlas.to_texel[:, 1].T)
    )
    x = np.minimum(np.maximum(x, np.take(atlas.texel_lo[:, 0], face)), np.take(atlas.texel_hi[:, 0], face))
    y = np.minimum(np.maximum(y, np.take(atlas.texel_lo[:, 1], face)), np.take(atlas.texel_hi[:, 1], face))
    # Mip level from the pixel's footprint in texels: z / f metres across, stretched by the
    # obliquity; the square root of the stretch trades a little aliasing for less blur on
    # surfaces seen at a glancing angle.
    n = atlas.faces.normal
    cos = np.abs(np.take(n[:, 0], face) * d[0] + np.take(n[:, 1], face) * d[1] + np.take(n[:, 2], face) * d[2])
    footprint = (PX_PER_M / camera.K[0, 0]) * t * np.sqrt(camera.length / np.maximum(cos, 0.02 * camera.length))
    lod = np.clip(np.log2(footprint), 0, MIP_LEVELS - 1).astype(np.float32)
    x, y = x.astype(np.float32), y.astype(np.float32)
    colour = np.zeros(camera.shape + (3,), np.float32)
    for k, level in enumerate(atlas.levels):
        weight = np.maximum(0.0, 1.0 - np.abs(lod - k))
        if not np.any(weight > 0):
            continue
        sampled = cv2.remap(level, x * 0.5**k, y * 0.5**k, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        colour += weight[..., None] * sampled
    image = np.clip(np.rint(colour), 0, 255).astype(np.uint8)
    return image, (t * 1000.0).astype(np.float32)


def check_trajectory(trajectory) -> None:
    """``capture.room.trajectory``: one of :data:`TRAJECTORIES` (also checked by the sources stage)."""
    if trajectory not in TRAJECTORIES:
        raise PoseregError(f"capture.room.trajectory: expected one of {list(TRAJECTORIES)}, got {trajectory!r}")
