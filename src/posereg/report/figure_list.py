"""The report's figures as data: each one's file, caption, how it is drawn and whether it applies to a run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from posereg.figures import (accumulated_error, depth_pairs, error_cdfs, image_grid, per_axis, top_view,
                             training_curves)
from posereg.inference import load_checkpoint
from posereg.params import Section, read_seeds, run_dir
from posereg.settings import variant_names
from posereg.report.load import Run, depth_examples, depth_pngs, method_axis_errors
from posereg.report.tables import THESES
from posereg.visualize import maximize_activation


def _visualize(run: Run) -> list[Section]:
    """``report.visualize``: the units whose maximally activating inputs are shown."""
    return [Section(entry, f"report.visualize[{i}]") for i, entry in enumerate(run.report.visualize)]


def feature_images(run: Run) -> list[tuple[str, object]]:
    """(title, image) of each unit of ``report.visualize``, from the first training seed's model."""
    steps, variants, seed = run.report.visualize_steps, variant_names(run.params), read_seeds(run.params)[0]
    images = []
    for item in _visualize(run):
        variant = item.choice("variant", variants)
        model, ckpt = load_checkpoint(run_dir(run.inputs.models, variant, seed) / "model.pt", variant)
        for channel in item.get("channels", [0]):
            img = maximize_activation(model, item.get("layer"), int(channel), ckpt["image_size"], ckpt["in_channels"],
                                      steps=steps)
            images.append((f"{variant} {item.get('layer')}[{channel}]", img))
    return images


def _logged_curves(run: Run) -> bool:
    # as posereg.figures.training_curves_figure: a variant's curves but its learning rate
    return any(not key.endswith("lr") for m in run.methods if m.kind == "variant" for key in m.curves)


@dataclass(frozen=True)
class FigureSpec:
    file: str  # under reports/figures/
    caption: str
    draw: Callable[[Run, Path], object]  # writes the figure to the path
    applies: Callable[[Run], bool] = lambda run: True


FIGURES = (
    FigureSpec("error_cdf.png", "Error CDFs on the test split",
               lambda run, path: error_cdfs(run.methods, run.units, path)),
    FigureSpec("per_axis.png", "Each axis along the test sequence: predictions against the reference "
               f"({THESES['001']}, Fig 5.3)", lambda run, path: per_axis(run.methods, run.units, path)),
    FigureSpec("top_view.png", f"Top view of the test trajectory ({THESES['001']}, Fig 5.13)",
               lambda run, path: top_view(run.methods, run.units, path)),
    FigureSpec("accumulated_error.png", "Accumulated absolute error per axis along the test sequence "
               f"({THESES['001']}, Fig 5.4)",
               lambda run, path: accumulated_error(run.methods, {m.name: method_axis_errors(m) for m in run.methods},
                                                   run.units, path)),
    FigureSpec("training_curves.png", "Training curves per variant (dvclive)",
               lambda run, path: training_curves(run.methods, path), _logged_curves),
    FigureSpec("depth.png", f"Depth predictions beside the ground truth ({THESES['001']}, Fig 5.5)",
               lambda run, path: depth_pairs(depth_examples(run.methods, run.inputs.frames), path),
               lambda run: any(depth_pngs(m) for m in run.methods)),
    FigureSpec("features.png", f"Inputs that maximally activate chosen filters and capsules ({THESES['002']}, §5.1.1)",
               lambda run, path: image_grid(feature_images(run), path),
               lambda run: any(item.get("channels", [0]) for item in _visualize(run))),
)


def draw_figures(run: Run, fig_dir: Path) -> list[tuple[str, str]]:
    """Draw every figure that applies to ``run`` into ``fig_dir``: their (caption, path in the report)."""
    drawn = []
    for spec in FIGURES:
        if spec.applies(run):
            spec.draw(run, Path(fig_dir) / spec.file)
            drawn.append((spec.caption, f"figures/{spec.file}"))
    return drawn
