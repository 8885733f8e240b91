"""The report's inputs: every method's results (results/), training logs (dvclive/) and budgets (models/),
and the run's capture, labels and split summaries."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from posereg import io
from posereg.data import load_images
from posereg.errors import PoseregError
from posereg.metrics import across_seeds, axis_errors, read_thresholds
from posereg.params import read_seeds, run_dir
from posereg.protocols import report_part
from posereg.settings import Evaluate, Report, variant_names
from posereg.variants import read_combinations


@dataclass
class Method:
    """One method of the report: a variant (trained once per seed) or a baseline (one run).

    ``metrics`` are the method's numbers: a single run's metrics.json, or for several seeds their
    means with t-intervals (:func:`posereg.metrics.across_seeds`). ``runs`` holds each run's predictions
    (one table per seed, paired by image); ``predictions``, ``curves`` and ``training`` are the first
    seed's, for the figures.
    """

    name: str
    metrics: dict
    predictions: pd.DataFrame
    kind: str  # "variant" or "baseline"
    curves: dict[str, pd.DataFrame] = field(default_factory=dict)
    training: dict = field(default_factory=dict)  # dvclive's summary (steps, epochs_run, ...) for variants
    arch: str | None = None
    seeds: list[int] = field(default_factory=list)  # the training seeds of a variant; empty for a baseline
    runs: list[pd.DataFrame] = field(default_factory=list)
    folder: Path | None = None  # the first run's results folder
    part: str = "both"  # what a variant was trained on: both, or only position or rotation (combined at evaluation)
    budget: dict = field(default_factory=dict)  # a variant's steps, epochs, parameters, input size (:func:`budget`)

    def __post_init__(self):
        if not self.runs:
            self.runs = [self.predictions]


@dataclass(frozen=True)
class Inputs:
    """Where the report reads from (the report stage's flags; the paths are declared in dvc.yaml)."""

    results: Path  # results/variants/<variant>/seed<s>/ and results/<baseline>/
    live: Path  # dvclive/<variant>/seed<s>/: training curves
    models: Path  # models/<variant>/seed<s>/model.pt: budgets and feature visualisations
    capture: Path  # data/raw/capture.json
    sfm: Path  # data/labels/sfm.json
    split: Path  # data/split/split.json
    frames: Path  # data/frames: the inputs and true depth beside depth predictions
    variants: Path  # data/variants: every variant's resolved settings (the Protocol section)


@dataclass
class Run:
    """Everything one report is written from."""

    params: dict
    inputs: Inputs
    capture: dict
    sfm: dict
    split: dict
    thresholds: list  # (position, angle, name) of each % within figure (posereg.metrics.read_thresholds)
    methods: list[Method]
    skipped: dict[str, str]  # the baselines that do not apply to this data, and why (:func:`not_applicable`)
    report: Report  # params.yaml's report section
    protocol: dict | None = None  # a thesis protocol's run: its section and tables (protocols.report_part)

    @property
    def units(self) -> str:
        return self.capture["units"]


def load_run(root: Path, params: dict, inputs: Inputs) -> Run:
    """Read every input of the report under ``params`` (``root``: the repository, for the protocols)."""
    r = Report.of(params)
    # each variant's arch and options as the variants stage resolved them (data/variants/<variant>.json)
    resolved = {name: io.read_json(inputs.variants / f"{name}.json") for name in variant_names(params)}
    variants = {name: v["arch"] for name, v in resolved.items()}
    parts = {name: v["options"]["part"] for name, v in resolved.items() if v["options"].get("part", "both") != "both"}
    # a combination is of its position part's family (the model registry's family)
    variants |= {name: variants[pos] for name, (pos, _) in read_combinations(params).items()}
    capture, split = io.read_json(inputs.capture), io.read_json(inputs.split)
    thresholds = read_thresholds(Evaluate.of(params), capture["units"], split.get("extent"))
    baselines = list(r.baselines)
    methods = load_methods(inputs.results, variants, baselines, inputs.live, read_seeds(params), thresholds, parts,
                           inputs.models)
    return Run(params, inputs, capture, io.read_json(inputs.sfm), split, thresholds, methods,
               not_applicable(inputs.results, baselines), r,
               report_part(root, r.protocol, params, inputs.variants) if r.protocol else None)


def _read_run(folder: Path) -> tuple[dict, pd.DataFrame]:
    metrics = io.read_json(folder / "metrics.json")
    return metrics, io.read_table(folder / "predictions.csv", io.PREDICTION_COLUMNS)


def _read_live(folder: Path) -> tuple[dict[str, pd.DataFrame], dict]:
    curves = {}
    plots = folder / "plots" / "metrics"
    for tsv in sorted(plots.rglob("*.tsv")) if plots.is_dir() else []:
        curves[tsv.relative_to(plots).with_suffix("").as_posix()] = pd.read_csv(tsv, sep="\t")
    summary, timing = folder / "metrics.json", folder / io.TIMING
    training = io.read_json(summary) if summary.exists() else {}
    if timing.exists():  # not restored with the run cache (not a DVC output): the time is then unknown
        training["seconds"] = io.read_json(timing).get("seconds")
    return curves, training


def _paired_runs(name: str, folders: list[Path], tables: list[pd.DataFrame]) -> list[pd.DataFrame]:
    first = tables[0]["image"].tolist()
    for folder, table in zip(folders[1:], tables[1:]):
        if sorted(table["image"]) != sorted(first):
            raise PoseregError(f"{folder / 'predictions.csv'}: not the test images of {folders[0]}; "
                               f"expected every seed of {name} scored on the same split")
    return [t.set_index("image").loc[first].reset_index() for t in tables]


def load_methods(results_dir: Path, variants: dict[str, str], baselines: list[str], live_dir: Path,
                 seeds: list[int], thresholds: list, parts: dict[str, str] | None = None,
                 models_dir: Path | None = None) -> list[Method]:
    """Each variant (name -> arch) from results/variants/<variant>/seed<s>/ for every seed, then each baseline
    from results/<baseline>/. ``parts``: the variants trained on one part of the pose only (name -> position
    or rotation), which the learning audit judges on that part. ``models_dir``: where the first seed's
    model.pt of each variant is, for its parameter count and input size (:func:`budget`)."""
    methods = []
    for name, arch in variants.items():
        folders = [run_dir(results_dir / "variants", name, s) for s in seeds]
        runs = [_read_run(f) for f in folders]
        tables = _paired_runs(name, folders, [t for _, t in runs])
        metrics = runs[0][0]
        if len(seeds) > 1:
            pos, rot = (np.stack([t[c].to_numpy(float) for t in tables], axis=1) for c in io.ERRORS)
            metrics = across_seeds([m for m, _ in runs], pos, rot, thresholds)
        curves, training = _read_live(run_dir(live_dir, name, seeds[0]))
        methods.append(Method(name, metrics, tables[0], "variant", curves, training, arch, list(seeds), tables,
                              folders[0], (parts or {}).get(name, "both"),
                              budget(training, models_dir and run_dir(models_dir, name, seeds[0]) / "model.pt")))
    for name in baselines:
        metrics, table = _read_run(results_dir / name)
        if not applies(metrics):
            continue
        methods.append(Method(name, metrics, table, "baseline", folder=results_dir / name))
    if not methods:
        raise PoseregError("report: no methods to report; expected models in params.yaml")
    return methods


def budget(training: dict, model_path: Path | None) -> dict:
    """A variant's training budget: optimiser steps and epochs (dvclive's summary), parameters and input size
    (its model.pt, where there is one: a combination of two variants has none)."""
    out = {"steps": training.get("steps"), "epochs": training.get("epochs_run"), "seconds": training.get("seconds")}
    if model_path is not None and Path(model_path).exists():
        import torch

        ckpt = torch.load(model_path, map_location="cpu", weights_only=True)
        out["parameters"] = int(sum(v.numel() for k, v in ckpt["state_dict"].items()
                                    if v.is_floating_point() and not k.endswith(("running_mean", "running_var"))))
        out["image_size"] = ckpt.get("image_size")
    return out


def applies(metrics: dict) -> bool:
    """Whether a baseline's metrics.json scores it on this data (localize writes ``applicable: false`` without a camera)."""
    return metrics.get("applicable") is not False


def not_applicable(results_dir: Path, baselines: list[str]) -> dict[str, str]:
    """The baselines that do not apply to this data (``applicable: false`` in their metrics.json), and why.

    They are left out of every table, figure and claim and named once in the Summary: an image a
    method cannot even attempt is not a failure of it.
    """
    found = {}
    for name in baselines:
        metrics = io.read_json(Path(results_dir) / name / "metrics.json")
        if not applies(metrics):
            found[name] = metrics.get("note", "does not apply to this data")
    return found


def method_axis_errors(m: Method) -> dict[str, np.ndarray]:
    p = m.predictions
    return axis_errors(p[io.PRED_POSITION].to_numpy(float), _safe_q(p[io.PRED_QUATERNION].to_numpy(float)),
                       p[io.REF_POSITION].to_numpy(float), p[io.REF_QUATERNION].to_numpy(float))


def _safe_q(q: np.ndarray) -> np.ndarray:
    # A failed image has no quaternion: give it the identity so the axis maths runs; its
    # position is NaN, so its errors stay NaN and it loses every comparison.
    bad = ~np.isfinite(q).all(axis=1)
    q = q.copy()
    q[bad] = [1.0, 0.0, 0.0, 0.0]
    return q


def errors_of(m: Method, column: str, images: list[str]) -> np.ndarray:
    """(n_images, n_seeds) per-image errors of ``m`` in the order of ``images`` (capture order)."""
    return np.stack([t.set_index("image").loc[images, column].to_numpy(np.float64) for t in m.runs], axis=1)


def depth_pngs(m: Method) -> list[Path]:
    """The depth predictions evaluate saved for ``m`` (depth models only)."""
    return sorted((m.folder / "depth").glob("*.png")) if m.folder else []


def depth_examples(methods: list[Method], frames_dir: Path) -> list[tuple]:
    """(title, input image, ground-truth depth, predicted depth) for each saved depth prediction."""
    rows = []
    for m in methods:
        for png in depth_pngs(m):
            pred = io.read_depth(png)
            ref = cv2.resize(io.read_depth(frames_dir / "depth" / png.name), pred.shape[::-1], interpolation=cv2.INTER_NEAREST)
            img = load_images(frames_dir / "frames", [png.name], pred.shape[0])[0].permute(1, 2, 0).numpy()
            rows.append((f"{m.name}: {png.name}", img.squeeze(), ref, pred))
    return rows
