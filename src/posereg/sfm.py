"""SfM labelling of camera frames from the images alone, with pycolmap.

The SpaceYNet thesis (SpaceYNet) labels unlabelled RGB frames with VisualSfM; here pycolmap's incremental
mapper does the same job: SIFT features into a database with one shared PINHOLE camera of the
known intrinsics, sequential, exhaustive or retrieval matching (hloc's pairs from retrieval, with a VLAD
of each image's SIFT features for the global descriptor), incremental mapping with the
intrinsics held fixed, and the largest model kept. The poses come back in our convention
(DESIGN.md, Conventions) through :func:`posereg.geometry.pose_from_world_to_camera`.

pycolmap reports most failures only in its log (an empty dict of models, images with no
features, pairs with no verified matches); :func:`run_sfm` checks for each of them and raises
:class:`~posereg.errors.PoseregError` with the counts.

A capture of more than ``sfm.max_mapped_frames`` frames is labelled in two steps (:func:`mapped_frames`):
that many frames, evenly spaced in the order given, are reconstructed by the incremental mapper, and every
other frame is localised in their model (:func:`posereg.scene_map.localize_in_map`, with the mapper's own
registration thresholds). The mapper's bundle adjustments grow faster than N² on a dense trajectory (each
3-D point is seen by more frames as N grows), while localising a frame in a model of fixed size costs the
same at any N (as COLMAP's ``image_registrator`` adds new images to an existing model).

SfM poses live in an arbitrary similarity frame; :func:`align_to_reference` brings them into
the frame of ground-truth camera centres with pycolmap's Sim(3) estimator and measures the
label error there.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pycolmap

from posereg.errors import PoseregError
from posereg.settings import FeatureSettings, Sfm
from posereg.geometry import pose_from_world_to_camera, rotation_error_deg, world_to_camera_from_pose
from posereg.scene_map import Localization, SceneMap, localize_in_map
from posereg.vlad import kmeans_vocabulary, to_root_sift, vlad

logger = logging.getLogger(__name__)

# pycolmap settings that are not params: COLMAP's own defaults, pinned so that a pycolmap release
# that changes them does not change the labels
MIN_NUM_INLIERS = 15  # of a two-view geometry, for a verified pair
INIT_MIN_NUM_INLIERS = 100  # of the mapper's initial pair
ABS_POSE_MIN_NUM_INLIERS = 30  # of an image registered by the mapper, or localised in its model
ABS_POSE_MAX_ERROR = 12.0  # px, the absolute pose's RANSAC threshold, the same two ways
MAX_RATIO = 0.8  # Lowe's ratio of 2D-3D matching to the model (COLMAP's default for SIFT matching)
# Retrieval matching's global descriptor, not params: a VLAD codebook of NetVLAD's 64 words, fitted on at most
# this many SIFT descriptors (the same share of each image's), and the images whose similarities to all are held
# at once, so that memory grows as N, not N², at N = 2000 images of 4096 features
RETRIEVAL_WORDS = 64
RETRIEVAL_SAMPLES = 20_000
RETRIEVAL_BLOCK = 256


@dataclass
class SfmResult:
    """Per-image SfM poses, in ``names`` order, and the summary of the kept model.

    ``centres`` (N, 3) and ``quats`` (N, 4, w x y z camera-to-world, ``qw >= 0``) are NaN
    where ``registered`` is False. ``mapped`` marks the images the mapper reconstructed; the others were
    localised in its model. ``model_dir`` holds the kept model (the mapped images) in COLMAP binary format.
    """

    names: list[str]
    registered: np.ndarray  # (N,) bool
    centres: np.ndarray  # (N, 3)
    quats: np.ndarray  # (N, 4)
    num_points3d: int
    mean_reprojection_error: float  # pixels
    num_models: int
    num_features: np.ndarray  # (N,) SIFT keypoints per image
    num_verified_pairs: int
    num_matched_pairs: int
    mapped: np.ndarray  # (N,) bool
    model_dir: Path | None = None
    reconstruction: pycolmap.Reconstruction | None = field(default=None, repr=False)

    @property
    def num_registered(self) -> int:
        return int(np.count_nonzero(self.registered))

    @property
    def num_images(self) -> int:
        return len(self.names)


@dataclass
class Alignment:
    """The SfM poses mapped into the reference frame, the Sim(3) that did it, the label error.

    ``ref = scale * rotation @ sfm + translation``. ``error`` holds ``position_rmse``,
    ``position_median``, ``position_max`` (reference units), ``rotation_median_deg``,
    ``rotation_max_deg`` and the counts ``num_aligned``, ``num_registered``, ``num_images``, and, where
    some images were localised rather than mapped, their own ``localised_position_median`` and
    ``localised_rotation_median_deg``; ``position_errors`` / ``rotation_errors_deg`` are per image, NaN where not aligned.
    """

    centres: np.ndarray  # (N, 3), NaN where not registered
    quats: np.ndarray  # (N, 4)
    scale: float
    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    error: dict[str, float | int]
    position_errors: np.ndarray  # (N,)
    rotation_errors_deg: np.ndarray  # (N,)

    def __iter__(self) -> Iterator:
        # Unpacks as ``poses, (scale, R, t), error``.
        yield (self.centres, self.quats)
        yield (self.scale, self.rotation, self.translation)
        yield self.error


def _pinhole_params(camera: Mapping) -> tuple[int, int, str]:
    model = camera.get("model")
    if model != "PINHOLE":
        raise PoseregError(f"sfm: camera model {model!r} is not supported; expected 'PINHOLE'")
    missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in camera]
    if missing:
        raise PoseregError(f"sfm: camera.json lacks {', '.join(missing)}")
    pinhole = [float(camera[k]) for k in ("fx", "fy", "cx", "cy")]
    if not all(np.isfinite(pinhole)) or pinhole[0] <= 0 or pinhole[1] <= 0:
        raise PoseregError(f"sfm: camera focal lengths must be positive, got fx={pinhole[0]}, fy={pinhole[1]}")
    return int(camera["width"]), int(camera["height"]), ",".join(repr(p) for p in pinhole)


def pinhole_camera(camera: Mapping, camera_id: int = 1) -> pycolmap.Camera:
    """The pycolmap camera of our camera.json dict (PINHOLE), validated as :func:`run_sfm` does."""
    width, height, _ = _pinhole_params(camera)
    params = [float(camera[k]) for k in ("fx", "fy", "cx", "cy")]
    return pycolmap.Camera(model="PINHOLE", width=width, height=height, params=params, camera_id=camera_id)


def fixed_intrinsics_options(seed: int, num_threads: int = 1) -> pycolmap.IncrementalPipelineOptions:
    """pycolmap's mapping/triangulation options with the intrinsics held fixed, on the CPU, seeded."""
    options = pycolmap.IncrementalPipelineOptions(
        num_threads=num_threads,
        random_seed=seed,
        ba_refine_focal_length=False,
        ba_refine_principal_point=False,
        ba_refine_extra_params=False,
        ba_use_gpu=False,
        extract_colors=False,
    )
    options.mapper.num_threads = num_threads
    options.mapper.random_seed = seed
    options.mapper.abs_pose_refine_focal_length = False
    options.mapper.abs_pose_refine_extra_params = False
    options.triangulation.random_seed = seed
    return options


