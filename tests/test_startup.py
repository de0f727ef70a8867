"""Start-up: building the command line loads none of the numerics (docs/solvers.md, "Start-up").

``nonaffine --help`` and every ``nonaffine CMD --help`` must not import numpy, scipy, h5py,
matplotlib, numba or LAMMPS; the names the options list without importing them (the solver
routes, the Hessian routes, the peptide kernels) are written out in the API and checked here
against the modules they copy.
"""

from __future__ import annotations

from test_api import _python  # python -c CODE on this tree's src, its stdout

HEAVY = ("numpy", "scipy", "h5py", "matplotlib", "numba", "lammps")


def test_building_the_parser_loads_no_numerics():
    out = _python(
        "import sys; from nonaffine.cli import build_parser; build_parser(); "
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    assert out == "[]"


# every command's --help, in one process (what one loads stays loaded: the check is cumulative)
_EVERY_HELP = f"""
import argparse, contextlib, io, sys
from nonaffine.cli import build_parser, main

def commands(parser, prefix=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield prefix + (name,)
                yield from commands(sub, prefix + (name,))

cmds = [()] + list(commands(build_parser()))
for words in cmds:
    with contextlib.redirect_stdout(io.StringIO()) as buf:
        try:
            main([*words, "--help"])
        except SystemExit as exc:
            assert exc.code == 0, words
    assert "usage:" in buf.getvalue(), words
print(len(cmds), sorted(m for m in {HEAVY!r} if m in sys.modules))
"""


def test_every_command_help_loads_no_numerics():
    n, loaded = _python(_EVERY_HELP).split(" ", 1)
    assert int(n) > 10  # the commands were found (generate's subcommands included)
    assert loaded == "[]"


def test_version_is_printed_on_stdout():
    out = _python("from nonaffine.cli import main\ntry:\n    main(['--version'])\nexcept SystemExit:\n    pass")
    from nonaffine.util.version import __version__

    assert out == f"nonaffine {__version__}"


def test_the_written_out_names_match_their_modules():
    from nonaffine.api import lammps, tools
    from nonaffine.interop.routes import ROUTES
    from nonaffine.model.generators import peptide_lattice
    from nonaffine.solvers import SOLVERS

    assert tools.solver_names() == tuple(SOLVERS)
    assert lammps.HESSIAN_ROUTES == tuple(ROUTES)
    choices = tools.peptide_choices()
    assert choices.kernels == tuple(peptide_lattice.KERNELS)
    assert choices.default_kernel == peptide_lattice.DEFAULT_KERNEL
    assert choices.min_size == peptide_lattice.MIN_SIZE
