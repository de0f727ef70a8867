"""The command line package (issue 10 item 2, issue 14 item 3): one parser, help with defaults and
an example per command, -q/-v everywhere, one warning per problem, no import circle, and solvers
that import nothing about fibres."""

from __future__ import annotations

import argparse
import ast
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from nonaffine.cli import build_parser, main
from nonaffine.cli.common import HelpFormatter

SRC = Path(__file__).resolve().parents[1] / "src" / "nonaffine"


def _leaves(parser, path=()):
    """(command words, parser) of every runnable command (``generate`` has its own commands)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _leaves(sub, (*path, name))
            return
    yield path, parser


LEAVES = list(_leaves(build_parser()))
NAMES = [" ".join(p) for p, _ in LEAVES]


def test_every_command_is_found():
    assert {
        "spectra",
        "modes",
        "run",
        "ensemble",
        "generate triangular",
        "generate fcc",
        "generate mikado3d",
        "generate peptide",
        "relax",
        "hessian",
        "crossval",
        "renumber",
        "prestrain",
    } <= set(NAMES)


@pytest.mark.parametrize("words, parser", LEAVES, ids=NAMES)
def test_every_command_that_writes_takes_o_and_out(words, parser):
    """One convention (issue 23 item 3): the output of every command is ``-o`` or ``--out``."""
    options = {s for a in parser._actions for s in a.option_strings}
    if {"-o", "--out", "--output"} & options:
        assert {"-o", "--out"} <= options, words


def test_the_generate_group_has_an_example(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["generate", "--help"])
    assert "example:\n  nonaffine generate triangular" in capsys.readouterr().out


def test_python_dash_m_nonaffine():
    r = subprocess.run([sys.executable, "-m", "nonaffine", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "spectra" in r.stdout and "generate" in r.stdout and "--blas-threads" in r.stdout


def _example(parser) -> list[str]:
    text = parser.epilog or ""
    assert text.startswith("example:\n  nonaffine "), text
    return shlex.split(text.splitlines()[1].strip())[1:]


@pytest.mark.parametrize("path,parser", LEAVES, ids=NAMES)
def test_help_shows_defaults_and_an_example_that_parses(path, parser):
    fmt = HelpFormatter(parser.prog)
    shown = 0
    for a in parser._actions:
        if not a.option_strings or a.default in (None, False, argparse.SUPPRESS) or a.dest == "help":
            continue
        assert "default" in fmt._get_help_string(a), (path, a.option_strings)
        shown += 1
    text = parser.format_help()
    assert "example:\n  nonaffine " + " ".join(path) in text
    if shown:
        assert "(default: " in text
    argv = _example(parser)
    assert argv[: len(path)] == list(path)
    args = build_parser().parse_args(argv)  # the example is a valid command line
    assert args.func is parser.get_default("func")


@pytest.mark.parametrize("path,parser", LEAVES, ids=NAMES)
def test_quiet_and_verbose_everywhere(path, parser):
    argv = _example(parser)
    assert build_parser().parse_args([*argv, "-q"]).quiet is True
    assert build_parser().parse_args([*argv, "--verbose"]).verbose is True
    assert build_parser().parse_args(["-q", *argv]).quiet is True  # before the command too
    assert build_parser().parse_args([*argv, "--blas-threads", "1"]).blas_threads == 1
    assert build_parser().parse_args(argv).quiet is False


@pytest.mark.parametrize(
    "argv,where", [([], ""), (["spectra"], "spectra: "), (["generate", "peptide"], "generate peptide: ")]
)
def test_bare_command_error_has_one_prefix(argv, where, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert err.startswith(f"nonaffine: error: {where}") and err.count("nonaffine") == 1, err


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "x"])
def test_numbers_refuse_nan_inf_and_name_the_option(bad, tmp_path, capsys):
    for argv, option in (
        (["generate", "fcc", "--p", bad], "--p"),
        (["generate", "mikado3d", "--box", "1", "1", bad, "--length", "1", "--density", "1"], "--box"),
        (["relax", "net.data", "--ftol", bad], "--ftol"),
        (["spectra", "net.data", "--drag", bad], "--drag"),
        (["spectra", "net.data", "--omega", f"1,{bad}"], "--omega"),
    ):
        out = tmp_path / "o.data"
        assert main([*argv, "--out", str(out)]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and option in err and "nonaffine: error:" in err, err
        assert not out.exists()


def test_blas_threads_is_applied_and_restored(tmp_path, monkeypatch):
    from nonaffine.util import threads

    seen = []
    monkeypatch.delenv(threads.ENV, raising=False)
    monkeypatch.setattr(
        "nonaffine.cli.generate.cmd_generate_triangular", lambda args: seen.append(threads.threads_for("sparse")) or 0
    )
    assert main(["generate", "triangular", "--out", str(tmp_path / "t.data"), "--blas-threads", "2"]) == 0
    assert seen == [2]
    assert threads._override is None  # restored: the next call (or library use) has the defaults
    assert main(["generate", "triangular", "--out", str(tmp_path / "t.data"), "--blas-threads", "0"]) == 2


@pytest.fixture
def floppy_net(tmp_path):
    """A diluted lattice whose drive has a share on floppy modes (measured: 0.25)."""
    path = tmp_path / "t.data"
    assert (
        main(
            ["generate", "triangular", "--nx", "8", "--ny", "8", "--p", "0.6", "--seed", "2", "--out", str(path), "-q"]
        )
        == 0
    )
    return path


def _floppy_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if "floppy" in ln and "warning" in ln]


def test_run_warns_once_per_problem_and_quiet_silences(floppy_net, tmp_path, capsys):
    """(The flowing network's estimate is above rtol: without the opt-in the run is refused,
    tests/test_error_contract.py; with it, its warnings are said once and -q silences them.)"""
    scene = tmp_path / "s.toml"
    scene.write_text(f'[network]\nsource = "file"\npath = "{floppy_net}"\n[outputs]\nfigures = []\n')
    capsys.readouterr()
    assert main(["run", str(scene), "-o", str(tmp_path / "a"), "--accept-inaccurate"]) == 0
    err = capsys.readouterr().err
    lines = _floppy_lines(err)
    assert len(lines) == 1, err  # the solver's warning and the run's report said it twice before
    assert lines[0].startswith("nonaffine: warning: ") and lines[0].count("warning") == 1
    assert main(["run", str(scene), "-o", str(tmp_path / "b"), "-q", "--accept-inaccurate"]) == 0
    assert capsys.readouterr().err == ""


def test_spectra_warns_once_and_quiet_silences(floppy_net, tmp_path, capsys):
    capsys.readouterr()
    assert main(["spectra", str(floppy_net), "--out", str(tmp_path / "s.csv"), "--accept-inaccurate"]) == 0
    err = capsys.readouterr().err
    assert len(_floppy_lines(err)) == 1, err
    assert main(["spectra", str(floppy_net), "--out", str(tmp_path / "s.csv"), "-q", "--accept-inaccurate"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["-v", "spectra", str(floppy_net), "--out", str(tmp_path / "s.csv"), "--accept-inaccurate"]) == 0
    assert len(_floppy_lines(capsys.readouterr().err)) == 1


def test_ensemble_imports_without_the_cli():
    code = (
        "import sys, nonaffine.pipeline.ensemble\n"
        "bad = [m for m in sys.modules if m == 'nonaffine.cli' or m.startswith('nonaffine.cli.')]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


# modules that know about fibres and networks: the numerics below them must not import them (the
# layer folders above solvers, and the deprecated top-level shims and old top-level names)
FIBRE_MODULES = (
    "model",
    "physics",
    "observables",
    "interop",
    "outputs",
    "pipeline",
    "api",
    "cli",
    "network",
    "drive",
    "hessian",
    "bulk",
    "verdicts",
    "rigidity",
    "terms",
    "generators",
    "run",
    "ensemble",
    "scene",
    "io",
    "plotting",
    "routes",
    "lammps",
    "aggregate",
    "analysis",
)


def _imports(path: Path, package: str) -> set[str]:
    """Every module a file imports (at any depth of the file, relative imports resolved)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            found.add(mod)
            found.update(f"{mod}.{a.name}" for a in node.names)  # "from . import modal"
    return found