@contextlib.contextmanager
def glog_level(level: int) -> Iterator[None]:
    before = pycolmap.logging.minloglevel
    pycolmap.logging.minloglevel = level
    try:
        yield
    finally:
        pycolmap.logging.minloglevel = before


@dataclass
class _DatabaseCounts:
    features: np.ndarray  # (N,) keypoints per image, names order; -1 where not in the database
    verified_pairs: int
    matched_pairs: int  # image pairs matched, verified or not
    camera_sizes: list[tuple[int, int]]


def _database_counts(database: Path, names: list[str]) -> _DatabaseCounts:
    with pycolmap.Database.open(database) as db:
        ids = {image.name: image.image_id for image in db.read_all_images()}
        features = np.array([db.num_keypoints_for_image(ids[n]) if n in ids else -1 for n in names])
        sizes = [(c.width, c.height) for c in db.read_all_cameras()]
        _, inliers = db.read_two_view_geometry_num_inliers()  # the verified pairs' only
        matched = db.num_matched_image_pairs()
    return _DatabaseCounts(features, int(np.count_nonzero(np.asarray(inliers) > 0)), matched, sizes)


def _count_summary(counts: np.ndarray) -> str:
    return f"min {counts.min()}, median {int(np.median(counts))}, max {counts.max()}"


