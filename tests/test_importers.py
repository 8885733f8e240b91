"""Importers: each format on a hand-made case with a known answer, the real files in
../shared/data where present, and bad input."""

import ast
import hashlib
import inspect
import json
import textwrap
import re
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from posereg.capture.layout import write_capture
from posereg.capture.importers import FORMATS, IMPORTERS, OPTIONS, associate, import_dataset
from posereg.errors import PoseregError
from posereg.geometry import (axis_angle_quat, look_at_rotation, project, quat_to_rotmat, rotation_error_deg,
                              rotmat_to_quat, world_to_camera_from_pose)

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
PLUS_REAL = {"NwirePhantomFreehand": 97, "fCal_Test_Validation_3NWires": 94, "SpinePhantomFreehand": 21}
TEMPLE = SHARED / "middlebury" / "templeRing"


def imported(path, fmt, *, units=None, every=1, keep_split=False, options=None):
    """:func:`import_dataset` with what a plain import of ``fmt`` takes (params.yaml's capture.folder.units null,
    every 1, keep_split false, no options) unless a test sets one."""
    return import_dataset(path, fmt, units=units, every=every, keep_split=keep_split, options=options)


def _png(path: Path, value: int = 128, size=(24, 32)) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    img = np.full((*size, 3), value, np.uint8)
    img[0, 0] = (value + 1) % 256  # not uniform
    assert cv2.imwrite(str(path), img)


def _same_rotation(q1, q2, tol_deg=1e-4):
    assert rotation_error_deg(np.asarray(q1), np.asarray(q2)).max() < tol_deg


def _pose(k: int):
    """A camera pose (C, q_wc) looking roughly at the origin, different for each k."""
    centre = np.array([1.0 + k, -2.0 + 0.5 * k, 1.5])
    return centre, rotmat_to_quat(look_at_rotation(-centre + [0.1 * k, 0, 0]))


