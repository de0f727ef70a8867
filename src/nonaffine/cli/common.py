"""What every command shares: the parser class, help layout, global options, logging, progress.

- :class:`Parser`: argparse errors become :class:`~nonaffine.errors.InputError` (one line, exit 2).
- :func:`add_command`: a subcommand with the help formatter (defaults shown), one example in its
  epilog, and the options every command takes (``-q``, ``-v``, ``--blas-threads``).
- Logging: the CLI installs ONE handler on the ``nonaffine`` logger (:func:`logging_to_stderr`);
  library warnings (``warnings.warn``) and report lines go through it, each problem once.
  ``-q`` shows errors only, ``-v`` adds debug lines.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import re
import sys
import warnings

from ..errors import InputError
from .numbers import integer

log = logging.getLogger("nonaffine")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2 (raised as InputError).

    The message is prefixed with the subcommand (``spectra: ...``), not with the program name:
    ``main`` adds ``nonaffine: error:`` once.
    """

    def error(self, message):  # noqa: D401 - argparse API
        where = self.prog.removeprefix("nonaffine").strip()
        raise InputError(f"{where}: {message}" if where else message)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help with every option's default: the value, or "none" for an option that is off unless
    given (None, an empty list); a flag (False) and a help text that names its default (the word
    "default") are left as they are. tests/test_cli_package.py walks every option of every command."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if (
            d is False
            or d is argparse.SUPPRESS
            or "default" in text
            or action.option_strings == []
            or action.required
            or isinstance(action, (argparse._HelpAction, argparse._VersionAction))
        ):
            return text
        if d is None or (isinstance(d, (list, tuple)) and not d):
            shown = "none"
        else:
            shown = " ".join(map(str, d)) if isinstance(d, (list, tuple)) else d
        return f"{text} (default: {shown})".strip()


def global_options(p: argparse.ArgumentParser, *, leaf: bool) -> None:
    """``-q``, ``-v`` and ``--blas-threads`` (on the top parser and on every command: a command's
    copy has no default of its own, so ``nonaffine -q spectra ...`` and ``... spectra -q`` agree)."""
    flag = {"default": argparse.SUPPRESS if leaf else False}
    g = p.add_argument_group("output and threads")
    g.add_argument(
        "-q", "--quiet", action="store_true", help="errors only: no messages, warnings or progress bars", **flag
    )
    g.add_argument("-v", "--verbose", action="store_true", help="also debug messages", **flag)
    g.add_argument(
        "--blas-threads",
        type=integer(1),
        metavar="N",
        help="BLAS threads for every stage (default: chosen per stage, nonaffine.util.threads)",
        **({"default": argparse.SUPPRESS} if leaf else {}),
    )


def add_command(sub, name: str, *, help: str, example: str, func, description: str | None = None):
    """Register one command: ``example`` is a command line shown in the help's epilog."""
    p = sub.add_parser(
        name,
        help=help,
        description=description or help[:1].upper() + help[1:] + ".",
        epilog=f"example:\n  {example}",
        formatter_class=HelpFormatter,
    )
    global_options(p, leaf=True)
    p.set_defaults(func=func)
    return p


# ------------------------------------------------------------------------------- data files
def add_data_file_args(p) -> None:
    """The data file and where its coefficients come from when it has no Coeffs sections."""
    p.add_argument("network", help="LAMMPS data file of the network")
    p.add_argument(
        "--coeffs",
        help="potentials file with bond_coeff / angle_coeff lines, for data files without Coeffs sections "
        "(default: the data file's own Coeffs sections)",
    )
    p.add_argument(
        "--bond-coeff",
        action="append",
        default=[],
        metavar="'TYPE K R0'",
        help="bond_style harmonic coefficients of one bond type (repeatable; default: none, the data "
        "file's or --coeffs')",
    )
    p.add_argument(
        "--angle-coeff",
        action="append",
        default=[],
        metavar="'TYPE K'",
        help="angle_style cosine coefficients of one angle type (repeatable; default: none, the data "
        "file's or --coeffs')",
    )
    p.add_argument(
        "--dimension",
        type=int,
        choices=(2, 3),
        default=None,
        help="read the network as 2D or 3D (default: 3D when the nodes' z extent exceeds 1e-9 of the x box length)",
    )


PROTOCOLS = ("boundary", "affine-solvent")  # problem.PROTOCOLS (not imported: --help stays light)
#: Options of the boundary drive: (attribute, option, given?) refused under --protocol affine-solvent.
BOUNDARY_OPTIONS = (
    ("f0", "--f0", lambda v: v is not None),
    ("balance", "--balance", bool),
    ("top", "--top", lambda v: v is not None),
    ("bottom", "--bottom", lambda v: v is not None),
    ("boundary_tol", "--boundary-tol", lambda v: v is not None),
    ("per_node", "--per-node", bool),
)


def add_protocol_arg(p) -> None:
    """``--protocol boundary | affine-solvent`` (docs/bulk.md)."""
    p.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="boundary",
        help="boundary: the paper's drive of the top and bottom rows; affine-solvent: the data "
        "file read as fully periodic, sheared (Lees-Edwards) in an affinely flowing solvent",
    )


