"""The report's Lineage section: the git commit, every stage's inputs from dvc.lock, the settings behind
each method, and the DAG, read from DVC's own view of dvc.yaml (matrix stages as DVC expands them)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import yaml

from posereg import io
from posereg.errors import PoseregError
from posereg.report.load import Method
from posereg.report.tables import markdown_table


def dag_stages(root: Path) -> dict[str, tuple[list[str], list[str]]]:
    """Every stage of ``root``/dvc.yaml as DVC resolves it against ``root``/params.yaml, in dvc.yaml's order:
    name (as in dvc.lock: ``train@posenet_bn-0`` per matrix entry) -> (dependency paths, output paths)."""
    from dvc.dependency import ParamsDependency
    from dvc.exceptions import DvcException
    from dvc.repo import Repo
    from dvc.repo.index import Index

    try:
        with Repo(str(root), uninitialized=True) as repo:
            stages = Index.from_file(repo, str(Path(repo.root_dir) / "dvc.yaml")).stages
    except DvcException as e:
        raise PoseregError(f"{root / 'dvc.yaml'}: DVC cannot read the pipeline ({e}); expected one that "
                           "`dvc dag` shows") from None
    return {s.name: ([d.def_path for d in s.deps if not isinstance(d, ParamsDependency)], [o.def_path for o in s.outs])
            for s in stages}


def mermaid_dag(stages: dict[str, tuple[list[str], list[str]]]) -> str:
    """The stage graph (:func:`dag_stages`) as a Mermaid flowchart, as `dvc dag --mermaid`: a stage feeds
    another where one of its outputs is, holds or lies in one of the other's dependencies."""
    ids = {name: f"s{i}" for i, name in enumerate(stages)}
    lines = ["flowchart TD"] + [f'  {ids[n]}["{n}"]' for n in stages]
    for b, (deps, _) in stages.items():
        for a, (_, outs) in stages.items():
            if a != b and any(d == o or d.startswith(o + "/") or o.startswith(d + "/") for d in deps for o in outs):
                lines.append(f"  {ids[a]} --> {ids[b]}")
    return "\n".join(dict.fromkeys(lines))


def _commit_line(root: Path) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "- git commit: unknown (git not available)"
    sha = commit.stdout.strip() or "unknown"
    return f"- git commit: `{sha}`" + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def _lock_lines(root: Path, lock: dict, methods: list[Method], current: dict) -> list[str]:
    """The inputs of every stage of this run's DAG (``current``) from dvc.lock, then each method's settings."""
    lines = ["", "Inputs of every stage of this run's DAG, from `dvc.lock` (md5 of each dependency):", ""]
    rows = []
    stages = lock.get("stages") or {}
    for stage, entry in sorted(stages.items()):
        if current and stage not in current:  # a variant or seed removed from params since: not this run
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
    has_dag = (root / "dvc.yaml").exists()
    current = dag_stages(root) if has_dag else {}
    lock_path = root / "dvc.lock"
    if lock_path.exists():
        lines += _lock_lines(root, yaml.safe_load(lock_path.read_text()) or {}, methods, current)
    else:
        lines.append("- dvc.lock: not yet written (run through `dvc repro` for the full lineage)")
    if has_dag:
        lines += ["", "The pipeline (`dvc dag`):", "", "```mermaid", mermaid_dag(current), "```"]
    return "\n".join(lines)