def _snapshot(folder: Path) -> dict:
    return {p: hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------------------ plus


def _homog(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _write_mha(path: Path, frames: list[dict], images: np.ndarray, compressed: bool) -> None:
    n, h, w = images.shape
    data = zlib.compress(images.tobytes()) if compressed else images.tobytes()
    lines = ["ObjectType = Image", "NDims = 3", "BinaryData = True", f"CompressedData = {compressed}",
             f"DimSize = {w} {h} {n}", "ElementType = MET_UCHAR", "UltrasoundImageOrientation = MFA"]
    if compressed:
        lines.append(f"CompressedDataSize = {len(data)}")
    for i, f in enumerate(frames):
        for key, value in f.items():
            if isinstance(value, np.ndarray):
                value = " ".join(f"{x:.10g}" for x in value.ravel())
            lines.append(f"Seq_Frame{i:04d}_{key} = {value}")
    lines.append("ElementDataFile = LOCAL")
    path.write_bytes(("\n".join(lines) + "\n").encode() + data)


PROBE_IN_REF = [  # known probe poses in the reference frame, mm
    _homog(quat_to_rotmat(axis_angle_quat([0, 0, 1], 0.3)), [10.0, 20.0, 30.0]),
    _homog(quat_to_rotmat(axis_angle_quat([1, 1, 0], -0.7)), [-5.0, 0.0, 12.5]),
    _homog(np.eye(3), [1.0, 2.0, 3.0]),
]
REF_TO_TRACKER = _homog(quat_to_rotmat(axis_angle_quat([0, 1, 1], 1.1)), [100.0, -50.0, -1900.0])


def _plus_case(tmp_path, compressed, scale=1.0):
    images = np.arange(3 * 6 * 8, dtype=np.uint8).reshape(3, 6, 8)
    frames = []
    for i, P in enumerate(PROBE_IN_REF):
        probe = REF_TO_TRACKER @ P
        probe[:3, :3] *= scale  # a probe transform that carries image scaling
        frames.append({
            "ProbeToTrackerTransform": probe, "ProbeToTrackerTransformStatus": "INVALID" if i == 1 else "OK",
            "ReferenceToTrackerTransform": REF_TO_TRACKER, "ReferenceToTrackerTransformStatus": "OK",
            "Timestamp": f"{10 + 0.1 * i:.6f}", "ImageStatus": "OK",
        })
    path = tmp_path / "scan.igs.mha"
    _write_mha(path, frames, images, compressed)
    return path, images


@pytest.mark.parametrize("compressed", [True, False])
def test_plus_known_poses_and_invalid_frame(tmp_path, compressed):
    path, images = _plus_case(tmp_path, compressed)
    cap = imported(path, "plus")
    assert cap.info["dropped_invalid"] == 1 and cap.info["frames_listed"] == 3
    assert cap.info["units"] == "mm" and cap.info["labels"] == "known" and cap.K is None
    assert cap.names == ["scan_0000.png", "scan_0002.png"]
    for j, i in enumerate([0, 2]):
        np.testing.assert_allclose(cap.centres[j], PROBE_IN_REF[i][:3, 3], atol=1e-6)
        _same_rotation(cap.quats[j], rotmat_to_quat(PROBE_IN_REF[i][:3, :3]), 1e-5)
        np.testing.assert_array_equal(cap.images[j], images[i])
    assert cap.images[0].ndim == 2 and cap.images[0].dtype == np.uint8
    np.testing.assert_allclose(cap.extra_columns["timestamp"], [10.0, 10.2])


def test_plus_scaled_probe_units_and_options(tmp_path):
    path, _ = _plus_case(tmp_path, True, scale=0.2)  # scale survives only in the rotation part
    cap = imported(path, "plus", units="cm")
    assert cap.info["units"] == "cm" and cap.info["max_scale_deviation"] == pytest.approx(0.8)
    np.testing.assert_allclose(cap.centres[0], PROBE_IN_REF[0][:3, 3] / 10, atol=1e-7)
    _same_rotation(cap.quats[0], rotmat_to_quat(PROBE_IN_REF[0][:3, :3]), 1e-5)
    # probe relative to the tracker itself, under a configurable name
    cap = imported(path, "plus", options={"probe_transform": "ReferenceToTracker", "reference_transform": None})
    assert cap.info["dropped_invalid"] == 0
    np.testing.assert_allclose(cap.centres, np.tile(REF_TO_TRACKER[:3, 3], (3, 1)), atol=1e-6)
    with pytest.raises(PoseregError, match="StylusToTrackerTransform.*ProbeToTracker, ReferenceToTracker"):
        imported(path, "plus", options={"probe_transform": "StylusToTracker"})


def test_plus_bad_files(tmp_path):
    path, _ = _plus_case(tmp_path, False)
    truncated = tmp_path / "short.igs.mha"
    truncated.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(PoseregError, match="short.igs.mha.*needs 144"):
        imported(truncated, "plus")
    text = path.read_bytes().replace(b"CompressedData = False", b"CompressedData = True")
    (tmp_path / "notzlib.igs.mha").write_bytes(text)
    with pytest.raises(PoseregError, match="not zlib"):
        imported(tmp_path / "notzlib.igs.mha", "plus")
    (tmp_path / "junk.igs.mha").write_bytes(b"\x89PNG\x00\x01")
    with pytest.raises(PoseregError, match="junk.igs.mha.*not a MetaImage"):
        imported(tmp_path / "junk.igs.mha", "plus")
    (tmp_path / "z").mkdir()
    packed, _ = _plus_case(tmp_path / "z", True)
    size = re.search(rb"CompressedDataSize = (\d+)", packed.read_bytes()).group(1)
    (tmp_path / "size.igs.mha").write_bytes(packed.read_bytes().replace(
        b"CompressedDataSize = " + size, b"CompressedDataSize = " + str(int(size) + 7).encode()))
    with pytest.raises(PoseregError, match=f"size.igs.mha: CompressedDataSize = {int(size) + 7} but the file holds {int(size)}"):
        imported(tmp_path / "size.igs.mha", "plus")
    key = b"Seq_Frame0000_ProbeToTrackerTransform = "
    bad = path.read_bytes().replace(key, key + b"nan ")
    (tmp_path / "nan.igs.mha").write_bytes(bad)
    with pytest.raises(PoseregError, match="Seq_Frame0000_ProbeToTrackerTransform: expected 16 finite"):
        imported(tmp_path / "nan.igs.mha", "plus")


@pytest.mark.skipif(not (SHARED / "plus").is_dir(), reason="../shared/data absent")
@pytest.mark.parametrize("stem", sorted(PLUS_REAL))
def test_plus_real_files(stem):
    cap = imported(SHARED / "plus" / f"{stem}.igs.mha", "plus")
    assert len(cap.images) == PLUS_REAL[stem] and cap.info["dropped_invalid"] == 0
    assert cap.images[0].shape == (616, 820)
    assert np.isfinite(cap.centres).all() and np.isfinite(cap.quats).all()
    assert np.abs(cap.centres).max() < 500  # mm, probe within half a metre of the reference
    assert np.ptp(cap.centres, axis=0).max() > 1  # the probe moved, by millimetres to centimetres
    assert cap.info["max_scale_deviation"] < 1e-4  # these probe transforms are rigid already
    assert np.all(np.diff(cap.extra_columns["timestamp"]) > 0)


@pytest.mark.skipif(not (SHARED / "plus").is_dir(), reason="../shared/data absent")
def test_plus_real_invalid_transform_dropped():
    # NwirePhantomFreehand's stylus is INVALID in every frame: all dropped, and said so
    with pytest.raises(PoseregError, match="no frames.*'dropped_invalid': 97"):
        imported(SHARED / "plus" / "NwirePhantomFreehand.igs.mha", "plus",
                       options={"probe_transform": "StylusToTracker"})


# ------------------------------------------------------------------------- cambridge


def _cambridge_case(tmp_path):
    root = tmp_path / "Shop"
    rows = {"train": [], "test": []}
    for k, (split, name) in enumerate([("train", "seq1/frame00001.png"), ("train", "seq1/frame00002.png"),
                                       ("test", "seq2/frame00001.png")]):
        _png(root / name, 10 * k)
        centre, q_wc = _pose(k)
        q_cw = rotmat_to_quat(quat_to_rotmat(q_wc).T)  # the file holds world-to-camera
        if k == 1:
            q_cw = -q_cw  # either sign of the quaternion is the same rotation
        rows[split].append(f"{name} " + " ".join(f"{x:.12f}" for x in [*centre, *q_cw]))
    for split, lines in rows.items():
        (root / f"dataset_{split}.txt").write_text(
            "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n" + "\n".join(lines) + "\n")
    return root


def test_cambridge_convention_and_split(tmp_path):
    root = _cambridge_case(tmp_path)
    before = _snapshot(root)
    cap = imported(root, "cambridge", keep_split=True)
    assert _snapshot(root) == before  # input never modified
    assert cap.names == ["seq1_frame00001.png", "seq1_frame00002.png", "seq2_frame00001.png"]
    assert cap.split == ["train", "train", "test"] and list(cap.sequences) == [0, 0, 1]
    for k in range(3):
        centre, q_wc = _pose(k)
        np.testing.assert_allclose(cap.centres[k], centre, atol=1e-9)
        _same_rotation(cap.quats[k], q_wc)
        assert cap.quats[k][0] >= 0
        # the camera looks at (about) the origin: it projects near the image centre, in front
        R_cw, t_cw = world_to_camera_from_pose(cap.centres[k], cap.quats[k])
        assert (R_cw @ np.zeros(3) + t_cw)[2] > 0
    assert imported(root, "cambridge").split is None


@pytest.mark.parametrize("row, message", [
    ("seq1/frame00001.png 0 0 0 0 0 0 0", "row 4: zero quaternion"),
    ("seq1/frame00001.png 0 nan 0 1 0 0 0", "row 4: non-finite"),
    ("seq1/frame00001.png 0 0 0 1 0 0", "row 4: expected 'image X Y Z W P Q R'"),
    ("seq1/missing.png 0 0 0 1 0 0 0", "row 4: image 'seq1/missing.png' not found"),
    ("../../x.png 0 0 0 1 0 0 0", "row 4: '../../x.png': path escapes"),
    ("/etc/passwd 0 0 0 1 0 0 0", "row 4: '/etc/passwd': path escapes"),
    ("seq1/frame00001.png 0 0 0 1 0 0 0\nseq1/frame00001.png 0 0 0 1 0 0 0", "row 5: duplicate image name"),
])
def test_cambridge_bad_rows(tmp_path, row, message):
    _png(tmp_path / "seq1" / "frame00001.png")
    (tmp_path / "dataset_train.txt").write_text("a\nb\n\n" + row + "\n")
    with pytest.raises(PoseregError, match=message):
        imported(tmp_path, "cambridge")


@pytest.mark.parametrize("header", ["Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n", ""])
def test_cambridge_with_or_without_its_header_lines(tmp_path, header):
    rows = []
    for k in range(4):
        _png(tmp_path / f"f{k}.png")
        centre, q_wc = _pose(k)
        q_cw = rotmat_to_quat(quat_to_rotmat(q_wc).T)
        rows.append(f"f{k}.png " + " ".join(f"{x:.12f}" for x in [*centre, *q_cw]))
    (tmp_path / "dataset_train.txt").write_text(header + "\n".join(rows) + "\n")
    cap = imported(tmp_path, "cambridge")
    assert cap.names == [f"f{k}.png" for k in range(4)]  # no frame taken for a header line
    np.testing.assert_allclose(cap.centres[0], _pose(0)[0], atol=1e-9)


# --------------------------------------------------------------------------- 7scenes


def test_7scenes_poses_split_depth(tmp_path):
    for s, seq in enumerate(["seq-01", "seq-02"]):
        for i in range(2):
            stem = tmp_path / seq / f"frame-{i:06d}"
            _png(Path(f"{stem}.color.png"), 50 * s + i)
            centre, q = _pose(2 * s + i)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = quat_to_rotmat(q), centre
            np.savetxt(f"{stem}.pose.txt", T, fmt="%.10e", delimiter="\t")
            depth = np.full((24, 32), 1500, np.uint16)
            depth[0, :5] = 65535
            cv2.imwrite(f"{stem}.depth.png", depth)
    (tmp_path / "TrainSplit.txt").write_text("sequence1\n")
    (tmp_path / "TestSplit.txt").write_text("sequence2\n")
    cap = imported(tmp_path, "7scenes", keep_split=True, units="cm")
    assert cap.names[:2] == ["seq-01_frame-000000.png", "seq-01_frame-000001.png"]
    assert cap.split == ["train", "train", "test", "test"] and list(cap.sequences) == [0, 0, 1, 1]
    for k in range(4):
        centre, q = _pose(k)
        np.testing.assert_allclose(cap.centres[k], centre * 100, atol=1e-6)
        _same_rotation(cap.quats[k], q, 1e-5)
    np.testing.assert_allclose(cap.K, [[585, 0, 320], [0, 585, 240], [0, 0, 1]])
    assert cap.depths_mm[0][0, 0] == 0 and cap.depths_mm[0][5, 5] == 1500  # 65535 = no depth
    sub = imported(tmp_path, "7scenes", every=2)
    assert sub.names == ["seq-01_frame-000000.png", "seq-02_frame-000000.png"]


def test_7scenes_bad_pose(tmp_path):
    _png(tmp_path / "seq-01" / "frame-000000.color.png")
    (tmp_path / "seq-01" / "frame-000000.pose.txt").write_text("1 0 0 inf\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    with pytest.raises(PoseregError, match="frame-000000.pose.txt: non-finite"):
        imported(tmp_path, "7scenes")
    (tmp_path / "seq-01" / "frame-000000.pose.txt").unlink()
    with pytest.raises(PoseregError, match="frame-000000.pose.txt: file not found"):
        imported(tmp_path, "7scenes")


# ------------------------------------------------------------------------------- tum


def test_tum_association_and_dropped(tmp_path):
    rgb_t = [1.000, 1.033, 1.066, 1.500]  # the last has no ground truth within 0.02 s
    lines = ["# color images", "# timestamp filename"]
    for t in rgb_t:
        _png(tmp_path / "rgb" / f"{t:.6f}.png")
        lines.append(f"{t:.6f} rgb/{t:.6f}.png")
    (tmp_path / "rgb.txt").write_text("\n".join(lines) + "\n")
    gt_t = [0.990, 1.005, 1.030, 1.080, 1.600]
    gt = ["# ground truth trajectory", "# timestamp tx ty tz qx qy qz qw"]
    for k, t in enumerate(gt_t):
        q = axis_angle_quat([0, 0, 1], 0.1 * k)  # w x y z
        gt.append(f"{t:.4f} {k} {2 * k} {3 * k} {q[1]:.12f} {q[2]:.12f} {q[3]:.12f} {q[0]:.12f}")
    (tmp_path / "groundtruth.txt").write_text("\n".join(gt) + "\n")
    cap = imported(tmp_path, "tum")
    # 1.000 -> 1.005 (0.005 beats 0.010), 1.033 -> 1.030, 1.066 -> 1.080 (0.014), 1.500 none
    assert cap.info["dropped_no_match"] == 1 and cap.info["frames_listed"] == 4
    np.testing.assert_allclose(cap.extra_columns["timestamp_groundtruth"], [1.005, 1.030, 1.080])
    np.testing.assert_allclose(cap.centres[:, 0], [1, 2, 3])
    _same_rotation(cap.quats[2], axis_angle_quat([0, 0, 1], 0.3))
    assert cap.names[0] == "rgb_1.000000.png"
    assert imported(tmp_path, "tum", options={"max_difference": 0.004}).info["dropped_no_match"] == 3


def test_associate_is_one_to_one():
    pairs = associate(np.array([1.0, 1.001]), np.array([1.0005]), 0.02)
    assert pairs == [(0, 0)]  # the ground truth is taken once, by the closer image (tie: first)


# ------------------------------------------------------------------------ middlebury

K_CAL = np.array([[60.0, 0, 30.0], [0, 62.0, 25.0], [0, 0, 1]])  # calibrated frame 64 x 48
WORLD_POINT = np.array([0.02, -0.01, 0.0])


def _middlebury_case(tmp_path, views, ang=True):
    """views: (name, latitude, how the stored image is turned from its calibrated frame)."""
    par, angs = [str(len(views))], []
    for k, (name, lat, turn) in enumerate(views):
        centre, q = _pose(k)
        centre = centre / 10
        q = rotmat_to_quat(look_at_rotation(-centre))
        R_cw, t_cw = world_to_camera_from_pose(centre, q)
        uv = project(K_CAL, centre, q, WORLD_POINT[None])[0]
        img = np.zeros((48, 64, 3), np.uint8)
        img[int(uv[1]), int(uv[0])] = 255  # a dot where the calibration sees the point
        if turn:
            img = cv2.rotate(img, cv2.ROTATE_90_COUNTERCLOCKWISE if turn == "ccw" else cv2.ROTATE_90_CLOCKWISE)
        cv2.imwrite(str(tmp_path / name), img)
        par.append(name + " " + " ".join(f"{x:.15g}" for x in [*K_CAL.ravel(), *R_cw.ravel(), *t_cw]))
        angs.append(f"{lat} {10 * k} {name}")
    (tmp_path / "obj_par.txt").write_text("\n".join(par) + "\n")
    if ang:
        (tmp_path / "obj_ang.txt").write_text("\n".join(angs) + "\n")


def test_middlebury_turned_views(tmp_path):
    _middlebury_case(tmp_path, [("v1.png", -80, "ccw"), ("v2.png", -80, "ccw"), ("v3.png", 80, "cw")])
    cap = imported(tmp_path, "middlebury")
    assert cap.info["turned_ccw"] == 2 and cap.info["turned_cw"] == 1
    assert cap.info["labels"] == "known" and cap.info["pose_origin"] == "the calibration of the multi-view set"
    assert cap.images[0].shape == (64, 48, 3)
    for k, img in enumerate(cap.images):
        K = np.array([[cap.extra_columns["fx"][k], 0, cap.extra_columns["cx"][k]],
                      [0, cap.extra_columns["fy"][k], cap.extra_columns["cy"][k]], [0, 0, 1]])
        uv = project(K, cap.centres[k], cap.quats[k], WORLD_POINT[None])[0]
        row, col = np.unravel_index(np.argmax(img[..., 0]), img.shape[:2])
        assert abs(uv[0] - (col + 0.5)) <= 0.5 + 1e-9 and abs(uv[1] - (row + 0.5)) <= 0.5 + 1e-9
    np.testing.assert_allclose(cap.K, [[62, 0, 25], [0, 60, 64 - 30], [0, 0, 1]])  # most common: ccw


def test_middlebury_unturned_and_without_ang(tmp_path):
    _middlebury_case(tmp_path, [("v1.png", 80, None), ("v2.png", -80, None)], ang=False)
    cap = imported(tmp_path, "middlebury")
    np.testing.assert_allclose(cap.K, K_CAL)
    assert cap.extra_columns.get("fx") is None and cap.info["turned_ccw"] == 0
    for name in ("v1.png", "v2.png"):  # both turned, and no _ang.txt to say which way
        cv2.imwrite(str(tmp_path / name), cv2.rotate(cv2.imread(str(tmp_path / name)), cv2.ROTATE_90_CLOCKWISE))
    with pytest.raises(PoseregError, match="row 2: v1.png is 48x64 but its calibration is for a 64x48"):
        imported(tmp_path, "middlebury")
    assert imported(tmp_path, "middlebury", options={"turn": "cw"}).info["turned_cw"] == 2


@pytest.mark.skipif(not TEMPLE.is_dir(), reason="../shared/data absent")
def test_middlebury_real_temple_ring():
    cap = imported(TEMPLE, "middlebury")
    assert len(cap.images) == 47 and cap.info["turned_ccw"] == 31 and cap.info["turned_cw"] == 16
    assert cap.images[0].shape == (640, 480, 3)
    # the point every optical axis passes closest to (the object), least squares
    A, b = np.zeros((3, 3)), np.zeros(3)
    for centre, q in zip(cap.centres, cap.quats):
        d = quat_to_rotmat(q)[:, 2]
        P = np.eye(3) - np.outer(d, d)
        A, b = A + P, b + P @ centre
    target = np.linalg.solve(A, b)
    lo, hi = np.array([-0.023121, -0.038009, -0.091940]), np.array([0.078626, 0.121636, -0.017395])  # README
    assert np.all(target > lo) and np.all(target < hi)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    flip = np.diag([-1.0, -1.0, 1.0])  # the opposite 90° turn: the image plane rotated a further 180°
    for k, img in enumerate(cap.images):
        K = np.array([[cap.extra_columns["fx"][k], 0, cap.extra_columns["cx"][k]],
                      [0, cap.extra_columns["fy"][k], cap.extra_columns["cy"][k]], [0, 0, 1]])
        u, v = project(K, cap.centres[k], cap.quats[k], target[None])[0]
        assert 0.3 * 480 < u < 0.7 * 480 and 0.3 * 640 < v < 0.7 * 640, cap.names[k]
        # the object's bounding box, projected, covers more of the bright object than the other turn's
        fg = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) > 40
        R_wc = quat_to_rotmat(cap.quats[k])
        cover = []
        for R in (R_wc, R_wc @ flip):
            Kc = K if R is R_wc else np.array([[K[0, 0], 0, 480 - K[0, 2]], [0, K[1, 1], 640 - K[1, 2]], [0, 0, 1]])
            uv = project(Kc, cap.centres[k], rotmat_to_quat(R), corners)
            mask = np.zeros(fg.shape, np.uint8)
            cv2.fillConvexPoly(mask, cv2.convexHull(uv.astype(np.int32)), 1)
            cover.append((fg & (mask > 0)).sum() / fg.sum())
        assert cover[0] > cover[1] and cover[0] > 0.85, (cap.names[k], cover)


# ---------------------------------------------------------------------------- colmap


def _colmap_case(tmp_path):
    model = tmp_path / "sparse" / "0"
    model.mkdir(parents=True)
    (model / "cameras.txt").write_text("# cams\n1 PINHOLE 32 24 30 31 16 12\n2 SIMPLE_PINHOLE 32 24 40 16 12\n")
    lines = ["# images"]
    for k in range(2):
        centre, q = _pose(k)
        R_cw, t_cw = world_to_camera_from_pose(centre, q)
        q_cw = rotmat_to_quat(R_cw)  # COLMAP text: QW QX QY QZ of world-to-camera
        lines += [f"{k + 1} " + " ".join(f"{x:.15g}" for x in [*q_cw, *t_cw]) + f" {k + 1} f{k}.png", ""]
        _png(tmp_path / "images" / f"f{k}.png", 30 * k)
    (model / "images.txt").write_text("\n".join(lines) + "\n")
    (model / "points3D.txt").write_text("")
    return model


@pytest.mark.parametrize("binary", [False, True])
def test_colmap_model(tmp_path, binary):
    model = _colmap_case(tmp_path)
    if binary:
        import pycolmap

        rec = pycolmap.Reconstruction(str(model))
        for name in ("cameras.txt", "images.txt", "points3D.txt"):
            (model / name).unlink()
        rec.write_binary(str(model))
    cap = imported(model, "colmap")
    assert cap.names == ["f0.png", "f1.png"] and cap.info["labels"] == "known"
    for k in range(2):
        centre, q = _pose(k)
        np.testing.assert_allclose(cap.centres[k], centre, atol=1e-9)
        _same_rotation(cap.quats[k], q)
    np.testing.assert_allclose(cap.extra_columns["fx"], [30, 40])
    np.testing.assert_allclose(cap.extra_columns["fy"], [31, 40])


def test_colmap_bad(tmp_path):
    with pytest.raises(PoseregError, match="no cameras.bin or cameras.txt"):
        imported(tmp_path, "colmap")
    model = _colmap_case(tmp_path)
    (tmp_path / "images" / "f1.png").unlink()
    with pytest.raises(PoseregError, match=r"image 2 \(f1.png\): image 'f1.png' not found"):
        imported(model, "colmap")


# ------------------------------------------------------------------------------ nerf


def _nerf_frames(tmp_path, split, n):
    frames = []
    for k in range(n):
        name = f"{split}/r_{k}"
        _png(tmp_path / f"{name}.png", 20 * k, size=(40, 40))
        M = np.eye(4)
        M[:3, 3] = [0.0, 0.0, 4.0 + k]  # OpenGL camera at z = 4 looking down -z at the origin
        frames.append({"file_path": f"./{name}", "transform_matrix": M.tolist()})
    return frames


def test_nerf_axis_flip_and_focal(tmp_path):
    angle = 2 * np.arctan(20 / 50)  # fx = 50 for 40 px
    meta = {"camera_angle_x": angle, "frames": _nerf_frames(tmp_path, "all", 2)}
    (tmp_path / "transforms.json").write_text(json.dumps(meta))
    cap = imported(tmp_path, "nerf")
    np.testing.assert_allclose(cap.K, [[50, 0, 20], [0, 50, 20], [0, 0, 1]])
    _same_rotation(cap.quats[0], [0, 1, 0, 0])  # OpenCV axes: 180° about x
    np.testing.assert_allclose(cap.centres[1], [0, 0, 5])
    uv = project(cap.K, cap.centres[0], cap.quats[0], np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0]]))
    np.testing.assert_allclose(uv[0], [20, 20])  # the origin, dead ahead
    assert uv[1][1] < 20 and uv[2][0] > 20  # world up is image up, world right is image right
    assert cap.names == ["all_r_0.png", "all_r_1.png"] and cap.split is None


