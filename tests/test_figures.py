"""The report's figures on a planted run of 14 variants in three families and three baselines:
real PNGs read back, one colour per method in every figure, a panel per family that has variants,
baselines in every panel, legends clear of the data, and the same bytes for the same data."""

from __future__ import annotations

import types

import cv2
import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex

from posereg import figures
from posereg.baselines import BASELINES as BASELINE_REGISTRY
from posereg.metrics import AXES
from posereg.models import MODELS

VARIANTS = [  # (name, arch) as in params.yaml
    ("posenet", "posenet"), ("posenet_bn", "posenet"), ("posenet_bn_scaled_l2", "posenet"), ("posenet_bn_l1", "posenet"),
    ("posenet_bn_scaled_l1", "posenet"), ("posenet_bn_large", "posenet"), ("posenet_bn_l1_large", "posenet"),
    ("posenet_bn_nodropout", "posenet"), ("contextualnet", "contextualnet"), ("spaceynet_v1", "spaceynet_v1"),
    ("spaceynet_v2", "spaceynet_v2"), ("posecap", "posecap"), ("posecap_split", "posecap_split"),
    ("emposecap", "emposecap"),
]
BASELINES = ["mean", "retrieve", "localize"]
POSENET, SPACEYNET, CAPSULES = ("PoseNet (the ultrasound PoseNet thesis)", "ContextualNet, SpaceYNet (the SpaceYNet thesis)",
                                "capsules (the PoseCap thesis)")
N = 40  # test images


def method(name: str, kind: str = "variant", arch: str | None = None, noise: float = 0.2, seed: int = 0,
           failed_every: int = 0):
    """A method on a loop of the room: predictions are the reference plus noise; ``mean`` predicts one pose."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, N, endpoint=False)
    ref = np.stack([3 * np.cos(t), 2 * np.sin(t), 1.5 + 0.1 * np.sin(3 * t)], axis=1)
    ref_yaw = 0.5 * np.sin(t)
    if name == "mean":
        pred, pred_yaw = np.repeat(ref.mean(axis=0, keepdims=True), N, axis=0), np.zeros(N)
    else:
        pred, pred_yaw = ref + rng.normal(0, noise, ref.shape), ref_yaw + rng.normal(0, noise, N)
    quat = lambda yaw: np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)  # noqa: E731
    pred_q, ref_q = quat(pred_yaw), quat(ref_yaw)
    pos_err = np.linalg.norm(pred - ref, axis=1)
    rot_err = np.degrees(np.abs(pred_yaw - ref_yaw))
    if failed_every:
        pred[::failed_every], pred_q[::failed_every] = np.nan, np.nan
        pos_err[::failed_every], rot_err[::failed_every] = np.inf, np.inf
    table = pd.DataFrame({"image": [f"{i:06d}.png" for i in range(N)]})
    for i, c in enumerate("xyz"):
        table[f"pred_t{c}"], table[f"ref_t{c}"] = pred[:, i], ref[:, i]
    for i, c in enumerate("wxyz"):
        table[f"pred_q{c}"], table[f"ref_q{c}"] = pred_q[:, i], ref_q[:, i]
    table["position_error"], table["rotation_error_deg"] = pos_err, rot_err
    curves = {}
    if kind == "variant":
        epochs = np.arange(12)
        curves = {"train/loss": pd.DataFrame({"step": epochs, "train/loss": 4.0 * 0.7 ** epochs}),
                  "val/loss": pd.DataFrame({"step": epochs, "val/loss": 5.0 * 0.75 ** epochs}),
                  "train/lr": pd.DataFrame({"step": epochs, "train/lr": np.full(12, 1e-3)})}
        if arch.startswith("spaceynet"):
            curves["train/depth"] = pd.DataFrame({"step": epochs, "train/depth": 1.0 - 0.05 * epochs})
    return types.SimpleNamespace(name=name, kind=kind, arch=arch, predictions=table, curves=curves)


def run(variants=VARIANTS, baselines=BASELINES) -> list:
    ms = [method(n, "variant", a, noise=0.1 + 0.03 * i, seed=i) for i, (n, a) in enumerate(variants)]
    return ms + [method(n, "baseline", noise=0.4, seed=90 + i, failed_every=5 if n == "localize" else 0)
                 for i, n in enumerate(baselines)]


def axis_errors(m) -> dict[str, np.ndarray]:
    p = m.predictions
    out = {a: np.abs(p[f"pred_t{a}"] - p[f"ref_t{a}"]).to_numpy() for a in "xyz"}
    out["yaw"] = p["rotation_error_deg"].to_numpy()
    return out


def write_all(methods, folder, capture: list | None = None) -> dict:
    """Every comparison figure of ``methods`` under ``folder``; the figures saved are appended to ``capture``."""
    errors = {m.name: axis_errors(m) for m in methods}
    paths = {k: folder / f"{k}.png" for k in ("error_cdf", "per_axis", "top_view", "accumulated_error", "training")}
    figures.error_cdfs(methods, "m", paths["error_cdf"])
    figures.per_axis(methods, "m", paths["per_axis"])
    figures.top_view(methods, "m", paths["top_view"])
    figures.accumulated_error(methods, errors, "m", paths["accumulated_error"])
    assert figures.training_curves(methods, paths["training"])
    return paths


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The full run's five figures, written once: (paths, {name: the drawn Figure})."""
    saved = []
    save = figures._save_lines
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "_save_lines", lambda fig, path: (saved.append(fig), save(fig, path)))
        paths = write_all(run(), tmp_path_factory.mktemp("figures"))
    return paths, dict(zip(paths, saved))


