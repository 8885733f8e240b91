"""The module layering DESIGN.md states: imports run down or sideways, never up, and never in a circle."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "posereg"


def declared_layers() -> list[tuple[str, list[str]]]:
    """DESIGN.md's "Module layering" table, top layer first: (layer, module names relative to posereg)."""
    text = (ROOT / "DESIGN.md").read_text().split("## Module layering", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in text.splitlines() if line.startswith("| ") and "`" in line]
    return [(row.split("|")[1].strip(), re.findall(r"`([a-z_.]+)`", row.split("|")[2])) for row in rows]


def modules() -> dict[str, Path]:
    """Every module of posereg by its name relative to the package (the package's own __init__ left out: it imports nothing)."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts != ("__init__",):
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The posereg modules ``path`` imports, at module level or inside a function, relative names."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name == "posereg" or not name.startswith("posereg."):
                continue
            name = name.removeprefix("posereg.")
            while name and name not in known:  # "posereg.capture.Capture" is the module posereg.capture
                name = name.rpartition(".")[0]
            found.add(name)
    return found


def layer_of(module: str, layers: list[tuple[str, list[str]]]) -> int:
    """Index of the layer listing ``module`` or the package it is in (0 = the top)."""
    best = None
    for i, (_, names) in enumerate(layers):
        for name in names:
            if (module == name or module.startswith(name + ".")) and (best is None or len(name) > len(best[1])):
                best = (i, name)
    assert best is not None, f"posereg.{module} is in no layer of DESIGN.md's Module layering"
    return best[0]


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(path, known) - {name, ""} for name, path in known.items()}


def test_every_module_is_in_one_layer_and_imports_only_down_or_sideways():
    layers = declared_layers()
    assert len(layers) >= 4, layers
    listed = [name for _, names in layers for name in names]
    assert len(listed) == len(set(listed)), "a module is listed in two layers"
    assert not imports(PACKAGE / "__init__.py", modules()), "posereg/__init__.py imports a module: give it a layer"
    upward = []
    for module, deps in graph().items():
        mine = layer_of(module, layers)
        upward += [f"posereg.{module} ({layers[mine][0]}) imports posereg.{dep} ({layers[layer_of(dep, layers)][0]})"
                   for dep in sorted(deps) if layer_of(dep, layers) < mine]
    assert not upward, "\n".join(upward)


def test_no_import_cycle():
    edges = graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node], _ = 1, stack.append(node)
        for dep in sorted(edges[node]):
            if state.get(dep) == 1:
                return stack[stack.index(dep):] + [dep]
            if dep not in state and (cycle := visit(dep)):
                return cycle
        state[node], _ = 2, stack.pop()
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            raise AssertionError("import cycle: " + " -> ".join(f"posereg.{m}" for m in cycle))


def test_the_checks_see_a_planted_upward_import_and_cycle(tmp_path, monkeypatch):
    """The two checks fail on a tree that breaks them (so a green run means something)."""
    layers = [("top", ["report"]), ("bottom", ["io", "errors"])]
    assert layer_of("report.html", layers) == 0 and layer_of("io", layers) == 1
    fake = {"io": tmp_path / "io.py", "errors": tmp_path / "errors.py", "report": tmp_path / "report.py"}
    fake["io"].write_text("from posereg.report import build\nimport posereg.errors\n")
    fake["errors"].write_text("def f():\n    from posereg import io\n")
    fake["report"].write_text("")
    assert imports(fake["io"], fake) == {"report", "errors"}
    assert imports(fake["errors"], fake) == {"io"}
    monkeypatch.setattr(sys.modules[__name__], "modules", lambda: fake)
    edges = graph()
    assert edges["io"] == {"report", "errors"} and edges["errors"] == {"io"}
    with pytest.raises(AssertionError, match=r"import cycle: posereg.errors -> posereg.io -> posereg.errors"):
        test_no_import_cycle()
    layers_planted = [("top", ["report"]), ("bottom", ["io", "errors"])]
    monkeypatch.setattr(sys.modules[__name__], "declared_layers", lambda: layers_planted + [("a", []), ("b", [])])
    with pytest.raises(AssertionError, match=r"posereg.io \(bottom\) imports posereg.report \(top\)"):
        test_every_module_is_in_one_layer_and_imports_only_down_or_sideways()
