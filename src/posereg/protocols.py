"""Thesis protocols: each thesis's experiment as one file, ``protocols/<name>.yaml``, that a reviewer can audit.

A protocol file holds

- ``thesis``: the thesis's text in ``shared/seeds/``; ``summary``; ``tables``: the thesis tables of
  ``published.yaml`` whose rows the report's Published section fills with our numbers;
- ``set``: the overrides of the CPU-scale run (Hydra's grammar, as ``dvc exp run -S`` takes them);
- ``thesis_settings``: every setting the thesis states for the experiment, ``key: {value, cite}``. A key
  is a params.yaml path (``capture.ultrasound.frames``), ``train.<key>`` (every variant's resolved
  training setting), ``models.<variant>.<key>`` (one variant's, training or architecture, defaults
  included) or ``models.*.<key>`` (every variant that has the key); ``value: null`` where the thesis
  does not say (the table shows what this run does);
- ``departures``: ``key: why`` for every thesis setting this run does not take; ``key: {why, keep:
  true}`` where the thesis's own scale (``--paper``) cannot take it either, ``key: {why, paper: value}``
  where the thesis's value is no setting's (a rule in words) and ``--paper`` takes ``value``;
- ``fixed``: what the code does where the thesis says otherwise or nothing, and no setting changes it
  (``{what, thesis, cite, ours, why}``).

Nothing here is prose about the overrides: :func:`settings_rows` computes this run's value of every
thesis setting from the params the overrides make (refusing a key no run can express), :func:`audit`
refuses a departure without a reason and a reason for a setting that does not depart, :func:`shadowed`
finds an override that a variant's own key hides, :func:`under_test` refuses a departure (or an
override) on what one of the protocol's claims compares, and :func:`paper_overrides` derives the
thesis's scale from ``thesis_settings`` (:func:`plan` then stores frames at the largest input any
variant takes).

What a claim compares (:func:`compared`) is computed from the resolved settings of its two methods'
variants (a ``combine`` entry stands for both of its variants; a baseline has none): its architecture;
between two variants of one architecture (an ablation: the ultrasound PoseNet thesis's Table 3.2),
every training setting and architecture option; between two architectures, the architecture's own
options and the run's size (:data:`RUN_SIZE`: the epochs, batch, steps, learning-rate schedule and
input size each network was trained with) are the architecture's, and every other training setting
(the target, the loss and its weights, the optimiser) is compared; how a run computes (:data:`HOW_IT_RUNS`:
a batch in pieces, threads, the device) never is. A claim varies a setting it
compares where its variants take different values of it in this run or in the thesis (``thesis_settings``,
else params.yaml as shipped), and, for the loss's weights (:data:`LOSS_WEIGHTS`), wherever it varies the
loss. The protocol may not change a varied setting of a variant of the claim, except to scale it: a run
size that keeps the thesis's order of the two (80 px against 64 px for its 512 against 256).
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path

import yaml

from posereg.errors import PoseregError
from posereg.params import read_yaml
from posereg.published import thesis_name
from posereg.settings import CaptureSettings, Image, Report, TRAIN_KEYS, load_params, variant_entries, variant_names
from posereg.text import markdown_table
from posereg.variants import check, read_combinations, variant_settings

FIELDS = {"thesis", "summary", "tables", "set", "thesis_settings", "departures", "fixed"}
# the size of a network's training: between two architectures each takes its own (a thesis tunes them per
# network), and a departure may scale them; between two variants of one architecture only keeping their order
RUN_SIZE = frozenset({"epochs", "batch_size", "image_size", "random_crop", "lr", "lr_schedule", "lr_decay",
                      "decay_steps", "step_epochs", "lr_steps", "warmup_steps", "patience", "validation_fraction"})
LOSS_WEIGHTS = frozenset({"beta", "scaled_range_floor"})  # the loss's own weights: compared wherever the loss is
# how a run computes, not what it trains: never what a claim compares (pieces of a batch, threads, where it runs)
HOW_IT_RUNS = frozenset({"micro_batch_size", "threads", "device", "cudnn_benchmark", "resume_every_s",
                         "images_in_memory_mib"})
FIXED_FIELDS = {"what", "thesis", "cite", "ours", "why"}
EVERY_VARIANT = "*"
OVERRIDE = re.compile(r"^(?P<op>\+{0,2}|~)(?P<key>[A-Za-z0-9_.*]+)(?:=(?P<value>.*))?$")


@dataclass(frozen=True)
class Row:
    """One thesis setting: the thesis's value and citation, this run's value, and why they differ."""

    setting: str
    thesis: object
    cite: str
    run: object  # a dict {variant: value} where the run's variants differ
    why: str | None

    @property
    def departs(self) -> bool:
        return self.thesis is not None and not same(self.thesis, self.run)  # None: the thesis does not say


def available(root: Path) -> list[str]:
    return sorted(p.stem for p in (Path(root) / "protocols").glob("*.yaml"))


def load_protocol(root: Path, name: str) -> dict:
    """protocols/<name>.yaml, its fields checked."""
    path = Path(root) / "protocols" / f"{name}.yaml"
    if not path.parent.is_dir():
        raise PoseregError(f"protocol {name!r}: no protocols/ folder in {Path(root).resolve()}; expected a posereg "
                           "checkout (run it where params.yaml and protocols/ are, or give --params there)")
    if not path.is_file():
        raise PoseregError(f"protocol {name!r}: no {path}; expected one of {available(root)}")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or set(data) != FIELDS:
        got = sorted(data) if isinstance(data, dict) else data
        raise PoseregError(f"{path}: expected the fields {sorted(FIELDS)}, got {got}")
    for key in ("set", "tables"):
        if not isinstance(data[key], list) or not all(isinstance(v, str) for v in data[key]):
            raise PoseregError(f"{path}: {key}: expected a list of strings, got {data[key]!r}")
    for key, entry in _mapping(data, "thesis_settings", path).items():
        if not isinstance(entry, dict) or set(entry) != {"value", "cite"} or not str(entry["cite"]).strip():
            raise PoseregError(f"{path}: thesis_settings.{key}: expected {{value, cite}} with a citation, got {entry!r}")
    for key, entry in _mapping(data, "departures", path).items():
        if isinstance(entry, str):
            entry = data["departures"][key] = {"why": entry}
        if (not isinstance(entry, dict) or not set(entry) <= {"why", "keep", "paper"} or {"keep", "paper"} <= set(entry)
                or not str(entry.get("why") or "").strip()):
            raise PoseregError(f"{path}: departures.{key}: expected a reason: a string, or {{why}} with keep: true "
                               f"or paper: <value>, got {entry!r}")
        if key not in data["thesis_settings"]:
            raise PoseregError(f"{path}: departures.{key}: not a thesis setting of this protocol "
                               f"(thesis_settings has {sorted(data['thesis_settings'])})")
    if not isinstance(data["fixed"], list):
        raise PoseregError(f"{path}: fixed: expected a list of {sorted(FIXED_FIELDS)}, got {data['fixed']!r}")
    for i, entry in enumerate(data["fixed"]):
        if not isinstance(entry, dict) or set(entry) != FIXED_FIELDS:
            raise PoseregError(f"{path}: fixed[{i}]: expected the fields {sorted(FIXED_FIELDS)}, got {entry!r}")
    data["path"] = path
    return data


def _mapping(data: dict, key: str, path: Path) -> dict:
    if not isinstance(data[key], dict):
        raise PoseregError(f"{path}: {key}: expected a mapping, got {data[key]!r}")
    return data[key]


def same(a, b) -> bool:
    """The thesis's value ``a`` and this run's ``b`` (a {variant: value} dict where the variants differ)."""
    if isinstance(b, dict) and not isinstance(a, dict):
        return all(same(a, v) for v in b.values())
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0)
    return a == b


def _collapse(values: dict):
    """One value where every variant has it, else the dict."""
    distinct = [v for i, v in enumerate(values.values()) if not any(same(v, w) for w in list(values.values())[:i])]
    return distinct[0] if len(distinct) == 1 else dict(values)


def _variant_value(settings: dict, field: str):
    if field in settings["train"]:
        return True, settings["train"][field]
    if field in settings["options"]:
        return True, settings["options"][field]
    return False, None


def _covered(key: str, variants: dict[str, dict], own: set[str]) -> dict[str, dict]:
    """The variants a ``train.<key>`` or ``models.*.<key>`` setting speaks for: all but those with their own row."""
    field = key.split(".")[-1]
    return {n: s for n, s in variants.items() if f"models.{n}.{field}" not in own}


def run_value(key: str, params: dict, variants: dict[str, dict], own: set[str] = frozenset()):
    """This run's value of the thesis setting ``key``; ``variants`` are the resolved settings
    (:func:`resolved_variants`), ``own`` the settings with a row of their own (``models.<v>.<key>``,
    which ``train.<key>`` and ``models.*.<key>`` then leave out). A key that names nothing of the run
    is refused."""
    head, _, rest = key.partition(".")
    if head == "train" and rest in TRAIN_KEYS:
        return _collapse({name: s["train"][rest] for name, s in _covered(key, variants, own).items()})
    if head == "models":
        name, _, field = rest.partition(".")
        if name == EVERY_VARIANT:
            found = {n: value for n, s in _covered(key, variants, own).items()
                     for ok, value in [_variant_value(s, field)] if ok}
            if found:
                return _collapse(found)
            raise PoseregError(f"{key}: no variant of this run has a setting {field!r}")
        if name not in variants:
            raise PoseregError(f"{key}: {name!r} is not a variant of this run (expected one of {sorted(variants)})")
        ok, value = _variant_value(variants[name], field)
        if not ok:
            raise PoseregError(f"{key}: not a setting of {name} ({variants[name]['arch']}); expected one of "
                               f"{sorted({*variants[name]['train'], *variants[name]['options']})}")
        return value
    node = params
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise PoseregError(f"{key}: no such setting in params.yaml (expected a params key, train.<key>, "
                               "models.<variant>.<key> or models.*.<key>)")
        node = node[part]
    return node


def resolved_variants(params: dict) -> dict[str, dict]:
    """Every variant's settings as the variants stage writes them, the architecture's defaults filled in
    (and the architecture's input size checked: both need the models, and torch)."""
    from posereg.training import resolve_variant

    return {name: with_defaults(variant_settings(*resolve_variant(params, name)))
            for name in variant_names(params)}


def with_defaults(settings: dict) -> dict:
    """A variant's settings (variants.variant_settings) with its architecture's defaults filled in."""
    from posereg.models import architecture_settings

    return {**settings, "options": architecture_settings(settings["arch"], settings["options"])}


def settings_rows(protocol: dict, params: dict, variants: dict[str, dict]) -> list[Row]:
    """Every thesis setting beside this run's value and the protocol's reason where they differ."""
    rows, own = [], set(protocol["thesis_settings"])
    for key, entry in protocol["thesis_settings"].items():
        try:
            run = run_value(key, params, variants, own)
        except PoseregError as exc:
            raise PoseregError(f"{protocol['path']}: thesis_settings.{exc}") from None
        reason = protocol["departures"].get(key)
        rows.append(Row(key, entry["value"], str(entry["cite"]), run, reason["why"] if reason else None))
    return rows


def hydra_value(value) -> str:
    """``value`` in Hydra's override grammar."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(hydra_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{hydra_value(v)}" for k, v in value.items()) + "}"
    text = str(value)
    return text if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", text) else "'" + text.replace("'", "\\'") + "'"


def setting_overrides(key: str, value, params: dict, variants: dict[str, dict], own: set[str]) -> list[str]:
    """The overrides that give the thesis setting ``key`` the value ``value`` in this run."""
    head, _, rest = key.partition(".")
    v = hydra_value(value)
    covered = _covered(key, variants, own)
    if head == "train" and rest in TRAIN_KEYS:
        shadowing = [n for n in covered if rest in variant_entries(params)[n]]
        return [f"train.{rest}={v}", *[f"models.{n}.{rest}={v}" for n in shadowing]]
    if head == "models":
        name, _, field = rest.partition(".")
        names = [n for n, s in covered.items() if _variant_value(s, field)[0]] if name == EVERY_VARIANT else [name]
        return [f"++models.{n}.{field}={v}" for n in names]
    return [f"{key}={v}"]


def paper_overrides(protocol: dict, params: dict, variants: dict[str, dict]) -> list[str]:
    """The thesis's own scale: every thesis setting at the thesis's value but those the departures keep."""
    out = []
    for row in settings_rows(protocol, params, variants):
        departure = protocol["departures"].get(row.setting, {})
        if row.departs and not departure.get("keep"):
            out += setting_overrides(row.setting, departure.get("paper", row.thesis), params, variants,
                                     set(protocol["thesis_settings"]))
    return out


def largest_input(variants: dict[str, dict]) -> int:
    """The largest image side any variant decodes (its input plus its random-crop margin)."""
    return max(s["train"]["image_size"] + s["train"]["random_crop"] for s in variants.values())


def shadowed(sets: list[str], params: dict) -> str | None:
    """The first ``train.<key>`` (or top-level ``loss``) override that a variant's own key hides from it."""
    targeted = {m["key"] for s in sets if (m := OVERRIDE.match(s))}
    for s in sets:
        m = OVERRIDE.match(s)
        if not m or m["op"] == "~" or m["value"] is None:
            continue
        key = m["key"]
        field = "loss" if key == "loss" else key[len("train."):] if key.startswith("train.") else None
        if field is None:
            continue
        for name, entry in variant_entries(params).items():
            if isinstance(entry, dict) and field in entry and not {f"models.{name}", f"models.{name}.{field}"} & targeted:
                return (f"{s} does not reach models.{name}, whose own {field}: {entry[field]!r} wins; set "
                        f"models.{name}.{field} as well (the thesis's value, or its own with a departure)")
    return None


def audit(protocol: dict, rows: list[Row]) -> None:
    """Refuse a departing setting without a reason and a reason for a setting that does not depart."""
    where = protocol["path"]
    for row in rows:
        if row.departs and row.why is None:
            raise PoseregError(f"{where}: thesis_settings.{row.setting}: this run's {show(row.run)} is not the "
                               f"thesis's {show(row.thesis)} ({row.cite}) and departures gives no reason")
        if not row.departs and row.why is not None:
            raise PoseregError(f"{where}: departures.{row.setting}: this run takes the thesis's "
                               f"{show(row.thesis)}; drop the reason")


@dataclass(frozen=True)
class Comparison:
    """One setting a claim compares, between a variant of its ``a`` and one of its ``b``."""

    claim: str
    field: str
    variants: tuple[str, str]
    run: tuple  # this run's values of the two
    reference: tuple  # the thesis's (or params.yaml's, where the thesis is silent)
    changed: tuple[str, ...]  # what gives a value other than the reference's: departures.<key> or set: <override>
    of_loss: bool = False  # a weight of the loss, which the claim varies

    @property
    def varied(self) -> bool:
        return self.of_loss or not same(*self.run) or not same(*self.reference)

    @property
    def scaled(self) -> bool:
        """A run size whose two values keep the reference's order."""
        return self.field in RUN_SIZE and _order(*self.run) == _order(*self.reference)


def _order(x, y):
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
    return (x > y) - (x < y) if numbers else same(x, y)


def claim_sides(params: dict, variants: dict[str, dict]) -> list[tuple[str, list[str], list[str]]]:
    """The run's claims made in its capture's setting (``report.claims``, read by posereg.claims), each named
    as the report names it and with the variants of its a and b (a combine stands for its two; a claim with a
    baseline or a method not in the run is left out). Only a claim's a, b, kind and settings are read: the
    report checks the rest."""
    from posereg.claims import SETTINGS, read_claims, setting_of

    sides = {name: [name] for name in variants}
    sides.update({name: list(dict.fromkeys(pair)) for name, pair in read_combinations(params).items()})
    setting = setting_of(CaptureSettings.of(params).kind)
    out = []
    for entry in read_claims(Report.of(params).claims):
        if not isinstance(entry, dict) or entry.get("a") not in sides or entry.get("b") not in sides:
            continue
        if setting in entry.get("settings", SETTINGS):
            relation = RELATIONS.get(entry.get("kind", "better"), entry.get("kind"))
            out.append((f"{entry['a']} {relation} {entry['b']}", sides[entry["a"]], sides[entry["b"]]))
    return out


RELATIONS = {"better": "better than", "tie": "ties with", "no_worse": "no worse than"}  # as claims.Claim.name


MISSING = object()  # a field a variant's settings do not have


def _field(settings: dict, field: str):
    if field == "arch":
        return settings["arch"]
    return settings["train"].get(field, settings["options"].get(field, MISSING))


def compared_fields(a: dict, b: dict) -> list[str]:
    """The settings a claim compares between resolved variant settings ``a`` and ``b`` (module docstring)."""
    one_arch = a["arch"] == b["arch"]
    train = [f for f in a["train"] if f in b["train"] and f not in HOW_IT_RUNS and (one_arch or f not in RUN_SIZE)]
    options = [f for f in a["options"] if f in b["options"]] if one_arch else []
    return ["arch", *train, *options]


def thesis_key(protocol: dict, variant: str, field: str) -> str | None:
    """The thesis setting that speaks for ``field`` of ``variant`` (as :func:`run_value` resolves it)."""
    keys = [f"models.{variant}.{field}", f"models.{EVERY_VARIANT}.{field}"]
    keys += [f"train.{field}"] if field in TRAIN_KEYS else []
    keys += ["loss"] if field == "loss" else []
    return next((k for k in keys if k in protocol["thesis_settings"]), None)


def _override(sets: list[str], variant: str, field: str) -> str:
    """The override of ``sets`` that gives ``field`` of ``variant`` its value (the last that names it)."""
    keys = {f"models.{variant}.{field}", f"models.{variant}", *([f"train.{field}"] if field in TRAIN_KEYS else []),
            *(["loss"] if field == "loss" else [])}
    return next((s for s in reversed(sets) if (m := OVERRIDE.match(s)) and m["key"] in keys),
                f"models.{variant}.{field}")


def _reference(protocol: dict, variant: str, field: str, shipped: dict[str, dict]) -> tuple[object, str]:
    """The value a variant's ``field`` is held to, and what to name where the run's differs: the thesis's
    (departures.<key>), else params.yaml's as shipped (the protocol's override); MISSING where neither says."""
    key = thesis_key(protocol, variant, field)
    if key is not None and protocol["thesis_settings"][key]["value"] is not None:
        return protocol["thesis_settings"][key]["value"], f"departures.{key}"
    shipped_value = _field(shipped[variant], field) if variant in shipped else MISSING
    return shipped_value, f"set: {_override(protocol['set'], variant, field)}"


def compared(protocol: dict, variants: dict[str, dict], shipped: dict[str, dict], params: dict) -> list[Comparison]:
    """Every setting each in-setting claim of the run compares (module docstring), with this run's values, the
    reference's (:func:`_reference`; ``shipped``: params.yaml's variants without the protocol) and what made
    the run's differ from the reference's."""
    out = []
    for claim, side_a, side_b in claim_sides(params, variants):
        for pair in ((va, vb) for va in side_a for vb in side_b if va != vb):
            settings = [variants[v] for v in pair]
            loss_varies = not same(*(s["train"]["loss"] for s in settings))
            for field in compared_fields(*settings):
                run = tuple(_field(s, field) for s in settings)
                held = [_reference(protocol, v, field, shipped) for v in pair]
                reference = tuple(value if value is not MISSING else r for (value, _), r in zip(held, run))
                changed = tuple(cause for (_, cause), r, value in zip(held, run, reference) if not same(value, r))
                out.append(Comparison(claim, field, pair, run, reference, changed,
                                      field in LOSS_WEIGHTS and loss_varies))
    return out


def under_test(protocol: dict, comparisons: list[Comparison]) -> None:
    """Refuse, in one line, a departure or override on a setting a claim of the protocol varies (module docstring)."""
    for c in comparisons:
        if c.changed and c.varied and not c.scaled:
            (va, vb), (ra, rb), (ta, tb) = c.variants, c.run, c.reference
            weight = ", a weight of the loss it compares" if c.of_loss else ""
            raise PoseregError(f"{protocol['path']}: {c.changed[0]}: the claim '{c.claim}' compares {c.field}{weight} "
                               f"({va}: {show(ra)} against {vb}: {show(rb)} in this run; {show(ta)} against {show(tb)} "
                               "in the thesis, or params.yaml where it is silent); a departure may scale the run (frames, "
                               "steps, epochs, batch, input size) but not change what a claim compares")


def apply(params_path: Path, sets: list[str]) -> tuple[dict, dict[str, dict]]:
    """The params that ``sets`` make of ``params_path`` (on a copy), through the checks every stage runs,
    and the variants resolved from them."""
    params = applied_params(params_path, sets)
    return params, resolved_variants(params)


def override_hint(params: dict, sets: list[str]) -> str:
    """'did you mean 'train.epochs'?' for the first override whose key ``params`` lacks, where one is near; else
    what an override may name."""
    def keys(node, prefix=""):
        for key, value in node.items() if isinstance(node, dict) else ():
            yield f"{prefix}{key}"
            yield from keys(value, f"{prefix}{key}.")

    known = set(keys(params))
    for entry in sets:
        key = entry.split("=", 1)[0]
        if not key.startswith(("+", "~")) and key not in known:
            near = get_close_matches(key, sorted(known), n=1, cutoff=0.8)
            if near:
                return f"-S {key}: did you mean '{near[0]}'?"
    return "a key params.yaml has, or +key=value to add one a variant may set"


def applied_params(params_path: Path, sets: list[str]) -> dict:
    """The params that ``sets`` make of ``params_path`` (on a copy), through :func:`check`."""
    from dvc.utils.hydra import apply_overrides

    if not Path(params_path).is_file():
        raise PoseregError(f"{params_path}: no such params file; expected the project's params.yaml (--params)")
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "params.yaml"
        shutil.copyfile(params_path, copy)
        try:
            apply_overrides(copy, sets)
        except Exception as exc:  # dvc's InvalidArgumentError wraps Hydra's parse errors
            cause = str(exc.__cause__ or exc).splitlines()[0]
            raise PoseregError(f"protocol: an override does not apply to {params_path}: {cause} "
                               f"({override_hint(read_yaml(Path(params_path)), sets)})") from None
        try:
            params = load_params(copy)
            check(params)
        except PoseregError as exc:
            raise PoseregError(str(exc).replace(str(copy), f"{params_path} with the protocol")) from None
    return params


@dataclass(frozen=True)
class Plan:
    """A protocol made ready to run: its overrides, the params they make and the settings table."""

    protocol: dict
    sets: list[str]
    params: dict
    rows: list[Row]


SMOKE_STEPS = 3  # optimiser steps of each variant in a smoke run (--paper --smoke)
SMOKE = ["seeds=[0]", f"train.max_steps={SMOKE_STEPS}"]


def plan(root: Path, name: str, params_path: Path, paper: bool = False, extra: list[str] | None = None,
         smoke: bool = False) -> Plan:
    """Check protocol ``name`` against ``params_path`` and return what it runs; refuses, in one line, an
    override that does not apply or that a variant shadows, a departure the file does not give a reason
    for, and one on what a claim compares (the user's own ``-S`` overrides may depart: the table says so).

    ``smoke`` (with ``paper``): the thesis's scale end to end, the full frame count through every data stage,
    each variant trained for :data:`SMOKE_STEPS` optimiser steps at its paper input size and batch, one seed:
    what breaks at that scale shows here rather than in a GPU user's first hour."""
    if smoke and not paper:
        raise PoseregError(f"protocol {name}: --smoke runs the thesis's scale; expected --paper with it")
    protocol = load_protocol(root, name)
    sets = [f"report.protocol={name}", *protocol["set"]]
    params, variants = apply(params_path, sets)
    _refuse_shadowed(name, sets, params)
    audit(protocol, settings_rows(protocol, params, variants))
    under_test(protocol, compared(protocol, variants, resolved_variants(load_params(params_path)), params))
    if paper:
        sets = sets + paper_overrides(protocol, params, variants)
        params, variants = _applied(params_path, sets, f"protocol {name} --paper")
        size = largest_input(variants)
        if size > Image.of(params).size:
            sets.append(f"image.size={size}")
            params, variants = _applied(params_path, sets, f"protocol {name} --paper")
    if smoke:
        sets += SMOKE
        params, variants = _applied(params_path, sets, f"protocol {name} --paper --smoke")
    if extra:  # the user's own -S overrides
        sets += extra
        params, variants = _applied(params_path, sets, f"protocol {name}")
    _refuse_shadowed(name, sets, params)
    return Plan(protocol, sets, params, settings_rows(protocol, params, variants))


def _refuse_shadowed(name: str, sets: list[str], params: dict) -> None:
    problem = shadowed(sets, params)
    if problem:
        raise PoseregError(f"protocol {name}: {problem}")


def _applied(params_path: Path, sets: list[str], what: str) -> tuple[dict, dict]:
    try:
        return apply(params_path, sets)
    except PoseregError as exc:
        raise PoseregError(f"{what}: {exc}") from None


def show(value) -> str:
    if isinstance(value, dict):
        counts: dict[str, list[str]] = {}
        for name, v in value.items():
            counts.setdefault(show(v), []).append(name)
        common = max(counts, key=lambda k: len(counts[k]))
        rest = [f"{', '.join(names)}: {v}" for v, names in counts.items() if v != common]
        return f"{common} ({'; '.join(rest)})"
    if value is None:
        return "null"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(show(v) for v in value) + "]"
    return str(value)


def settings_table(protocol: dict, rows: list[Row]) -> str:
    """The settings table (markdown): every thesis setting, its citation, this run's value and the reason."""
    body = [[f"`{r.setting}`", "not stated" if r.thesis is None else show(r.thesis), r.cite, show(r.run),
             ("" if not r.departs else r.why or "not in the protocol: an override of this run")] for r in rows]
    table = markdown_table(["setting", "the thesis", "cite", "this run", "why this run departs"], body)
    fixed = [[f["what"], f["thesis"], f["cite"], f["ours"], f["why"]] for f in protocol["fixed"]]
    if fixed:
        table += "\n\nWhat no setting changes:\n\n" + markdown_table(
            ["what", "the thesis", "cite", "posereg", "why"], fixed)
    return table


def experiment_command(name: str, sets: list[str]) -> list[str]:
    return ["dvc", "exp", "run", "-n", name, *[arg for s in sets for arg in ("-S", s)]]


def report_part(root: Path, name: str, params: dict, variants_dir: Path) -> dict:
    """What the report of protocol ``name``'s run shows (report.build_report's ``protocol``): ``section``, the
    Protocol section, and ``tables``, the thesis tables of its Published section."""
    protocol = load_protocol(root, name)
    return {"section": report_section(protocol, params, variants_dir),
            "tables": [(protocol["thesis"], table) for table in protocol["tables"]]}


def report_section(protocol: dict, params: dict, variants_dir: Path) -> list[str]:
    """The report's Protocol section: the protocol this run is and its settings table, computed from the
    params the run used and the variants stage's resolved settings (data/variants/<variant>.json)."""
    from posereg import io

    name = protocol["path"].stem
    variants = {v: with_defaults(io.read_json(Path(variants_dir) / f"{v}.json")) for v in variant_names(params)}
    rows = settings_rows(protocol, params, variants)
    departing = sum(r.departs for r in rows)
    return ["## Protocol", "",
            f"This run is the protocol `{name}` (`protocols/{name}.yaml`) of {thesis_name(protocol['thesis'])} "
            f"(`{protocol['thesis']}`): "
            f"{protocol['summary']}", "",
            f"Every setting the thesis states, with its citation (section or table, and the line of the thesis's text), "
            f"beside this run's value, computed from the params it ran with: {departing} of {len(rows)} depart, each "
            "with its reason.", "", settings_table(protocol, rows), ""]
