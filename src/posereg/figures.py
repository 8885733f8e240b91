"""The report's figures, one function each, written as PNG with matplotlib's Agg backend.

With 14 variants and three baselines in a run, the method comparisons are small multiples: one
panel (grid column) per family of variants (the model registry's ``family`` of each variant's ``arch``), every
family read against the baselines, each method in one colour and line style in every figure
(``method_styles``), and each column's legend in its own row under the data, never over it.
A ``*_figure`` function builds a figure; the function without the suffix writes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.colors import to_hex  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from PIL import Image  # noqa: E402

from posereg import io  # noqa: E402
from posereg.baselines import BASELINES  # noqa: E402
from posereg.chance import CHANCE  # noqa: E402
from posereg.metrics import AXES, yaw_deg  # noqa: E402
from posereg.models import MODELS  # noqa: E402

DPI = 90
MAX_WIDTH_IN = 14.0  # 1260 px at DPI: fits the report's 1400 px page without scaling
MIN_WIDTH_IN = 6.0
MAIN_CURVES = ("train/loss", "val/loss")  # first rows of the training curves; the loss's parts follow

UNKNOWN_FAMILY = "variants"  # a variant that names no arch
BASELINES_PANEL = "baselines"


@dataclass(frozen=True)
class Style:
    color: str
    linestyle: object = "-"
    linewidth: float = 1.0
    marker: str = "."

    def line(self) -> dict:
        return {"color": self.color, "linestyle": self.linestyle, "linewidth": self.linewidth}


BASELINE_STYLES = {entry.name: Style(**entry.style) for entry in BASELINES.entries()}
# Any other baseline, in the order the run lists them (cycled past the third).
OTHER_BASELINE_STYLES = (
    Style("#a9a9a9", (0, (5, 1, 1, 1, 1, 1)), 1.3, "v"),
    Style("#555555", (0, (3, 1, 1, 1)), 1.3, "D"),
    Style("#c4c4c4", (0, (8, 2)), 1.3, "P"),
)
VARIANT_DASHES = ("-", (0, (6, 2)), (0, (1.5, 1.5)), (0, (6, 2, 1.5, 2)))
REFERENCE = {"color": "#000000", "linestyle": "-", "linewidth": 2.2, "zorder": 1.5}


def _variant_palette(n: int) -> list[str]:
    # tab20's ten strong hues, then their light partners, so the first variants of a family (and
    # the whole PoseNet family) get hues that differ; its grey pair is left to the baselines.
    tab20 = [to_hex(c) for c in matplotlib.colormaps["tab20"].colors]
    palette = [c for i, c in enumerate(tab20[0::2] + tab20[1::2]) if i % 10 != 7]
    if n <= len(palette):
        return palette[:n]
    return [to_hex(c) for c in matplotlib.colormaps["turbo"](np.linspace(0.05, 0.95, n))]


def _is_variant(m) -> bool:
    return m.kind == "variant"


def method_styles(methods) -> dict[str, Style]:
    """Each method's colour and line style, the same in every figure of a run.

    Variants take the palette in the order the run lists them (params.yaml ``models``), so all
    figures built from one run agree, and a method keeps its colour when a later one is dropped;
    dropping an earlier variant shifts the ones after it. Baselines do not take palette slots:
    chance (``mean``) is black dashed, ``retrieve`` grey dash-dot, ``localize`` navy dotted, in any run.
    """
    variants = [m for m in methods if _is_variant(m)]
    # within a family (one panel) each variant also takes the next line style, so that neighbours in a
    # panel differ in two ways, not only by a hue
    place: dict[str, int] = {}
    styles = {}
    for m, c in zip(variants, _variant_palette(len(variants))):
        i = place[family(m)] = place.get(family(m), -1) + 1
        styles[m.name] = Style(c, VARIANT_DASHES[i % len(VARIANT_DASHES)], 1.3)
    others = 0
    for m in methods:
        if not _is_variant(m) and m.name in BASELINE_STYLES:
            styles[m.name] = BASELINE_STYLES[m.name]
        elif not _is_variant(m):
            styles[m.name] = OTHER_BASELINE_STYLES[others % len(OTHER_BASELINE_STYLES)]
            others += 1
    return styles


def method_colours(methods) -> dict[str, str]:
    """Method name -> colour (hex) of ``method_styles``."""
    return {name: s.color for name, s in method_styles(methods).items()}


def family(method) -> str | None:
    """The panel title of a variant's family (its arch's ``family`` in the model registry, else the arch);
    None for a baseline."""
    if not _is_variant(method):
        return None
    arch = getattr(method, "arch", None)
    return MODELS.entry(arch).family if arch in MODELS else arch or UNKNOWN_FAMILY


def families(methods) -> list[tuple[str, list]]:
    """(family, its variants in run order) for each family with a variant: the registry's families by the
    smallest ``order`` of their architectures, then unknown archs."""
    groups: dict[str, list] = {}
    for m in methods:
        if _is_variant(m):
            groups.setdefault(family(m), []).append(m)
    known = list(dict.fromkeys(e.family for e in sorted(MODELS.entries(), key=lambda e: e.order)))
    return sorted(groups.items(), key=lambda kv: known.index(kv[0]) if kv[0] in known else len(known))


def panels(methods, all_baselines: bool = True) -> list[tuple[str, list]]:
    """A figure's columns: (title, methods drawn) per family, its variants then the baselines.

    ``all_baselines``: every baseline in every family's panel; else only chance, and one more panel
    of all the baselines (where there is more than chance to show). A run without variants gets the
    baselines panel alone.
    """
    base = [m for m in methods if not _is_variant(m)]
    shown = base if all_baselines else [m for m in base if m.name == CHANCE]
    cols = [(title, [*vs, *shown]) for title, vs in families(methods)]
    if not cols or len(shown) < len(base):
        cols.append((BASELINES_PANEL, base))
    return cols


@dataclass
class _Grid:
    """Rows x cols data axes and, under each column, an axes that only holds that column's legend."""

    fig: Figure
    axes: np.ndarray  # (rows, cols) of Axes
    legend_axes: list
    legend_ncol: int

    def finish(self, cols: list[tuple[str, list]]) -> Figure:
        """Titles from ``cols`` (title, methods), and under each column its legend: reference, then its methods."""
        for ax, (title, _) in zip(self.axes[0], cols):
            ax.set_title(title, fontsize=9)
        for c, (lax, (_, shown)) in enumerate(zip(self.legend_axes, cols)):
            entries: dict[str, object] = {}
            for ax in self.axes[:, c]:
                for handle, label in zip(*ax.get_legend_handles_labels()):
                    entries.setdefault(label, handle)
            order = ["reference", *(m.name for m in shown)]
            labels = sorted(entries, key=lambda label: order.index(label) if label in order else len(order))
            if labels:
                lax.legend([entries[k] for k in labels], labels, loc="upper center", ncol=self.legend_ncol,
                           fontsize=8.5, frameon=False, borderaxespad=0.0, handlelength=2.6)
        return self.fig


