"""The localize and retrieve baselines on a small rendered room, labelled with its ground truth."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pycolmap
import pytest

from conftest import BASE

from posereg import io
from posereg.baselines import SplitPoses, read_split, score
from posereg.baselines.localization import build_map, localize
from posereg.scene_map import SceneMap
from posereg.baselines.retrieval import (
    average_poses,
    average_quaternions,
    global_descriptors,
    read_gray,
    retrieve,
    run_retrieve,
)
from posereg.capture.room import render_room
from posereg.errors import PoseregError
from posereg.geometry import axis_angle_quat, normalize_quat, quat_multiply, rotation_error_deg
from posereg.metrics import Scoring
from posereg.poses import PoseStats
from posereg.settings import Localize, Retrieve, Sfm, Standardize
from posereg.sfm import run_sfm

FRAMES = 24
TEST = list(range(1, FRAMES, 3))  # every third frame: 8 test, 16 training images
BLANK = 10  # a test frame replaced by a flat grey image: no features, so no pose
SCORING = Scoring([(0.05, 5.0, "within_0.05m_5deg")], None, None)
# the shipped params.yaml's settings: a test changes only what it is about
LOCALIZE = vars(Localize.of(BASE))
MAP = {k: LOCALIZE[k] for k in ("min_tri_angle_deg", "max_reprojection_error_px", "seed")}
QUERY = {k: LOCALIZE[k] for k in ("ratio", "max_error_px", "min_inliers", "seed")}
RETRIEVE = Retrieve.of(BASE)
DESCRIBE = {k: vars(RETRIEVE)[k] for k in ("vocabulary_size", "dense_step", "max_features", "seed")}


@dataclass
class Room:
    image_dir: Path
    camera: dict
    database: Path
    split: SplitPoses
    blank: str
    scene: SceneMap
    map_db: Path


@pytest.fixture(scope="module")
def room(tmp_path_factory) -> Room:
    root = tmp_path_factory.mktemp("room")
    capture = render_room(frames=FRAMES, width=160, height=120, trajectory="handheld", seed=0, fov_deg=70.0)
    names = [f"{i:06d}.png" for i in range(FRAMES)]
    (root / "frames").mkdir()
    for i, (name, image) in enumerate(zip(names, capture.images)):
        io.write_image(np.full_like(image, 128) if i == BLANK else image, root / "frames" / name)
    K = capture.K
    camera = dict(model="PINHOLE", width=160, height=120, fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2])
    # Only for its database.db (features and verified matches of every frame, as the sfm stage
    # leaves them); the labels are the ground truth, not the SfM poses.
    run_sfm(root / "frames", names, camera, root / "sfm", Sfm.of(BASE).features)
    train = [i for i in range(FRAMES) if i not in TEST]
    split = SplitPoses(
        [names[i] for i in train], capture.centres[train], capture.quats[train],
        [names[i] for i in TEST], capture.centres[TEST], capture.quats[TEST], "m",
    )
    database = root / "sfm" / "database.db"
    scene = build_map(database, split.train_names, split.train_centres, split.train_quats, camera, root / "map", **MAP)
    return Room(root / "frames", camera, database, split, names[BLANK], scene, root / "map" / "map.db")


@pytest.fixture(scope="module")
def localized(room):
    return localize(room.scene, room.database, room.split.test_names, **QUERY)


@pytest.fixture(scope="module")
def retrieved(room):
    return run_retrieve(room.image_dir, room.split, replace(RETRIEVE, descriptor="dense_vlad", k=1, vocabulary_size=32,
                                                            dense_step=8))


def _median_position_error(split: SplitPoses, centres, quats) -> float:
    table, _ = score(split, centres, quats, SCORING)
    return float(np.median(table["position_error"]))


def test_the_map_holds_no_observation_of_a_test_image(room):
    rec = room.scene.reconstruction
    train, test = set(room.split.train_names), set(room.split.test_names)
    names = {image.image_id: image.name for image in rec.images.values()}
    assert set(names.values()) == train
    assert rec.num_points3D() == room.scene.num_points > 200
    observed = {names[el.image_id] for point in rec.points3D.values() for el in point.track.elements}
    assert observed <= train and not observed & test
    with pycolmap.Database.open(room.map_db) as db:
        assert {image.name for image in db.read_all_images()} == train
    # The poses are the labels, held fixed: the map is in their frame and units.
    for image in rec.images.values():
        i = room.split.train_names.index(image.name)
        assert np.allclose(image.projection_center(), room.split.train_centres[i], atol=1e-9)


def test_localize_recovers_test_poses_to_centimetres(room, localized):
    ok = [n != room.blank for n in room.split.test_names]
    table, metrics = score(room.split, localized.centres, localized.quats, SCORING)
    assert np.all(np.isfinite(localized.centres[ok]))
    assert np.median(table["position_error"][ok]) < 0.05
    assert np.median(table["rotation_error_deg"][ok]) < 1.0
    assert np.all(localized.num_inliers[ok] >= 12)
    assert metrics["failed"] == 1


def test_localize_repeats_exactly(room, localized):
    again = localize(room.scene, room.database, room.split.test_names, **QUERY)
    np.testing.assert_array_equal(again.centres, localized.centres)
    np.testing.assert_array_equal(again.num_inliers, localized.num_inliers)


def test_localize_is_far_more_accurate_than_retrieval(room, localized, retrieved):
    loc = _median_position_error(room.split, localized.centres, localized.quats)
    ret = _median_position_error(room.split, retrieved.centres, retrieved.quats)
    assert loc * 5 < ret, (loc, ret)


def test_retrieve_with_k1_returns_a_training_pose_exactly(room, retrieved):
    ok = ~retrieved.failed
    assert ok.sum() == len(room.split.test_names) - 1
    nearest = retrieved.neighbours[:, 0]
    np.testing.assert_array_equal(retrieved.centres[ok], room.split.train_centres[nearest[ok]])
    np.testing.assert_array_equal(retrieved.quats[ok], room.split.train_quats[nearest[ok]])


@pytest.mark.parametrize("method", ["localize", "retrieve"])
def test_a_featureless_image_is_a_failure_with_infinite_error(room, localized, retrieved, method, tmp_path):
    found = localized if method == "localize" else retrieved
    table, metrics = score(room.split, found.centres, found.quats, SCORING)
    assert table["image"].tolist() == room.split.test_names
    row = table[table["image"] == room.blank].iloc[0]
    assert np.isnan(row[["pred_tx", "pred_qw"]].to_numpy(float)).all()
    assert np.isinf(row["position_error"]) and np.isinf(row["rotation_error_deg"])
    assert metrics["count"] == len(room.split.test_names) and metrics["failed"] == 1
    assert metrics["within_0.05m_5deg"] <= 100.0 * (metrics["count"] - 1) / metrics["count"]
    io.write_table(table, tmp_path / "predictions.csv")
    back = pd.read_csv(tmp_path / "predictions.csv")
    assert len(back) == len(table) and np.isinf(back["position_error"]).sum() == 1


def test_retrieve_averages_the_top_k_poses(room):
    images = read_gray(room.image_dir, room.split.train_names + room.split.test_names, RETRIEVE.max_image_size)
    n = len(room.split.train_names)
    train_desc, test_desc = global_descriptors(images[:n], images[n:], "thumbnail", **DESCRIBE)
    split = room.split
    found = retrieve(train_desc, test_desc, split.train_centres, split.train_quats, k=3, weighting="similarity")
    i = 0
    rows, sim = found.neighbours[i], found.similarities[i]
    assert np.all(np.diff(sim) <= 0) and np.allclose(sim, test_desc[i] @ train_desc[rows].T)
    w = np.clip(sim, 0, None)
    np.testing.assert_allclose(found.centres[i], (w[:, None] * room.split.train_centres[rows]).sum(0) / w.sum())
    np.testing.assert_allclose(found.quats[i], average_quaternions(room.split.train_quats[rows], w))


def test_quaternion_average_by_hand():
    rng = np.random.default_rng(0)
    base = axis_angle_quat([0.3, -0.2, 0.9], 0.7)
    noise = [axis_angle_quat(rng.normal(size=3), rng.uniform(0, 0.3)) for _ in range(5)]
    quats = np.array([quat_multiply(base, n) for n in noise])
    quats *= rng.choice([-1.0, 1.0], size=(5, 1))  # q and -q are one rotation
    weights = rng.uniform(0.1, 2.0, size=5)
    M = sum(w * np.outer(q, q) for w, q in zip(weights, quats))
    by_hand = np.linalg.eigh(M)[1][:, -1]
    by_hand = by_hand * np.sign(by_hand[0])
    np.testing.assert_allclose(average_quaternions(quats, weights), by_hand, atol=1e-9)
    assert rotation_error_deg(average_quaternions(quats, weights), base) < 10.0

    z0, z90 = axis_angle_quat([0, 0, 1], 0.0), axis_angle_quat([0, 0, 1], np.pi / 2)
    halfway = axis_angle_quat([0, 0, 1], np.pi / 4)
    np.testing.assert_allclose(average_quaternions(np.array([z0, -z90])), halfway, atol=1e-12)
    centre, q = average_poses(np.array([[0.0, 0, 0], [4.0, 0, 0]]), np.array([z0, z90]), np.array([3.0, 1.0]))
    np.testing.assert_allclose(centre, [1.0, 0, 0])
    np.testing.assert_allclose(q, normalize_quat(np.linalg.eigh(3 * np.outer(z0, z0) + np.outer(z90, z90))[1][:, -1]))


def test_read_split_destandardizes_positions(tmp_path):
    rng = np.random.default_rng(1)
    centres = rng.normal(size=(6, 3)) * [2.0, 1.0, 0.5] + [1.0, 2.0, 3.0]
    quats = normalize_quat(rng.normal(size=(6, 4)))
    stats = PoseStats.fit(centres, "m", Standardize("zscore", 0.0, 0.0), None)
    table = pd.DataFrame({"image": [f"{i}.png" for i in range(6)]})
    table[io.POSITION] = stats.standardize(centres)
    table[io.QUATERNION] = quats
    io.write_table(table.iloc[:4], tmp_path / "train.csv")
    io.write_table(table.iloc[4:], tmp_path / "test.csv")
    io.write_json(stats.to_dict(), tmp_path / "stats.json")
    split = read_split(tmp_path / "train.csv", tmp_path / "test.csv", tmp_path / "stats.json")
    assert split.train_names == ["0.png", "1.png", "2.png", "3.png"] and split.units == "m"
    np.testing.assert_allclose(split.test_centres, centres[4:], atol=1e-8)


def test_mistakes_are_one_line_errors(room, tmp_path):
    with pytest.raises(PoseregError, match="retrieve.k"):
        retrieve(np.eye(3), np.eye(3), np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1)), k=4, weighting="uniform")
    with pytest.raises(PoseregError, match="retrieve.vocabulary_size"):
        global_descriptors([np.full((32, 32), 7, np.uint8)] * 2, [], "dense_vlad", **{**DESCRIBE, "vocabulary_size": 8})
    with pytest.raises(PoseregError, match="not in the database"):
        localize(room.scene, room.database, ["missing.png"], **QUERY)
    with pytest.raises(PoseregError, match="not found"):
        build_map(tmp_path / "none.db", room.split.train_names, room.split.train_centres, room.split.train_quats,
                  room.camera, tmp_path / "map", **MAP)


def test_the_vocabulary_samples_every_images_rows_alike_however_few_descriptors_are_kept(monkeypatch):
    from posereg.baselines import retrieval
    from posereg.vlad import kmeans_vocabulary

    rng = np.random.default_rng(4)
    images = [rng.integers(0, 255, (40 + 8 * (i % 3), 48), dtype=np.uint8) for i in range(9)]
    images[4] = np.full((40, 48), 9, np.uint8)  # flat: no descriptors, a zero-length run of rows
    settings = dict(DESCRIBE, vocabulary_size=16, dense_step=6)
    local = [retrieval.root_sift(i, dense_step=6, max_features=0) for i in images]
    pool = np.concatenate(local)  # every row of every image at once, as a small split can afford
    picked = np.sort(np.random.default_rng(settings["seed"]).choice(len(pool), 500, replace=False))
    expected = kmeans_vocabulary(pool[picked], 16, settings["seed"])
    np.testing.assert_array_equal(retrieval.learn_vocabulary(local, 16, settings["seed"], max_samples=500), expected)

    calls = []
    kept = global_descriptors(images[:6], images[6:], "dense_vlad", **settings)
    monkeypatch.setattr(retrieval, "KEPT_DESCRIPTORS_MIB", 0)  # keep none: each pass computes them again
    monkeypatch.setattr(retrieval, "root_sift", _counting(retrieval.root_sift, calls))
    again = global_descriptors(images[:6], images[6:], "dense_vlad", **settings)
    # the training images counted (6), sampled and VLAD-coded (5 each: the flat one's no rows take no memory, so
    # they are kept), the queries once
    assert len(calls) == 6 + 5 + 5 + 3
    np.testing.assert_array_equal(kept[0], again[0])
    np.testing.assert_array_equal(kept[1], again[1])


def test_a_frame_larger_than_max_image_size_is_described_downscaled(tmp_path):
    from posereg.baselines.retrieval import GrayImages

    image = np.random.default_rng(5).integers(0, 255, (48, 64), dtype=np.uint8)
    io.write_image(image, tmp_path / "a.png", rgb=False)
    assert GrayImages(tmp_path, ["a.png"], 32)[0].shape == (24, 32)
    np.testing.assert_array_equal(GrayImages(tmp_path, ["a.png"], 64)[0], image)  # at the bound: as stored
    smaller = cv2.resize(image, (32, 24), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(read_gray(tmp_path, ["a.png"], 32)[0], smaller)


def _counting(fn, calls):
    def counted(*args, **kwargs):
        calls.append(1)
        return fn(*args, **kwargs)
    return counted