@dataclass
class Features:
    """What :func:`extract_and_match` left in ``database``: SIFT keypoints per image, verified pairs."""

    database: Path
    num_features: np.ndarray  # (N,) keypoints per image, in the order of the names given
    num_verified_pairs: int
    num_matched_pairs: int  # the pairs matching tried, verified or not


def _check_images(image_dir: Path, names: list[str]) -> None:
    if len(names) < 2:
        raise PoseregError(f"sfm: needs at least 2 images, got {len(names)}")
    if len(set(names)) != len(names):
        raise PoseregError(f"sfm: image names repeat ({len(names) - len(set(names))} duplicates)")
    missing = [n for n in names if not (image_dir / n).is_file()]
    if missing:
        raise PoseregError(f"sfm: {len(missing)} of {len(names)} images not found in {image_dir}, e.g. {missing[0]}")


def extract_and_match(
    image_dir: Path,
    image_names: list[str],
    camera: Mapping,
    database: Path,
    settings: FeatureSettings,
    *,
    intrinsics: Mapping[str, Mapping] | None = None,
    num_threads: int = 1,
    quiet: bool = True,
) -> Features:
    """SIFT features of ``image_names`` and their verified matches into a new ``database``.

    One shared PINHOLE camera of ``camera`` (our camera.json dict); ``settings.matching`` is
    ``"sequential"`` (each image against the next ``settings.overlap`` ones, ordered by name as COLMAP
    does, with quadratic overlap; no loop detection, which needs a vocabulary tree), ``"exhaustive"``
    or ``"retrieval"`` (the pairs of :func:`retrieval_pairs` with ``settings.retrieval_k`` over a VLAD of
    each image's SIFT descriptors); at most ``settings.max_num_features`` keypoints per image. Pairs need
    ``MIN_NUM_INLIERS`` inliers of a two-view geometry. ``intrinsics`` (name -> camera.json
    dict, :func:`posereg.io.frame_cameras`) gives each image a camera of its own. Raises when
    pycolmap could not read an image, when fewer than two images have features, or when no pair
    is verified.
    """
    image_dir, database = Path(image_dir), Path(database)
    names = list(image_names)
    width, height, params = _check_inputs(image_dir, names, camera, settings, intrinsics)
    database.parent.mkdir(parents=True, exist_ok=True)
    database.unlink(missing_ok=True)

    pycolmap.set_random_seed(settings.seed)
    with glog_level(pycolmap.logging.WARNING if quiet else pycolmap.logging.minloglevel):
        counts = _extract(image_dir, names, database, params, (width, height), settings, intrinsics, num_threads)
        with_features = int(np.count_nonzero(counts))
        if with_features < 2:
            raise PoseregError(
                f"sfm: SIFT found features in {with_features} of {len(names)} images "
                f"(features per image: {_count_summary(counts)}); expected at least 2"
            )
        _match(database, names, settings, num_threads)
    found = _database_counts(database, names)
    if found.verified_pairs == 0:
        raise PoseregError(
            f"sfm: no image pair of {len(names)} images passed geometric verification "
            f"({settings.matching} matching, at least {MIN_NUM_INLIERS} inliers; features per image: "
            f"{_count_summary(counts)}); expected at least one"
        )
    return Features(database, counts, found.verified_pairs, found.matched_pairs)