def test_nerf_splits(tmp_path):
    for split, n in (("train", 2), ("val", 1), ("test", 1)):
        (tmp_path / f"transforms_{split}.json").write_text(
            json.dumps({"camera_angle_x": 0.8, "frames": _nerf_frames(tmp_path, split, n)}))
    cap = imported(tmp_path, "nerf", keep_split=True)
    assert cap.split == ["train", "train", "train", "test"]  # val views train
    bad = {"camera_angle_x": 0.8, "frames": [{"file_path": "./train/r_0", "transform_matrix": [[1, 0], [0, 1]]}]}
    (tmp_path / "transforms_train.json").write_text(json.dumps(bad))
    with pytest.raises(PoseregError, match=r"transforms_train.json: frames\[0\]: transform_matrix is not a 4x4"):
        imported(tmp_path, "nerf")


# ------------------------------------------------------------------------------- csv


def test_csv_import_and_units(tmp_path):
    _png(tmp_path / "a.png")
    _png(tmp_path / "sub" / "b.png")
    (tmp_path / "poses.csv").write_text("image,tx,ty,tz,qw,qx,qy,qz\na.png,1,2,3,2,0,0,0\nsub/b.png,4,5,6,0,0,0,-1\n")
    with pytest.raises(PoseregError, match="needs units"):
        imported(tmp_path / "poses.csv", "csv")
    cap = imported(tmp_path / "poses.csv", "csv", units="cm")
    assert cap.info["units"] == "cm" and cap.names == ["a.png", "sub_b.png"] and cap.K is None
    np.testing.assert_allclose(cap.quats[0], [1, 0, 0, 0])
    _same_rotation(cap.quats[1], [0, 0, 0, 1])
    np.testing.assert_allclose(cap.centres[1], [4, 5, 6])


