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