def _check_inputs(image_dir: Path, names: list[str], camera: Mapping, settings: FeatureSettings,
                  intrinsics: Mapping[str, Mapping] | None) -> tuple[int, int, list[float]]:
    """The shared camera's (width, height, PINHOLE params), once the images and their intrinsics are there."""
    matching = settings.matching
    Sfm.check(matching=matching)
    _check_images(image_dir, names)
    width, height, params = _pinhole_params(camera)
    if intrinsics is not None:
        missing = [n for n in names if n not in intrinsics]
        if missing:
            raise PoseregError(f"sfm: {len(missing)} images have no intrinsics of their own, e.g. {missing[0]}")
        for name in names:
            if _pinhole_params(intrinsics[name])[:2] != (width, height):
                raise PoseregError(f"sfm: {name}'s camera is not {width}x{height} like camera.json")
    if matching == "sequential" and names != sorted(names):
        logger.warning("sfm: sequential matching orders images by name, not by the order given")
    if matching == "retrieval":
        _check_retrieval_k(settings.retrieval_k)
        # COLMAP's pairs file splits its lines at spaces and skips those starting with '#'
        unlisted = [n for n in names if n.startswith("#") or any(c.isspace() for c in n)]
        if unlisted:
            raise PoseregError(
                f"sfm.matching: retrieval cannot pair {len(unlisted)} images whose names hold white space or "
                f"start with '#', e.g. {unlisted[0]!r}; rename them, or use sequential or exhaustive matching"
            )
    return width, height, params


def _extract(image_dir: Path, names: list[str], database: Path, params: list[float], size: tuple[int, int],
             settings: FeatureSettings, intrinsics: Mapping[str, Mapping] | None, num_threads: int) -> np.ndarray:
    """SIFT keypoints of ``names`` into ``database``; the keypoints per image, once every image has been read."""
    reader = pycolmap.ImageReaderOptions(camera_model="PINHOLE", camera_params=params)
    extraction = pycolmap.FeatureExtractionOptions(
        num_threads=num_threads, use_gpu=False, max_image_size=settings.max_image_size
    )
    extraction.sift.max_num_features = settings.max_num_features
    pycolmap.extract_features(
        database,
        image_dir,
        image_names=names,
        camera_mode=pycolmap.CameraMode.SINGLE if intrinsics is None else pycolmap.CameraMode.PER_IMAGE,
        reader_options=reader,
        extraction_options=extraction,
        device=pycolmap.Device.cpu,
    )
    if intrinsics is not None:
        _set_intrinsics(database, intrinsics)
    found = _database_counts(database, names)
    counts = found.features
    if set(found.camera_sizes) != {size}:
        sizes = ", ".join(f"{w}x{h}" for w, h in found.camera_sizes)
        raise PoseregError(f"sfm: images are {sizes} but camera.json says {size[0]}x{size[1]}")
    unread = [n for n, c in zip(names, counts) if c < 0]
    if unread:
        raise PoseregError(
            f"sfm: pycolmap could not read {len(unread)} of {len(names)} images, e.g. "
            f"{unread[0]} (unreadable, or not the size of the first image)"
        )
    return counts


def _match(database: Path, names: list[str], settings: FeatureSettings, num_threads: int) -> None:
    """Match the features in ``database`` (sequential, exhaustive or retrieval pairs) and verify each pair's geometry."""
    matching_options = pycolmap.FeatureMatchingOptions(num_threads=num_threads, use_gpu=False)
    verification = pycolmap.TwoViewGeometryOptions(min_num_inliers=MIN_NUM_INLIERS)
    verification.ransac.random_seed = settings.seed
    verification.ransac.num_threads = num_threads
    if settings.matching == "sequential":
        pairing = pycolmap.SequentialPairingOptions(
            overlap=settings.overlap, quadratic_overlap=True, loop_detection=False, num_threads=num_threads,
        )
        pycolmap.match_sequential(database, matching_options, pairing, verification, device=pycolmap.Device.cpu)
    elif settings.matching == "exhaustive":
        pycolmap.match_exhaustive(
            database, matching_options, pycolmap.ExhaustivePairingOptions(), verification, device=pycolmap.Device.cpu
        )
    else:
        if settings.retrieval_k >= len(names) - 1:
            pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names))]  # every pair: no need to rank
        else:
            pairs = retrieval_pairs(vlad_descriptors(database, names, settings.seed), settings.retrieval_k)
        logger.info("sfm: retrieval matching of %d pairs of %d images (k = %d)", len(pairs), len(names),
                    settings.retrieval_k)
        with tempfile.TemporaryDirectory(dir=database.parent) as scratch:
            pairs_file = Path(scratch) / "pairs.txt"
            pairs_file.write_text("".join(f"{names[i]} {names[j]}\n" for i, j in pairs))
            pycolmap.match_image_pairs(
                database, matching_options, pycolmap.ImportedPairingOptions(match_list_path=pairs_file), verification,
                device=pycolmap.Device.cpu,
            )