def data_axes(fig) -> list:
    return [ax for ax in fig.axes if ax.axison]


def column_titles(fig) -> list[str]:
    return [ax.get_title() for ax in data_axes(fig) if ax.get_title()]


def labels(ax) -> set[str]:
    return set(ax.get_legend_handles_labels()[1])


def test_family_maps_each_arch_to_its_thesis_and_an_unknown_arch_to_itself():
    expect = {"posenet": POSENET, "contextualnet": SPACEYNET, "spaceynet_v1": SPACEYNET, "spaceynet_v2": SPACEYNET,
              "posecap": CAPSULES, "posecap_split": CAPSULES, "emposecap": CAPSULES, "mapnet": "mapnet"}
    for arch, title in expect.items():
        assert figures.family(types.SimpleNamespace(name="v", kind="variant", arch=arch)) == title
    assert figures.family(types.SimpleNamespace(name="mean", kind="baseline", arch=None)) is None
    assert figures.family(types.SimpleNamespace(name="v", kind="variant")) == figures.UNKNOWN_FAMILY  # no arch yet
    assert set(MODELS) == set(expect) - {"mapnet"}
    assert [title for title, _ in figures.families(run())] == [POSENET, SPACEYNET, CAPSULES]  # the theses' order


def test_baseline_styles_come_from_the_baselines_registry():
    assert list(figures.BASELINE_STYLES) == BASELINE_REGISTRY.names() == ["mean", "localize", "retrieve"]
    assert figures.BASELINE_STYLES["mean"] == figures.Style("#000000", "--", 1.4, "X")  # chance: black dashed


def test_every_variant_has_its_own_colour_and_the_baselines_theirs_in_any_run():
    methods = run()
    colours = figures.method_colours(methods)
    variant_colours = [colours[n] for n, _ in VARIANTS]
    assert len(set(variant_colours)) == len(VARIANTS)
    assert colours["mean"] == "#000000" and colours["retrieve"] == "#7f7f7f"
    assert not set(variant_colours) & {colours[b] for b in BASELINES}
    styles = figures.method_styles(methods)
    assert styles["mean"].linestyle == "--" and styles["localize"].linestyle == ":"
    assert figures.method_colours(methods) == colours  # a second call, e.g. for the next figure
    # Stable under dropping the last variant or a baseline; the baselines never move.
    fewer = figures.method_colours(run(VARIANTS[:-1], ["mean", "localize"]))
    assert all(fewer[k] == colours[k] for k in fewer)
    # Past the palette, still one colour each.
    many = [types.SimpleNamespace(name=f"v{i}", kind="variant", arch="posenet") for i in range(25)]
    assert len(set(figures.method_colours(many).values())) == 25


def test_each_figure_is_a_png_that_reads_back_small_enough_for_the_report(written):
    paths, _ = written
    for name, path in paths.items():
        image = cv2.imread(str(path))
        assert image is not None, name
        height, width, _ = image.shape
        assert 300 < width <= 1400 and height > 200, (name, image.shape)
        assert path.stat().st_size < 400_000, (name, path.stat().st_size)
        assert (image < 128).any() and (image > 250).any(), name  # something is drawn on white


def test_a_method_has_the_same_colour_in_every_figure(written):
    _, figs = written
    colours = figures.method_colours(run())
    seen = {}
    for name, fig in figs.items():
        for ax in data_axes(fig):
            for line in ax.get_lines():
                if line.get_label() in colours:
                    seen.setdefault(line.get_label(), set()).add(to_hex(line.get_color()))
    assert set(seen) == set(colours)
    assert all(found == {colours[m]} for m, found in seen.items())


