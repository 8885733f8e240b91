"""The typed settings of params.yaml: one frozen dataclass per section, read and validated once.

Each field declares its check beside it (:func:`integer`, :func:`number`, :func:`choice`, ...), so a
section's bounds and choices live in one place; ``Sfm.of(params)`` reads the ``sfm`` section and
fails with the same one-line :class:`~posereg.errors.PoseregError` as every other param
(``sfm.overlap: expected an integer >= 1, got 0``). The keys params.yaml may hold are these
dataclasses' fields (:func:`check_keys`): any other key is a typo and is refused with the nearest one.

Sections whose keys the user chooses (``models``, ``combine``, ``capture.folder.options``,
``evaluate.thresholds``) are declared :func:`user_keyed` and validated where they are used, as is
a value whose check needs the data (``crop.box``, a threshold in the data's units) or the source
(``capture.room.trajectory`` for the room, ``capture.folder.path`` for an import). This module imports only
:mod:`posereg.params`, so validating params needs neither torch nor pycolmap, and a stage that reads
its settings depends on no other module's code (tests/test_lineage.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from difflib import get_close_matches
from typing import Any, Callable, ClassVar

from posereg.errors import PoseregError
from posereg.params import Section, read_seeds, read_yaml

# The choices of the params with a fixed set of values: declared here once, taken by a field below, and
# imported from here by the code that acts on them.
LOSSES = ("l2", "l1", "scaled_l2", "scaled_l1", "posenet", "homoscedastic", "reprojection")
SFM_LABELS = ("auto", "sfm")  # SfM unless the capture brings its own poses, or always SfM
MATCHING = ("sequential", "exhaustive", "retrieval")
CROP_MODES = ("auto", "none", "center_square", "box")
RESIZE_MODES = ("none", "shorter", "square")
METHODS = ("zscore", "none")
STRATEGIES = ("random", "blocks", "given")
DESCRIPTORS = ("dense_vlad", "vlad", "thumbnail")
WEIGHTINGS = ("uniform", "similarity")
# The angle a threshold's bound is on: the geodesic rotation error, or the ultrasound PoseNet thesis's
# Euclidean distance of xyz Euler angles (its "% within 10°", §3.1.1).
ANGLE_ERRORS = ("geodesic", "euler")
OPTIMIZERS = ("adam", "amsgrad", "sgd", "adadelta", "rmsprop")
SCHEDULES = ("none", "exponential", "step", "cosine", "time", "piecewise")
DEVICES = ("auto", "cpu", "cuda")
PRECISIONS = ("auto", "fp32", "bf16", "fp16")


def _spec(read: Callable[[Section, str], Any], **meta) -> Any:
    return field(metadata={"read": read, **meta})


def integer(*, min: int | None = None, max: int | None = None) -> Any:
    return _spec(lambda s, k: s.integer(k, min=min, max=max))


def optional_integer(*, min: int | None = None) -> Any:
    """None, or an integer >= ``min`` (``capture.turntable.frames: null`` = the full grid)."""
    return _spec(lambda s, k: None if s.get(k) is None else s.integer(k, min=min))


def number(*, min: float | None = None, max: float | None = None, exclusive: bool = False) -> Any:
    return _spec(lambda s, k: s.number(k, min=min, max=max, exclusive=exclusive))


def number_or(word: str, *, min: float | None = None) -> Any:
    """``word`` (``train.beta: auto``) or a number >= ``min``."""
    def read(s: Section, k: str) -> float | str:
        value = s.get(k)
        if value == word:
            return word
        try:
            return s.number(k, min=min)
        except PoseregError:
            raise s.fail(k, value, f"{word!r} or a number >= {min}") from None

    return _spec(read)


def choice(choices: tuple[str, ...]) -> Any:
    return _spec(lambda s, k: s.choice(k, choices), choices=choices)


def boolean() -> Any:
    return _spec(lambda s, k: s.boolean(k))


def checked_where_used() -> Any:
    """A value whose check needs the data or the source it applies to: taken as given here."""
    return _spec(lambda s, k: s.get(k), where_used=True)


def _mapping(what: str) -> Callable[[Section, str], dict]:
    def read(s: Section, k: str) -> dict:
        value = s.get(k)
        if value is not None and not isinstance(value, dict):
            raise s.fail(k, value, what)
        return dict(value or {})

    return read


def user_keyed(what: str = "a mapping") -> Any:
    """A mapping whose keys the user chooses (variant names, format options, threshold units); null is empty."""
    return _spec(_mapping(what), user_keyed=True)


def subsection(cls: type) -> Any:
    return _spec(lambda s, k: cls.read(s.section(k)), section=cls)


class SettingsSection:
    """A params section as a frozen dataclass whose fields say how each key is read."""

    name: ClassVar[str]

    @classmethod
    def read(cls, section: Section):
        return cls(**{f.name: f.metadata["read"](section, f.name) for f in fields(cls)})

    @classmethod
    def of(cls, params: dict):
        return cls.read(Section.of(params, cls.name))

    @classmethod
    def check(cls, **values) -> None:
        """Check each of ``values`` as this section's key of that name is checked in params.yaml: for a library
        function called with plain values (a renderer, a test), so that each bound is written once, on its field."""
        reads = {f.name: f.metadata["read"] for f in fields(cls)}
        view = Section(values, cls.name)
        for key in values:
            reads[key](view, key)

    def view(self) -> Section:
        """The section's values as a :class:`~posereg.params.Section`, for a check made where a value is used."""
        return Section(vars(self), self.name)


