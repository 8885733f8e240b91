"""Reading params.yaml as YAML, and :class:`Section`, the view that names a bad value's dotted key.

The typed sections and the check of every key are one layer up, in :mod:`posereg.settings`, whose
``load_params`` is what stages call.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Iterable

import yaml

from posereg.errors import PoseregError

_MISSING = object()


class _Loader(yaml.SafeLoader):
    """YAML 1.2's floats: ``5e-05`` (no dot), as DVC's ruamel writes a small number back after ``-S``,
    is a string to YAML 1.1's resolver and a float to DVC's."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"),
    list("-+0123456789."),
)


def read_yaml(path: Path) -> dict:
    """The params file at ``path`` as a mapping of sections, its keys not yet checked."""
    try:
        with open(path) as f:
            params = yaml.load(f, Loader=_Loader)
    except FileNotFoundError:
        raise PoseregError(f"{path}: params file not found") from None
    except yaml.YAMLError as exc:
        raise PoseregError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(params, dict):
        raise PoseregError(f"{path}: expected a mapping of sections at the top level")
    return params


class Section:
    """A view of one params section that validates each key as it is read."""

    def __init__(self, data: Any, name: str):
        if not isinstance(data, dict):
            raise PoseregError(f"{name}: expected a mapping, got {data!r}")
        self.data = data
        self.name = name

    @classmethod
    def of(cls, params: dict, name: str) -> "Section":
        if name not in params:
            raise PoseregError(f"params.yaml: missing section {name!r}")
        return cls(params[name], name)

    def dotted(self, key: str) -> str:
        """``key``'s full name: ``sfm.overlap``, or ``loss`` in the top level (a section named "")."""
        return f"{self.name}.{key}" if self.name else key

    def _get(self, key: str, default: Any) -> Any:
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise PoseregError(f"{self.dotted(key)}: missing")
        return default

    def fail(self, key: str, value: Any, expected: str) -> PoseregError:
        return PoseregError(f"{self.dotted(key)}: expected {expected}, got {value!r}")

    def section(self, key: str) -> "Section":
        return Section(self._get(key, _MISSING), self.dotted(key))

    def get(self, key: str, default: Any = _MISSING) -> Any:
        return self._get(key, default)

    def choice(self, key: str, choices: Iterable[str], default: Any = _MISSING) -> str:
        choices = list(choices)
        value = self._get(key, default)
        if value not in choices:
            raise self.fail(key, value, f"one of {choices}")
        return value

    def integer(self, key: str, default: Any = _MISSING, *, min: int | None = None, max: int | None = None) -> int:
        value = self._get(key, default)
        low = min is not None and isinstance(value, int) and value < min
        high = max is not None and isinstance(value, int) and value > max
        if isinstance(value, bool) or not isinstance(value, int) or low or high:
            bound = (f" in [{min}, {max}]" if min is not None and max is not None else f" >= {min}" if min is not None
                     else f" <= {max}" if max is not None else "")
            raise self.fail(key, value, "an integer" + bound)
        return value

    def number(
        self, key: str, default: Any = _MISSING, *, min: float | None = None, max: float | None = None,
        exclusive: bool = False,
    ) -> float:
        value = self._get(key, default)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value == value
        if ok and min is not None:
            ok = value > min if exclusive else value >= min
        if ok and max is not None:
            ok = value < max if exclusive else value <= max
        if not ok:
            bounds = ""
            if min is not None or max is not None:
                lo = "(" if exclusive else "["
                hi = ")" if exclusive else "]"
                bounds = f" in {lo}{min if min is not None else '-inf'}, {max if max is not None else 'inf'}{hi}"
            raise self.fail(key, value, "a number" + bounds)
        return float(value)

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        value = self._get(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, value, "true or false")
        return value


def read_seeds(params: dict) -> list[int]:
    """The top-level ``seeds``: the training seeds every variant is trained with (a DVC matrix axis)."""
    if "seeds" not in params:
        raise PoseregError("params.yaml: missing 'seeds' (the training seeds, e.g. seeds: [0])")
    seeds = params["seeds"]
    ok = isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                   for s in seeds)
    if not ok or len(set(seeds)) != len(seeds):
        raise PoseregError(f"params.yaml: seeds: expected a non-empty list of distinct integers >= 0, got {seeds!r}")
    return list(seeds)


def run_dir(root: str | Path, variant: str, seed: int) -> Path:
    """Where one training run of a variant lives under models/, dvclive/ and results/variants/: <root>/<variant>/seed<seed>."""
    return Path(root) / variant / f"seed{seed}"