def test_a_csv_with_a_header_and_no_rows_names_the_file(tmp_path):
    (tmp_path / "poses.csv").write_text("image,tx,ty,tz,qw,qx,qy,qz\n")
    with pytest.raises(PoseregError, match=r"poses.csv: no frames to import as csv"):
        imported(tmp_path / "poses.csv", "csv", units="m")


@pytest.mark.parametrize("body, message", [
    ("image,tx,ty,tz,qw,qx,qy\na.png,1,2,3,1,0,0", "missing columns \\['qz'\\]"),
    ("image,tx,ty,tz,qw,qx,qy,qz\na.png,1,nan,3,1,0,0,0", "row 2 \\(a.png\\).*not finite"),
    ("image,tx,ty,tz,qw,qx,qy,qz\na.png,1,2,3,0,0,0,0", "row 2 \\(a.png\\).*zero quaternion"),
    ("image,tx,ty,tz,qw,qx,qy,qz\na.png,1,2,3,1,0,0,0\na.png,1,2,3,1,0,0,0", "row 3: duplicate image name"),
    ("image,tx,ty,tz,qw,qx,qy,qz\n../../x.png,1,2,3,1,0,0,0", "row 2: '../../x.png': path escapes"),
    ("image,tx,ty,tz,qw,qx,qy,qz\nb.png,1,2,3,1,0,0,0", "row 2: image 'b.png' not found"),
    ("image,tx,ty,tz,qw,qx,qy,qz\nbroken.png,1,2,3,1,0,0,0", "broken.png: not a readable image"),
])
def test_csv_bad_input(tmp_path, body, message):
    _png(tmp_path / "a.png")
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    (tmp_path / "poses.csv").write_text(body + "\n")
    with pytest.raises(PoseregError, match=message):
        imported(tmp_path / "poses.csv", "csv", units="m")


