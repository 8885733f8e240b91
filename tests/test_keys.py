"""Typos in params.yaml are refused with the nearest key; the keys are the settings dataclasses' fields,
which are the shipped params.yaml's keys."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
import yaml

from posereg import settings
from posereg.errors import PoseregError
from posereg.settings import load_params

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = yaml.safe_load((ROOT / "params.yaml").read_text())


def _tree(node: dict, name: str = "") -> dict[str, set]:
    """The key set of every section of a params tree, as settings.SECTIONS names them."""
    out = {name: set(node)}
    for key, value in node.items():
        child = f"{name}.{key}" if name else key
        if isinstance(value, dict) and child not in settings.USER_KEYED:
            out.update(_tree(value, child))
    return out


def test_the_settings_fields_are_the_shipped_params_keys():
    assert _tree(SHIPPED) == {name: set(known) for name, known in settings.SECTIONS.items()}


def _defaults_in_code() -> list[str]:
    """Calls that read a params.yaml key with a fallback value of their own: ``cfg.integer("key", 10)``,
    ``cfg.choice("key", CHOICES, "x")``, ``cfg.get("key", [])``. Every default lives in params.yaml."""
    import ast

    known = set().union(*settings.SECTIONS.values()) | settings.TRAIN_KEYS
    where_default = {"integer": 1, "number": 1, "boolean": 1, "get": 1, "choice": 2}  # its positional index
    found = []
    for path in sorted([*(ROOT / "src/posereg").rglob("*.py"), *(ROOT / "stages").glob("*.py")]):
        if path.name == "importers.py":  # capture.folder.options: each format's own options, user-keyed
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in where_default and node.args and isinstance(node.args[0], ast.Constant)
                    and node.args[0].value in known):
                continue
            if len(node.args) > where_default[node.func.attr] or any(k.arg == "default" for k in node.keywords):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    return found


def test_no_default_of_a_params_key_is_written_in_the_code():
    assert _defaults_in_code() == []


def _choices() -> dict[str, tuple]:
    """Each params key with a fixed set of values: its choices in the code (a settings field's, or
    those of the code that checks a value where it is used)."""
    from dataclasses import fields

    from posereg.capture import SOURCES
    from posereg.capture.importers import FORMATS
    from posereg.capture.room import TRAJECTORIES
    from posereg.capture.ultrasound import PRESETS
    from posereg.targets import TARGETS

    declared = {}
    for name, cls in [("", settings.Settings), *((f.name, f.metadata["section"]) for f in fields(settings.Settings)
                                                 if "section" in f.metadata)]:
        for f in fields(cls):
            if "choices" in f.metadata and not f.metadata.get("outside"):
                declared[f"{name}.{f.name}" if name else f.name] = f.metadata["choices"]
    return {**declared, "capture.source": tuple(SOURCES), "capture.room.trajectory": TRAJECTORIES,
            "capture.ultrasound.preset": PRESETS,
            "capture.folder.format": tuple(f for f in FORMATS if f != "video"),
            "train.target": TARGETS}


def _strip_parentheses(text: str) -> str:
    while re.search(r"\([^()]*\)", text):
        text = re.sub(r"\([^()]*\)", "", text)
    return text


def _commented_choices() -> dict[str, list[str]]:
    """``key: value  # a | b (what b is) | c`` in params.yaml: {dotted key: [a, b, c]}."""
    out, parents = {}, []
    for line in (ROOT / "params.yaml").read_text().splitlines():
        found = re.match(r"^( *)([a-z_0-9]+):[^#]*#(.*\|.*)$", line)
        key = re.match(r"^( *)([a-z_0-9]+):", line)
        if key:
            depth = len(key.group(1)) // 2
            parents = parents[:depth] + [key.group(2)]
        if found:
            pieces = _strip_parentheses(found.group(3)).split("|")
            pieces[0] = pieces[0].rsplit(":", 1)[-1]
            out[".".join(parents)] = [p.strip() for p in pieces]
    return out


def test_the_choices_in_params_comments_and_docs_params_are_the_codes():
    choices = _choices()
    assert {k: tuple(v) for k, v in _commented_choices().items()} == choices
    readme = (ROOT / "docs" / "params.md").read_text()
    listed = {}
    for dotted, values in choices.items():
        key = dotted.rsplit(".", 1)[-1]
        for start in (m.end() for m in re.finditer(rf"`{key}`\s*\(", readme)):
            depth, end = 1, start
            while depth:
                depth += {"(": 1, ")": -1}.get(readme[end], 0)
                end += 1
            inner = _strip_parentheses(readme[start:end - 1])
            if "|" in inner:  # "`key` (what: `a` | `b`: what b is | `c`)": the values after the start, a colon or a bar
                listed[dotted] = tuple(re.findall(r"(?:^|\||:)\s*`([a-z0-9_]+)`", inner))
                break
    assert len(listed) == len(choices), sorted(set(choices) - set(listed))  # docs/params.md lists them
    assert listed == {k: choices[k] for k in listed}


@pytest.mark.parametrize("edit, message", [
    (lambda p: p.__setitem__("trian", p.pop("train")), "params.yaml: unknown key 'trian'; did you mean 'train'?"),
    (lambda p: p["split"].__setitem__("train_fration", 0.7),
     "params.yaml: unknown key 'split.train_fration'; did you mean 'split.train_fraction'?"),
    (lambda p: p["capture"]["ultrasound"].__setitem__("noise", 1.0),
     "params.yaml: unknown key 'capture.ultrasound.noise'; did you mean 'capture.ultrasound.noise_mm'?"),
    (lambda p: p["standardize"].__setitem__("metod", "none"),
     "unknown key 'standardize.metod'; did you mean 'standardize.method'?"),
    (lambda p: p.__setitem__("zzz", 1), "unknown key 'zzz'; expected one of ['capture'"),
    (lambda p: p["capture"].__setitem__("frames", 200),  # a key of the capture section before it was nested
     "params.yaml: 'capture.frames' has moved to 'capture.room.frames' (the capture section is nested by source)"),
    (lambda p: p["capture"].__setitem__("preset", "phantom"),
     "params.yaml: 'capture.preset' has moved to 'capture.ultrasound.preset'"),
])
def test_a_typo_is_refused_with_its_full_path_and_the_nearest_key(tmp_path, edit, message):
    params = copy.deepcopy(SHIPPED)
    edit(params)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    with pytest.raises(PoseregError, match=re.escape(message)):
        load_params(path)


def test_keys_chosen_by_the_user_are_free():
    params = copy.deepcopy(SHIPPED)
    params["models"]["my_variant"] = {"arch": "posenet", "norm": "batch"}
    params["capture"]["folder"]["options"] = {"anything": 1}
    params["evaluate"]["thresholds"]["km"] = [[1, None]]
    settings.check_keys(params)
