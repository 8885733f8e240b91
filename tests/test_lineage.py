"""Every stage declares as deps its script and every posereg module it imports (transitively)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _module_file(name: str) -> Path | None:
    base = SRC / Path(*name.split("."))
    if (base / "__init__.py").exists():
        return base / "__init__.py"
    if base.with_suffix(".py").exists():
        return base.with_suffix(".py")
    return None


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return {n for n in names if n.split(".")[0] == "posereg"}


def imported_files(script: Path) -> set[Path]:
    """Files of every posereg module ``script`` imports, parents' ``__init__`` included."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        path = todo.pop()
        for name in _imports(path):
            parts = name.split(".")
            for i in range(1, len(parts) + 1):
                f = _module_file(".".join(parts[:i]))
                if f is not None and f not in seen:
                    seen.add(f)
                    todo.append(f)
                    if f.name == "__init__.py" and "pkgutil.iter_modules" in f.read_text():
                        # A registry that imports every module of its package.
                        for sub in f.parent.glob("*.py"):
                            if sub not in seen:
                                seen.add(sub)
                                todo.append(sub)
    return seen


def _stages():
    spec = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    for name, stage in spec["stages"].items():
        yield name, stage["cmd"], stage.get("deps", [])


def test_every_stage_declares_the_modules_it_imports():
    checked = 0
    for name, cmd, deps in _stages():
        script = re.search(r"stages/\w+\.py", cmd)
        assert script, f"stage {name}: command {cmd!r} runs no stages/*.py script"
        assert script.group(0) in deps, f"stage {name}: its script {script.group(0)} is not a dep"
        dep_paths = [ROOT / d for d in deps if "$" not in d]
        for f in imported_files(ROOT / script.group(0)):
            covered = any(f == d or d in f.parents for d in dep_paths)
            assert covered, f"stage {name}: imports {f.relative_to(ROOT)} but does not declare it as a dep"
        checked += 1
    assert checked >= 7


def test_the_import_scan_sees_transitive_imports():
    files = imported_files(ROOT / "stages" / "evaluate.py")
    rel = {f.relative_to(SRC).as_posix() for f in files}
    assert {"posereg/inference.py", "posereg/geometry.py", "posereg/errors.py", "posereg/__init__.py"} <= rel


def test_no_unsafe_loading_or_shell():
    """No torch.load without weights_only=True, no pickle, no shell=True anywhere in the code."""
    for path in [*(ROOT / "src").rglob("*.py"), *(ROOT / "stages").glob("*.py")]:
        text = path.read_text()
        for match in re.finditer(r"torch\.load\(([^)]*)\)", text):
            assert "weights_only=True" in match.group(1), f"{path}: {match.group(0)}"
        assert "shell=True" not in text and "import pickle" not in text, path