def vlad_descriptors(database: Path, names: list[str], seed: int) -> np.ndarray:
    """(N, RETRIEVAL_WORDS * 128) float32 unit VLADs of ``names``' SIFT descriptors in ``database``; zero rows where none.

    The codebook is fitted per run by seeded k-means++ (:func:`posereg.vlad.kmeans_vocabulary`) on a seeded draw
    of each image's RootSIFT descriptors, RETRIEVAL_SAMPLES in all (fewer words where there are fewer
    descriptors than RETRIEVAL_WORDS). Each image's descriptors are read twice, once for the draw and once for
    its VLAD, rather than all held at once (1 GB at 2000 images of 4096 features).
    """
    rng = np.random.default_rng(seed)
    per_image = -(-RETRIEVAL_SAMPLES // len(names))
    with pycolmap.Database.open(database) as db:
        ids = {image.name: image.image_id for image in db.read_all_images()}

        def local(name: str) -> np.ndarray:
            return to_root_sift(db.read_descriptors(ids[name]).data.reshape(-1, 128))

        pool = []
        for name in names:
            desc = local(name)
            pool.append(desc[np.sort(rng.choice(len(desc), per_image, replace=False))] if len(desc) > per_image
                        else desc)
        pool = np.concatenate(pool)
        vocabulary = kmeans_vocabulary(pool, min(RETRIEVAL_WORDS, len(pool)), seed)
        return np.array([vlad(local(name), vocabulary) for name in names], dtype=np.float32)


def _check_retrieval_k(k: int) -> None:
    Sfm.check(retrieval_k=int(k) if isinstance(k, np.integer) else k)


def retrieval_pairs(descriptors: np.ndarray, k: int) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, in order, where ``j`` is one of row ``i``'s ``k`` most similar rows or ``i``
    one of ``j``'s: hloc's pairs from retrieval, symmetrised and deduplicated, at most N·k of them.

    Similarity is the dot product of the rows (the cosine of unit descriptors, (N, D)); a tie goes to the lower
    row; an all-zero row (an image without features) is in no pair and no row's neighbour. ``k >= N - 1`` gives
    every pair of the rows that are not zero. Computed RETRIEVAL_BLOCK rows at a time, so memory is
    O(RETRIEVAL_BLOCK · N).
    """
    _check_retrieval_k(k)
    desc = np.asarray(descriptors)
    empty = ~np.any(desc != 0, axis=1)  # (N,)
    keep = min(k, len(desc) - 1)
    pairs = set()
    for start in range(0, len(desc), RETRIEVAL_BLOCK):
        rows = np.arange(start, min(start + RETRIEVAL_BLOCK, len(desc)))
        sim = (desc[rows] @ desc.T).astype(np.float64)  # (B, N)
        sim[:, empty] = -np.inf
        sim[np.arange(len(rows)), rows] = -np.inf  # not itself
        nearest = np.argsort(-sim, axis=1, kind="stable")[:, :keep]  # (B, keep), ties to the lower row
        for i, row, similar in zip(rows, nearest, sim):
            if not empty[i]:
                pairs.update((min(i, j), max(i, j)) for j in row[np.isfinite(similar[row])].tolist())
    return sorted((int(i), int(j)) for i, j in pairs)


def _set_intrinsics(database: Path, intrinsics: Mapping[str, Mapping]) -> None:
    """Each image's camera in ``database`` (one per image, PER_IMAGE mode) set to its own intrinsics."""
    with pycolmap.Database.open(database) as db, pycolmap.DatabaseTransaction(db):
        for image in db.read_all_images():
            cam = db.read_camera(image.camera_id)
            cam.params = [float(intrinsics[image.name][k]) for k in ("fx", "fy", "cx", "cy")]
            db.update_camera(cam)


def reconstruct(
    features: Features, image_dir: Path, names: list[str], *, seed: int, num_threads: int = 1,
    mapper_options: Mapping | None = None, quiet: bool = True,
) -> tuple[pycolmap.Reconstruction, int]:
    """The largest model pycolmap's incremental mapper builds from ``features``, and how many it built.

    Intrinsics held fixed; ``mapper_options`` are extra :class:`pycolmap.IncrementalPipelineOptions`
    fields, e.g. ``{"mapper": {"init_min_tri_angle": 8}}``.
    """
    options = fixed_intrinsics_options(seed, num_threads)
    options.mapper.init_min_num_inliers = INIT_MIN_NUM_INLIERS
    options.mapper.abs_pose_min_num_inliers = ABS_POSE_MIN_NUM_INLIERS
    options.mapper.abs_pose_max_error = ABS_POSE_MAX_ERROR
    if mapper_options:
        options.mergedict(dict(mapper_options))
    pycolmap.set_random_seed(seed)
    with glog_level(pycolmap.logging.WARNING if quiet else pycolmap.logging.minloglevel), \
            tempfile.TemporaryDirectory(dir=features.database.parent) as scratch:
        models = pycolmap.incremental_mapping(features.database, image_dir, scratch, options)
    if not models:
        raise PoseregError(
            f"sfm: pycolmap reconstructed no model from {len(names)} images (features per image: "
            f"{_count_summary(features.num_features)}; {features.num_verified_pairs} verified pairs); "
            "expected at least one"
        )
    return max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D())), len(models)


