"""The typed settings: read once with the same one-line messages, no second default in a library signature,
and params checked without torch."""

from __future__ import annotations

import copy
import importlib
import inspect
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
