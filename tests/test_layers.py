"""The layer rule of docs/design.md, read from the code: imports only go down, and no cycle.

Every ``import`` and ``from ... import`` in ``src/nonaffine`` counts, those inside functions
included (a lazy import is still an arrow). A module may import its own layer and the layers
below it; within a layer, the arrows between modules form no cycle. The workflows, the scripts
users copy, import only the public API (``import nonaffine`` and its documented names).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "nonaffine"

# bottom to top; the first match of a module's dotted name decides its layer
LAYERS = [
    ("support", ("nonaffine.errors", "nonaffine.util")),
    ("solvers", ("nonaffine.solvers",)),
    ("model", ("nonaffine.model",)),
    ("physics", ("nonaffine.physics",)),
    ("observables", ("nonaffine.observables",)),
    ("interop", ("nonaffine.interop",)),
    ("outputs", ("nonaffine.outputs",)),
    ("pipeline", ("nonaffine.pipeline",)),
    ("api", ("nonaffine.api", "nonaffine.generate", "nonaffine.compat", "nonaffine")),
    ("cli", ("nonaffine.cli", "nonaffine.__main__")),
]

# the deprecated top-level shims of old import paths (CHANGELOG.md): they re-export from below
SHIMS = {"nonaffine.hessian", "nonaffine.bulk", "nonaffine.verdicts", "nonaffine.rigidity"}


def modules() -> dict[str, Path]:
    out = {}
    for p in SRC.rglob("*.py"):
        parts = ("nonaffine",) + p.relative_to(SRC).with_suffix("").parts
        name = ".".join(parts).removesuffix(".__init__")
        out[name] = p
    return out


MODS = modules()


def layer_of(name: str) -> int:
    if name in SHIMS:
        return len(LAYERS) - 2
    for i, (_, prefixes) in reversed(list(enumerate(LAYERS))):
        pass
    best = None
    for i, (_, prefixes) in enumerate(LAYERS):
        for pre in prefixes:
            if name == pre or name.startswith(pre + "."):
                if best is None or len(pre) > best[1]:
                    best = (i, len(pre))
    assert best is not None, name
    return best[0]


def imports_of(name: str, path: Path) -> list[tuple[int, str]]:
    """(line, imported module) for every import of a package module, lazy ones included."""
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((node.lineno, sub if sub in MODS else target))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return [(line, t) for line, t in out if t in MODS and t != name]


GRAPH = {m: imports_of(m, p) for m, p in MODS.items()}


def test_every_module_has_a_layer():
    for m in MODS:
        layer_of(m)


def test_imports_only_go_down():
    bad = []
    for m, deps in GRAPH.items():
        for line, t in deps:
            if layer_of(t) > layer_of(m):
                bad.append(f"{MODS[m].relative_to(ROOT)}:{line}: {m} ({LAYERS[layer_of(m)][0]}) imports "
                           f"{t} ({LAYERS[layer_of(t)][0]})")
    assert not bad, "imports up the layers:\n" + "\n".join(bad)


def test_no_import_cycle():
    graph = {m: {t for _, t in deps} for m, deps in GRAPH.items()}
    # a package's __init__ is imported by its submodules implicitly; only explicit arrows count
    colour, stack, cycles = {}, [], []

    def visit(u):
        colour[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if colour.get(v) == 1:
                cycles.append(" -> ".join(stack[stack.index(v):] + [v]))
            elif v not in colour:
                visit(v)
        stack.pop()
        colour[u] = 2

    for m in sorted(graph):
        if m not in colour:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_rule_can_fail():
    """The walk sees a lazy import inside a function, and ranks it."""
    tree = ast.parse("def f():\n    from ..cli import main\n")
    node = tree.body[0].body[0]
    assert isinstance(node, ast.ImportFrom) and node.level == 2
    assert layer_of("nonaffine.cli.common") > layer_of("nonaffine.physics.bulk")
    assert any(t == "nonaffine.solvers.floppy" for _, t in GRAPH["nonaffine.solvers.krylov"])


def test_at_most_ten_modules_at_the_top():
    top = [p.name for p in SRC.glob("*.py")]
    assert len(top) <= 10, top


@pytest.mark.parametrize("path", sorted((ROOT / "workflows").glob("*.py")), ids=lambda p: p.name)
def test_workflows_use_only_the_public_api(path):
    """Workflows import ``nonaffine`` (the package's public names) and nothing below it."""
    bad = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("nonaffine"):
            if node.module != "nonaffine":
                bad.append(f"{path.name}:{node.lineno}: from {node.module} import ...")
            else:
                import nonaffine

                for a in node.names:
                    if a.name not in nonaffine.__all__:
                        bad.append(f"{path.name}:{node.lineno}: nonaffine.{a.name} is not public")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("nonaffine."):
                    bad.append(f"{path.name}:{node.lineno}: import {a.name}")
    assert not bad, "\n".join(bad)
