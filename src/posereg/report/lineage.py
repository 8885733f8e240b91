"""The report's Lineage section: the git commit, every stage's inputs from dvc.lock, the settings behind
each method, and the DAG, read from DVC's own view of dvc.yaml (matrix stages as DVC expands them)."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

import yaml

from posereg import io
from posereg.errors import PoseregError
from posereg.report.load import Method
from posereg.text import markdown_table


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


def mermaid_dag(dag: Dag) -> str:
    """The stage graph as a Mermaid flowchart, as `dvc dag --mermaid` (node ids by dvc.yaml's order)."""
    ids = {name: f"s{i}" for i, name in enumerate(dag.stages)}
    lines = ["flowchart TD"] + [f'  {ids[n]}["{n}"]' for n in dag.stages]
    lines += [f"  {ids[a]} --> {ids[b]}" for a, b in dag.edges]
    return "\n".join(lines)


def _commit_line(root: Path) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "- git commit: unknown (git not available)"
    sha = commit.stdout.strip() or "unknown"
    return f"- git commit: `{sha}`" + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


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
              "`dvc.lock`):", ""]
    for m in methods:
        resolved = root / "data" / "variants" / f"{m.name}.json"
        settings = io.read_json(resolved) if m.kind == "variant" and resolved.exists() else (
            (stages.get(m.name) or {}).get("params"))
        if settings:
            flat = yaml.safe_dump(settings, sort_keys=True, default_flow_style=True, width=10**6).strip()
            lines.append(f"- **{m.name}**: `{flat}`")
    return lines


def lineage(root: Path, methods: list[Method]) -> str:
    """The Lineage section of the repository at ``root``: what the reported numbers were computed from."""
    lines = [_commit_line(root)]
    dag = read_dag(root) if (root / "dvc.yaml").exists() else None
    lock_path = root / "dvc.lock"
    if lock_path.exists():
        lines += _lock_lines(root, yaml.safe_load(lock_path.read_text()) or {}, methods, dag)
    else:
        lines.append("- dvc.lock: not yet written (run through `dvc repro` for the full lineage)")
    if dag is not None:
        lines += ["", "The pipeline (`dvc dag`):", "", "```mermaid", mermaid_dag(dag), "```"]
    return "\n".join(lines)
