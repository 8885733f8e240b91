"""Seed protocols: each seed's experiment as one named set of params overrides, ``protocols/<name>.yaml``.

A protocol file holds ``seed`` (the seed's file), ``summary``, ``tables`` (the seed tables of
``published.yaml`` its report's Published section fills with our numbers), ``set`` (Hydra overrides
as ``dvc exp run -S`` takes them, ``~key`` deleting a key, sized for a CPU), ``paper`` (the further
overrides of the seed's own scale, for a GPU) and ``departures`` (where it differs from the seed and
why). :func:`experiment_command` is the ``dvc exp run`` that runs it; :func:`check` applies the
overrides to a copy of params.yaml and runs the params checks every stage would, so a protocol
that cannot run is refused before anything starts.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import yaml

from posereg.errors import PoseregError
from posereg.params import Section, load_params

FIELDS = {"seed", "summary", "tables", "set", "paper", "departures"}


def available(root: Path) -> list[str]:
    return sorted(p.stem for p in (Path(root) / "protocols").glob("*.yaml"))


def load_protocol(root: Path, name: str) -> dict:
    """protocols/<name>.yaml, its fields checked."""
    path = Path(root) / "protocols" / f"{name}.yaml"
    if not path.is_file():
        raise PoseregError(f"protocol {name!r}: no {path}; expected one of {available(root)}")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or set(data) != FIELDS:
        got = sorted(data) if isinstance(data, dict) else data
        raise PoseregError(f"{path}: expected the fields {sorted(FIELDS)}, got {got}")
    for key in ("set", "paper", "tables"):
        if not isinstance(data[key], list) or not all(isinstance(v, str) for v in data[key]):
            raise PoseregError(f"{path}: {key}: expected a list of strings, got {data[key]!r}")
    return data


def overrides(protocol: dict, paper: bool = False, extra: list[str] | None = None) -> list[str]:
    """The -S overrides in order: the protocol's, then its paper scale if asked, then the user's own."""
    return [*protocol["set"], *(protocol["paper"] if paper else []), *(extra or [])]


def check(params_path: Path, sets: list[str]) -> dict:
    """The params that ``sets`` make of ``params_path`` (on a copy), through the checks every stage runs."""
    from dvc.utils.hydra import apply_overrides

    from posereg.evaluation import read_combinations
    from posereg.training import resolve_variant

    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "params.yaml"
        shutil.copyfile(params_path, copy)
        try:
            apply_overrides(copy, sets)
        except Exception as exc:  # dvc's InvalidArgumentError wraps Hydra's parse errors
            cause = str(exc.__cause__ or exc).splitlines()[0]
            raise PoseregError(f"protocol: an override does not apply to {params_path}: {cause} (a key params.yaml "
                               "has, or +key=value to add one a variant may set)") from None
        try:
            params = load_params(copy)
            models = Section.of(params, "models").data
            for name in models:
                resolve_variant(params, name)
            read_combinations(params)
            for i, entry in enumerate(Section.of(params, "report").get("visualize")):
                Section(entry, f"report.visualize[{i}]").choice("variant", list(models))
        except PoseregError as exc:
            raise PoseregError(str(exc).replace(str(copy), f"{params_path} with the protocol")) from None
    return params


def experiment_command(name: str, sets: list[str]) -> list[str]:
    return ["dvc", "exp", "run", "-n", name, *[arg for s in sets for arg in ("-S", s)]]
