"""Command-line arguments shared by every subcommand that reads a network's data file."""

from __future__ import annotations


def add_data_file_args(p) -> None:
    """The data file and where its coefficients come from when it has no Coeffs sections."""
    p.add_argument("network", help="LAMMPS data file of the network")
    p.add_argument("--coeffs", help="potentials file with bond_coeff / angle_coeff lines, for "
                                    "data files without Coeffs sections")
    p.add_argument("--bond-coeff", action="append", default=[], metavar="'TYPE K R0'",
                   help="bond_style harmonic coefficients of one bond type (repeatable)")
    p.add_argument("--angle-coeff", action="append", default=[], metavar="'TYPE K'",
                   help="angle_style cosine coefficients of one angle type (repeatable)")
    p.add_argument("--dimension", type=int, choices=(2, 3), default=None,
                   help="read the network as 2D or 3D (default: 3D when the nodes' z extent "
                        "exceeds 1e-9 of the x box length)")


def coefficients_from_args(args):
    """The Coefficients the options name, or None (then the data file's own are used)."""
    from .io.lammps_data import parse_coeff_options, read_coefficients

    if args.coeffs:
        return read_coefficients(args.coeffs)
    if args.bond_coeff or args.angle_coeff:
        return parse_coeff_options(args.bond_coeff, args.angle_coeff)
    return None


# ------------------------------------------------------------------------- numbers of options
def real(low: float | None = None, high: float | None = None, *, low_open: bool = True,
         high_open: bool = True):
    """An argparse ``type``: a finite float in the interval (low, high) (ends open or closed).

    argparse prefixes the message with the option's name (``argument --drag: ...``).
    """
    import argparse
    import math

    lo_s = "" if low is None else ("(" if low_open else "[") + f"{low:g}"
    hi_s = "" if high is None else f"{high:g}" + (")" if high_open else "]")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if low is not None and (v < low or (low_open and v == low)):
            raise argparse.ArgumentTypeError(f"must be {'>' if low_open else '>='} {low:g}, got {text}")
        if high is not None and (v > high or (high_open and v == high)):
            raise argparse.ArgumentTypeError(f"must be {'<' if high_open else '<='} {high:g}, got {text}")
        return v

    parse.__name__ = f"number in {lo_s or '(-inf'}, {hi_s or 'inf)'}"
    return parse


def integer(low: int | None = None):
    """An argparse ``type``: an integer >= ``low`` (no float spelling: '1e3' and '2.5' are refused)."""
    import argparse

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if low is not None and v < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {v}")
        return v

    parse.__name__ = "integer"
    return parse


positive = real(0.0)
rtol_type = real(0.0, 1.0)                        # rtol in (0, 1)
floppy_tol_type = real(0.0, 1.0, low_open=False)  # floppy tolerance in [0, 1)
non_negative = real(0.0, low_open=False)
