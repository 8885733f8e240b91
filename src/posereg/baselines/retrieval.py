"""**retrieve** is the point of Sattler et al. (CVPR 2019, "Understanding the limitations of
CNN-based absolute camera pose regression"): a pose regressor behaves like image retrieval, so
the pose of the most similar training image, or an average over the top k, is what it has to
beat (:func:`retrieve`, run by :func:`run_retrieve`). The global descriptor needs no
pretrained weights: VLAD (Jégou et al., CVPR 2010; intra-normalised, Arandjelović & Zisserman,
CVPR 2013) over RootSIFT on a dense grid (DenseVLAD, Torii et al., CVPR 2015, the retrieval
baseline of Sattler et al.) or at DoG keypoints, with a codebook learned on the training images
by seeded k-means++ (:mod:`posereg.vlad`, which SfM's retrieval matching shares); or a downsampled,
zero-mean, unit-norm thumbnail (the "tiny image"). Its descriptors come from the images themselves,
so it also runs on data SfM does not label.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from posereg import io
from posereg.baselines import SplitPoses
from posereg.chance import chordal_mean_quaternion
from posereg.errors import PoseregError
from posereg.settings import Retrieve
from posereg.vlad import kmeans_vocabulary, to_root_sift, vlad

logger = logging.getLogger(__name__)

DENSE_BINS_PX = (4.0, 6.0, 8.0)  # spatial bin widths of dense SIFT (Torii et al. 2015 add 10)
# The training images' local descriptors kept between the vocabulary's passes; beyond this they are computed
# again when asked again (the same values). Dense SIFT of 6592 frames at 512 px would be 41 GB.
KEPT_DESCRIPTORS_MIB = 2048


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


def read_gray(image_dir: Path, names: Sequence[str], max_image_size: int | None) -> list[np.ndarray]:
    return list(GrayImages(image_dir, names, max_image_size))


class GrayImages(Sequence):
    """The grayscale images ``names`` under ``image_dir``, each read from disk when it is used, and one whose
    longer side exceeds ``max_image_size`` downscaled to it (area interpolation)."""

    def __init__(self, image_dir: Path, names: Sequence[str], max_image_size: int | None):
        self.image_dir, self.names, self.max_image_size = image_dir, list(names), max_image_size

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, i):
        image = io.read_image(io.resolve_inside(self.image_dir, self.names[i]), cv2.IMREAD_GRAYSCALE)
        h, w = image.shape[:2]
        if self.max_image_size is None or max(h, w) <= self.max_image_size:
            return image
        scale = self.max_image_size / max(h, w)
        return cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)


class _Described(Sequence):
    """Each image's local descriptors, computed when first asked and kept while all kept fit in
    :data:`KEPT_DESCRIPTORS_MIB` (then computed again when asked again: the same values in less memory)."""

    def __init__(self, images: Sequence[np.ndarray], describe):
        self.images, self.describe, self.kept, self.kept_bytes = images, describe, {}, 0

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, i):
        if i in self.kept:
            return self.kept[i]
        desc = self.describe(self.images[i])
        if self.kept_bytes + desc.nbytes <= KEPT_DESCRIPTORS_MIB * 2**20:
            self.kept[i], self.kept_bytes = desc, self.kept_bytes + desc.nbytes
        return desc


def root_sift(image: np.ndarray, *, dense_step: int | None, max_features: int) -> np.ndarray:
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
    return to_root_sift(desc)


def learn_vocabulary(descriptors: Sequence[np.ndarray], size: int, seed: int, max_samples: int = 20_000) -> np.ndarray:
    """(size, 128) k-means++ centres of the descriptors, on a seeded sample of at most ``max_samples`` of all
    the images' rows together. Two passes over ``descriptors`` (count, then take the sampled rows), so that
    no more than the sample is ever held at once."""
    counts = np.array([len(descriptors[i]) for i in range(len(descriptors))], dtype=np.int64)
    total = int(counts.sum())
    if total < size:
        raise PoseregError(
            f"retrieve.vocabulary_size: {size} words but the training images give {total} "
            "SIFT descriptors; expected textured images or a smaller vocabulary"
        )
    rng = np.random.default_rng(seed)
    picked = np.sort(rng.choice(total, max_samples, replace=False)) if total > max_samples else np.arange(total)
    starts = np.cumsum(counts) - counts
    owner = np.searchsorted(starts, picked, side="right") - 1  # the image each sampled row is of
    rows = [descriptors[i][picked[owner == i] - starts[i]] for i in np.unique(owner)]
    return kmeans_vocabulary(np.concatenate([np.zeros((0, 128), np.float32), *rows], axis=0), size, seed)


def thumbnail(image: np.ndarray, width: int = 32) -> np.ndarray:
    """A zero-mean, unit-norm thumbnail ``width`` pixels wide (aspect kept); zeros for a flat image."""
    h, w = image.shape[:2]
    small = cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    small = small.astype(np.float64).ravel()
    small -= small.mean()
    norm = np.linalg.norm(small)
    return small / norm if norm > 1e-3 else np.zeros_like(small)


def global_descriptors(
    train: list[np.ndarray], query: list[np.ndarray], descriptor: str, *,
    vocabulary_size: int, dense_step: int, max_features: int, seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-norm global descriptors (N_train, D), (N_query, D) of grayscale images; zero rows where featureless.

    The VLAD codebook is learned on the training images only.
    """
    Retrieve.check(descriptor=descriptor)
    if descriptor == "thumbnail":
        return np.array([thumbnail(i) for i in train]), np.array([thumbnail(i) for i in query])
    step = dense_step if descriptor == "dense_vlad" else None

    def describe(image: np.ndarray) -> np.ndarray:
        return root_sift(image, dense_step=step, max_features=max_features)

    local_train = _Described(train, describe)
    vocabulary = learn_vocabulary(local_train, vocabulary_size, seed)
    train_desc = np.array([vlad(local_train[i], vocabulary) for i in range(len(train))])
    query_desc = np.array([vlad(describe(query[i]), vocabulary) for i in range(len(query))])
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
    *, k: int, weighting: str,
) -> Retrieval:
    """For each query, the poses of its ``k`` most similar training images (cosine), averaged.

    ``weighting="similarity"`` weights the k poses by their similarity (clipped at 0; uniform
    if all are 0). Ties go to the earlier training row. A query whose descriptor is all zero
    (no features) fails.
    """
    Retrieve.check(weighting=weighting)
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


def run_retrieve(image_dir: Path, split: SplitPoses, settings: Retrieve) -> Retrieval:
    """The retrieve baseline: each test image of ``split`` gets the pose of its nearest training images."""
    descriptor = settings.descriptor
    train_desc, test_desc = global_descriptors(
        GrayImages(image_dir, split.train_names, settings.max_image_size),
        GrayImages(image_dir, split.test_names, settings.max_image_size), descriptor,
        vocabulary_size=settings.vocabulary_size, dense_step=settings.dense_step, max_features=settings.max_features,
        seed=settings.seed,
    )
    found = retrieve(train_desc, test_desc, split.train_centres, split.train_quats, k=settings.k,
                     weighting=settings.weighting)
    if found.failed.any():
        logger.warning("retrieve: %d test images have no %s descriptor; counted as failures",
                       int(found.failed.sum()), descriptor)
    return found