def test_solvers_import_nothing_about_fibres():
    seen, todo, bad = set(), sorted((SRC / "solvers").glob("*.py")), []
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        rel = path.relative_to(SRC.parent).with_suffix("")
        package = ".".join(rel.parts[:-1] if rel.name != "__init__" else rel.parts[:-1])
        for mod in _imports(path, package if rel.name != "__init__" else ".".join(rel.parts[:-1])):
            if not mod.startswith("nonaffine."):
                continue
            top = mod.split(".")[1]
            if top in FIBRE_MODULES:
                bad.append(f"{rel}: {mod}")
            for cand in (
                (SRC.parent / Path(*mod.split("."))).with_suffix(".py"),
                SRC.parent / Path(*mod.split(".")) / "__init__.py",
            ):
                if cand.is_file():
                    todo.append(cand)
    assert any(p.name == "histogram.py" for p in seen)  # the walk follows the imports
    assert not bad, bad


def test_the_fibre_check_sees_the_layers_above_solvers(tmp_path):
    """The check above can fail: an import of any layer above solvers is a fibre module."""
    path = tmp_path / "probe.py"  # as if it were src/nonaffine/solvers/probe.py
    path.write_text("def f():\n    from ..model.network import Network\nfrom ..physics import hessian\n")
    mods = _imports(path, "nonaffine.solvers")
    tops = {m.split(".")[1] for m in mods if m.startswith("nonaffine.")}
    assert tops == {"model", "physics"} and tops <= set(FIBRE_MODULES)


