"""Model registry: the one way a model is built from its name in params.yaml.

Every model maps images to a dict:

- ``"pose"``: (B, 7) raw pose, position (3, standardised units) then quaternion (4, w x y z,
  not normalised); for sequence models (``sequence_window > 1``) the input is (B, T, C, H, W)
  and every output gains the T axis after B.
- ``"aux"``: optional list of ``(weight, (B, 7) tensor)`` pairs, auxiliary pose heads whose
  losses are added with those weights (GoogLeNet's 0.3/0.3 heads).
- ``"depth"``: optional (B, 1, H, W) depth prediction in [0, 1] for depth-predicting models.

Class attributes tell the training loop what a model needs: ``predicts_depth`` (bool) and
``sequence_window`` (int, 1 for single-image models).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import torch.nn as nn

from posereg.errors import PoseregError

_REGISTRY: dict[str, Callable[..., nn.Module]] = {}
# (architecture options, square input side in px) -> why the architecture cannot take it, or None
InputRule = Callable[[dict, int], "str | None"]
_INPUT_RULES: dict[str, InputRule] = {}
_CONFIGS: dict[str, type] = {}


def register_model(fn: Callable[..., nn.Module] | None = None, *, input_rule: InputRule | None = None,
                   config: type | None = None):
    """Decorator: make ``fn`` buildable by its ``__name__`` through :func:`create_model`.

    ``input_rule`` says which input sizes the architecture can take (its strides and kernels), so that
    a bad ``image_size`` is refused before training instead of deep inside a forward pass. ``config`` is
    the dataclass of its keywords, whose defaults :func:`architecture_settings` reports.
    """

    def add(f: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        _REGISTRY[f.__name__] = f
        if input_rule is not None:
            _INPUT_RULES[f.__name__] = input_rule
        if config is not None:
            _CONFIGS[f.__name__] = config
        return f

    return add(fn) if fn is not None else add


def architecture_settings(name: str, options: dict) -> dict:
    """Every keyword architecture ``name`` is built with: its config's defaults, then ``options``; not
    ``in_channels``, which the frames decide."""
    _import_families()
    config = _CONFIGS.get(name)
    defaults = {f.name: f.default for f in dataclasses.fields(config) if f.name != "in_channels"} if config else {}
    return {**defaults, **options}


def input_size_problem(name: str, options: dict, size: int) -> str | None:
    """Why architecture ``name`` with ``options`` cannot take ``size`` x ``size`` images, or None."""
    _import_families()
    rule = _INPUT_RULES.get(name)
    return rule(options, size) if rule else None


def available_models() -> list[str]:
    _import_families()
    return sorted(_REGISTRY)


def create_model(name: str, **cfg) -> nn.Module:
    """Build the architecture ``name`` with its config keywords."""
    _import_families()
    if name not in _REGISTRY:
        raise PoseregError(f"unknown architecture {name!r}; expected one of {sorted(_REGISTRY)}")
    try:
        return _REGISTRY[name](**cfg)
    except TypeError as exc:
        raise PoseregError(f"bad settings for architecture {name!r}: {exc}") from None


def _import_families() -> None:
    # Importing a family module runs its @register_model decorators.
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
