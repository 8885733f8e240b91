"""SfM labelling: real calibrated views, pycolmap's silent failures, and Sim(3) alignment."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from conftest import BASE

from posereg.errors import PoseregError
from posereg.geometry import (
    axis_angle_quat,
    pose_from_world_to_camera,
    quat_to_rotmat,
    rotation_error_deg,
    rotmat_to_quat,
)
from posereg.settings import Localize, Sfm
from posereg import sfm
from posereg.sfm import SfmResult, align_to_reference, retrieval_pairs, run_sfm

FEATURES = Sfm.of(BASE).features  # the shipped params.yaml's: a test changes only what it is about

TEMPLE = Path(__file__).resolve().parents[2] / "shared" / "data" / "middlebury" / "templeRing"

# templeR_par.txt projects into a 640x480 landscape frame (u reaches ~590), but the PNGs are
# 480x640 with the temple upright: views with negative latitude are that frame turned 90°
# counter-clockwise (x' = v, y' = 640 - u), those with positive latitude 90° clockwise
# (x' = 480 - v, y' = u). The same turn about the optical axis maps the rotation.
_TURN = {
    "ccw": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    "cw": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
}


def _temple_views() -> dict[str, tuple[dict, np.ndarray, np.ndarray]]:
    """Per view: camera.json dict in the PNG's frame, centre, quaternion (our convention)."""
    lat = {
        line.split()[2]: float(line.split()[0])
        for line in (TEMPLE / "templeR_ang.txt").read_text().splitlines()
        if line.strip()
    }
    views = {}
    for line in (TEMPLE / "templeR_par.txt").read_text().splitlines()[1:]:
        name, *values = line.split()
        v = np.array(values, dtype=np.float64)
        K, R, t = v[:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:21]
        turn = "ccw" if lat[name] < 0 else "cw"
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
        if turn == "ccw":
            params = dict(fx=fy, fy=fx, cx=cy, cy=640.0 - cx)
        else:
            params = dict(fx=fy, fy=fx, cx=480.0 - cy, cy=cx)
        camera = dict(model="PINHOLE", width=480, height=640, **params)
        centre, quat = pose_from_world_to_camera(_TURN[turn] @ R, _TURN[turn] @ t)
        views[name] = (camera, centre, quat)
    return views


@pytest.fixture(scope="module")
def temple():
    if not TEMPLE.is_dir():
        pytest.skip(f"{TEMPLE} is absent (only the development checkout has ../shared)")
    return _temple_views()


# 14 consecutive views on one side of the ring (latitude -82°, longitude 50° to 149°), all
# sharing one camera in the PNG frame.
TEMPLE_SUBSET = [f"templeR{i:04d}.png" for i in range(13, 27)]


@pytest.fixture(scope="module")
def temple_sfm(temple, tmp_path_factory):
    camera = temple[TEMPLE_SUBSET[0]][0]
    assert all(temple[n][0] == camera for n in TEMPLE_SUBSET)
    return run_sfm(TEMPLE, TEMPLE_SUBSET, camera, tmp_path_factory.mktemp("temple"), FEATURES)


def _assert_labels_match_calibration(temple, result, names):
    """``result``'s labels of ``names`` Sim(3)-aligned to the calibration, to 1 % of the arc and a degree; the alignment."""
    alignment = align_to_reference(result, {n: temple[n][1] for n in names}, {n: temple[n][2] for n in names})
    error = alignment.error
    centres = np.array([temple[n][1] for n in names])
    extent = np.linalg.norm(centres.max(axis=0) - centres.min(axis=0))
    assert error["position_rmse"] < 0.01 * extent
    assert error["position_max"] < 0.02 * extent
    assert error["rotation_median_deg"] < 1.0
    assert error["rotation_max_deg"] < 2.0
    return alignment