def test_histogram_moved_and_re_exported():
    from nonaffine.observables import moduli as observables
    from nonaffine.solvers import spectral_density
    from nonaffine.util import histogram

    assert observables.Histogram is histogram.Histogram is spectral_density.Histogram
    assert observables.log_bins is histogram.log_bins


def test_peptide_public_names_still_import_from_peptide():
    pytest.importorskip("numba")
    from nonaffine.model.generators import peptide, peptide_mapping, peptide_snapshot, peptide_stats

    for name in peptide.__all__:
        assert hasattr(peptide, name), name
    assert peptide.LatticeSnapshot is peptide_snapshot.LatticeSnapshot
    assert peptide.snapshot_to_network is peptide_mapping.snapshot_to_network
    assert peptide.StructureStats is peptide_stats.StructureStats
    for f in ("peptide.py", "peptide_lattice.py", "peptide_mapping.py", "peptide_snapshot.py", "peptide_stats.py"):
        assert len((SRC / "model" / "generators" / f).read_text().splitlines()) < 500, f


def test_dead_code_is_gone():
    import nonaffine.pipeline.run
    from nonaffine.model.network import Network

    assert not hasattr(Network, "with_bending")
    assert not hasattr(nonaffine.pipeline.run, "build_network")


@pytest.mark.parametrize("path,parser", LEAVES, ids=NAMES)
def test_every_option_with_a_value_shows_its_default(path, parser):
    """Issue 23 item 3: every option that takes a value says its default in --help, "none" for
    one that is off unless given (--bond-coeff, --coeffs, ...), and never an empty one."""
    fmt = HelpFormatter(parser.prog)
    for a in parser._actions:
        if not a.option_strings or a.nargs == 0 or a.required or a.dest == "help":
            continue
        text = fmt._get_help_string(a)
        assert "default" in text, (path, a.option_strings, text)
        assert "(default: )" not in text, (path, a.option_strings)
    assert "(default: )" not in parser.format_help()


def test_an_empty_list_default_shows_none():
    p = argparse.ArgumentParser(formatter_class=HelpFormatter)
    a = p.add_argument("--x", action="append", default=[], help="repeatable")
    b = p.add_argument("--y", help="off unless given")
    fmt = HelpFormatter("p")
    assert fmt._get_help_string(a) == "repeatable (default: none)"
    assert fmt._get_help_string(b) == "off unless given (default: none)"


@pytest.mark.parametrize("script", sorted(p.name for p in (SRC.parents[1] / "workflows").glob("[a-z]*.py")))
def test_workflow_help_shows_the_default_output_folder(script):
    r = subprocess.run(
        [sys.executable, str(SRC.parents[1] / "workflows" / script), "--help"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    flat = " ".join(r.stdout.split())
    assert "--out" in flat and "(default: " in flat.split("--out", 1)[1], r.stdout
