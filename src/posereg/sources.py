"""Fingerprints DVC depends on in place of many files: a stage script's code, and a folder's files.

A stage script's code is its posereg imports, followed transitively, with the md5 of each file, and
each imported module's own data file beside it (``published.py`` reads ``published.yaml``).

The ``sources`` stage writes one such manifest per script (``data/sources/<script>.json``) and every other
stage depends on its own manifest instead of listing a dozen modules: a code change re-runs exactly the
stages whose imported files changed, while ``dvc.lock`` (which DVC parses and rewrites after every stage)
holds one code entry per stage instead of one per module. Likewise crop_resize writes the md5 of every
frame to ``data/frames/manifest.json`` and the stages that read frames depend on that one file: DVC
would otherwise walk and look up every frame once per dependent stage on each ``dvc repro``.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

PACKAGE = "posereg"


def _module_file(src: Path, name: str) -> Path | None:
    base = src / Path(*name.split("."))
    if (base / "__init__.py").exists():
        return base / "__init__.py"
    if base.with_suffix(".py").exists():
        return base.with_suffix(".py")
    return None


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return {n for n in names if n.split(".")[0] == PACKAGE}


def imported_files(script: Path, src: Path) -> set[Path]:
    """Files of every posereg module ``script`` imports (under ``src``), parents' ``__init__`` included.

    A package whose ``__init__`` walks ``pkgutil.iter_modules`` (a registry that imports every module of
    its package) brings all its modules.
    """
    seen: set[Path] = set()
    todo = [script]
    while todo:
        path = todo.pop()
        for name in _imports(path):
            parts = name.split(".")
            for i in range(1, len(parts) + 1):
                f = _module_file(src, ".".join(parts[:i]))
                if f is None or f in seen:
                    continue
                seen.add(f)
                todo.append(f)
                if f.name == "__init__.py" and "pkgutil.iter_modules" in f.read_text():
                    for sub in f.parent.glob("*.py"):
                        if sub not in seen:
                            seen.add(sub)
                            todo.append(sub)
    return seen | {f.with_suffix(".yaml") for f in seen if f.with_suffix(".yaml").is_file()}


def md5(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def manifest(script: Path, root: Path) -> dict:
    """The script and every file it imports, as paths relative to ``root`` with their md5, sorted."""
    files = sorted({script, *imported_files(script, root / "src")})
    return {"script": script.relative_to(root).as_posix(),
            "files": {f.relative_to(root).as_posix(): md5(f) for f in files}}


MANIFEST = "manifest.json"


def folder_manifest(folder: Path) -> dict[str, str]:
    """The md5 of every file under ``folder`` (its manifest aside), by path relative to it, sorted."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.relative_to(folder).as_posix() != MANIFEST)
    return {f.relative_to(folder).as_posix(): md5(f) for f in files}