def poses_in(rec: pycolmap.Reconstruction, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(registered (N,), centres (N, 3), quats (N, 4)) of ``names`` in ``rec``, NaN where not registered."""
    registered = np.zeros(len(names), dtype=bool)
    centres = np.full((len(names), 3), np.nan)
    quats = np.full((len(names), 4), np.nan)
    for i, name in enumerate(names):
        image = rec.find_image_with_name(name)
        if image is None or not image.has_pose:
            continue
        cam_from_world = image.cam_from_world()
        centres[i], quats[i] = pose_from_world_to_camera(cam_from_world.rotation.matrix(), cam_from_world.translation)
        registered[i] = True
    return registered, centres, quats


def run_sfm(
    image_dir: Path,
    image_names: list[str],
    camera: Mapping,
    work_dir: Path,
    settings: FeatureSettings,
    *,
    intrinsics: Mapping[str, Mapping] | None = None,
    num_threads: int = 1,
    mapper_options: Mapping | None = None,
    quiet: bool = True,
) -> SfmResult:
    """Label ``image_names`` (files under ``image_dir``) with SfM poses; see :class:`SfmResult`.

    :func:`extract_and_match` of the :func:`mapped_frames` (at most ``settings.max_mapped_frames``) into
    ``work_dir/database.db``, :func:`reconstruct`, the largest model written to ``work_dir/model/`` (COLMAP
    binary), and the other images, if any, localised in it (:func:`localize_unmapped`, their features added to
    the database); all rebuilt from scratch on every call. Runs on the CPU with ``num_threads`` threads and
    pycolmap's PRNG seeded with ``settings.seed``; with one thread the result repeats exactly.
    """
    image_dir, work_dir = Path(image_dir), Path(work_dir)
    names = list(image_names)
    mapped = mapped_frames(len(names), settings.max_mapped_frames)
    if not mapped.all():  # else extract_and_match checks them all
        _check_inputs(image_dir, names, camera, settings, intrinsics)
    map_names = [n for n, m in zip(names, mapped) if m]
    model_dir = work_dir / "model"
    shutil.rmtree(model_dir, ignore_errors=True)
    features = extract_and_match(
        image_dir, map_names, camera, work_dir / "database.db", settings, intrinsics=intrinsics,
        num_threads=num_threads, quiet=quiet,
    )
    rec, num_models = reconstruct(features, image_dir, map_names, seed=settings.seed, num_threads=num_threads,
                                  mapper_options=mapper_options, quiet=quiet)
    model_dir.mkdir(parents=True)
    rec.write(model_dir)
    registered, centres, quats = poses_in(rec, names)
    num_features = np.zeros(len(names), dtype=features.num_features.dtype)
    num_features[mapped] = features.num_features
    if not mapped.all():
        rest = ~mapped
        found, num_features[rest] = localize_unmapped(
            rec, features, image_dir, [n for n, m in zip(names, rest) if m], camera, settings,
            intrinsics=intrinsics, num_threads=num_threads, quiet=quiet,
        )
        registered[rest], centres[rest], quats[rest] = ~found.failed, found.centres, found.quats
    result = SfmResult(
        names=names,
        registered=registered,
        centres=centres,
        quats=quats,
        num_points3d=int(rec.num_points3D()),
        mean_reprojection_error=float(rec.compute_mean_reprojection_error()),
        num_models=num_models,
        num_features=num_features,
        num_verified_pairs=features.num_verified_pairs,
        num_matched_pairs=features.num_matched_pairs,
        mapped=mapped,
        model_dir=model_dir,
        reconstruction=rec,
    )
    logger.info(
        "sfm: registered %d of %d images (%d mapped, the others localised) in the largest of %d models; "
        "%d points, mean reprojection error %.3f px",
        result.num_registered, len(names), len(map_names), num_models, result.num_points3d,
        result.mean_reprojection_error,
    )
    return result


def mapped_frames(n: int, max_mapped: int | None) -> np.ndarray:
    """(n,) bool: the frames the incremental mapper reconstructs. All of them when ``max_mapped`` is None or
    at least ``n``; else ``max_mapped`` (>= 2) of them evenly spaced in the order given, the first and the last
    included (a video's or a tracked sweep's time order; for an unordered photo collection an arbitrary
    but even draw)."""
    mapped = np.zeros(n, dtype=bool)
    if max_mapped is None or max_mapped >= n:
        mapped[:] = True
    else:
        mapped[np.linspace(0, n - 1, max_mapped).round().astype(int)] = True
    return mapped


def localize_unmapped(
    rec: pycolmap.Reconstruction, features: Features, image_dir: Path, names: list[str], camera: Mapping,
    settings: FeatureSettings, *, intrinsics: Mapping[str, Mapping] | None = None, num_threads: int = 1,
    quiet: bool = True,
) -> tuple[Localization, np.ndarray]:
    """The images ``names``, which the mapper did not see, localised in its model ``rec``, and their keypoint counts.

    Their SIFT features (the same extraction as the mapped images') are added to ``features.database``, so that
    it holds every image's; each is matched to the model's points and posed with the mapper's own thresholds
    (ratio ``MAX_RATIO``, RANSAC at ``ABS_POSE_MAX_ERROR`` px, at least ``ABS_POSE_MIN_NUM_INLIERS`` inliers).
    An image that fails is left unregistered, as one the mapper could not register.
    """
    width, height, params = _pinhole_params(camera)
    with glog_level(pycolmap.logging.WARNING if quiet else pycolmap.logging.minloglevel):
        counts = _extract(image_dir, names, features.database, params, (width, height), settings, intrinsics,
                          num_threads)
    scene = SceneMap.of(rec, features.database, [rec.images[i].name for i in rec.reg_image_ids()],
                        features.num_verified_pairs)
    found = localize_in_map(scene, features.database, names, ratio=MAX_RATIO, max_error_px=ABS_POSE_MAX_ERROR,
                            min_inliers=ABS_POSE_MIN_NUM_INLIERS, seed=settings.seed)
    logger.info("sfm: localised %d of %d unmapped images in the model of %d points", int((~found.failed).sum()),
                len(names), scene.num_points)
    return found, counts


def align_to_reference(
    result: SfmResult,
    ref_centres: Mapping[str, np.ndarray],
    ref_quats: Mapping[str, np.ndarray],
    *,
    max_error: float | None = None,
) -> Alignment:
    """Sim(3)-align the registered SfM poses to reference camera centres; see :class:`Alignment`.

    The similarity is fitted to the centres of the images that are both registered and in
    ``ref_centres`` (at least 3, not all on one line): least squares with
    ``pycolmap.estimate_sim3d``, or, when ``max_error`` (reference units) is given,
    LO-RANSAC with ``pycolmap.estimate_sim3d_robust``. It is then applied to every registered
    pose, rotation included; the rotation error is measured against ``ref_quats``.
    """
    names = result.names
    common = [i for i, n in enumerate(names) if result.registered[i] and n in ref_centres]
    if len(common) < 3:
        raise PoseregError(
            f"sfm: only {len(common)} of {result.num_registered} registered images have a "
            f"reference pose; Sim(3) alignment needs at least 3"
        )
    src = np.ascontiguousarray(result.centres[common], dtype=np.float64)
    tgt = np.ascontiguousarray([np.asarray(ref_centres[names[i]], dtype=np.float64) for i in common])
    if max_error is None:
        tgt_from_src = pycolmap.estimate_sim3d(src, tgt)
    else:
        ransac = pycolmap.RANSACOptions(max_error=max_error, random_seed=0)
        found = pycolmap.estimate_sim3d_robust(src, tgt, ransac)
        tgt_from_src = found["tgt_from_src"] if found else None
    if tgt_from_src is None or not np.isfinite(tgt_from_src.scale) or tgt_from_src.scale <= 0:
        raise PoseregError(
            f"sfm: Sim(3) alignment of {len(common)} camera centres failed (degenerate: "
            f"coincident or collinear centres?)"
        )

    centres = np.full_like(result.centres, np.nan)
    quats = np.full_like(result.quats, np.nan)
    for i in np.flatnonzero(result.registered):
        R_cw, t_cw = world_to_camera_from_pose(result.centres[i], result.quats[i])
        cam_from_world = tgt_from_src.transform_camera_world(
            pycolmap.Rigid3d(pycolmap.Rotation3d(R_cw), t_cw)
        )
        centres[i], quats[i] = pose_from_world_to_camera(
            cam_from_world.rotation.matrix(), cam_from_world.translation
        )

    position_errors = np.full(len(names), np.nan)
    rotation_errors = np.full(len(names), np.nan)
    position_errors[common] = np.linalg.norm(centres[common] - tgt, axis=1)
    with_quat = [i for i in common if names[i] in ref_quats]
    if with_quat:
        rotation_errors[with_quat] = rotation_error_deg(
            quats[with_quat], np.array([ref_quats[names[i]] for i in with_quat], dtype=np.float64)
        )
    err = position_errors[common]
    rot = rotation_errors[with_quat]
    error = {
        "position_rmse": float(np.sqrt(np.mean(err**2))),
        "position_median": float(np.median(err)),
        "position_max": float(np.max(err)),
        "rotation_median_deg": float(np.median(rot)) if len(rot) else float("nan"),
        "rotation_max_deg": float(np.max(rot)) if len(rot) else float("nan"),
        "num_aligned": len(common),
        "num_registered": result.num_registered,
        "num_images": result.num_images,
    }
    if not result.mapped.all():  # the frames localised in the mapped frames' model, on their own
        error["localised_position_median"] = float(np.nanmedian(position_errors[~result.mapped]))
        error["localised_rotation_median_deg"] = float(np.nanmedian(rotation_errors[~result.mapped]))
    return Alignment(
        centres=centres,
        quats=quats,
        scale=float(tgt_from_src.scale),
        rotation=np.array(tgt_from_src.rotation.matrix()),
        translation=np.array(tgt_from_src.translation).reshape(3),
        error=error,
        position_errors=position_errors,
        rotation_errors_deg=rotation_errors,
    )


def observed_points(
    model_dir: Path, names: list[str], sim3: Mapping | None = None, max_points: int = 64
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``max_points`` SfM 3-D points seen in each image of ``names``: (N, M, 3) and a (N, M) mask.

    Points are mapped by the ``sim3`` of sfm.json (``scale``, ``rotation``, ``translation``) into
    the labels' frame; an image the model does not hold gets an all-False mask row. The points of
    an image are taken evenly over its observations, so the choice is deterministic.
    """
    rec = pycolmap.Reconstruction(str(model_dir))
    by_name = {img.name: img for img in rec.images.values()}
    points = np.zeros((len(names), max_points, 3))
    mask = np.zeros((len(names), max_points), dtype=bool)
    for i, name in enumerate(names):
        img = by_name.get(name)
        if img is None or not img.has_pose:
            continue
        ids = sorted(p.point3D_id for p in img.points2D if p.has_point3D())
        if not ids:
            continue
        pick = [ids[j] for j in np.linspace(0, len(ids) - 1, min(max_points, len(ids))).round().astype(int)]
        xyz = np.array([rec.points3D[pid].xyz for pid in pick])
        if sim3 is not None:
            xyz = sim3["scale"] * xyz @ np.asarray(sim3["rotation"]).T + np.asarray(sim3["translation"])
        points[i, : len(pick)] = xyz
        mask[i, : len(pick)] = True
    return points, mask
