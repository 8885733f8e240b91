"""The localize baseline: structure-based localisation in a map triangulated at the training poses.

**localize** is what hloc does (Sarlin et al., CVPR 2019), here with SIFT: a 3-D map
triangulated from the training images at their label poses, then, for each test image, 2D–3D
matches against the map and an absolute pose by LO-RANSAC and refinement (:func:`build_map`,
:func:`localize`, both run by :func:`run_localize`).

- The map is triangulated with the label poses held fixed (``pycolmap.triangulate_points``),
  not reconstructed incrementally and then Sim(3)-aligned: it is in the labels' frame and
  units by construction, adds no alignment error of its own, and no training image can be
  left out of it by a failed registration.
- Its database is a copy of the training images' rows only (features, matches, verified
  two-view geometries among training images) of a feature database: the sfm stage's
  ``database.db`` where SfM labelled the frames, else one extracted and matched here with the
  ``sfm`` params (:func:`posereg.sfm.extract_and_match`): poses from a calibration, a tracker
  or a NeRF file get the same baseline. No test-image observation can reach the map.
- It needs perspective images of one pinhole camera (a ``camera.json``): on ultrasound B-mode
  frames, which have none, the baseline does not apply and says so (:data:`NOT_APPLICABLE`).
- Each map point carries the mean of its observations' SIFT descriptors, and a test image's
  descriptors, read from the same ``database.db``, are matched to them
  (:mod:`posereg.scene_map`, which SfM uses too, for the frames it does not map).
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pycolmap

from posereg.baselines import SplitPoses
from posereg.errors import PoseregError
from posereg.geometry import world_to_camera_from_pose
from posereg.scene_map import Localization, SceneMap, image_ids, localize_in_map
from posereg.settings import FeatureSettings, Localize
from posereg.sfm import extract_and_match, fixed_intrinsics_options, glog_level, pinhole_camera

logger = logging.getLogger(__name__)

NOT_APPLICABLE = "no pinhole camera (camera.json): the frames are not perspective images, e.g. ultrasound B-mode"


def build_map(
    database: Path,
    names: Sequence[str],
    centres: np.ndarray,
    quats: np.ndarray,
    camera: Mapping,
    work_dir: Path,
    *,
    min_tri_angle_deg: float,
    max_reprojection_error_px: float,
    seed: int,
    quiet: bool = True,
) -> SceneMap:
    """Triangulate a map from the images ``names`` at their poses ``centres``, ``quats``.

    ``database`` holds the features and verified matches of (at least) these images; only the
    rows of ``names`` and the pairs among them are copied into ``work_dir/map.db``, and
    ``pycolmap.triangulate_points`` triangulates them with the poses and each image's camera in
    ``database`` (one for all, or per image) held fixed, into ``work_dir/model``; ``camera``
    (our camera.json dict) is the size they must have; no image is read (the map needs no colours). Points
    need a triangulation angle of at least ``min_tri_angle_deg`` and reprojection errors of at
    most ``max_reprojection_error_px``. One thread, pycolmap seeded with ``seed``.
    """
    database, work_dir = Path(database), Path(work_dir)
    names = list(names)
    if len(names) < 2:
        raise PoseregError(f"localize: needs at least 2 training images for a map, got {len(names)}")
    if not database.is_file():
        raise PoseregError(f"{database}: not found; expected the database.db of the sfm stage")
    expected = pinhole_camera(camera)
    work_dir.mkdir(parents=True, exist_ok=True)
    map_db = work_dir / "map.db"
    map_db.unlink(missing_ok=True)
    pose = {n: (c, q) for n, c, q in zip(names, np.asarray(centres), np.asarray(quats))}
    with pycolmap.Database.open(database) as src:
        old_ids = image_ids(src, names, database)
        _check_image_size(src, expected, database)
        rec, new_id = _posed_images(src, names, old_ids, pose)
        pairs = _copy_training_rows(src, map_db, rec, new_id)
    if pairs == 0:
        raise PoseregError(
            f"localize: no pair of the {len(names)} training images has verified matches in "
            f"{database}; expected training images that overlap"
        )
    rec = _triangulate(rec, map_db, work_dir, min_tri_angle_deg, max_reprojection_error_px, seed, quiet)
    if rec.num_points3D() == 0:
        raise PoseregError(
            f"localize: triangulated no 3-D point from {len(names)} training images ({pairs} verified "
            "pairs); expected training images that overlap with some baseline between them"
        )
    scene = SceneMap.of(rec, map_db, names, pairs)
    logger.info(
        "localize: map of %d points (%d observations) from %d training images, %d verified pairs",
        scene.num_points, scene.num_observations, len(names), pairs,
    )
    return scene


def _check_image_size(db: pycolmap.Database, expected: pycolmap.Camera, database: Path) -> None:
    sizes = {(c.width, c.height) for c in db.read_all_cameras()}
    if sizes != {(expected.width, expected.height)}:
        shown = ", ".join(f"{w}x{h}" for w, h in sorted(sizes))
        raise PoseregError(f"{database}: its images are {shown} but camera.json says "
                           f"{expected.width}x{expected.height}")


def _posed_images(
    db: pycolmap.Database, names: list[str], old_ids: dict[str, int], pose: dict[str, tuple[np.ndarray, np.ndarray]],
) -> tuple[pycolmap.Reconstruction, dict[int, int]]:
    """A reconstruction of the images ``names`` at their ``pose`` (centre, quaternion), no points yet,
    and each image's new id by its id ``old_ids`` in ``db``.

    Each image keeps the camera ``db`` gives it (one for all, or its own intrinsics). New ids keep
    the order of the old ones, so every pair keeps its (id1 < id2) order and its matches and
    two-view geometry copy over unswapped.
    """
    camera_of = {n: db.read_image(old_ids[n]).camera_id for n in names}
    order = sorted(names, key=old_ids.get)
    new_id = {old_ids[n]: k + 1 for k, n in enumerate(order)}
    rec = pycolmap.Reconstruction()
    for camera_id in sorted(set(camera_of.values())):
        rec.add_camera_with_trivial_rig(db.read_camera(camera_id))
    for name in order:
        R_cw, t_cw = world_to_camera_from_pose(*pose[name])
        image = pycolmap.Image(name=name, camera_id=camera_of[name], image_id=new_id[old_ids[name]])
        rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(pycolmap.Rotation3d(R_cw), t_cw))
    return rec, new_id


def _copy_training_rows(src: pycolmap.Database, map_db: Path, rec: pycolmap.Reconstruction,
                        new_id: dict[int, int]) -> int:
    """Write ``rec``'s rigs, cameras, frames and images into the new ``map_db``, with their keypoints and
    descriptors from ``src`` and the verified pairs among them; the number of those pairs.

    ``new_id`` maps each image's id in ``src`` to its id in ``rec``, in the order of both.
    """
    pair_ids, geometries = src.read_two_view_geometries()
    pairs = 0
    with pycolmap.Database.open(map_db) as dst, pycolmap.DatabaseTransaction(dst):
        for rig in rec.rigs.values():
            dst.write_rig(rig, use_rig_id=True)
        for cam in rec.cameras.values():
            dst.write_camera(cam, use_camera_id=True)
        for frame in rec.frames.values():
            dst.write_frame(frame, use_frame_id=True)
        for old, new in new_id.items():
            dst.write_image(rec.image(new), use_image_id=True)
            dst.write_keypoints(new, src.read_keypoints(old))
            dst.write_descriptors(new, src.read_descriptors(old))
        for pair_id, geometry in zip(pair_ids, geometries):
            a, b = pycolmap.pair_id_to_image_pair(pair_id)
            if a in new_id and b in new_id and len(geometry.inlier_matches):
                dst.write_matches(new_id[a], new_id[b], src.read_matches(a, b))
                dst.write_two_view_geometry(new_id[a], new_id[b], geometry)
                pairs += 1
    return pairs


def _triangulate(rec: pycolmap.Reconstruction, map_db: Path, work_dir: Path, min_tri_angle_deg: float,
                 max_reprojection_error_px: float, seed: int, quiet: bool) -> pycolmap.Reconstruction:
    """``rec``'s points triangulated from the matches in ``map_db``, poses and cameras held fixed, into ``work_dir/model``."""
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
        return pycolmap.triangulate_points(rec, map_db, work_dir, model_dir, clear_points=True, options=options)