# --------------------------------------------------------------------- images, video


def test_images_folder_without_poses(tmp_path):
    for i in range(3):
        _png(tmp_path / f"img{i}.jpg" if i == 2 else tmp_path / f"img{i}.png", 40 * i)
    (tmp_path / "notes.txt").write_text("not an image")
    cap = imported(tmp_path, "images")
    assert cap.names == ["img0.png", "img1.png", "img2.png"] and cap.info["labels"] == "sfm"
    assert np.isnan(cap.centres).all() and np.isnan(cap.quats).all()
    np.testing.assert_allclose(cap.K[0, 0], 16 / np.tan(np.radians(30)))  # 60° across 32 px
    np.testing.assert_allclose(imported(tmp_path, "images", options={"fov_deg": 90}).K, [[16, 0, 16], [0, 16, 12],
                                                                                         [0, 0, 1]])
    with pytest.raises(PoseregError, match=r"^capture.folder.options.fov_deg: expected a horizontal field of view in "
                                           r"\(0, 180\) degrees, got 180"):
        imported(tmp_path, "images", options={"fov_deg": 180})
    cap = imported(tmp_path, "images", options={"fx": 20, "fy": 21, "cx": 16, "cy": 12})
    np.testing.assert_allclose(cap.K, [[20, 0, 16], [0, 21, 12], [0, 0, 1]])
    with pytest.raises(PoseregError, match="missing \\['cx', 'cy'\\]"):
        imported(tmp_path, "images", options={"fx": 20, "fy": 21})
    (tmp_path / "camera.json").write_text(json.dumps({"model": "PINHOLE", "width": 32, "height": 24,
                                                     "fx": 25, "fy": 25, "cx": 16, "cy": 12}))
    assert imported(tmp_path, "images").K[0, 0] == 25
    _png(tmp_path / "img9.png", size=(10, 10))
    with pytest.raises(PoseregError, match="img9.png: image is 10x10 but the first is 32x24"):
        imported(tmp_path, "images")