def test_temple_ring_registers_and_matches_calibration(temple, temple_sfm):
    result = temple_sfm
    assert result.names == TEMPLE_SUBSET
    assert result.num_registered >= 12
    assert result.num_points3d > 500
    assert result.mean_reprojection_error < 1.0
    assert (result.model_dir / "images.bin").is_file()

    registered = result.quats[result.registered]
    np.testing.assert_allclose(np.linalg.norm(registered, axis=1), 1.0, atol=1e-9)
    assert np.all(registered[:, 0] >= 0)

    # Intrinsics are known: the model keeps them exactly.
    camera = temple[TEMPLE_SUBSET[0]][0]
    (colmap_camera,) = result.reconstruction.cameras.values()
    assert colmap_camera.model.name == "PINHOLE"
    np.testing.assert_allclose(
        colmap_camera.params, [camera[k] for k in ("fx", "fy", "cx", "cy")], rtol=1e-12
    )

    # Measured: 14/14 registered, RMSE 0.86 mm over a 0.89 m arc (0.1 %), median 0.13°.
    poses, (scale, R, t), error = _assert_labels_match_calibration(temple, result, TEMPLE_SUBSET)
    assert error["num_aligned"] == result.num_registered
    assert scale > 0 and np.isclose(np.linalg.det(R), 1.0)
    assert np.all(np.isfinite(poses[0][result.registered]))


def test_views_beyond_max_mapped_frames_are_localised_in_the_mapped_views_model(temple, temple_sfm, tmp_path):
    """sfm.max_mapped_frames 8 of the 14 views: 8 evenly spaced are reconstructed and the other 6 localised in
    their model, all 14 within the calibration tolerance of the full reconstruction, each view's features in
    the database (the localize baseline reads them there)."""
    import pycolmap

    camera = temple[TEMPLE_SUBSET[0]][0]
    result = run_sfm(TEMPLE, TEMPLE_SUBSET, camera, tmp_path, replace(FEATURES, max_mapped_frames=8))
    assert result.mapped.sum() == 8 and result.mapped[0] and result.mapped[-1]
    assert {result.reconstruction.images[i].name for i in result.reconstruction.reg_image_ids()} <= {
        n for n, m in zip(TEMPLE_SUBSET, result.mapped) if m}
    assert result.num_registered == temple_sfm.num_registered
    alignment = _assert_labels_match_calibration(temple, result, TEMPLE_SUBSET)
    # the localised views on their own, against the mapped ones (measured: 0.58 against 0.95 mm, 0.32 against 0.37 deg)
    for errors, key in ((alignment.position_errors, "localised_position_median"),
                        (alignment.rotation_errors_deg, "localised_rotation_median_deg")):
        assert np.nanmedian(errors[~result.mapped]) < 1.5 * np.nanmedian(errors[result.mapped])
        assert alignment.error[key] == pytest.approx(np.nanmedian(errors[~result.mapped]))
    with pycolmap.Database.open(tmp_path / "database.db") as db:
        assert sorted(image.name for image in db.read_all_images()) == sorted(TEMPLE_SUBSET)
    assert np.all(result.num_features > 0)


@pytest.mark.parametrize("n, max_mapped, expected", [
    (10, None, range(10)), (10, 10, range(10)), (10, 25, range(10)), (10, 4, [0, 3, 6, 9]), (9, 3, [0, 4, 8]),
    (5, 2, [0, 4]),
])
def test_mapped_frames_are_evenly_spaced_with_both_ends(n, max_mapped, expected):
    assert np.flatnonzero(sfm.mapped_frames(n, max_mapped)).tolist() == list(expected)