def _grid(rows: int, cols: int, panel: tuple[float, float], legend_entries: int,
          sharex: str | None = None, sharey: str | None = None) -> _Grid:
    """``panel``: (width, height) in inches of one panel; ``share*``: "all", "row", "col" or None."""
    width = float(np.clip(panel[0] * cols, MIN_WIDTH_IN, MAX_WIDTH_IN))
    ncol = max(1, int(width / cols // 2.0))  # legend columns: a long variant name and its line are ~1.9 in
    legend_h = 0.19 * -(-legend_entries // ncol) + 0.15
    fig = Figure(figsize=(width, panel[1] * rows + legend_h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(rows + 1, cols, height_ratios=[panel[1]] * rows + [legend_h])
    axes = np.empty((rows, cols), dtype=object)
    for r in range(rows):
        for c in range(cols):
            first = {"all": axes[0, 0], "col": axes[0, c], "row": axes[r, 0]}
            ax = axes[r, c] = fig.add_subplot(gs[r, c], sharex=first.get(sharex), sharey=first.get(sharey))
            ax.grid(alpha=0.3)
            ax.tick_params(which="both", labelsize=9)
            if sharex in ("all", "col") and r < rows - 1:
                ax.tick_params(labelbottom=False)
            if sharey in ("all", "row") and c > 0:
                ax.tick_params(labelleft=False)
    legend_axes = [fig.add_subplot(gs[rows, c]) for c in range(cols)]
    for ax in legend_axes:
        ax.set_axis_off()
    return _Grid(fig, axes, legend_axes, ncol)


def _most_entries(cols: list[tuple[str, list]], extra: int = 0) -> int:
    return max(len(ms) for _, ms in cols) + extra


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    # No timestamps or software tag in the file, so the same data give the same bytes.
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def _save_lines(fig: Figure, path: Path) -> None:
    """A figure of lines and points as a 256-colour PNG: a third of the bytes of matplotlib's RGBA
    (17 methods along a sequence: 300 KB -> 100 KB), no visible change. PIL writes no time or
    software chunk, so the same data give the same bytes."""
    fig.canvas.draw()
    image = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).convert("RGB")
    image.quantize(256, method=Image.Quantize.FASTOCTREE).save(path, format="PNG", optimize=True, dpi=(DPI, DPI))


def _zorder(m) -> float:
    return 2.0 if _is_variant(m) else 1.8  # the baselines' dashes under the variants' lines


def _finite_cdf(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted finite errors and the fraction of all images at or below each (failures never count)."""
    values = np.asarray(values, float)
    err = np.sort(np.where(np.isnan(values), np.inf, values))  # nan_to_num would make inf the largest float
    frac = np.arange(1, len(err) + 1) / max(len(err), 1)
    ok = np.isfinite(err)
    return err[ok], frac[ok]


def error_cdfs_figure(methods, units: str) -> Figure:
    """Position (top row) and rotation (bottom row) error CDFs, one column per family, every baseline in each."""
    styles, cols = method_styles(methods), panels(methods)
    grid = _grid(2, len(cols), (3.6, 2.4), _most_entries(cols), sharex="row", sharey="all")
    for c, (_, shown) in enumerate(cols):
        for r, col in enumerate(io.ERRORS):
            ax = grid.axes[r, c]
            for m in shown:
                err, frac = _finite_cdf(m.predictions[col].to_numpy(float))
                ax.step(err, frac, where="post", label=m.name, zorder=_zorder(m), **styles[m.name].line())
            ax.set_xscale("symlog", linthresh=1e-2)
            ax.set_ylim(0, 1.02)
        grid.axes[0, c].set_xlabel(f"position error ({units})", fontsize=10)
        grid.axes[1, c].set_xlabel("rotation error (deg)", fontsize=10)
    for ax in grid.axes[:, 0]:
        ax.set_ylabel("fraction of test images", fontsize=10)
    return grid.finish(cols)


def error_cdfs(methods, units: str, path: Path) -> None:
    _save_lines(error_cdfs_figure(methods, units), path)


def _axis_values(pred_or_ref: str, m) -> dict[str, np.ndarray]:
    p = m.predictions
    pos = p[[f"{pred_or_ref}_{c}" for c in io.POSITION]].to_numpy(float)
    q = p[[f"{pred_or_ref}_{c}" for c in io.QUATERNION]].to_numpy(float)
    ok = np.isfinite(q).all(axis=1)
    yaw = np.full(len(p), np.nan)
    yaw[ok] = yaw_deg(q[ok])
    return {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "yaw": yaw}


def unwrapped_yaw(ref: np.ndarray, pred: np.ndarray | None = None) -> np.ndarray:
    """The reference yaw (deg) unwrapped along the sequence, or with ``pred`` the prediction drawn beside it:
    the reference plus the prediction's difference from it wrapped to [-180, 180), so a turn through ±180°
    is a continuous line, not a jump across the panel."""
    ref = np.asarray(ref, float)
    out = ref.copy()
    ok = np.isfinite(ref)
    out[ok] = np.degrees(np.unwrap(np.radians(ref[ok])))
    if pred is None:
        return out
    return out + (np.asarray(pred, float) - ref + 180.0) % 360.0 - 180.0


def _axis_label(a: str, units: str) -> str:
    return f"{a} ({'deg' if a == 'yaw' else units})"


def per_axis_figure(methods, units: str) -> Figure:
    """The SpaceYNet thesis's Fig 5.3: each axis (row) along the test sequence, one column per family.

    A family's column draws the reference (thick black), its variants and chance; retrieval,
    localization and any other baseline are drawn once, in a last "baselines" column, rather than in
    every family's: their jumps along the sequence would hide the variants.
    """
    styles, cols = method_styles(methods), panels(methods, all_baselines=False)
    grid = _grid(len(AXES), len(cols), (3.6, 1.6), _most_entries(cols, 1), sharex="all", sharey="row")
    ref = _axis_values("ref", methods[0])
    raw_yaw, ref["yaw"] = ref["yaw"], unwrapped_yaw(ref["yaw"])
    for c, (_, shown) in enumerate(cols):
        values = [(m, _axis_values("pred", m)) for m in shown]
        for _, v in values:
            v["yaw"] = unwrapped_yaw(raw_yaw, v["yaw"])
        for r, a in enumerate(AXES):
            grid.axes[r, c].plot(ref[a], label="reference", **REFERENCE)
            for m, v in values:
                line = styles[m.name].line()
                if _is_variant(m):
                    line.update(linewidth=0.8, marker=".", ms=2.5)
                grid.axes[r, c].plot(v[a], label=m.name, zorder=_zorder(m), **line)
        grid.axes[-1, c].set_xlabel("test image (sequence order)", fontsize=10)
    for ax, a in zip(grid.axes[:, 0], AXES):
        ax.set_ylabel(_axis_label(a, units), fontsize=10)
    return grid.finish(cols)


def per_axis(methods, units: str, path: Path) -> None:
    _save_lines(per_axis_figure(methods, units), path)


def _view_limits(ref: np.ndarray, preds: list[np.ndarray]) -> tuple[tuple[float, float], tuple[float, float]]:
    # The reference and the bulk (1st-99th percentile) of each method's predictions: a few wild ones
    # go out of view rather than shrink every panel's trajectory to a dot.
    bulk = [np.nanpercentile(p, [1, 99], axis=0) for p in preds if np.isfinite(p).all(axis=1).any()]
    pts = np.vstack([ref, *bulk])
    lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
    pad = 0.05 * max(float(np.max(hi - lo)), 1e-9)
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


def top_view_figure(methods, units: str) -> Figure:
    """The SpaceYNet thesis's Fig 5.13: the trajectory seen from above, one panel per family, all on the same axes.

    As in ``per_axis_figure``, a family's panel draws the reference, its variants and chance (one
    point, the mean pose); the other baselines are in a last "baselines" panel.
    """
    styles, cols = method_styles(methods), panels(methods, all_baselines=False)
    grid = _grid(1, len(cols), (3.4, 3.4), _most_entries(cols, 1), sharex="all", sharey="all")
    ref = methods[0].predictions[io.REF_POSITION[:2]].to_numpy(float)
    xlim, ylim = _view_limits(ref, [m.predictions[io.PRED_POSITION[:2]].to_numpy(float) for m in methods])
    for ax, (_, shown) in zip(grid.axes[0], cols):
        ax.plot(ref[:, 0], ref[:, 1], label="reference", **{**REFERENCE, "linewidth": 1.4})
        for m in shown:
            s, p = styles[m.name], m.predictions
            ax.plot(p[io.PRED_POSITION[0]], p[io.PRED_POSITION[1]], linestyle="none", marker=s.marker, color=s.color,
                    ms=9 if m.name == CHANCE else 4, alpha=0.85 if _is_variant(m) else 1.0, label=m.name)
        ax.set_xlabel(f"x ({units})", fontsize=10)
        ax.set_aspect("equal", adjustable="box")
    grid.axes[0, 0].set_xlim(*xlim)
    grid.axes[0, 0].set_ylim(*ylim)
    grid.axes[0, 0].set_ylabel(f"y ({units})", fontsize=10)
    return grid.finish(cols)


def top_view(methods, units: str, path: Path) -> None:
    _save_lines(top_view_figure(methods, units), path)


def accumulated_error_figure(methods, errors: dict, units: str) -> Figure:
    """The SpaceYNet thesis's Fig 5.4: absolute error per axis (row) summed along the test sequence, one column per
    family with every baseline; a failed image adds nothing (its error is not known)."""
    styles, cols = method_styles(methods), panels(methods)
    grid = _grid(len(AXES), len(cols), (3.6, 1.6), _most_entries(cols), sharex="all", sharey="row")
    top = np.zeros(len(AXES))
    for c, (_, shown) in enumerate(cols):
        for r, a in enumerate(AXES):
            for m in shown:
                total = np.cumsum(np.nan_to_num(np.asarray(errors[m.name][a], float), nan=0.0, posinf=0.0))
                grid.axes[r, c].plot(total, label=m.name, zorder=_zorder(m), **styles[m.name].line())
                if m.name != CHANCE and total.size:
                    top[r] = max(top[r], float(total[-1]), float(np.max(total)))
    for r in range(len(AXES)):  # chance's line climbs out of the top rather than squash every other line
        if top[r] > 0:
            grid.axes[r, 0].set_ylim(0, 1.08 * top[r])
        grid.axes[-1, c].set_xlabel("test image (sequence order)", fontsize=10)
    for ax, a in zip(grid.axes[:, 0], AXES):
        ax.set_ylabel(f"accumulated |{_axis_label(a, units)}|", fontsize=10)
    return grid.finish(cols)


def accumulated_error(methods, errors: dict, units: str, path: Path) -> None:
    _save_lines(accumulated_error_figure(methods, errors, units), path)


def _curve_panel(ax, variants, key: str, styles: dict[str, Style]) -> None:
    drawn = [m for m in variants if key in m.curves]
    if not drawn:  # this family logs no such curve (no depth, no validation): no panel
        ax.set_visible(False)
        return
    values = []
    for m in drawn:
        df = m.curves[key]
        values.append(df[df.columns[-1]].to_numpy(float))
        ax.plot(df["step"] + 1, values[-1], label=m.name, **styles[m.name].line())
    values = np.concatenate(values)
    if (values[np.isfinite(values)] > 0).all():
        ax.set_yscale("log")  # losses fall by decades; on a linear axis all but the first epochs look flat


def training_curves_figure(methods) -> Figure | None:
    """Each logged curve but the learning rate (row) over epochs, one column per family; variants only
    (baselines do not train). None where no variant logged a curve."""
    with_curves = [m for m in methods if _is_variant(m) and m.curves]
    keys = sorted({k for m in with_curves for k in m.curves if not k.endswith("lr")},
                  key=lambda k: (MAIN_CURVES.index(k) if k in MAIN_CURVES else len(MAIN_CURVES), k))
    if not keys:
        return None
    styles, cols = method_styles(methods), families(with_curves)
    grid = _grid(len(keys), len(cols), (3.6, 1.8), _most_entries(cols))
    for c, (_, variants) in enumerate(cols):
        for r, key in enumerate(keys):
            _curve_panel(grid.axes[r, c], variants, key, styles)
        grid.axes[-1, c].set_xlabel("epoch", fontsize=10)
    for row, key in zip(grid.axes, keys):  # the row's label on its first panel drawn (a family may log no such curve)
        next(ax for ax in row if ax.get_visible()).set_ylabel(key, fontsize=10)
    return grid.finish(cols)


def training_curves(methods, path: Path) -> bool:
    fig = training_curves_figure(methods)
    if fig is None:
        return False
    _save_lines(fig, path)
    return True


def depth_pairs(rows: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], path: Path) -> None:
    """The SpaceYNet thesis's Fig 5.5: input, ground-truth depth and predicted depth, one row per image."""
    fig, axes = plt.subplots(len(rows), 3, figsize=(9, 2.8 * len(rows)), squeeze=False)
    for (title, img, ref, pred), ax in zip(rows, axes):
        vmax = float(max(np.percentile(ref[ref > 0], 99) if (ref > 0).any() else 1.0, 1.0))
        ax[0].imshow(img, cmap="gray" if img.ndim == 2 else None)
        ax[1].imshow(ref, vmin=0, vmax=vmax, cmap="viridis")
        shown = ax[2].imshow(pred, vmin=0, vmax=vmax, cmap="viridis")
        for a, t in zip(ax, (title, "ground truth depth", "predicted depth")):
            a.set_title(t, fontsize=10)
            a.axis("off")
        fig.colorbar(shown, ax=ax[2], fraction=0.046, pad=0.04).set_label("depth (mm), both maps", fontsize=9)
    _save(fig, path)


def image_grid(images: list[tuple[str, np.ndarray]], path: Path, cols: int = 4) -> None:
    rows = int(np.ceil(len(images) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.6 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, img) in zip(axes.ravel(), images):
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None)
        ax.set_title(title, fontsize=9)
    _save(fig, path)


def _layers(nodes: list[str], edges: list[tuple[str, str]]) -> dict[str, int]:
    """Each node's column: the length of the longest path reaching it (its inputs all lie to its left)."""
    depth = dict.fromkeys(nodes, 0)
    for _ in nodes:  # at most len(nodes) relaxations in a DAG
        changed = False
        for a, b in edges:
            if depth[b] < depth[a] + 1:
                depth[b], changed = depth[a] + 1, True
        if not changed:
            break
    return depth


def transitive_reduction(nodes: list[str], edges: list[tuple[str, str]]) -> list[tuple[str, str]]:
    """The edges no longer path also connects: the same order, drawn with far fewer arrows (every stage reads
    its own code manifest from ``sources``, which an arrow to each would bury)."""
    after = {n: [b for a, b in edges if a == n] for n in nodes}

    def reaches(start: str, goal: str, skip: tuple[str, str]) -> bool:
        seen, todo = set(), [start]
        while todo:
            n = todo.pop()
            for b in after[n]:
                if (n, b) != skip and b not in seen:
                    if b == goal:
                        return True
                    seen.add(b)
                    todo.append(b)
        return False

    return [(a, b) for a, b in edges if not reaches(a, b, (a, b))]


def dag_figure(nodes: list[str], edges: list[tuple[str, str]]) -> Figure:
    """The pipeline as boxes (stages, in columns by their longest path from the first) and arrows (an output
    of one feeds the other; only where no longer path does too), read left to right."""
    edges = transitive_reduction(nodes, edges)
    depth = _layers(nodes, edges)
    columns: dict[int, list[str]] = {}
    for n in nodes:
        columns.setdefault(depth[n], []).append(n)
    tallest = max(len(c) for c in columns.values())
    fig = Figure(figsize=(min(MAX_WIDTH_IN, 1.55 * len(columns) + 0.5), 0.62 * tallest + 0.6), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-0.6, len(columns) - 0.4)
    ax.set_ylim(-0.6, tallest - 0.4)
    ax.axis("off")
    where = {n: (x, (tallest - 1) / 2 + (len(col) - 1) / 2 - i) for x, col in columns.items() for i, n in enumerate(col)}
    for a, b in edges:
        ax.annotate("", xy=where[b], xytext=where[a], zorder=1, arrowprops={
            "arrowstyle": "-|>", "color": "#777777", "lw": 0.9, "shrinkA": 30, "shrinkB": 30})
    for n, (x, y) in where.items():
        ax.text(x, y, n, ha="center", va="center", fontsize=9, zorder=2,
                bbox={"boxstyle": "round,pad=0.35", "facecolor": "#eef3fa", "edgecolor": "#4c72b0"})
    return fig


def dag(nodes: list[str], edges: list[tuple[str, str]], path: Path) -> None:
    _save_lines(dag_figure(nodes, edges), path)
