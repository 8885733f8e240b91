"""The report's Lineage section: the git commit, the date, the packages and the machine the report was made
with; per number, the model and predictions files behind it (md5) and what each model was trained on
(device, precision, threads, hardware); every stage's inputs from dvc.lock, the settings behind each
method, and the DAG, read from DVC's own view of dvc.yaml (matrix stages as DVC expands them) and drawn."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import yaml

from posereg import environment, figures, io
from posereg.errors import PoseregError
from posereg.params import run_dir
from posereg.report.load import Method
from posereg.sources import md5
from posereg.text import markdown_table


DAG_FIGURE = "dag.png"


@dataclass(frozen=True)
class Dag:
    """The pipeline as DVC sees it: its stages in dvc.yaml's order, named as in dvc.lock (``train@posenet_bn-0``
    per matrix entry), and each (upstream, downstream) pair where one stage's output feeds the other."""

    stages: list[str]
    edges: list[tuple[str, str]]


def read_dag(root: Path) -> Dag:
    """``root``/dvc.yaml resolved by DVC against ``root``/params.yaml, with DVC's own stage graph."""
    from dvc.exceptions import DvcException
    from dvc.repo import Repo
    from dvc.repo.index import Index

    try:
        with Repo(str(root), uninitialized=True) as repo:
            index = Index.from_file(repo, str(Path(repo.root_dir) / "dvc.yaml"))
            graph = index.graph  # an edge (stage, a stage it depends on)
    except DvcException as e:
        raise PoseregError(f"{root / 'dvc.yaml'}: DVC cannot read the pipeline ({e}); expected one that "
                           "`dvc dag` shows") from None
    stages = index.stages
    return Dag([s.name for s in stages], [(a.name, b.name) for b in stages for a in stages
                                          if a is not b and graph.has_edge(b, a)])


def grouped_dag(dag: Dag) -> Dag:
    """The DAG with each matrix stage's entries folded into one node, ``train × 14`` for its 14
    ``train@<variant>-<seed>`` stages: the drawing's nodes (the lock table lists every entry)."""
    counts: dict[str, int] = {}
    for name in dag.stages:
        if "@" in name:
            base = name.split("@")[0]
            counts[base] = counts.get(base, 0) + 1

    def node(name: str) -> str:
        base = name.split("@")[0]
        return f"{base} × {counts[base]}" if "@" in name else name

    stages = list(dict.fromkeys(node(n) for n in dag.stages))
    edges = list(dict.fromkeys((node(a), node(b)) for a, b in dag.edges if node(a) != node(b)))
    return Dag(stages, edges)


def _commit_line(root: Path) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "- git commit: unknown (git not available)"
    sha = commit.stdout.strip() or "unknown"
    tree = "uncommitted changes to tracked files" if dirty.stdout.strip() else "a clean tree"
    return f"- git commit: `{sha}`, {tree}"


def _environment_lines() -> list[str]:
    """The date, the package versions and the machine of the process writing the report."""
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    where = environment.machine()
    packages = ", ".join(f"{k} {v}" for k, v in environment.versions().items())
    return [f"- written: {now} on {where['cpu']} ({where['cores']} cores, {where['system']})",
            f"- packages: {packages}"]


def _run_rows(m: Method, models_dir: Path) -> list[list]:
    """Per training seed of a variant (one row for a baseline): the files behind its numbers and what the
    model was trained on (the first seed's training summary, dvclive's metrics.json)."""
    t = m.training
    ran = ", ".join(str(t[k]) for k in ("device", "precision") if t.get(k)) + (
        f", {t['threads']} threads, {t['hardware']}, torch {t['torch']}" if t.get("hardware") else "")
    rows = []
    for i, seed in enumerate(m.seeds or [None]):
        results = m.folder if seed is None else m.folder.parent / f"seed{seed}"
        model = run_dir(models_dir, m.name, seed) / "model.pt" if seed is not None else None
        files = [model, results / "predictions.csv" if results else None]
        rows.append([m.name, "–" if seed is None else seed,
                     *[f"`{md5(f)}`" if f is not None and f.exists() else "–" for f in files],
                     (ran or "–") if i == 0 else "as above" if ran else "–"])
    return rows


def _files_table(methods: list[Method], models_dir: Path) -> list[str]:
    rows = [row for m in methods for row in _run_rows(m, models_dir)]
    return ["", "The files behind each method's numbers (md5) and what each model was trained on:", "",
            markdown_table(["method", "training seed", "model.pt md5", "predictions.csv md5",
                            "trained on (device, precision, threads, hardware)"], rows)]


def _lock_lines(root: Path, lock: dict, methods: list[Method], dag: Dag | None) -> list[str]:
    """The inputs of every stage of this run's DAG from dvc.lock, then each method's settings."""
    lines = ["", "Inputs of every stage of this run's DAG, from `dvc.lock` (md5 of each dependency):", ""]
    rows = []
    stages = lock.get("stages") or {}
    for stage, entry in sorted(stages.items()):
        if dag is not None and stage not in dag.stages:  # a variant or seed removed from params since: not this run
            continue
        rows += [[stage, f"`{dep['path']}`", f"`{dep.get('md5', '')}`"] for dep in entry.get("deps", [])]
    lines.append(markdown_table(["stage", "input", "md5"], rows))
    lines += ["", "Settings behind each method's numbers (a variant's resolved settings, "
              "`data/variants/<variant>.json`, which its train stages depend on; a baseline's params in "
              "`dvc.lock`), a line each in a box that scrolls sideways:", ""]
    block = []
    for m in methods:
        resolved = root / "data" / "variants" / f"{m.name}.json"
        settings = io.read_json(resolved) if m.kind == "variant" and resolved.exists() else (
            (stages.get(m.name) or {}).get("params"))
        if settings:
            flat = yaml.safe_dump(settings, sort_keys=True, default_flow_style=True, width=10**6).strip()
            block.append(f"{m.name}: {flat}")
    return [*lines, "```text", *block, "```"] if block else lines


def lineage(root: Path, methods: list[Method], models_dir: Path | None = None, fig_dir: Path | None = None) -> str:
    """The Lineage section of the repository at ``root``: what the reported numbers were computed from.
    ``models_dir``: the trained models (default ``root``/models); ``fig_dir``: where the DAG's drawing goes
    (without one the section lists each stage's upstream stages instead)."""
    lines = [_commit_line(root), *_environment_lines(),
             *_files_table(methods, models_dir if models_dir is not None else root / "models")]
    dag = read_dag(root) if (root / "dvc.yaml").exists() else None
    lock_path = root / "dvc.lock"
    if lock_path.exists():
        lines += _lock_lines(root, yaml.safe_load(lock_path.read_text()) or {}, methods, dag)
    else:
        lines.append("- dvc.lock: not yet written (run through `dvc repro` for the full lineage)")
    if dag is not None and fig_dir is not None:
        drawn = grouped_dag(dag)
        figures.dag(drawn.stages, drawn.edges, Path(fig_dir) / DAG_FIGURE)
        lines += ["", f"![The pipeline (`dvc dag`): each matrix stage's entries in one box, an arrow only where no longer "
                  f"path joins the two stages (every stage also reads its code manifest from sources)](figures/{DAG_FIGURE})"]
    elif dag is not None:
        upstream = {n: [a for a, b in dag.edges if b == n] for n in dag.stages}
        lines += ["", "The pipeline (`dvc dag`):", "",
                  markdown_table(["stage", "runs after"], [[n, ", ".join(upstream[n]) or "–"] for n in dag.stages])]
    return "\n".join(lines)
