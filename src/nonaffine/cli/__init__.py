"""The ``nonaffine`` command line: parse, call the public API, report. No physics here.

Bad input, and a solver that refuses because its answer could not be trusted
(:class:`~nonaffine.errors.SolverError`: not converged to rtol, a singular factor, a route that
cannot serve the problem), give one line on stderr, ``nonaffine: error: ...``, and exit status
2; exit status 1 is kept for ``crossval``'s verdict (a route outside its tolerance) and for an
unexpected library error. Messages and
warnings (the library's ``warnings.warn`` included) go through the ``nonaffine`` logger, with one
handler installed by :func:`main`; each problem is warned about once; ``-q`` leaves errors only,
``-v`` adds debug lines. ``--blas-threads N`` sets the BLAS threads of every stage
(:func:`nonaffine.api.tools.set_blas_threads`).

The command line imports only the public API (:mod:`nonaffine.api` and its modules, such as
:mod:`nonaffine.api.tools` and :mod:`nonaffine.api.lammps`), :mod:`nonaffine.errors` and its own
modules (tests/test_layers.py): no physics and no choice of route here.

Layout: one module per command group, each with ``register(subparsers)``:

- :mod:`.network`   ``spectra``, ``modes``
- :mod:`.generate`  ``generate triangular | fcc | mikado3d | peptide``
- :mod:`.run`       ``run``, ``ensemble``
- :mod:`.prestrain` ``prestrain``
- :mod:`.lammps`    ``relax``, ``hessian``, ``crossval``, ``renumber``
- :mod:`.info`      ``info`` (an output's provenance), ``scene show | keys``
- :mod:`.numbers`   the one style of number parsing (argparse types: finite floats in an
  interval, integers, comma-separated lists; NaN/inf refused, the option named in the error)
- :mod:`.common`    parser class, help formatter (defaults shown), global options, logging

Adding a command is a one-file change: in the module of its group (or a new module listed in
``COMMAND_MODULES`` below) call :func:`.common.add_command` with its name, help, one example
command line and the function ``cmd_x(args) -> int`` that runs it; that gives it ``-q``, ``-v``,
``--blas-threads``, the defaults in its help and the example in the epilog. Options take their
``type`` from :mod:`.numbers`; output paths named ``--out``, ``--distribution`` or ``-o`` are
checked before any work (:func:`check_cli_paths`). A test
(tests/test_cli_package.py) checks every registered command for defaults and an example.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from ..errors import InputError, LammpsError, NonaffineError, SolverError, missing_extra
from .common import Parser, global_options, log, logging_to_stderr, set_level

#: the command groups, in the order of ``nonaffine --help``
COMMAND_MODULES = ("network", "generate", "run", "prestrain", "lammps", "info")


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked (importlib.metadata costs
    ~70 ms of every start-up otherwise)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from ..api.tools import __version__

        parser._print_message(f"nonaffine {__version__}\n", sys.stdout)
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The whole ``nonaffine`` parser: every command group registers its commands."""
    p = Parser(
        prog="nonaffine",
        description="Linear viscoelastic response of disordered fibre "
        "networks from their normal modes (Rizzi, Auer, Head, arXiv:1512.06738).",
        epilog="example:\n  nonaffine run -o out   (the embedded default scene)\n"
        "'nonaffine COMMAND --help' shows a command's options, defaults and an example.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action=_VersionAction, help="show program's version number and exit")
    global_options(p, leaf=False)
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f".{name}", __name__).register(sub)
    return p


def check_cli_paths(args) -> None:
    """The output paths of a parsed command line (every command that writes), before any work."""
    from ..api.tools import check_output_paths

    inputs = [getattr(args, k, None) for k in ("network", "coeffs", "hessian", "scene")]
    outputs = [getattr(args, k, None) for k in ("out", "distribution")]
    check_output_paths(inputs=inputs, outputs=outputs, dirs=[getattr(args, "output", None)])


def main(argv=None) -> int:
    """Run one command line (``argv``: the words after ``nonaffine``); return the exit status."""
    from ..api.tools import set_blas_threads

    threads = None
    with logging_to_stderr():
        try:
            args = build_parser().parse_args(argv)
            set_level(args)
            check_cli_paths(args)  # every output path, before any work
            threads = getattr(args, "blas_threads", None)
            if threads is not None:
                set_blas_threads(threads)
            return args.func(args)
        except (InputError, LammpsError, SolverError) as exc:
            log.error("%s", exc)
            return 2
        except ImportError as exc:  # an optional dependency that is not installed
            extra = missing_extra(exc)
            if extra is None:
                raise
            log.error("%s", extra)
            return 2
        except NonaffineError as exc:
            log.error("%s", exc)
            return 1
        except MemoryError:  # an allocation no estimate foresaw: one line, never a traceback
            log.error("out of memory (an allocation failed); use fewer frequencies or a smaller network")
            return 2
        except KeyboardInterrupt:
            log.setLevel(logging.INFO)
            log.info("nonaffine: interrupted")
            return 130
        finally:
            if threads is not None:
                set_blas_threads(None)