def test_retrieval_matching_registers_shuffled_views_from_few_pairs(temple, tmp_path):
    """hloc's pairs from retrieval: the temple views under names in a random order (no sequence to follow),
    each matched against its 3 most similar by VLAD, register as all of them do under exhaustive matching, as
    accurately, from at most N·k of the N(N-1)/2 pairs."""
    order = np.random.default_rng(5).permutation(len(TEMPLE_SUBSET))
    shuffled = {f"view{rank:02d}.png": TEMPLE_SUBSET[i] for rank, i in enumerate(order)}
    image_dir = tmp_path / "images"
    image_dir.mkdir()
    for name, original in shuffled.items():
        (image_dir / name).symlink_to(TEMPLE / original)
    names = sorted(shuffled)
    camera = temple[TEMPLE_SUBSET[0]][0]
    views = {name: temple[shuffled[name]] for name in names}
    k, n = 3, len(names)
    result = run_sfm(image_dir, names, camera, tmp_path / "work", replace(FEATURES, matching="retrieval", retrieval_k=k))
    # Measured: 14/14 registered (all, as exhaustive), from 23 of the 91 pairs, all verified; RMSE 0.72 mm, max 0.30°.
    assert result.num_registered == n
    assert n * k / 2 <= result.num_matched_pairs <= n * k < n * (n - 1) / 2
    assert result.num_verified_pairs >= n - 1
    _assert_labels_match_calibration(views, result, names)
    # the pairs matched are those of the descriptors in the database, the same on every run
    pairs = retrieval_pairs(sfm.vlad_descriptors(tmp_path / "work" / "database.db", names, FEATURES.seed), k)
    assert len(pairs) == result.num_matched_pairs
    assert retrieval_pairs(sfm.vlad_descriptors(tmp_path / "work" / "database.db", names, FEATURES.seed), k) == pairs


# Six hand-made unit descriptors in four dimensions, s = 1/sqrt(2): rows 0-2 a chain along the first two axes
# (row 1 exactly as close to 0 as to 2), rows 3-4 a pair along the last two, row 5 all zero (an image without
# features). Every dot product is 1, s or 0, exactly.
_S = 1.0 / np.sqrt(2.0)
HAND = np.array([[1, 0, 0, 0], [_S, _S, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, _S, _S], [0, 0, 0, 0]])


@pytest.mark.parametrize("k, pairs", [
    # k = 1: 0 -> 1, 1 -> 0 (its tie with 2 goes to the lower row), 2 -> 1, 3 -> 4, 4 -> 3; (1, 2) is 2's choice
    (1, [(0, 1), (1, 2), (3, 4)]),
    # k = 2: each row's second neighbour is a tie at 0 among the other group, which goes to its lowest row
    (2, [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (3, 4)]),
    # k >= N - 1: every pair of the rows with features
    (5, [(i, j) for i in range(5) for j in range(i + 1, 5)]),
    (50, [(i, j) for i in range(5) for j in range(i + 1, 5)]),
])
def test_retrieval_pairs_of_hand_made_descriptors(k, pairs):
    assert retrieval_pairs(HAND, k) == pairs
    assert retrieval_pairs(HAND.astype(np.float32), k) == pairs


def test_retrieval_pairs_are_each_rows_exact_top_k_symmetrised(monkeypatch):
    rng = np.random.default_rng(0)
    desc = rng.normal(size=(40, 16)).astype(np.float32)
    desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    k = 4
    pairs = retrieval_pairs(desc, k)
    sim = desc.astype(np.float64) @ desc.T.astype(np.float64)
    np.fill_diagonal(sim, -np.inf)
    top = {i: set(np.argsort(-sim[i])[:k].tolist()) for i in range(len(desc))}
    expected = sorted({(min(i, j), max(i, j)) for i in top for j in top[i]})
    assert pairs == expected  # no ties among random floats: exactly the brute-force top k, symmetrised
    assert all(i < j for i, j in pairs) and len(set(pairs)) == len(pairs) <= len(desc) * k
    assert retrieval_pairs(desc, k) == pairs  # deterministic
    monkeypatch.setattr(sfm, "RETRIEVAL_BLOCK", 7)  # blocks that do not divide N: the same pairs
    assert retrieval_pairs(desc, k) == pairs


def test_sfm_repeats_exactly_with_one_thread(temple, tmp_path):
    names = TEMPLE_SUBSET[:6]
    camera = temple[names[0]][0]
    first = run_sfm(TEMPLE, names, camera, tmp_path, replace(FEATURES, matching="exhaustive", seed=3))
    second = run_sfm(TEMPLE, names, camera, tmp_path, replace(FEATURES, matching="exhaustive", seed=3))
    assert first.num_registered >= 5
    np.testing.assert_array_equal(first.registered, second.registered)
    np.testing.assert_array_equal(first.centres, second.centres)
    np.testing.assert_array_equal(first.quats, second.quats)
    assert first.num_points3d == second.num_points3d


