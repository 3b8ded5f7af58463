"""The package's architecture, enforced: sub-packages in layers, each importing only those below
it (function-level imports included), and no import cycle anywhere in ``vpasm``.

    asm, _io    the language: opcode table, IR, parser, validation, printer, analysis (no NumPy);
                _display: how its objects (and all of vpasm's) show in a notebook
    sim         running programs: numerics policies, float math, executors, run front end
    scene       scenes: transforms, meshes, c[] layouts, scene files, renders
    verify      checking results: tolerances, cross-checks, lighting validation
    vpasm       the public API (vpasm/__init__.py)
    cli         the command line and the main job
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "vpasm"
LAYERS = [("vpasm.asm", "vpasm._io", "vpasm._display"), ("vpasm.sim",), ("vpasm.scene",),
          ("vpasm.verify",), ("vpasm",), ("vpasm.cli", "vpasm.serve")]


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The vpasm modules that module ``name`` imports, anywhere in its body."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "vpasm")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "vpasm":
                continue
            for alias in node.names:  # `from . import x` may name a module
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in MODULES else target)
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def layer(module: str) -> int:
    """The index in LAYERS of the most specific entry that contains ``module``."""
    best = (-1, -1)
    for k, entries in enumerate(LAYERS):
        for entry in entries:
            if module == entry or module.startswith(entry + "."):
                best = max(best, (len(entry), k))
    assert best[1] >= 0, f"{module} is in no layer: add it to LAYERS"
    return best[1]


def test_the_graph_is_read() -> None:
    """The scan sees the imports it must (else the checks below would pass on nothing)."""
    assert "vpasm.asm.isa" in GRAPH["vpasm.asm.parser"]
    assert "vpasm.sim.numerics" in GRAPH["vpasm.sim.backends.reference"]
    assert "vpasm.sim.runtime" in GRAPH["vpasm"]
    assert len(MODULES) > 30


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_only_its_own_layer_or_below(module: str) -> None:
    bad = sorted(m for m in GRAPH[module] if layer(m) > layer(module))
    assert not bad, f"{module} (layer {LAYERS[layer(module)]}) imports from above: {bad}"


def test_no_import_cycles() -> None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(GRAPH[m]):
            if state.get(d) == 1:
                cycle = [*stack[stack.index(d):], d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


def test_the_language_layer_needs_no_numpy() -> None:
    for name, path in MODULES.items():
        if layer(name) == 0:
            tree = ast.parse(path.read_text(encoding="utf-8"))
            names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                     for a in n.names}
            names |= {(n.module or "").split(".")[0] for n in ast.walk(tree)
                      if isinstance(n, ast.ImportFrom) and not n.level}
            assert "numpy" not in names, f"{name} imports NumPy"