def localize(
    scene: SceneMap,
    database: Path,
    names: Sequence[str],
    *,
    ratio: float,
    max_error_px: float,
    min_inliers: int,
    seed: int,
) -> Localization:
    """The test images ``names`` localised in the training map ``scene`` (:func:`posereg.scene_map.localize_in_map`);
    raises if one of them is a training image."""
    names = list(names)
    in_map = sorted(set(names) & set(scene.names))
    if in_map:
        raise PoseregError(f"localize: {len(in_map)} test images are also training images, e.g. {in_map[0]}")
    return localize_in_map(scene, Path(database), names, ratio=ratio, max_error_px=max_error_px, min_inliers=min_inliers,
                           seed=seed)


def run_localize(
    database: Path | None, camera: Mapping, split: SplitPoses, settings: Localize, *,
    image_dir: Path | None = None, features: FeatureSettings | None = None, intrinsics: Mapping | None = None,
) -> tuple[Localization, SceneMap]:
    """The localize baseline: a map of ``split``'s training images, its test images localised in it.

    ``database`` is the sfm stage's feature database; opening an SQLite database can write to
    it, so only a copy is opened and the stage's output stays as DVC hashed it. Without one
    (labels not from SfM), the split's images under ``image_dir`` are extracted and matched
    into a new one with ``features`` (the ``sfm`` section's, :attr:`posereg.settings.Sfm.features`), each image
    with its own camera where ``intrinsics`` gives them (:func:`posereg.io.frame_cameras`).
    """
    with tempfile.TemporaryDirectory(prefix="posereg-localize-") as work:
        if database is None:
            if image_dir is None or features is None:
                raise ValueError("run_localize: without a database, image_dir and features are needed")
            names = sorted(split.train_names + split.test_names)
            database = extract_and_match(Path(image_dir), names, camera, Path(work) / "sfm.db", features,
                                         intrinsics=intrinsics).database
        elif not Path(database).is_file():
            raise PoseregError(f"{database}: not found; expected the database.db of the sfm stage")
        else:
            database = Path(shutil.copy2(database, Path(work) / "sfm.db"))
        scene = build_map(
            database, split.train_names, split.train_centres, split.train_quats, camera, Path(work),
            min_tri_angle_deg=settings.min_tri_angle_deg, max_reprojection_error_px=settings.max_reprojection_error_px,
            seed=settings.seed,
        )
        found = localize(
            scene, database, split.test_names,
            ratio=settings.ratio, max_error_px=settings.max_error_px, min_inliers=settings.min_inliers, seed=settings.seed,
        )
    return found, scene
