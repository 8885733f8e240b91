"""Typos in params.yaml are refused with the nearest key; the key lists follow params.yaml and the code."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
import yaml

from posereg import keys
from posereg.errors import PoseregError
from posereg.params import load_params

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = yaml.safe_load((ROOT / "params.yaml").read_text())


def _tree(node: dict, name: str = "") -> dict[str, set]:
    """The key set of every section of a params tree, as keys.SECTIONS names them."""
    out = {name: set(node)}
    for key, value in node.items():
        child = f"{name}.{key}" if name else key
        if isinstance(value, dict) and child not in keys.USER_KEYED:
            out.update(_tree(value, child))
    return out


def test_the_key_lists_are_the_shipped_params_keys():
    assert _tree(SHIPPED) == {name: set(known) for name, known in keys.SECTIONS.items()}


def _defaults_in_code() -> list[str]:
    """Calls that read a params.yaml key with a fallback value of their own: ``cfg.integer("key", 10)``,
    ``cfg.choice("key", CHOICES, "x")``, ``cfg.get("key", [])``. Every default lives in params.yaml."""
    import ast

    known = set().union(*keys.SECTIONS.values()) | set(keys.TRAIN)
    where_default = {"integer": 1, "number": 1, "boolean": 1, "get": 1, "choice": 2}  # its positional index
    found = []
    for path in sorted([*(ROOT / "src/posereg").rglob("*.py"), *(ROOT / "stages").glob("*.py")]):
        if path.name == "importers.py":  # capture.options: each format's own options, user-keyed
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


def test_the_training_keys_are_the_trainers():
    from posereg.training import TRAIN_KEYS

    assert set(keys.TRAIN) == TRAIN_KEYS


@pytest.mark.parametrize("edit, message", [
    (lambda p: p.__setitem__("trian", p.pop("train")), "params.yaml: unknown key 'trian'; did you mean 'train'?"),
    (lambda p: p["split"].__setitem__("train_fration", 0.7),
     "params.yaml: unknown key 'split.train_fration'; did you mean 'split.train_fraction'?"),
    (lambda p: p["capture"]["ultrasound"].__setitem__("noise", 1.0),
     "params.yaml: unknown key 'capture.ultrasound.noise'; did you mean 'capture.ultrasound.noise_mm'?"),
    (lambda p: p["standardize"].__setitem__("robust", True), "unknown key 'standardize.robust'; this section takes no keys"),
    (lambda p: p.__setitem__("zzz", 1), "unknown key 'zzz'; expected one of ['capture'"),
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
    params["capture"]["options"] = {"anything": 1}
    params["evaluate"]["thresholds"]["km"] = [[1, None]]
    keys.check_keys(params)