@dataclass(frozen=True)
class Room(SettingsSection):
    name = "capture.room"
    trajectory: str = checked_where_used()  # room.TRAJECTORIES
    frames: int = integer(min=2)
    width: int = integer(min=16)
    height: int = integer(min=16)
    fov_deg: float = number(min=10.0, max=150.0)


@dataclass(frozen=True)
class Ultrasound(SettingsSection):
    name = "capture.ultrasound"
    preset: str = checked_where_used()  # ultrasound.PRESETS
    frames: int = integer(min=2)
    passes: int = integer(min=1)  # the preset's scanning pattern, performed this many times over the frames
    noise_mm: float = number(min=0.0, max=50.0)  # tracker position noise


@dataclass(frozen=True)
class Turntable(SettingsSection):
    name = "capture.turntable"
    frames: int | None = optional_integer(min=2)
    width: int = integer(min=16)
    height: int = integer(min=16)
    lightings: int = integer(min=1, max=6)  # turntable.LIGHTINGS
    distance: float = number(min=0.0, exclusive=True)
    rgb: bool = boolean()
    fov_deg: float = number(min=5.0, max=120.0)  # the camera's horizontal field of view


@dataclass(frozen=True)
class Folder(SettingsSection):
    name = "capture.folder"
    path: str | None = checked_where_used()  # an existing file or folder
    format: str = checked_where_used()  # importers.FORMATS
    units: str | None = checked_where_used()
    every: int = integer(min=1)
    keep_split: bool = boolean()
    options: dict = user_keyed("a mapping of format options")


@dataclass(frozen=True)
class CaptureSettings(SettingsSection):
    name = "capture"
    source: str = checked_where_used()  # capture.SOURCES
    seed: int = integer(min=0)
    room: Room = subsection(Room)  # synthetic_room
    ultrasound: Ultrasound = subsection(Ultrasound)  # synthetic_ultrasound
    turntable: Turntable = subsection(Turntable)  # synthetic_turntable
    folder: Folder = subsection(Folder)  # folder, video

    @property
    def kind(self) -> dict:
        """What :func:`posereg.claims.setting_of` reads of a capture, from these settings before it is made."""
        return {"source": self.source, "format": self.folder.format, "trajectory": self.room.trajectory}


# Keys of the flat capture section before it was nested by source: each refused with its new place.
MOVED = {f"capture.{key}": f"capture.{section}.{key}" for section, keys in (
    ("room", ("trajectory", "frames", "width", "height", "fov_deg")), ("ultrasound", ("preset",)),
    ("folder", ("path", "format", "units", "every", "keep_split", "options"))) for key in keys}


@dataclass(frozen=True)
class Crop(SettingsSection):
    name = "crop"
    mode: str = choice(CROP_MODES)
    box: list | None = checked_where_used()  # [x, y, w, h] inside the image: images.plan_crop_resize


@dataclass(frozen=True)
class Image(SettingsSection):
    name = "image"
    resize: str = choice(RESIZE_MODES)
    size: int = integer(min=8)  # the shorter side (shorter) or both (square); unused by none


@dataclass(frozen=True)
class FeatureSettings:
    """What SIFT extraction and matching take (:func:`posereg.sfm.extract_and_match`), and how many frames the
    mapper takes (:func:`posereg.sfm.run_sfm`): the sfm stage and the localize baseline (on data labelled
    without SfM) both use the ``sfm`` section's."""

    matching: str
    overlap: int
    retrieval_k: int
    max_num_features: int
    max_image_size: int
    max_mapped_frames: int | None
    seed: int


