"""The report's page and figures: report.html as markdown-it renders it, the figure list, and the report
stage's flags (paths declared in dvc.yaml only)."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from conftest import BASE
from posereg.report import FIGURES, Inputs, Run, draw_figures, load_methods, to_html
from posereg.settings import Report

ROOT = Path(__file__).resolve().parents[1]


def test_the_page_renders_tables_embeds_figures_and_escapes_text(tmp_path):
    png = b"\x89PNG\r\n\x1a\nnot really"
    (tmp_path / "cdf.png").write_bytes(png)
    markdown = ("# posereg report\n\n| method | note |\n|---|---|\n| posenet | 1 < 2 & **best** |\n"
                "- `localize` is not applicable here: no camera.\n\n"
                "![Error CDFs <all>](figures/cdf.png)\n\n"
                "A <script>alert(1)</script> & more\n\n## Learning audit\n\nwords\n")
    page = to_html(markdown, tmp_path)
    assert page.startswith("<!DOCTYPE html>") and "<style>" in page and "<h1>posereg report</h1>" in page
    table = page[page.index("<table>"):page.index("</table>")]
    assert '<div class="table"><table>' in page and "</table>\n</div>" in page  # its own box, which scrolls sideways
    assert "<th>method</th>" in table and "<td>1 &lt; 2 &amp; <strong>best</strong></td>" in table
    assert "localize" not in table and "<li><code>localize</code> is not applicable here: no camera.</li>" in page
    data = base64.b64encode(png).decode()
    assert (f'<figure><img alt="Error CDFs &lt;all&gt;" src="data:image/png;base64,{data}">'
            "<figcaption>Error CDFs &lt;all&gt;</figcaption></figure>") in page
    assert "figures/cdf.png" not in page  # self-contained: no link to the file
    assert "<script>" not in page and "<p>A &lt;script&gt;alert(1)&lt;/script&gt; &amp; more</p>" in page
    assert '<h2 id="learning-audit">Learning audit</h2>' in page  # the anchor the contents line links to


def write_run(folder: Path, rng: np.random.Generator, n: int = 12) -> None:
    from posereg import io
    from posereg.metrics import summarize

    pos, rot = rng.uniform(0.1, 1.0, n), rng.uniform(1, 10, n)
    table = {"image": [f"{i:03d}.png" for i in range(n)]}
    for c in io.PRED_POSITION + io.REF_POSITION:
        table[c] = rng.normal(size=n)
    for c in io.PRED_QUATERNION + io.REF_QUATERNION:
        table[c] = 1.0 if c.endswith("qw") else 0.0
    folder.mkdir(parents=True)
    io.write_results(folder, pd.DataFrame({**table, "position_error": pos, "rotation_error_deg": rot}),
                     summarize(pos, rot, []))


def test_only_the_figures_that_apply_are_drawn_and_captioned(tmp_path):
    rng = np.random.default_rng(0)
    write_run(tmp_path / "results/variants/v/seed0", rng)
    write_run(tmp_path / "results/mean", rng)
    methods = load_methods(tmp_path / "results", {"v": "posenet"}, ["mean"], tmp_path / "dvclive", [0], [])
    inputs = Inputs(*(tmp_path / name for name in ("results", "dvclive", "models", "capture.json", "sfm.json",
                                                   "split.json", "frames", "variants")))
    params = {"seeds": [0], "models": {"v": {"arch": "posenet"}}, "report": {**BASE["report"], "visualize": []}}
    run = Run(params, inputs, {"units": "m"}, {}, {}, [], methods, {}, Report.of(params))
    (tmp_path / "figures").mkdir()
    drawn = draw_figures(run, tmp_path / "figures")
    # no training curves logged, no depth predicted, no unit to visualise: those three are left out
    assert [path for _, path in drawn] == ["figures/error_cdf.png", "figures/per_axis.png", "figures/top_view.png",
                                           "figures/accumulated_error.png"]
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(Path(p).name for _, p in drawn)
    assert [caption for caption, _ in drawn] == [spec.caption for spec in FIGURES[:4]]


def test_figure_captions_name_the_theses():
    captions = " ".join(spec.caption for spec in FIGURES)
    assert "the SpaceYNet thesis, Fig 5.3" in captions and "the PoseCap thesis, §5.1.1" in captions
    assert not re.search(r"seed \d", captions)


def test_every_flag_of_the_report_stage_is_given_by_dvc_yaml():
    """Paths are declared in dvc.yaml only: the report stage's path flags have no defaults to drift from it."""
    flags = dict(re.findall(r'add_argument\("(--[\w-]+)", (\w+)=', (ROOT / "stages" / "report.py").read_text()))
    assert len(flags) == 10 and [f for f, kind in flags.items() if kind != "required"] == ["--params"]  # DVC's file
    cmd = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["report"]["cmd"].split()
    assert [flag for flag, kind in flags.items() if kind == "required" and flag not in cmd] == []
