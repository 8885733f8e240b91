"""The classical baselines the pose regressors are compared with: localisation and retrieval.

**localize** is structure-based localisation, what hloc does (Sarlin et al., CVPR 2019), here
with SIFT: a 3-D map triangulated from the training images at their label poses, then, for
each test image, 2D–3D matches against the map and an absolute pose by LO-RANSAC and
refinement (:func:`build_map`, :func:`localize`, both run by :func:`run_localize`).

- The map is triangulated with the label poses held fixed (``pycolmap.triangulate_points``),
  not reconstructed incrementally and then Sim(3)-aligned: it is in the labels' frame and
  units by construction, adds no alignment error of its own, and no training image can be
  left out of it by a failed registration.
- Its database is a copy of the training images' rows only (features, matches, verified
  two-view geometries among training images) of the sfm stage's ``database.db``, so no
  test-image observation can reach the map.
- Each map point carries the mean of its observations' SIFT descriptors (direct 2D–3D
  matching, Sattler et al., ICCV 2011); a test image's descriptors, read from the same
  ``database.db``, are matched to them by exact nearest neighbours (OpenCV's BFMatcher) with
  Lowe's ratio test.

**retrieve** is the point of Sattler et al. (CVPR 2019, "Understanding the limitations of
CNN-based absolute camera pose regression"): a pose regressor behaves like image retrieval, so
the pose of the most similar training image, or an average over the top k, is what it has to
beat (:func:`retrieve`, run by :func:`run_retrieve`). The global descriptor needs no
pretrained weights: VLAD (Jégou et al., CVPR 2010; intra-normalised, Arandjelović & Zisserman,
CVPR 2013) over RootSIFT on a dense grid (DenseVLAD, Torii et al., CVPR 2015, the retrieval
baseline of Sattler et al.) or at DoG keypoints, with a codebook learned on the training images
by seeded k-means++; or a downsampled, zero-mean, unit-norm thumbnail (the "tiny image").
Its descriptors come from the images themselves, so it also runs on data SfM does not label.

An image that a method cannot place gets a NaN pose: it stays in the predictions and counts as
a failure in :func:`posereg.metrics.summarize`.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pycolmap

from posereg import io
from posereg.chance import chordal_mean_quaternion
from posereg.errors import PoseregError
from posereg.geometry import pose_from_world_to_camera, world_to_camera_from_pose
from posereg.metrics import predictions_table, score as metrics_score
from posereg.poses import PoseStats
from posereg.sfm import fixed_intrinsics_options, glog_level, pinhole_camera

logger = logging.getLogger(__name__)

DESCRIPTORS = ("dense_vlad", "vlad", "thumbnail")
WEIGHTINGS = ("uniform", "similarity")
DENSE_BINS_PX = (4.0, 6.0, 8.0)  # spatial bin widths of dense SIFT (Torii et al. 2015 add 10)


# --- the split both baselines read, and the results both write ---------------------------


@dataclass
class SplitPoses:
    """Training and test images with their label poses in real units (de-standardised)."""

    train_names: list[str]
    train_centres: np.ndarray  # (N_train, 3)
    train_quats: np.ndarray  # (N_train, 4) w x y z
    test_names: list[str]
    test_centres: np.ndarray  # (N_test, 3)
    test_quats: np.ndarray  # (N_test, 4)
    units: str


def read_split(train_csv: str | Path, test_csv: str | Path, stats_json: str | Path) -> SplitPoses:
    """The split stage's tables, positions de-standardised with the standardize stage's stats.

    Quaternions are passed on as the tables hold them (unit, ``qw >= 0``, by the standardize
    stage), so a training pose can come back bit for bit.
    """
    stats = PoseStats.from_dict(io.read_json(stats_json))
    tables = []
    for path in (train_csv, test_csv):
        table = io.read_table(path, ["image", *io.POSE_COLUMNS])
        io.check_poses(table, path)
        if table.empty:
            raise PoseregError(f"{path}: no images; expected at least one row")
        tables.append(table)
    train, test = tables
    return SplitPoses(
        train["image"].tolist(), stats.destandardize(train[io.POSITION].to_numpy()),
        train[io.QUATERNION].to_numpy(dtype=np.float64),
        test["image"].tolist(), stats.destandardize(test[io.POSITION].to_numpy()),
        test[io.QUATERNION].to_numpy(dtype=np.float64),
        stats.units,
    )


def score(split: SplitPoses, centres: np.ndarray, quats: np.ndarray, thresholds: list,
          sphere_target=None) -> tuple[pd.DataFrame, dict]:
    """predictions.csv's table and metrics.json's dict of predicted test poses.

    A failed image (non-finite predicted pose) keeps its row, with infinite errors, and counts
    as a failure in the metrics.
    """
    table = predictions_table(split.test_names, centres, quats, split.test_centres, split.test_quats)
    return table, metrics_score(table, thresholds, split.units, sphere_target)


# --- localize ------------------------------------------------------------------------------


@dataclass
class SceneMap:
    """The triangulated map: its points in the labels' frame, one SIFT descriptor each.

    A point's descriptor is the mean of its observations' descriptors; ``point_ids`` are the
    points' ids in ``reconstruction``, whose images are the training images ``names``.
    """

    reconstruction: pycolmap.Reconstruction = field(repr=False)
    names: list[str]
    xyz: np.ndarray  # (P, 3)
    point_ids: np.ndarray  # (P,)
    descriptors: np.ndarray  # (P, 128) float32
    num_observations: int
    num_pairs: int  # verified training pairs it was triangulated from

    @property
    def num_points(self) -> int:
        return len(self.xyz)


@dataclass
class Localization:
    """Per query image, in ``names`` order: pose (NaN where it failed), matches and inliers."""

    names: list[str]
    centres: np.ndarray  # (N, 3)
    quats: np.ndarray  # (N, 4) w x y z, camera-to-world
    num_matches: np.ndarray  # (N,) 2D–3D matches that passed the ratio test
    num_inliers: np.ndarray  # (N,) RANSAC inliers (0 where no pose was found)

    @property
    def failed(self) -> np.ndarray:
        return ~np.isfinite(self.centres).all(axis=1)


def _image_ids(db: pycolmap.Database, names: Sequence[str], database: Path) -> dict[str, int]:
    ids = {image.name: image.image_id for image in db.read_all_images()}
    missing = [n for n in names if n not in ids]
    if missing:
        raise PoseregError(
            f"{database}: {len(missing)} of {len(names)} images are not in the database, e.g. "
            f"{missing[0]}; expected the database.db the sfm stage wrote for these frames"
        )
    return {n: ids[n] for n in names}


def build_map(
    database: Path,
    names: Sequence[str],
    centres: np.ndarray,
    quats: np.ndarray,
    camera: Mapping,
    work_dir: Path,
    *,
    min_tri_angle_deg: float = 1.5,
    max_reprojection_error_px: float = 4.0,
    seed: int = 0,
    quiet: bool = True,
) -> SceneMap:
    """Triangulate a map from the images ``names`` at their poses ``centres``, ``quats``.

    ``database`` is the sfm stage's ``database.db``; only the rows of ``names`` and the pairs
    among them are copied into ``work_dir/map.db``, and ``pycolmap.triangulate_points``
    triangulates them with the poses and the intrinsics of ``camera`` (our camera.json dict)
    held fixed, into ``work_dir/model``; no image is read (the map needs no colours). Points
    need a triangulation angle of at least ``min_tri_angle_deg`` and reprojection errors of at
    most ``max_reprojection_error_px``. One thread, pycolmap seeded with ``seed``.
    """
    database, work_dir = Path(database), Path(work_dir)
    names = list(names)
    if len(names) < 2:
        raise PoseregError(f"localize: needs at least 2 training images for a map, got {len(names)}")
    if not database.is_file():
        raise PoseregError(f"{database}: not found; expected the database.db of the sfm stage")
    cam = pinhole_camera(camera, camera_id=1)
    work_dir.mkdir(parents=True, exist_ok=True)
    map_db = work_dir / "map.db"
    map_db.unlink(missing_ok=True)
    pose = {n: (c, q) for n, c, q in zip(names, np.asarray(centres), np.asarray(quats))}

    with pycolmap.Database.open(database) as src:
        old_ids = _image_ids(src, names, database)
        sizes = {(c.width, c.height) for c in src.read_all_cameras()}
        if sizes != {(cam.width, cam.height)}:
            shown = ", ".join(f"{w}x{h}" for w, h in sorted(sizes))
            raise PoseregError(f"{database}: its images are {shown} but camera.json says {cam.width}x{cam.height}")
        # New ids keep the order of the old ones, so every pair keeps its (id1 < id2) order and
        # its matches and two-view geometry copy over unswapped.
        order = sorted(names, key=old_ids.get)
        new_id = {old_ids[n]: k + 1 for k, n in enumerate(order)}

        rec = pycolmap.Reconstruction()
        rec.add_camera_with_trivial_rig(cam)
        for name in order:
            R_cw, t_cw = world_to_camera_from_pose(*pose[name])
            image = pycolmap.Image(name=name, camera_id=cam.camera_id, image_id=new_id[old_ids[name]])
            rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(pycolmap.Rotation3d(R_cw), t_cw))

        pair_ids, geometries = src.read_two_view_geometries()
        pairs = 0
        with pycolmap.Database.open(map_db) as dst, pycolmap.DatabaseTransaction(dst):
            for rig in rec.rigs.values():
                dst.write_rig(rig, use_rig_id=True)
            dst.write_camera(cam, use_camera_id=True)
            for frame in rec.frames.values():
                dst.write_frame(frame, use_frame_id=True)
            for name in order:
                old, new = old_ids[name], new_id[old_ids[name]]
                dst.write_image(rec.image(new), use_image_id=True)
                dst.write_keypoints(new, src.read_keypoints(old))
                dst.write_descriptors(new, src.read_descriptors(old))
            for pair_id, geometry in zip(pair_ids, geometries):
                a, b = pycolmap.pair_id_to_image_pair(pair_id)
                if a in new_id and b in new_id and len(geometry.inlier_matches):
                    dst.write_matches(new_id[a], new_id[b], src.read_matches(a, b))
                    dst.write_two_view_geometry(new_id[a], new_id[b], geometry)
                    pairs += 1
    if pairs == 0:
        raise PoseregError(
            f"localize: no pair of the {len(names)} training images has verified matches in "
            f"{database}; expected training images that overlap"
        )

    options = fixed_intrinsics_options(seed, num_threads=1)
    options.mapper.filter_min_tri_angle = min_tri_angle_deg
    options.mapper.filter_max_reproj_error = max_reprojection_error_px
    options.triangulation.min_angle = min_tri_angle_deg
    options.triangulation.complete_max_reproj_error = max_reprojection_error_px
    options.triangulation.merge_max_reproj_error = max_reprojection_error_px
    pycolmap.set_random_seed(seed)
    model_dir = work_dir / "model"
    model_dir.mkdir(exist_ok=True)
    # ERROR: the triangulator warns for every image it has no file of, and it needs none
    with glog_level(pycolmap.logging.ERROR if quiet else pycolmap.logging.minloglevel):
        rec = pycolmap.triangulate_points(rec, map_db, work_dir, model_dir, clear_points=True, options=options)
    if rec.num_points3D() == 0:
        raise PoseregError(
            f"localize: triangulated no 3-D point from {len(names)} training images ({pairs} verified "
            "pairs); expected training images that overlap with some baseline between them"
        )
    scene = _with_descriptors(rec, map_db, names, pairs)
    logger.info(
        "localize: map of %d points (%d observations) from %d training images, %d verified pairs",
        scene.num_points, scene.num_observations, len(names), pairs,
    )
    return scene


def _with_descriptors(rec: pycolmap.Reconstruction, map_db: Path, names: list[str], pairs: int) -> SceneMap:
    with pycolmap.Database.open(map_db) as db:
        per_image = {i: db.read_descriptors(i).data for i in rec.images}
    point_ids = np.array(sorted(rec.points3D), dtype=np.int64)
    xyz = np.zeros((len(point_ids), 3))
    descriptors = np.zeros((len(point_ids), 128), dtype=np.float32)
    observations = 0
    for k, pid in enumerate(point_ids):
        point = rec.points3D[pid]
        xyz[k] = point.xyz
        track = np.array([per_image[el.image_id][el.point2D_idx] for el in point.track.elements], np.float32)
        descriptors[k] = track.mean(axis=0)
        observations += len(track)
    return SceneMap(rec, names, xyz, point_ids, descriptors, observations, pairs)


def match_to_map(query: np.ndarray, scene: SceneMap, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """(query rows, map points) of the query descriptors that pass Lowe's ratio test.

    Exact nearest neighbours by L2 distance (OpenCV's brute-force matcher), so it repeats.
    """
    query = np.ascontiguousarray(query, dtype=np.float32)
    if len(query) == 0 or scene.num_points < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(query, scene.descriptors, k=2)
    kept = np.array([(m.queryIdx, m.trainIdx) for m, n in pairs if m.distance < ratio * n.distance], np.int64)
    kept = kept.reshape(-1, 2)
    return kept[:, 0], kept[:, 1]


def localize(
    scene: SceneMap,
    database: Path,
    names: Sequence[str],
    camera: Mapping,
    *,
    ratio: float = 0.8,
    max_error_px: float = 12.0,
    min_inliers: int = 12,
    seed: int = 0,
) -> Localization:
    """Poses of the images ``names`` in ``scene``'s frame, from their features in ``database``.

    Each image's SIFT descriptors are matched to the map (:func:`match_to_map`) and its pose
    comes from ``pycolmap.estimate_and_refine_absolute_pose`` with the intrinsics of
    ``camera`` held fixed (LO-RANSAC at ``max_error_px``, seeded, one thread, then
    refinement). An image with no features, fewer matches than ``min_inliers``, or fewer
    inliers gets a NaN pose.
    """
    database = Path(database)
    names = list(names)
    in_map = sorted(set(names) & set(scene.names))
    if in_map:
        raise PoseregError(f"localize: {len(in_map)} test images are also training images, e.g. {in_map[0]}")
    cam = pinhole_camera(camera, camera_id=1)
    estimation = pycolmap.AbsolutePoseEstimationOptions()
    estimation.ransac.max_error = max_error_px
    estimation.ransac.random_seed = seed
    estimation.ransac.num_threads = 1
    refinement = pycolmap.AbsolutePoseRefinementOptions()
    refinement.refine_focal_length = False
    refinement.refine_extra_params = False

    n = len(names)
    centres, quats = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    num_matches, num_inliers = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
    with pycolmap.Database.open(database) as db:
        ids = _image_ids(db, names, database)
        for i, name in enumerate(names):
            keypoints = db.read_keypoints(ids[name])
            rows, points = match_to_map(db.read_descriptors(ids[name]).data, scene, ratio)
            num_matches[i] = len(rows)
            found = None
            if len(rows) >= max(4, min_inliers):
                found = pycolmap.estimate_and_refine_absolute_pose(
                    np.ascontiguousarray(keypoints[rows, :2], dtype=np.float64),
                    np.ascontiguousarray(scene.xyz[points], dtype=np.float64),
                    cam, estimation, refinement,
                )
            num_inliers[i] = 0 if found is None else int(found["num_inliers"])
            if num_inliers[i] < min_inliers:
                logger.warning(
                    "localize: %s: %d features, %d matches, %d inliers (< %d); counted as a failure",
                    name, len(keypoints), num_matches[i], num_inliers[i], min_inliers,
                )
                continue
            cam_from_world = found["cam_from_world"]
            centres[i], quats[i] = pose_from_world_to_camera(
                cam_from_world.rotation.matrix(), cam_from_world.translation
            )
    return Localization(names, centres, quats, num_matches, num_inliers)


def run_localize(
    database: Path, camera: Mapping, split: SplitPoses, *,
    min_tri_angle_deg: float = 1.5, max_reprojection_error_px: float = 4.0,
    ratio: float = 0.8, max_error_px: float = 12.0, min_inliers: int = 12, seed: int = 0,
) -> tuple[Localization, SceneMap]:
    """The localize baseline: a map of ``split``'s training images, its test images localised in it.

    Opening an SQLite database can write to it, so only a copy of the sfm stage's is opened:
    the stage's output stays as DVC hashed it.
    """
    with tempfile.TemporaryDirectory(prefix="posereg-localize-") as work:
        if not Path(database).is_file():
            raise PoseregError(f"{database}: not found; expected the database.db of the sfm stage")
        database = Path(shutil.copy2(database, Path(work) / "sfm.db"))
        scene = build_map(
            database, split.train_names, split.train_centres, split.train_quats, camera, Path(work),
            min_tri_angle_deg=min_tri_angle_deg, max_reprojection_error_px=max_reprojection_error_px, seed=seed,
        )
        found = localize(
            scene, database, split.test_names, camera,
            ratio=ratio, max_error_px=max_error_px, min_inliers=min_inliers, seed=seed,
        )
    return found, scene


# --- retrieve ------------------------------------------------------------------------------


@dataclass
class Retrieval:
    """Per query: pose from its neighbours (NaN where it has no descriptor), which, how similar."""

    centres: np.ndarray  # (N, 3)
    quats: np.ndarray  # (N, 4)
    neighbours: np.ndarray  # (N, k) rows of the training images, most similar first
    similarities: np.ndarray  # (N, k) cosine similarity

    @property
    def failed(self) -> np.ndarray:
        return ~np.isfinite(self.centres).all(axis=1)


def read_gray(image_dir: Path, names: Sequence[str]) -> list[np.ndarray]:
    return [io.read_image(io.resolve_inside(image_dir, n), cv2.IMREAD_GRAYSCALE) for n in names]


def root_sift(image: np.ndarray, *, dense_step: int | None, max_features: int = 2000) -> np.ndarray:
    """RootSIFT descriptors (n, 128) float32 of a grayscale image; (0, 128) where it has none.

    With ``dense_step`` they sit on a grid of that many pixels, upright, with spatial bins of
    DenseVLAD's widths (:data:`DENSE_BINS_PX`); without, at up to ``max_features`` DoG keypoints.
    """
    sift = cv2.SIFT_create(nfeatures=max_features)
    if dense_step is None:
        _, desc = sift.detectAndCompute(image, None)
    elif float(image.std()) < 1e-3:
        desc = None  # a flat image: SIFT would return zero vectors, evidence of nothing
    else:
        h, w = image.shape[:2]
        # OpenCV's SIFT bins are 1.5 * KeyPoint.size wide (SIFT_DESCR_SCL_FCTR * size / 2).
        keypoints = [
            cv2.KeyPoint(float(x), float(y), bins / 1.5, 0.0)
            for bins in DENSE_BINS_PX
            for y in range(dense_step // 2, h, dense_step)
            for x in range(dense_step // 2, w, dense_step)
        ]
        _, desc = sift.compute(image, keypoints)
    if desc is None or len(desc) == 0:
        return np.zeros((0, 128), dtype=np.float32)
    desc = desc.astype(np.float64)
    desc /= np.maximum(desc.sum(axis=1, keepdims=True), 1e-12)  # L1, then sqrt: the Hellinger kernel
    return np.sqrt(desc).astype(np.float32)


def learn_vocabulary(descriptors: list[np.ndarray], size: int, seed: int, max_samples: int = 20_000) -> np.ndarray:
    """(size, 128) k-means++ centres of the descriptors, on a seeded sample of at most ``max_samples``."""
    pool = np.concatenate([np.zeros((0, 128), np.float32), *descriptors], axis=0)
    if len(pool) < size:
        raise PoseregError(
            f"retrieve.vocabulary_size: {size} words but the training images give {len(pool)} "
            "SIFT descriptors; expected textured images or a smaller vocabulary"
        )
    rng = np.random.default_rng(seed)
    if len(pool) > max_samples:
        pool = pool[np.sort(rng.choice(len(pool), max_samples, replace=False))]
    cv2.setRNGSeed(seed)  # OpenCV's k-means++ draws from its own global generator
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-4)
    _, _, centres = cv2.kmeans(np.ascontiguousarray(pool, np.float32), size, None, criteria, 1, cv2.KMEANS_PP_CENTERS)
    return centres


def vlad(descriptors: np.ndarray, vocabulary: np.ndarray) -> np.ndarray:
    """Intra-normalised, L2-normalised VLAD (K * 128,) of one image's descriptors; zeros when none."""
    k, dim = vocabulary.shape
    out = np.zeros((k, dim))
    if len(descriptors):
        nearest = np.argmin(np.sum(vocabulary**2, axis=1) - 2.0 * descriptors @ vocabulary.T, axis=1)  # (n,)
        d, v = descriptors.astype(np.float64), vocabulary.astype(np.float64)
        one_hot = np.zeros((len(d), k))
        one_hot[np.arange(len(d)), nearest] = 1.0
        out = one_hot.T @ d - one_hot.sum(axis=0)[:, None] * v  # (K, 128) residuals summed per word
        norms = np.linalg.norm(out, axis=1, keepdims=True)
        out = np.divide(out, norms, out=np.zeros_like(out), where=norms > 0)
    out = out.ravel()
    norm = np.linalg.norm(out)
    return out / norm if norm > 0 else out


def thumbnail(image: np.ndarray, width: int = 32) -> np.ndarray:
    """A zero-mean, unit-norm thumbnail ``width`` pixels wide (aspect kept); zeros for a flat image."""
    h, w = image.shape[:2]
    small = cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    small = small.astype(np.float64).ravel()
    small -= small.mean()
    norm = np.linalg.norm(small)
    return small / norm if norm > 1e-3 else np.zeros_like(small)


def global_descriptors(
    train: list[np.ndarray], query: list[np.ndarray], descriptor: str = "dense_vlad", *,
    vocabulary_size: int = 64, dense_step: int = 8, max_features: int = 2000, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-norm global descriptors (N_train, D), (N_query, D) of grayscale images; zero rows where featureless.

    The VLAD codebook is learned on the training images only.
    """
    if descriptor not in DESCRIPTORS:
        raise PoseregError(f"retrieve.descriptor: {descriptor!r} is not one of {', '.join(DESCRIPTORS)}")
    if descriptor == "thumbnail":
        return np.array([thumbnail(i) for i in train]), np.array([thumbnail(i) for i in query])
    step = dense_step if descriptor == "dense_vlad" else None
    local_train = [root_sift(i, dense_step=step, max_features=max_features) for i in train]
    vocabulary = learn_vocabulary(local_train, vocabulary_size, seed)
    train_desc = np.array([vlad(d, vocabulary) for d in local_train])
    query_desc = np.array([vlad(root_sift(i, dense_step=step, max_features=max_features), vocabulary) for i in query])
    return train_desc, query_desc


def average_quaternions(quats: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The weighted mean (w x y z, ``qw >= 0``) of unit quaternions (n, 4), blind to their sign:
    :func:`posereg.chance.chordal_mean_quaternion`, the one implementation the chance baseline and
    the trainer use too."""
    return chordal_mean_quaternion(quats, weights)


def average_poses(
    centres: np.ndarray, quats: np.ndarray, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted mean position and :func:`average_quaternions`; a single pose comes back unchanged."""
    centres, quats = np.asarray(centres, dtype=np.float64), np.asarray(quats, dtype=np.float64)
    if len(centres) == 1:
        return centres[0].copy(), quats[0].copy()
    w = np.ones(len(centres)) if weights is None else np.asarray(weights, dtype=np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(f"pose weights must be non-negative and not all zero, got {w.tolist()}")
    return (w[:, None] * centres).sum(axis=0) / w.sum(), average_quaternions(quats, w)


def retrieve(
    train_desc: np.ndarray, query_desc: np.ndarray, train_centres: np.ndarray, train_quats: np.ndarray,
    *, k: int = 1, weighting: str = "uniform",
) -> Retrieval:
    """For each query, the poses of its ``k`` most similar training images (cosine), averaged.

    ``weighting="similarity"`` weights the k poses by their similarity (clipped at 0; uniform
    if all are 0). Ties go to the earlier training row. A query whose descriptor is all zero
    (no features) fails.
    """
    if weighting not in WEIGHTINGS:
        raise PoseregError(f"retrieve.weighting: {weighting!r} is not one of {', '.join(WEIGHTINGS)}")
    if not 1 <= k <= len(train_desc):
        raise PoseregError(f"retrieve.k: expected 1 to the {len(train_desc)} training images, got {k}")
    query_desc = np.asarray(query_desc, dtype=np.float64)
    sim = query_desc @ np.asarray(train_desc, dtype=np.float64).T  # (N_query, N_train)
    neighbours = np.argsort(-sim, axis=1, kind="stable")[:, :k]
    similarities = np.take_along_axis(sim, neighbours, axis=1)
    n = len(sim)
    centres, quats = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    for i in np.flatnonzero(np.any(query_desc != 0, axis=1)):
        w = np.clip(similarities[i], 0.0, None) if weighting == "similarity" else np.ones(k)
        w = w if w.sum() > 0 else np.ones(k)
        centres[i], quats[i] = average_poses(train_centres[neighbours[i]], train_quats[neighbours[i]], w)
    return Retrieval(centres, quats, neighbours, similarities)


def run_retrieve(
    image_dir: Path, split: SplitPoses, *, descriptor: str = "dense_vlad", k: int = 1, weighting: str = "uniform",
    vocabulary_size: int = 64, dense_step: int = 8, max_features: int = 2000, seed: int = 0,
) -> Retrieval:
    """The retrieve baseline: each test image of ``split`` gets the pose of its nearest training images."""
    train_desc, test_desc = global_descriptors(
        read_gray(image_dir, split.train_names), read_gray(image_dir, split.test_names), descriptor,
        vocabulary_size=vocabulary_size, dense_step=dense_step, max_features=max_features, seed=seed,
    )
    found = retrieve(train_desc, test_desc, split.train_centres, split.train_quats, k=k, weighting=weighting)
    if found.failed.any():
        logger.warning("retrieve: %d test images have no %s descriptor; counted as failures",
                       int(found.failed.sum()), descriptor)
    return found