@dataclass(frozen=True)
class Sfm(SettingsSection):
    name = "sfm"
    labels: str = choice(SFM_LABELS)
    matching: str = choice(MATCHING)
    overlap: int = integer(min=1)
    retrieval_k: int = integer(min=1)
    max_num_features: int = integer(min=64)
    max_image_size: int = integer(min=16)
    max_mapped_frames: int | None = optional_integer(min=2)
    min_registered_fraction: float = number(min=0.0, max=1.0)
    align_to_ground_truth: bool = boolean()
    seed: int = integer(min=0)

    @property
    def features(self) -> "FeatureSettings":
        return FeatureSettings(**{f.name: getattr(self, f.name) for f in fields(FeatureSettings)})


@dataclass(frozen=True)
class Standardize(SettingsSection):
    name = "standardize"
    method: str = choice(METHODS)
    min_relative_spread: float = number(min=0.0, max=1.0)
    min_spread_over_noise: float = number(min=0.0)


@dataclass(frozen=True)
class Split(SettingsSection):
    name = "split"
    strategy: str = choice(STRATEGIES)
    train_fraction: float = number(min=0.0, max=1.0, exclusive=True)
    block_size: int = integer(min=1)
    seed: int = integer(min=0)


@dataclass(frozen=True)
class Localize(SettingsSection):
    name = "localize"
    min_tri_angle_deg: float = number(min=0.0)
    max_reprojection_error_px: float = number(min=0.0, exclusive=True)
    ratio: float = number(min=0.0, max=1.0, exclusive=True)  # Lowe ratio, 2D-3D matches
    max_error_px: float = number(min=0.0, exclusive=True)  # absolute-pose RANSAC threshold
    min_inliers: int = integer(min=4)
    seed: int = integer(min=0)


@dataclass(frozen=True)
class Retrieve(SettingsSection):
    name = "retrieve"
    descriptor: str = choice(DESCRIPTORS)
    k: int = integer(min=1)
    weighting: str = choice(WEIGHTINGS)
    vocabulary_size: int = integer(min=1)
    dense_step: int = integer(min=1)
    max_features: int = integer(min=1)
    max_image_size: int = integer(min=16)  # the longer side frames are described at
    seed: int = integer(min=0)


@dataclass(frozen=True)
class Evaluate(SettingsSection):
    name = "evaluate"
    thresholds: dict = user_keyed()  # per unit; checked in the data's units (metrics.read_thresholds)
    relative: list = checked_where_used()  # fractions of the scene's extent (metrics.read_thresholds)
    angle_error: str = choice(ANGLE_ERRORS)


@dataclass(frozen=True)
class Report(SettingsSection):
    name = "report"
    baselines: list = checked_where_used()
    chance_factor: float = number(min=0.0, exclusive=True)
    chance_min_rotation_deg: float = number(min=0.0)
    chance_min_position: float = number(min=0.0)
    claims: Any = checked_where_used()  # claims.read_claims
    alpha: float = number(min=0.0, max=1.0, exclusive=True)
    visualize: list = checked_where_used()  # each entry names a variant of models
    visualize_steps: int = integer(min=1)
    protocol: str | None = checked_where_used()
    headline: str | None = checked_where_used()  # report.conclusion.headline: a variant of this run, or null


def _lr_steps(s: Section, k: str) -> list:
    """``lr_steps``: [[epochs, lr], ...], each a whole number of epochs >= 1 and a learning rate > 0."""
    steps = s.get(k)
    ok = isinstance(steps, list) and all(
        isinstance(p, list) and len(p) == 2 and isinstance(p[0], int) and not isinstance(p[0], bool) and p[0] >= 1
        and isinstance(p[1], (int, float)) and not isinstance(p[1], bool) and p[1] > 0 for p in steps)
    if not ok:
        raise s.fail(k, steps, "a list of [epochs >= 1, lr > 0] pairs")
    return [[int(e), float(lr)] for e, lr in steps]


@dataclass(frozen=True)
class TrainConfig(SettingsSection):
    """One variant's training settings: ``train`` merged with the top-level ``loss`` and the variant's own keys
    (:func:`posereg.variants.resolve_settings`); read from that merged mapping, named ``models.<variant>``."""

    target: str = checked_where_used()  # targets.TARGETS
    loss: str = _spec(lambda s, k: s.choice(k, LOSSES), outside=True)  # top-level or a variant's own, never under train
    beta: float | str = number_or("auto", min=0.0)  # auto: losses.balanced_beta
    scaled_range_floor: float = number(min=0.0, max=1.0)
    optimizer: str = choice(OPTIMIZERS)
    lr: float = number(min=0.0, exclusive=True)
    weight_decay: float = number(min=0.0)
    lr_schedule: str = choice(SCHEDULES)
    lr_decay: float = number(min=0.0, max=1.0)
    decay_steps: int = integer(min=1)
    step_epochs: int = integer(min=1)
    lr_steps: list = _spec(_lr_steps)  # piecewise: [[epochs, lr], ...] in order
    warmup_steps: int = integer(min=0)
    epochs: int = integer(min=1)
    batch_size: int = integer(min=1)
    image_size: int = integer(min=16)
    random_crop: int = integer(min=0)
    validation_fraction: float = number(min=0.0, max=0.5)
    patience: int = integer(min=0)
    depth_weight: float = number(min=0.0)
    depth_max_mm: float = number(min=0.0, exclusive=True)
    device: str = choice(DEVICES)
    precision: str = choice(PRECISIONS)
    threads: int = integer(min=0)
    cudnn_benchmark: bool = boolean()
    resume_every_s: float = number(min=0.0)
    images_in_memory_mib: float = number(min=0.0)  # decoded training images beyond this are memory-mapped
    max_steps: int | None = optional_integer(min=1)  # null: every epoch; a smoke run's cap (protocol --paper --smoke)
    micro_batch_size: int | None = optional_integer(min=1)  # null: each batch in one piece (training.Trainer.train_step)