CAMERA = dict(model="PINHOLE", width=160, height=120, fx=150.0, fy=150.0, cx=80.0, cy=60.0)


def _write(folder: Path, images: list[np.ndarray]) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    names = [f"{i:03d}.png" for i in range(len(images))]
    for name, image in zip(names, images):
        cv2.imwrite(str(folder / name), image)
    return names


def _texture(seed: int = 0) -> np.ndarray:
    coarse = np.random.default_rng(seed).integers(0, 256, (30, 40, 3)).astype(np.uint8)
    return cv2.resize(coarse, (160, 120), interpolation=cv2.INTER_CUBIC)


@pytest.mark.parametrize(
    "kind, message",
    [
        ("flat", r"SIFT found features in 0 of 6 images \(features per image: min 0"),
        ("noise", r"no image pair of 6 images passed geometric verification"),
        ("identical", r"reconstructed no model from 6 images .*verified pairs\); expected at least one"),
    ],
)
def test_silent_pycolmap_failures_raise(tmp_path, kind, message):
    rng = np.random.default_rng(0)
    images = {
        "flat": lambda i: np.full((120, 160, 3), 90 + i, np.uint8),
        "noise": lambda i: rng.integers(0, 256, (120, 160, 3)).astype(np.uint8),
        "identical": lambda i: _texture(),
    }[kind]
    names = _write(tmp_path / "images", [images(i) for i in range(6)])
    with pytest.raises(PoseregError, match=message) as caught:
        run_sfm(tmp_path / "images", names, CAMERA, tmp_path / "work", FEATURES)
    assert "\n" not in str(caught.value)


def test_bad_inputs_raise(tmp_path):
    names = _write(tmp_path / "images", [_texture(), _texture(1)])
    image_dir, work = tmp_path / "images", tmp_path / "work"
    with pytest.raises(PoseregError, match="at least 2 images, got 1"):
        run_sfm(image_dir, names[:1], CAMERA, work, FEATURES)
    with pytest.raises(PoseregError, match="1 of 3 images not found"):
        run_sfm(image_dir, names + ["absent.png"], CAMERA, work, FEATURES)
    with pytest.raises(PoseregError, match="camera model 'SIMPLE_RADIAL'"):
        run_sfm(image_dir, names, dict(CAMERA, model="SIMPLE_RADIAL"), work, FEATURES)
    with pytest.raises(PoseregError,
                       match=r"^sfm.matching: expected one of \['sequential', 'exhaustive', 'retrieval'\], got 'vocab'$"):
        run_sfm(image_dir, names, CAMERA, work, replace(FEATURES, matching="vocab"))
    with pytest.raises(PoseregError, match=r"^sfm.retrieval_k: expected an integer >= 1, got 0$"):
        run_sfm(image_dir, names, CAMERA, work, replace(FEATURES, matching="retrieval", retrieval_k=0))
    with pytest.raises(PoseregError, match=r"^sfm.retrieval_k: expected an integer >= 1, got 0$"):
        retrieval_pairs(HAND, 0)
    (image_dir / "a b.png").write_bytes((image_dir / names[0]).read_bytes())
    with pytest.raises(PoseregError, match=r"sfm.matching: retrieval cannot pair 1 images whose names hold white "
                                           r"space or start with '#', e.g. 'a b.png'"):
        run_sfm(image_dir, [*names, "a b.png"], CAMERA, work, replace(FEATURES, matching="retrieval"))
    with pytest.raises(PoseregError, match="images are 160x120 but camera.json says 200x120"):
        run_sfm(image_dir, names, dict(CAMERA, width=200), work, FEATURES)
    cv2.imwrite(str(image_dir / "big.png"), cv2.resize(_texture(2), (200, 150)))
    with pytest.raises(PoseregError, match="could not read 1 of 3 images, e.g. big.png"):
        run_sfm(image_dir, names + ["big.png"], CAMERA, work, FEATURES)


