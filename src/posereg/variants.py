"""A variant's settings from params.yaml, read and validated without torch (protocols check them too).

A variant in ``models:`` names its ``arch`` and may override any shared ``train:`` key or the
top-level ``loss``; every other key is an architecture option, checked against its architecture
when the model is built (:func:`posereg.training.resolve_variant` adds the input size check).
"""

from __future__ import annotations

from dataclasses import asdict

from posereg.errors import PoseregError
from posereg.params import Section
from posereg.settings import TRAIN_KEYS, TrainConfig, load_settings, variant_entries, variant_names
from posereg.targets import QUATERNION_LOSSES, TARGETS


def resolve_settings(params: dict, name: str) -> tuple[str, dict, TrainConfig]:
    """(arch, architecture options, training config) of the variant ``name`` in params.yaml."""
    models = Section(variant_entries(params), "models")
    if name not in models.data:
        raise PoseregError(f"models.{name}: unknown variant; expected one of {sorted(models.data)}")
    variant = models.section(name)
    arch = variant.get("arch")
    if not isinstance(arch, str):
        raise variant.fail("arch", arch, "an architecture name")
    shared = Section.of(params, "train")
    own = {k: v for k, v in variant.data.items() if k in TRAIN_KEYS}
    merged = Section({**shared.data, "loss": params.get("loss"), **own}, f"models.{name}")
    merged.choice("target", TARGETS)
    cfg = TrainConfig.read(merged)
    if cfg.target != "quaternion" and cfg.loss in QUATERNION_LOSSES:
        raise merged.fail("loss", cfg.loss, f"an element-wise loss (l2, l1, scaled_l2, scaled_l1) with target: {cfg.target}; "
                          f"{cfg.loss} reads the output as a quaternion")
    if cfg.lr_schedule == "piecewise" and not cfg.lr_steps:
        raise merged.fail("lr_steps", cfg.lr_steps, "[[epochs, lr], ...] for lr_schedule: piecewise")
    if cfg.patience and not cfg.validation_fraction:
        raise merged.fail("patience", cfg.patience, "0 unless validation_fraction > 0 (early stopping needs a validation slice)")
    options = {k: v for k, v in variant.data.items() if k not in TRAIN_KEYS and k != "arch"}
    return arch, options, cfg


def read_combinations(params: dict) -> dict[str, tuple[str, str]]:
    """params.yaml's ``combine``: each name -> (the variant whose positions it takes, the one whose rotations).

    The PoseCap thesis's Table 4.5 trains Caps-Pos-Net and Caps-Ori-Net apart and scores them as one: here two
    ``models`` entries (``posecap_split`` with ``part: position`` and ``part: rotation``), each its own
    train stage, joined by the evaluate stage into ``results/variants/<name>/``.
    """
    entries = params.get("combine") or {}
    if not isinstance(entries, dict):
        raise PoseregError(f"params.yaml: combine: expected a mapping name -> {{position: <variant>, rotation: "
                           f"<variant>}}, got {entries!r}")
    models = variant_names(params)
    out = {}
    for name, entry in entries.items():
        if name in models:
            raise PoseregError(f"params.yaml: combine.{name}: a models entry has that name; expected a new name")
        item = Section(entry, f"combine.{name}") if isinstance(entry, dict) else None
        if item is None or set(entry) != {"position", "rotation"}:
            raise PoseregError(f"params.yaml: combine.{name}: expected {{position: <variant>, rotation: <variant>}}, "
                               f"got {entry!r}")
        out[name] = (item.choice("position", models), item.choice("rotation", models))
    return out


def variant_settings(arch: str, options: dict, cfg: TrainConfig) -> dict:
    """A variant's resolved settings as stages/variants.py writes them (data/variants/<variant>.json)."""
    return {"arch": arch, "options": options, "train": asdict(cfg)}


def read_headline(params: dict) -> str | None:
    """``report.headline``: the variant (or ``combine`` entry) the report's conclusion leads with, or None (the
    lowest median position error, said to be picked after the fact). Checked by the variants stage, before any
    training, and by a protocol's check."""
    report = Section.of(params, "report")
    if report.get("headline") is None:
        return None
    return report.choice("headline", [*variant_names(params), *read_combinations(params)])


def check(params: dict) -> None:
    """Every check the stages make of ``params``, none of which needs torch: every section's settings, the shared
    ``train`` (named as the user wrote it, before any variant inherits it), each variant's settings, the
    combinations, the variants the report visualises and leads with."""
    load_settings(params)
    TrainConfig.read(Section({**Section.of(params, "train").data, "loss": params.get("loss")}, "train"))
    variants = [name for name in variant_names(params) if resolve_settings(params, name)]
    read_combinations(params)
    for i, entry in enumerate(Section.of(params, "report").get("visualize")):
        Section(entry, f"report.visualize[{i}]").choice("variant", variants)
    read_headline(params)