def test_video_every(tmp_path):
    writer = cv2.VideoWriter(str(tmp_path / "clip.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 24))
    for i in range(7):
        writer.write(np.full((24, 32, 3), 30 * i, np.uint8))
    writer.release()
    cap = imported(tmp_path / "clip.avi", "video", every=3)
    assert cap.names == ["frame_000000.png", "frame_000003.png", "frame_000006.png"]
    assert cap.info["source"] == "video" and cap.info["frames_listed"] == 7 and cap.info["labels"] == "sfm"
    np.testing.assert_allclose(cap.extra_columns["timestamp"], [0.0, 0.3, 0.6], atol=1e-6)
    assert abs(cap.images[1].mean() - 90) < 3
    (tmp_path / "fake.mp4").write_bytes(b"not a video")
    with pytest.raises(PoseregError, match="fake.mp4"):
        imported(tmp_path / "fake.mp4", "video")


# ------------------------------------------------------------------------ arguments


def test_bad_arguments(tmp_path):
    with pytest.raises(PoseregError, match="format: unknown import format 'kitti'; expected one of plus, cambridge, 7scenes"):
        imported(tmp_path, "kitti")
    with pytest.raises(PoseregError, match="units 'inch'"):
        imported(tmp_path, "images", units="inch")
    with pytest.raises(PoseregError, match="every: expected an integer >= 1"):
        imported(tmp_path, "images", every=0)
    with pytest.raises(PoseregError, match="unknown key\\(s\\) \\['fov'\\] for format 'images'"):
        imported(tmp_path, "images", options={"fov": 50})
    with pytest.raises(PoseregError, match="nowhere: not found"):
        imported(tmp_path / "nowhere", "tum")
    with pytest.raises(PoseregError, match="rgb.txt: file not found"):
        imported(tmp_path, "tum")
    assert len(FORMATS) == 11


def _options_read(reader) -> set[str]:
    """The option keys ``reader`` reads: ``opts.get``/``opts.number`` of a literal key, ``opts.intrinsics()`` or
    ``_intrinsics(src, opts, ...)`` (fx fy cx cy); any other use of ``opts`` fails, as the test could not see it."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(reader)))
    keys: set[str] = set()
    handled: set[int] = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and func.value.id == "opts":
            handled.add(id(func.value))
            if func.attr == "intrinsics":
                keys |= {"fx", "fy", "cx", "cy"}
            else:
                assert func.attr in ("get", "number"), f"{reader.__name__}: opts.{func.attr}()"
                assert isinstance(node.args[0], ast.Constant), f"{reader.__name__}: opts.{func.attr} of a non-literal"
                keys.add(node.args[0].value)
        for arg in node.args:
            if isinstance(arg, ast.Name) and arg.id == "opts":
                assert isinstance(func, ast.Name) and func.id == "_intrinsics", \
                    f"{reader.__name__}: opts passed to {ast.unparse(func)}, which this test does not read"
                handled.add(id(arg))
                keys |= {"fx", "fy", "cx", "cy"}
    args = tree.body[0].args.args
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id == "opts" and id(node) not in handled:
            raise AssertionError(f"{reader.__name__}: opts used as {ast.unparse(node)} at line {node.lineno}")
    assert [a.arg for a in args] == ["path", "opts", "every"], reader.__name__
    return keys


def test_each_format_is_registered_once_with_the_options_its_reader_reads(tmp_path):
    assert FORMATS == ("plus", "cambridge", "7scenes", "tum", "middlebury", "strecha", "colmap", "nerf", "csv", "images",
                       "video")
    assert tuple(IMPORTERS) == FORMATS and tuple(OPTIONS) == FORMATS
    for name in FORMATS:
        importer = IMPORTERS.entry(name)
        assert importer.name == name and callable(importer.obj) and OPTIONS[name] == importer.options
        assert len(set(importer.options)) == len(importer.options), name
        assert set(importer.options) == _options_read(importer.obj), name  # declared == read
        allowed = ", ".join(importer.options) or "none"
        with pytest.raises(PoseregError, match=re.escape(f"unknown key(s) ['typo'] for format {name!r}; "
                                                         f"allowed: {allowed}")):
            imported(tmp_path, name, units="m", options={"typo": 1})


def test_write_capture_of_an_import(tmp_path):
    path, _ = _plus_case(tmp_path, True)
    info = write_capture(tmp_path / "raw", imported(path, "plus"), seed=0)
    assert info["frames"] == 2 and info["channels"] == 1 and info["dropped_invalid"] == 1
    assert not (tmp_path / "raw" / "camera.json").exists()
    assert (tmp_path / "raw" / "frames" / "scan_0002.png").is_file()
    table = (tmp_path / "raw" / "capture.csv").read_text().splitlines()
    assert table[0].startswith("image,sequence,t,tx,ty,tz,qw,qx,qy,qz") and "timestamp" in table[0]


def test_a_plus_name_keeps_its_dots_up_to_the_sequence_suffix(tmp_path):
    path, _ = _plus_case(tmp_path, False)
    dotted = path.rename(tmp_path / "SpinePhantom_fCal2.0.igs.mha")
    cap = imported(dotted, "plus")
    assert cap.names[0].startswith("SpinePhantom_fCal2.0_") and set(cap.sequences) == {0}


def test_nerf_with_windows_paths_and_distortion(tmp_path, caplog):
    frames = _nerf_frames(tmp_path, "images", 2)
    for fr in frames:
        fr["file_path"] = fr["file_path"].replace("/", "\\") + ".png"  # .\images\r_0.png
    meta = {"fl_x": 50, "fl_y": 50, "cx": 20, "cy": 20, "w": 40, "h": 40, "k1": -0.1, "p1": 0.0, "frames": frames}
    (tmp_path / "transforms.json").write_text(json.dumps(meta))
    with caplog.at_level("WARNING"):
        cap = imported(tmp_path, "nerf")
    assert cap.names == ["images_r_0.png", "images_r_1.png"]
    assert "lens distortion {'k1': -0.1} is not undone" in caplog.text
    assert cap.info["distortion_ignored"] == ["transforms.json"]  # and in capture.json


# ------------------------------------------------------------------------ strecha


def _strecha_case(root: Path, K: np.ndarray, R: np.ndarray, centre: np.ndarray, size=(32, 24), distortion="0 0 0"):
    _png(root / "images" / "0000.jpg", size=(size[1], size[0]))
    rows = [" ".join(map(str, r)) for r in K] + [distortion] + [" ".join(map(str, r)) for r in R]
    rows += [" ".join(map(str, centre)), f"{size[0]} {size[1]}"]
    (root / "gt_dense_cameras").mkdir(parents=True, exist_ok=True)
    (root / "gt_dense_cameras" / "0000.jpg.camera").write_text("\n".join(rows) + "\n")


def test_strecha_cameras_are_camera_to_world_rotations_and_centres(tmp_path):
    K = np.array([[30.0, 0, 16], [0, 31, 12], [0, 0, 1]])
    R = quat_to_rotmat(axis_angle_quat([0.3, -1.0, 0.2], 0.7))  # camera-to-world
    centre = np.array([1.0, -2.0, 0.5])
    _strecha_case(tmp_path, K, R, centre)
    cap = imported(tmp_path, "strecha")
    assert cap.names == ["0000.png"] and cap.info["units"] == "m" and cap.info["labels"] == "known"
    np.testing.assert_allclose(cap.centres[0], centre)
    # a point on the optical axis 2 m ahead projects to the principal point, by our pose convention
    ahead = centre + 2.0 * R[:, 2]
    np.testing.assert_allclose(cap.K, K)  # one camera for all: shared intrinsics
    np.testing.assert_allclose(project(cap.K, cap.centres[0], cap.quats[0], ahead[None])[0], [16, 12], atol=1e-9)


def test_strecha_refuses_a_camera_file_of_another_size_and_warns_of_distortion(tmp_path, caplog):
    K, R = np.array([[30.0, 0, 16], [0, 31, 12], [0, 0, 1]]), np.eye(3)
    _strecha_case(tmp_path, K, R, np.zeros(3), size=(32, 24))
    (tmp_path / "gt_dense_cameras" / "0000.jpg.camera").write_text(
        (tmp_path / "gt_dense_cameras" / "0000.jpg.camera").read_text().replace("32 24", "64 48"))
    with pytest.raises(PoseregError, match=r"0000.jpg.camera: says 64x48, but 0000.jpg is 32x24"):
        imported(tmp_path, "strecha")
    _strecha_case(tmp_path, K, R, np.zeros(3), distortion="0.1 0 0")
    with caplog.at_level("WARNING"):
        imported(tmp_path, "strecha")
    assert "1 of 1 cameras have radial distortion" in caplog.text
    with pytest.raises(PoseregError, match="expected gt_dense_cameras"):
        imported(tmp_path / "images", "strecha")


def test_every_option_a_format_reads_has_one_rule_and_its_default_is_valid():
    from posereg.capture.importers import IMPORTERS, OPTION_RULES

    read = {key for name in IMPORTERS.names() for key in IMPORTERS.entry(name).options}
    assert read == set(OPTION_RULES)  # every key read has its rule, and no rule is for a key nobody reads
    for key, rule in OPTION_RULES.items():
        assert rule.default is None or rule.valid(rule.default), key