def protocol_refusals(args) -> None:
    """InputError for an option the protocol cannot mean: under affine-solvent every boundary-drive
    option, --hydrodynamics rpy and --solver pencil; under boundary --solvent-viscosity."""
    eta = getattr(args, "solvent_viscosity", None)
    if args.protocol == "boundary":
        if eta is not None:
            raise InputError(
                "--solvent-viscosity needs --protocol affine-solvent (the boundary drive's solvent is at rest)"
            )
        return
    for attr, opt, given in BOUNDARY_OPTIONS:
        if hasattr(args, attr) and given(getattr(args, attr)):
            raise InputError(
                f"{opt} belongs to the boundary drive and means nothing under "
                "--protocol affine-solvent (the network is periodic: no boundary nodes)"
            )
    if getattr(args, "hydrodynamics", "none") != "none":
        raise InputError(
            "--hydrodynamics rpy is not available with --protocol affine-solvent (free-draining friction only)"
        )
    if getattr(args, "solver", "auto") == "pencil":
        raise InputError(
            "--solver pencil is the route of non-scalar friction; --protocol affine-solvent "
            "takes auto, modal, direct or krylov"
        )


def coefficients_from_args(args):
    """The Coefficients the options name, or None (then the data file's own are used)."""
    from ..api.tools import read_coefficients

    return read_coefficients(args.coeffs, bond_coeff=args.bond_coeff, angle_coeff=args.angle_coeff)


# ------------------------------------------------------------------------------------ logging
class _Stderr(logging.Handler):
    """Writes to the current ``sys.stderr`` (tests swap it); warnings and errors prefixed once."""

    PREFIX = {logging.WARNING: "nonaffine: warning: ", logging.ERROR: "nonaffine: error: "}

    def emit(self, record):
        try:
            msg = self.PREFIX.get(record.levelno, "") + record.getMessage()
            _write_line(msg)
        except Exception:  # noqa: BLE001 - logging must never raise
            self.handleError(record)


def _write_line(msg: str) -> None:
    try:
        from tqdm import tqdm

        tqdm.write(msg, file=sys.stderr)  # above a running progress bar, not through it
    except ImportError:
        print(msg, file=sys.stderr, flush=True)
    sys.stderr.flush()


# One problem, one warning: library warnings and report lines about the same problem (the
# solvers warn about floppy drive shares, and the run report says it again in other words).
_PROBLEMS = {
    "floppy-drive": re.compile(r"(drive has a share|of the drive acts on).*floppy"),
}


class _OncePerProblem(logging.Filter):
    def __init__(self):
        super().__init__()
        self.seen: set[str] = set()

    def filter(self, record):
        if record.levelno != logging.WARNING:
            return True
        msg = record.getMessage()
        key = next((k for k, rx in _PROBLEMS.items() if rx.search(msg)), msg)
        if key in self.seen:
            return False
        self.seen.add(key)
        return True


@contextlib.contextmanager
def logging_to_stderr(level: int = logging.INFO):
    """Install the CLI's one handler on the ``nonaffine`` logger and turn ``warnings.warn`` of the
    library into its warnings (each problem once) for the duration of one command."""
    handler = _Stderr()
    handler.addFilter(_OncePerProblem())
    old_level, old_propagate = log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(level)
    log.propagate = False
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = _show_warning
        try:
            yield handler
        finally:
            log.removeHandler(handler)
            log.setLevel(old_level)
            log.propagate = old_propagate


def _show_warning(message, category, filename, lineno, file=None, line=None):
    log.warning("%s", message)


def set_level(args) -> None:
    """``-q``: errors only; ``-v``: debug; otherwise messages and warnings."""
    quiet, verbose = getattr(args, "quiet", False), getattr(args, "verbose", False)
    if quiet and verbose:
        raise InputError("-q/--quiet and -v/--verbose exclude each other")
    log.setLevel(logging.ERROR if quiet else logging.DEBUG if verbose else logging.INFO)


def say(msg: str) -> None:
    """A message of a command (stderr, silenced by ``-q``)."""
    log.info("%s", msg)


def report_line(msg: str) -> None:
    """A library report line (``report=`` callbacks): ``warning: ...`` lines become warnings."""
    if msg.startswith("warning: "):
        log.warning("%s", msg.removeprefix("warning: "))
    else:
        log.info("%s", msg)


def progress_enabled(args) -> bool:
    """Progress bars: on a terminal, not with ``-q``."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


@contextlib.contextmanager
def spinner(desc: str, enabled: bool):
    """An indeterminate progress bar (elapsed time) for one step without progress of its own,
    such as a dense eigen-decomposition or a phonopy run. Nothing unless ``enabled``."""
    if not enabled:
        yield
        return
    import threading

    from tqdm import tqdm

    bar = tqdm(total=None, desc=desc, bar_format="{desc}: {elapsed}", file=sys.stderr, leave=False)
    stop = threading.Event()

    def tick():
        while not stop.wait(0.5):
            bar.refresh()

    t = threading.Thread(target=tick, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join()
        bar.close()


def add_accept_inaccurate(p) -> None:
    """``--accept-inaccurate``: keep a result whose error estimate is above rtol, marked (else exit 2)."""
    p.add_argument(
        "--accept-inaccurate",
        action="store_true",
        help="keep a result whose achieved error estimate is above rtol, marked so in the CSV header "
        "and results.h5 (default: refused, exit 2, nothing written)",
    )