def _fake_result(centres: np.ndarray, quats: np.ndarray, registered: np.ndarray) -> SfmResult:
    n = len(centres)
    return SfmResult(
        names=[f"{i:03d}.png" for i in range(n)],
        registered=registered,
        centres=np.where(registered[:, None], centres, np.nan),
        quats=np.where(registered[:, None], quats, np.nan),
        num_points3d=0,
        mean_reprojection_error=0.0,
        num_models=1,
        num_features=np.zeros(n, dtype=int),
        num_verified_pairs=0,
        num_matched_pairs=0,
        mapped=np.ones(n, dtype=bool),
    )


def _known_sim3(n: int = 12):
    rng = np.random.default_rng(7)
    centres = rng.normal(size=(n, 3))
    quats = rotmat_to_quat(quat_to_rotmat(rng.normal(size=(n, 4))))
    scale = 3.7
    R = quat_to_rotmat(axis_angle_quat([0.3, -1.0, 0.5], 2.1))
    t = np.array([10.0, -4.0, 2.5])
    ref_centres = scale * centres @ R.T + t
    ref_quats = rotmat_to_quat(R @ quat_to_rotmat(quats))
    return centres, quats, (scale, R, t), ref_centres, ref_quats


def test_align_to_reference_recovers_known_sim3():
    centres, quats, (scale, R, t), ref_centres, ref_quats = _known_sim3()
    registered = np.ones(len(centres), dtype=bool)
    registered[4] = False
    result = _fake_result(centres, quats, registered)
    names = result.names
    alignment = align_to_reference(
        result, dict(zip(names, ref_centres)), dict(zip(names, ref_quats))
    )
    (aligned_c, aligned_q), (s, R_est, t_est), error = alignment

    assert s == pytest.approx(scale, rel=1e-9)
    np.testing.assert_allclose(R_est, R, atol=1e-9)
    np.testing.assert_allclose(t_est, t, atol=1e-9)
    np.testing.assert_allclose(aligned_c[registered], ref_centres[registered], atol=1e-9)
    assert np.all(rotation_error_deg(aligned_q[registered], ref_quats[registered]) < 1e-5)
    assert np.all(np.isnan(aligned_c[4])) and np.isnan(alignment.position_errors[4])
    assert error["position_rmse"] < 1e-9 and error["position_max"] < 1e-9
    assert error["rotation_max_deg"] < 1e-5
    assert (error["num_aligned"], error["num_registered"], error["num_images"]) == (11, 11, 12)


def test_align_to_reference_robust_ignores_an_outlier_and_reports_it():
    centres, quats, (scale, R, t), ref_centres, ref_quats = _known_sim3()
    result = _fake_result(centres, quats, np.ones(len(centres), dtype=bool))
    names = result.names
    bad = ref_centres.copy()
    bad[2] += 50.0
    alignment = align_to_reference(
        result, dict(zip(names, bad)), dict(zip(names, ref_quats)), max_error=0.01
    )
    assert alignment.scale == pytest.approx(scale, rel=1e-9)
    assert alignment.position_errors[2] == pytest.approx(50.0 * np.sqrt(3), rel=1e-6)
    assert alignment.error["position_median"] < 1e-9
    assert alignment.error["position_max"] == pytest.approx(50.0 * np.sqrt(3), rel=1e-6)


def test_align_to_reference_needs_three_common_centres():
    centres, quats, _, ref_centres, ref_quats = _known_sim3(5)
    result = _fake_result(centres, quats, np.array([True, True, False, False, True]))
    names = result.names
    with pytest.raises(PoseregError, match="only 2 of 3 registered images have a reference pose"):
        align_to_reference(result, dict(zip(names[:2], ref_centres)), dict(zip(names, ref_quats)))
    line = np.outer(np.arange(5.0), [1.0, 2.0, 0.5])
    with pytest.raises(PoseregError, match="degenerate"):
        align_to_reference(
            _fake_result(line, quats, np.ones(5, dtype=bool)),
            dict(zip(names, 2 * line)),
            dict(zip(names, ref_quats)),
        )


