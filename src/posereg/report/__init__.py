"""The report reviewers audit: every number comes from results/*/metrics.json, and the lineage
section ties it to the data hashes and params in dvc.lock.

Sections: dataset summary, SfM label quality, the ultrasound PoseNet thesis's threshold table with
means and medians, further metrics, the per-axis head-to-head matrix (the SpaceYNet thesis, Figs 5.2,
5.8, 5.19), figures (error CDFs, per-axis predictions along the test sequence (Fig 5.3), top view
(Fig 5.13), accumulated error (Fig 5.4), training curves, depth (Fig 5.5), feature visualisations
(the PoseCap thesis, §5.1.1)), and lineage (git commit, dvc.lock hashes and params, the DAG).

Modules, each importing only those above it: ``load`` (the inputs), ``tables`` (formatting, the
tables of results), ``audit`` (the learning audit), ``conclusion`` (the first words), ``lineage`` (from
DVC's own view of the pipeline), ``sections`` (the markdown), ``figure_list`` (the figures as data),
``html`` (the page), ``export`` (headline.json, metrics.csv, metrics.json, the plots' tables).
"""

from posereg.report.audit import PART_KEYS, RETRIEVAL, ChanceRule, learning_audit
from posereg.report.export import headline_metrics, write_headline_json, write_metrics_csv, write_metrics_json, write_plots
from posereg.report.figure_list import FIGURES, FigureSpec, draw_figures, feature_images
from posereg.report.html import to_html
from posereg.report.lineage import Dag, grouped_dag, lineage, read_dag
from posereg.report.load import (Inputs, Method, Run, depth_examples, load_methods, load_run, method_axis_errors,
                                 not_applicable)
from posereg.report.sections import (Findings, build_report, claim_context, claims_table, findings, published_section,
                                     summary_section, summary_columns)
from posereg.report.tables import THESES, seeds_table, thesis_title

__all__ = ["PART_KEYS", "RETRIEVAL", "ChanceRule", "learning_audit", "write_metrics_csv", "write_metrics_json",
           "headline_metrics", "write_headline_json", "write_plots", "Findings", "findings",
           "FIGURES", "FigureSpec", "draw_figures", "feature_images", "to_html", "Dag", "read_dag", "lineage",
           "grouped_dag", "Inputs", "Method", "Run", "depth_examples", "load_methods", "load_run",
           "method_axis_errors", "not_applicable", "build_report", "claim_context", "claims_table",
           "published_section", "summary_section", "summary_columns", "THESES", "seeds_table", "thesis_title"]