def test_one_column_per_family_with_the_baselines_drawn_in_each(written):
    _, figs = written
    families = [POSENET, SPACEYNET, CAPSULES]
    posenets = {n for n, a in VARIANTS if a == "posenet"}
    assert column_titles(figs["error_cdf"]) == families
    assert column_titles(figs["accumulated_error"]) == families
    assert column_titles(figs["training"]) == families
    # per axis and top view: chance in each family, the other baselines in a panel of their own
    assert column_titles(figs["per_axis"]) == [*families, figures.BASELINES_PANEL]
    assert column_titles(figs["top_view"]) == [*families, figures.BASELINES_PANEL]
    cdf = np.array(data_axes(figs["error_cdf"])).reshape(2, 3)
    for ax in cdf.ravel():
        assert set(BASELINES) <= labels(ax)
    assert labels(cdf[0, 0]) == posenets | set(BASELINES)
    per_axis = np.array(data_axes(figs["per_axis"])).reshape(len(AXES), 4)
    assert labels(per_axis[0, 0]) == posenets | {"reference", "mean"}
    assert labels(per_axis[-1, 3]) == {"reference", *BASELINES}
    assert not labels(data_axes(figs["training"])[0]) & set(BASELINES)  # baselines do not train
    # localize failed on every fifth image: its CDF stops at 80%
    localize = next(line for line in cdf[0, 0].get_lines() if line.get_label() == "localize")
    assert localize.get_ydata().max() == pytest.approx(0.8)


def test_families_without_variants_get_no_panel():
    methods = run([v for v in VARIANTS if v[1] == "posenet"][:3] + [("posecap", "posecap")], ["mean"])
    assert [t for t, _ in figures.panels(methods)] == [POSENET, CAPSULES]
    cdf = figures.error_cdfs_figure(methods, "m")
    assert column_titles(cdf) == [POSENET, CAPSULES] and len(data_axes(cdf)) == 2 * 2
    # only chance: no baselines panel, it is already in every family's
    assert len(data_axes(figures.per_axis_figure(methods, "m"))) == len(AXES) * 2
    assert column_titles(figures.top_view_figure(methods, "m")) == [POSENET, CAPSULES]
    unknown = run([("mapnet_a", "mapnet"), ("posenet", "posenet")], ["mean"])
    assert [t for t, _ in figures.families(unknown)] == [POSENET, "mapnet"]
    baselines_only = run([], BASELINES)
    assert column_titles(figures.error_cdfs_figure(baselines_only, "m")) == [figures.BASELINES_PANEL]
    assert figures.training_curves_figure(baselines_only) is None


def test_legends_sit_outside_every_data_area_and_inside_the_figure(written):
    _, figs = written
    for name, fig in figs.items():  # drawn when saved
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert len(legends) == len(column_titles(fig)), name
        for legend in legends:
            box = legend.get_window_extent()
            assert fig.bbox.x0 - 1 <= box.x0 and box.x1 <= fig.bbox.x1 + 1, name  # not cut
            assert fig.bbox.y0 - 1 <= box.y0 and box.y1 <= fig.bbox.y1 + 1, name
            for ax in data_axes(fig):
                assert not box.overlaps(ax.get_window_extent()), (name, ax.get_title())


def test_the_same_data_give_the_same_bytes(written, tmp_path):
    first, _ = written
    second = write_all(run(), tmp_path)
    for name in first:
        assert first[name].read_bytes() == second[name].read_bytes(), name


def test_a_method_that_failed_on_every_image_draws_without_warnings(tmp_path):
    # every pose NaN, every error infinite (a localize whose map matched nothing): the figures skip
    # what cannot be drawn instead of handing matplotlib infinities (overflow warnings, slow autoscale)
    import warnings

    methods = run(VARIANTS[:2], ["mean"]) + [method("localize", "baseline", noise=0.4, seed=92, failed_every=1)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = write_all(methods, tmp_path)
    assert all(cv2.imread(str(p)) is not None for p in paths.values())


def test_the_dag_drawing_keeps_only_the_arrows_no_longer_path_implies():
    nodes = ["sources", "capture", "split", "train", "report"]
    edges = [("sources", "capture"), ("capture", "split"), ("sources", "split"), ("split", "train"),
             ("sources", "train"), ("train", "report"), ("capture", "report")]
    assert figures.transitive_reduction(nodes, edges) == [("sources", "capture"), ("capture", "split"),
                                                          ("split", "train"), ("train", "report")]
    assert figures._layers(nodes, edges) == {"sources": 0, "capture": 1, "split": 2, "train": 3, "report": 4}
