"""Model registry: the one way a model is built from its name in params.yaml.

A family module registers each architecture with :func:`register_model`, stating its family (the report's
figure column), display order and whether it predicts depth; :data:`MODELS` is the registry they fill.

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
from posereg.registry import Registry
from posereg.settings import TRAIN_KEYS, unknown_key

# The theses' families of architectures, each the title of its column in the report's figures.
POSENET_FAMILY = "PoseNet (the ultrasound PoseNet thesis)"
SPACEYNET_FAMILY = "ContextualNet, SpaceYNet (the SpaceYNet thesis)"
CAPSULE_FAMILY = "capsules (the PoseCap thesis)"

# (architecture options, square input side in px) -> why the architecture cannot take it, or None
InputRule = Callable[[dict, int], "str | None"]


def _import_families() -> None:
    # Importing a family module runs its @register_model decorators.
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")


# Each entry: the builder, and ``family`` (one of the *_FAMILY titles), ``order`` (where the architecture
# comes in the figures: a family comes at the smallest order of its architectures), ``predicts_depth``,
# ``input_rule`` (InputRule or None) and ``config`` (the dataclass of its keywords, or None).
MODELS = Registry("architecture", load=_import_families)


def register_model(*, family: str, order: int, predicts_depth: bool, input_rule: InputRule | None = None,
                   config: type | None = None) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    """Decorator: make the builder buildable by its ``__name__`` through :func:`create_model`.

    ``family`` and ``order`` place the architecture in the report's figures; ``predicts_depth`` says
    whether it has a depth output (its class's ``predicts_depth``, which the trainer reads).
    ``input_rule`` says which input sizes the architecture can take (its strides and kernels), so that
    a bad ``image_size`` is refused before training instead of deep inside a forward pass. ``config`` is
    the dataclass of its keywords, whose defaults :func:`architecture_settings` reports.
    """
    return MODELS.register(family=family, order=order, predicts_depth=predicts_depth, input_rule=input_rule,
                           config=config)


def architecture_settings(name: str, options: dict) -> dict:
    """Every keyword architecture ``name`` is built with: its config's defaults, then ``options``; not
    ``in_channels``, which the frames decide."""
    config = MODELS.entry(name).config if name in MODELS else None
    defaults = {f.name: f.default for f in dataclasses.fields(config) if f.name != "in_channels"} if config else {}
    return {**defaults, **options}


def check_options(variant: str, name: str, options: dict) -> None:
    """Refuse, as one line naming ``models.<variant>.<key>``, an architecture ``name`` no family registers, an
    option that neither its config nor the training settings know, with the nearest name, and a value its config
    refuses: before any training, not minutes into a train stage."""
    config = MODELS.entry(name, f"models.{variant}.arch").config
    known = {f.name for f in dataclasses.fields(config) if f.name != "in_channels"}
    for key in options:
        if key not in known:
            raise unknown_key("params.yaml", f"models.{variant}", key, known | TRAIN_KEYS | {"arch"})
    try:
        config(**options)
    except PoseregError as exc:  # a config names its keys '<arch>.<key>' or '<key>'
        message = str(exc).removeprefix(f"{name}.")
        raise PoseregError(f"models.{variant}.{message}") from None


def input_size_problem(name: str, options: dict, size: int) -> str | None:
    """Why architecture ``name`` with ``options`` cannot take ``size`` x ``size`` images, or None."""
    rule = MODELS.entry(name).input_rule if name in MODELS else None
    return rule(options, size) if rule else None


def sized(name: str, options: dict, size: int) -> dict:
    """``options`` with ``input_size`` set to ``size`` for an architecture built for one input size (its config
    has ``input_size``: the capsule nets), so that the variant's image_size is the one size it is given."""
    config = MODELS.entry(name).config if name in MODELS else None
    takes = config is not None and any(f.name == "input_size" for f in dataclasses.fields(config))
    return {**options, "input_size": size} if takes else options


def available_models() -> list[str]:
    return sorted(MODELS.names())


def create_model(name: str, **cfg) -> nn.Module:
    """Build the architecture ``name`` with its config keywords."""
    build = MODELS.get(name)
    try:
        return build(**cfg)
    except TypeError as exc:
        raise PoseregError(f"bad settings for architecture {name!r}: {exc}") from None