TRAIN_KEYS = frozenset(f.name for f in fields(TrainConfig))


@dataclass(frozen=True)
class Settings(SettingsSection):
    """Every section of params.yaml; ``train``, ``models`` and ``combine`` stay mappings, resolved per variant."""

    seeds: list = _spec(lambda s, k: read_seeds(s.data))
    loss: str = choice(LOSSES)
    capture: CaptureSettings = subsection(CaptureSettings)
    crop: Crop = subsection(Crop)
    image: Image = subsection(Image)
    sfm: Sfm = subsection(Sfm)
    standardize: Standardize = subsection(Standardize)
    split: Split = subsection(Split)
    train: dict = _spec(_mapping("a mapping"), section=TrainConfig)
    models: dict = user_keyed()
    combine: dict = user_keyed()
    localize: Localize = subsection(Localize)
    retrieve: Retrieve = subsection(Retrieve)
    evaluate: Evaluate = subsection(Evaluate)
    report: Report = subsection(Report)


def variant_names(params: dict) -> list[str]:
    """The variants of ``models``, in params.yaml's order (the train matrix's)."""
    return list(variant_entries(params))


def variant_entries(params: dict) -> dict[str, Any]:
    """``models`` as params.yaml gives it: each variant's own keys (:mod:`posereg.variants` resolves them; the
    protocol check reads which keys a variant sets itself, :mod:`posereg.protocols`)."""
    return Section.of(params, "models").data


def load_settings(params: dict) -> Settings:
    """Every section of ``params`` (a loaded params.yaml) read and validated."""
    return Settings.read(Section(params, ""))


def _key_tree(cls: type, name: str, sections: dict[str, frozenset], user: set[str]) -> None:
    sections[name] = frozenset(f.name for f in fields(cls) if not f.metadata.get("outside"))
    for f in fields(cls):
        child = f"{name}.{f.name}" if name else f.name
        if f.metadata.get("user_keyed"):
            user.add(child)
        elif "section" in f.metadata:
            _key_tree(f.metadata["section"], child, sections, user)


SECTIONS: dict[str, frozenset] = {}  # dotted section name ("" the top level) -> the keys it may hold
USER_KEYED: set[str] = set()
_key_tree(Settings, "", SECTIONS, USER_KEYED)


def unknown_key(where: str, name: str, key: str, known) -> PoseregError:
    """'<where>: unknown key '<name>'; did you mean '<nearest>'?' (or the keys allowed, when none is near); a key
    that has moved (:data:`MOVED`) is named with its new place."""
    full = f"{name}.{key}" if name else key
    if full in MOVED:
        return PoseregError(f"{where}: '{full}' has moved to '{MOVED[full]}' (the capture section is nested by source)")
    near = get_close_matches(str(key), sorted(known), n=1, cutoff=0.6)
    if near:
        hint = f"did you mean '{f'{name}.{near[0]}' if name else near[0]}'?"
    else:
        hint = f"expected one of {sorted(known)}" if known else "this section takes no keys"
    return PoseregError(f"{where}: unknown key '{full}'; {hint}")


def load_params(path: str | Path = "params.yaml") -> dict:
    """params.yaml as a mapping, every key checked against these dataclasses' fields (values are checked
    when a section is read)."""
    params = read_yaml(Path(path))
    check_keys(params, str(path))
    return params


def check_keys(params: dict, where: str = "params.yaml") -> None:
    """Refuse the first key of ``params`` that no section lists, naming its full dotted path."""
    _check(params, "", where)


def _check(node: dict, name: str, where: str) -> None:
    known = SECTIONS[name]
    for key, value in node.items():
        if key not in known:
            raise unknown_key(where, name, key, known)
        child = f"{name}.{key}" if name else str(key)
        if child in SECTIONS and isinstance(value, dict):
            _check(value, child, where)
