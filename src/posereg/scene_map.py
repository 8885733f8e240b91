"""A map of 3-D points with one SIFT descriptor each, and images localised in it.

Two users: the localize baseline (:mod:`posereg.baselines.localization`) localises the test images in a map
triangulated at the training poses, and SfM (:mod:`posereg.sfm`) localises the frames it did not reconstruct
in the model of those it did, when a capture has more frames than ``sfm.max_mapped_frames``.

- Each map point carries the mean of its observations' SIFT descriptors (direct 2D–3D matching, Sattler et
  al., ICCV 2011); an image's descriptors are matched to them by exact nearest neighbours (OpenCV's
  BFMatcher) with Lowe's ratio test (:func:`match_to_map`).
- Its pose is ``pycolmap.estimate_and_refine_absolute_pose`` of those matches, its camera in the feature
  database held fixed: LO-RANSAC, seeded, one thread, then refinement (:func:`localize_in_map`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pycolmap

from posereg.errors import PoseregError
from posereg.geometry import pose_from_world_to_camera

logger = logging.getLogger(__name__)


@dataclass
class SceneMap:
    """The points of a reconstruction, one SIFT descriptor each.

    A point's descriptor is the mean of its observations' descriptors; ``point_ids`` are the
    points' ids in ``reconstruction``, whose images are ``names``.
    """

    reconstruction: pycolmap.Reconstruction = field(repr=False)
    names: list[str]
    xyz: np.ndarray  # (P, 3)
    point_ids: np.ndarray  # (P,)
    descriptors: np.ndarray  # (P, 128) float32
    num_observations: int
    num_pairs: int  # verified pairs it was built from

    @property
    def num_points(self) -> int:
        return len(self.xyz)

    @classmethod
    def of(cls, rec: pycolmap.Reconstruction, database: Path, names: list[str], pairs: int) -> SceneMap:
        """``rec``'s points with their descriptors, read from the feature ``database`` ``rec`` was built from."""
        with pycolmap.Database.open(database) as db:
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
        return cls(rec, names, xyz, point_ids, descriptors, observations, pairs)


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


def image_ids(db: pycolmap.Database, names: Sequence[str], database: Path) -> dict[str, int]:
    """Each of ``names``' image id in ``db`` (opened from ``database``); raises naming one that is not there."""
    ids = {image.name: image.image_id for image in db.read_all_images()}
    missing = [n for n in names if n not in ids]
    if missing:
        raise PoseregError(
            f"{database}: {len(missing)} of {len(names)} images are not in the database, e.g. "
            f"{missing[0]}; expected the database.db the sfm stage wrote for these frames"
        )
    return {n: ids[n] for n in names}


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


def localize_in_map(
    scene: SceneMap,
    database: Path,
    names: Sequence[str],
    *,
    ratio: float,
    max_error_px: float,
    min_inliers: int,
    seed: int,
) -> Localization:
    """Poses of the images ``names`` in ``scene``'s frame, from their features in ``database``.

    Each image's SIFT descriptors are matched to the map (:func:`match_to_map`) and its pose
    comes from ``pycolmap.estimate_and_refine_absolute_pose`` with the image's camera in
    ``database`` held fixed (LO-RANSAC at ``max_error_px``, seeded, one thread, then
    refinement). An image with no features, fewer matches than ``min_inliers``, or fewer
    inliers gets a NaN pose.
    """
    estimation = pycolmap.AbsolutePoseEstimationOptions()
    estimation.ransac.max_error = max_error_px
    estimation.ransac.random_seed = seed
    estimation.ransac.num_threads = 1
    refinement = pycolmap.AbsolutePoseRefinementOptions()
    refinement.refine_focal_length = False
    refinement.refine_extra_params = False

    names = list(names)
    n = len(names)
    centres, quats = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    num_matches, num_inliers = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
    with pycolmap.Database.open(database) as db:
        ids = image_ids(db, names, database)
        for i, name in enumerate(names):
            keypoints = db.read_keypoints(ids[name])
            cam = db.read_camera(db.read_image(ids[name]).camera_id)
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
                    "localising %s: %d features, %d matches, %d inliers (< %d); counted as a failure",
                    name, len(keypoints), num_matches[i], num_inliers[i], min_inliers,
                )
                continue
            cam_from_world = found["cam_from_world"]
            centres[i], quats[i] = pose_from_world_to_camera(
                cam_from_world.rotation.matrix(), cam_from_world.translation
            )
    return Localization(names, centres, quats, num_matches, num_inliers)
