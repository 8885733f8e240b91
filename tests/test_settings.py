"""The typed settings: read once with the same one-line messages, no second default in a library signature,
and params checked without torch."""

from __future__ import annotations

import ast
import copy
import importlib
import inspect
import re
import subprocess
import sys
from dataclasses import fields

import pytest

from conftest import BASE, ROOT
from posereg import settings
from posereg.errors import PoseregError

# Each module that acts on a params section: the sections whose keys none of its public signatures may default.
SECTION_OF = {
    "posereg.sfm": ("sfm",), "posereg.poses": ("standardize",), "posereg.data": ("split",),
    "posereg.losses": ("train", ""), "posereg.training": ("train", ""),
    "posereg.baselines.localization": ("localize", "sfm"), "posereg.baselines.retrieval": ("retrieve",),
    "posereg.capture": ("capture", "capture.ultrasound", "capture.turntable"),
    "posereg.capture.room": ("capture",), "posereg.capture.ultrasound": ("capture", "capture.ultrasound"),
    "posereg.capture.turntable": ("capture.turntable",), "posereg.capture.importers": ("capture",),
    "posereg.evaluation": ("evaluate",), "posereg.metrics": ("evaluate",), "posereg.baselines": ("evaluate",),
}
# (module.function, parameter): why it may keep a default of its own; none does today
ALLOWED: dict[tuple[str, str], str] = {}


def _public_functions(module):
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{module.__name__}.{name}", obj
        elif inspect.isclass(obj):
            for attr, member in vars(obj).items():
                member = getattr(member, "__func__", member)
                if inspect.isfunction(member) and (attr == "__init__" or not attr.startswith("_")):
                    yield f"{module.__name__}.{name}.{attr}", member


def test_no_library_signature_defaults_a_setting_params_yaml_owns():
    found = []
    for module_name, sections in SECTION_OF.items():
        keys = set().union(*(settings.SECTIONS[s] for s in sections)) - {s for s in settings.SECTIONS if s}
        for where, fn in _public_functions(importlib.import_module(module_name)):
            for p in inspect.signature(fn).parameters.values():
                if p.name in keys and p.default is not p.empty and (where, p.name) not in ALLOWED:
                    found.append(f"{where}({p.name}={p.default!r})")
    assert found == []


def test_every_section_of_the_shipped_params_reads():
    loaded = settings.load_settings(BASE)
    assert loaded.sfm == settings.Sfm.of(BASE) and loaded.sfm.overlap == BASE["sfm"]["overlap"]
    assert loaded.capture.turntable.frames is None and loaded.standardize.min_relative_spread == 0.05
    for f in fields(settings.Settings):
        if "section" in f.metadata and f.name != "train":
            section = getattr(loaded, f.name)
            assert set(vars(section)) == set(BASE[f.name]), f.name


@pytest.mark.parametrize("section, key, value, message", [
    ("sfm", "overlap", 0, "sfm.overlap: expected an integer >= 1, got 0"),
    ("sfm", "matching", "vocab", "sfm.matching: expected one of ['sequential', 'exhaustive', 'retrieval'], got 'vocab'"),
    ("sfm", "retrieval_k", 0, "sfm.retrieval_k: expected an integer >= 1, got 0"),
    ("sfm", "retrieval_k", 2.5, "sfm.retrieval_k: expected an integer >= 1, got 2.5"),
    ("split", "train_fraction", 1.0, "split.train_fraction: expected a number in (0.0, 1.0), got 1.0"),
    ("localize", "ratio", True, "localize.ratio: expected a number in (0.0, 1.0), got True"),
    ("sfm", "align_to_ground_truth", "yes", "sfm.align_to_ground_truth: expected true or false, got 'yes'"),
    ("capture.turntable", "frames", 1, "capture.turntable.frames: expected an integer >= 2, got 1"),
    ("capture.folder", "options", [1], "capture.folder.options: expected a mapping of format options, got [1]"),
])
def test_a_bad_value_is_one_line_naming_its_dotted_key(section, key, value, message):
    params = copy.deepcopy(BASE)
    node = params
    for part in section.split("."):
        node = node[part]
    node[key] = value
    with pytest.raises(PoseregError) as exc:
        settings.load_settings(params)
    assert str(exc.value) == message


def test_protocols_are_checked_without_torch():
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from posereg import protocols\n"
        f"root = Path({str(ROOT)!r})\n"
        "names = protocols.available(root)\n"
        "for name in names:\n"
        "    sets = [f'report.protocol={name}', *protocols.load_protocol(root, name)['set']]\n"
        "    protocols.applied_params(root / 'params.yaml', sets)\n"
        "assert names and 'torch' not in sys.modules, sorted(m for m in sys.modules if m.startswith('torch'))[:5]\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]