def test_localize_on_calibrated_views_without_sfm(temple, tmp_path):
    """Poses from the calibration, no SfM database: localize extracts and matches its own features,
    each view with its own intrinsics (the ring's views are stored turned one way or the other, so
    two cameras), triangulates a map at the training poses and places the held-out views in the
    calibration's frame."""
    from posereg.baselines import SplitPoses
    from posereg.baselines.localization import run_localize

    names = sorted(temple)
    intrinsics = {n: temple[n][0] for n in names}
    assert len({(c["cx"], c["cy"]) for c in intrinsics.values()}) == 2  # both turns are in the ring
    test = names[2::5]
    train = [n for n in names if n not in test]

    def poses(subset):
        return np.array([temple[n][1] for n in subset]), np.array([temple[n][2] for n in subset])

    split = SplitPoses(train, *poses(train), test, *poses(test), "m")
    found, scene = run_localize(None, intrinsics[names[0]], split, Localize.of(BASE), image_dir=TEMPLE, features=FEATURES,
                                intrinsics=intrinsics)
    distinct = {tuple(c.params) for c in scene.reconstruction.cameras.values()}
    assert len(distinct) == 2 and scene.num_points > 1000  # each view its own camera, of the two turns
    errors = np.linalg.norm(found.centres - split.test_centres, axis=1)
    angles = np.array([rotation_error_deg(a, b) for a, b in zip(found.quats, split.test_quats)])
    print(f"{len(test)} views: {found.failed.sum()} failed, median {np.median(errors[~found.failed]) * 1000:.2f} mm, "
          f"{np.median(angles[~found.failed]):.3f} deg")
    # the calibration's own frame and units (a 0.7 m ring): millimetres and tenths of a degree
    assert not found.failed.any()
    assert np.median(errors) < 0.005 and np.max(angles) < 1.0


def test_sfm_labels_of_the_temple_views_do_not_depend_on_the_networks_input_size(temple, tmp_path):
    """crop_resize writes SfM's frames at their own resolution (640 x 480 here, under sfm.max_image_size),
    whatever image.size the networks take: the sfm stage, run on each, labels the views alike, to the bit."""
    import subprocess
    import sys

    import yaml

    from conftest import ROOT, digest
    from posereg import io
    from posereg.capture.importers import import_dataset
    from posereg.capture.layout import Capture, write_capture
    from posereg.images import crop_resize_folder
    from posereg.settings import Crop, Image

    cap = import_dataset(TEMPLE, "middlebury", units=None, every=1, keep_split=False, options=None)
    keep = [cap.names.index(n) for n in TEMPLE_SUBSET[:8]]
    write_capture(tmp_path / "raw", Capture(
        [cap.images[k] for k in keep], cap.centres[keep], cap.quats[keep], cap.info, K=cap.K,
        names=[cap.names[k] for k in keep],
        extra_columns={key: values[keep] for key, values in cap.extra_columns.items()}), seed=0)
    params = dict(BASE, sfm=dict(BASE["sfm"], labels="sfm"))
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    labels = {}
    for size in (64, 200):
        run = tmp_path / f"size{size}"
        crop_resize_folder(tmp_path / "raw", run / "frames", Crop.of(params), Image("shorter", size),
                           sfm_out=run / "sfm_frames", sfm_max_size=Sfm.of(params).max_image_size)
        assert io.read_camera(run / "frames/camera.json")["width"] == size
        assert io.read_camera(run / "sfm_frames/camera.json")["width"] == 480
        subprocess.run([sys.executable, str(ROOT / "stages/sfm.py"), "--params", str(tmp_path / "params.yaml"),
                        "--frames", str(run / "sfm_frames"), "--capture", str(tmp_path / "raw/capture.json"),
                        "--out", str(run / "labels")], check=True, capture_output=True)
        labels[size] = (digest(run / "sfm_frames"), (run / "labels/poses.csv").read_bytes(),
                        io.read_json(run / "labels/sfm.json"))
    assert labels[64][:2] == labels[200][:2]
    info = labels[64][2]
    assert info["image_size"] == [480, 640] and info["registered"] >= 7
    assert info["label_error"]["position_median"] < 0.01  # m, over a 0.5 m arc
