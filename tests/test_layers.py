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
                bad.append(
                    f"{MODS[m].relative_to(ROOT)}:{line}: {m} ({LAYERS[layer_of(m)][0]}) imports "
                    f"{t} ({LAYERS[layer_of(t)][0]})"
                )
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
                cycles.append(" -> ".join(stack[stack.index(v) :] + [v]))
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


# ------------------------------------------------------------------ the command line is thin
CLI_ALLOWED = ("nonaffine.api", "nonaffine.errors", "nonaffine.cli")


def _cli_violations(text: str, package: str) -> tuple[list[str], set[str]]:
    """(imports of nonaffine modules outside CLI_ALLOWED, every nonaffine module imported) of one
    source file whose package is ``package``; imports inside functions and ``importlib.import_module``
    count (a dynamic name that cannot be resolved is a violation)."""
    bad, seen = [], set()

    def check(line: int, full: str) -> None:
        if full != "nonaffine" and not full.startswith("nonaffine."):
            return
        seen.add(full)
        if not any(full == a or full.startswith(a + ".") for a in CLI_ALLOWED):
            bad.append(f"{line}: {full}")

    def relative(level: int, module: str | None) -> str:
        base = package.split(".")
        base = base[: len(base) - level + 1]
        return ".".join(base + ([module] if module else []))

    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            target = relative(node.level, node.module) if node.level else (node.module or "")
            if target == "nonaffine":  # from .. import X: X is the module (or a name of the package)
                for a in node.names:
                    check(node.lineno, f"nonaffine.{a.name}")
            else:
                check(node.lineno, target)
        elif isinstance(node, ast.Import):
            for a in node.names:
                check(node.lineno, a.name)
        elif isinstance(node, ast.Call) and (
            (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
            or (isinstance(node.func, ast.Name) and node.func.id in ("import_module", "__import__"))
        ):
            arg = node.args[0] if node.args else None
            relative_to_me = (
                len(node.args) > 1
                and isinstance(node.args[1], ast.Name)
                and node.args[1].id in ("__name__", "__package__")
            )
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                name = arg.value
            elif isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
                name = str(arg.values[0].value) + "?"  # the fixed prefix of an f-string
            else:
                bad.append(f"{node.lineno}: a dynamic import of an unknown module")
                continue
            if name.startswith("."):  # relative to this module: it stays in its package if one dot
                if not relative_to_me or name.startswith(".."):
                    bad.append(f"{node.lineno}: a relative dynamic import that may leave the package")
                    continue
                name = package + name
            if name.endswith("?"):  # an f-string: its fixed prefix must lie in an allowed package
                prefix = name[:-1]
                if any(prefix.startswith(a + ".") for a in CLI_ALLOWED):
                    check(node.lineno, prefix.rstrip("."))
                else:
                    bad.append(f"{node.lineno}: a dynamic import of {prefix}...")
                continue
            check(node.lineno, name)
    return bad, seen


def test_cli_uses_only_the_public_api():
    """The command line parses options, calls the public API (nonaffine.api and its modules) and
    reports: it imports no other nonaffine module, not even lazily inside a function."""
    files = sorted((SRC / "cli").glob("*.py")) + [SRC / "__main__.py"]
    bad, seen = [], set()
    for path in files:
        package = "nonaffine.cli" if path.parent.name == "cli" else "nonaffine"
        b, s = _cli_violations(path.read_text(encoding="utf-8"), package)
        bad += [f"{path.relative_to(ROOT)}:{x}" for x in b]
        seen |= s
    assert len(files) >= 8
    assert not bad, "the command line imports below the public API:\n" + "\n".join(bad)
    # the walk sees imports inside functions (cli/lammps.py imports api.lammps in its commands only)
    assert {"nonaffine.api.lammps", "nonaffine.api.tools", "nonaffine.errors", "nonaffine.cli.common"} <= seen


@pytest.mark.parametrize(
    "snippet,fails",
    [
        ("from ..solvers import SOLVERS", True),
        ("def register(sub):\n    from ..interop.routes import ROUTES\n", True),
        ("def f():\n    if True:\n        from ..pipeline.analysis import analyse\n", True),
        ("from .. import __version__", True),
        ("from .. import physics", True),
        ("import nonaffine", True),
        ("import nonaffine.physics.hessian", True),
        ("from nonaffine.util.version import __version__", True),
        ("from ..api.tools import solver_names\nfrom ..outputs.tables import write_modes_csv", True),
        ("import importlib\nimportlib.import_module('nonaffine.pipeline.run')", True),
        ("import importlib\nimportlib.import_module(f'..{name}', __name__)", True),
        ("import importlib\nimportlib.import_module(f'nonaffine.{name}')", True),
        ("from ..api.tools import solver_names", False),
        ("def f():\n    from ..api.lammps import crossval\n", False),
        ("from ..api import compute_spectra", False),
        ("from .. import api", False),
        ("import nonaffine.api.tools", False),
        ("from ..errors import InputError", False),
        ("from .common import say\nimport numpy as np", False),
        ("import importlib\nimportlib.import_module(f'.{name}', __name__)", False),
    ],
)
def test_the_cli_rule_can_fail(snippet, fails):
    bad, _ = _cli_violations(snippet, "nonaffine.cli")
    assert bool(bad) is fails, bad