# The settings layer: params.yaml read as YAML (params), its sections typed (settings), a variant's merged
# settings (variants). Every other module and stage takes what these return.
SETTINGS_LAYER = {"params.py", "settings.py", "variants.py"}


def _code_files():
    for path in sorted([*(ROOT / "src" / "posereg").rglob("*.py"), *(ROOT / "stages").glob("*.py")]):
        if not (path.parent.name == "posereg" and path.name in SETTINGS_LAYER):
            yield path


def _raw_reads(tree: ast.AST) -> list[int]:
    """Lines that read a params mapping directly: ``Section.of(...)``, ``params[...]``, ``params.get(...)`` (or
    ``<x>.params[...]``)."""
    def is_params(node):
        return (isinstance(node, ast.Name) and node.id == "params") or (
            isinstance(node, ast.Attribute) and node.attr == "params")

    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and is_params(node.value):
            found.append(node.lineno)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = node.func.value
            if (node.func.attr == "of" and isinstance(owner, ast.Name) and owner.id == "Section") or (
                    node.func.attr == "get" and is_params(owner)):
                found.append(node.lineno)
    return found


def test_the_scan_finds_each_kind_of_raw_read():
    code = "a = params['x']\nb = run.params.get('y')\nc = Section.of(params, 'models').data\nd = variant_names(params)\n"
    assert _raw_reads(ast.parse(code)) == [1, 2, 3]


def test_only_the_settings_layer_reads_params_yaml():
    found = [f"{path.relative_to(ROOT)}:{line}" for path in _code_files()
             for line in _raw_reads(ast.parse(path.read_text()))]
    assert found == []


def _bounded_keys(cls=settings.Settings, name: str = "") -> dict[str, str]:
    """Each dotted key whose field here bounds it or lists its choices -> how (integer, number, choice, ...)."""
    out = {}
    for f in fields(cls):
        key = f"{name}.{f.name}" if name else f.name
        if "section" in f.metadata:
            out.update(_bounded_keys(f.metadata["section"], key))
        elif not (f.metadata.get("where_used") or f.metadata.get("user_keyed")):
            out[key] = f.type
    return out


# A bound that depends on the data it applies to, checked there on top of its field's own: key -> why
DATA_BOUNDS = {
    "capture.turntable.distance": "the camera outside the object the seed builds",
    "capture.turntable.frames": "at most the views of the grid",
    "retrieve.k": "at most the training images",
    "retrieve.vocabulary_size": "at most the training images' descriptors",
    "split.block_size": "at least two blocks of the usable frames",
    "train.validation_fraction": "both sides of the training split non-empty",
}


def test_no_bound_of_a_setting_is_written_outside_the_settings():
    """A library check of a bounded key says ``<key>: expected``: that is the field's bound written twice (the
    library calls ``<Section>.check(key=value)`` instead), unless the bound needs the data (DATA_BOUNDS)."""
    bounded = _bounded_keys()
    assert set(DATA_BOUNDS) <= set(bounded) | {f"train.{k}" for k in settings.TRAIN_KEYS}
    pattern = re.compile(r"""["']((?:[a-z_]+\.)+[a-z_]+): (?:expected|\{)""")
    found = []
    for path in _code_files():
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for key in pattern.findall(line):
                train = key.startswith("train.") and key[len("train."):] in settings.TRAIN_KEYS
                if (key in bounded or train) and key not in DATA_BOUNDS:
                    found.append(f"{path.relative_to(ROOT)}:{n}: {key}")
    assert found == []


def test_a_library_function_checks_plain_values_with_the_fields_own_bounds():
    from posereg.capture.turntable import LIGHTINGS

    settings.Turntable.check(lightings=len(LIGHTINGS))  # the field's bound is the renderer's lightings
    with pytest.raises(PoseregError, match=rf"^capture.turntable.lightings: expected an integer in \[1, {len(LIGHTINGS)}\]"):
        settings.Turntable.check(lightings=len(LIGHTINGS) + 1)
    with pytest.raises(PoseregError, match=r"^capture.room.fov_deg: expected a number in \[10.0, 150.0\], got 9$"):
        settings.Room.check(fov_deg=9)
    with pytest.raises(PoseregError, match=r"^capture.seed: expected an integer >= 0, got True$"):
        settings.CaptureSettings.check(seed=True)
