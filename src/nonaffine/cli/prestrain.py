"""``prestrain``: a strain path of a periodic network (``--protocol affine-solvent --strain``) or a
prestress path of a strip (``--protocol boundary --prestress``) and the response about each
state -> DIR.

Exit status 0 for a whole sweep; 3 when a state that is not a minimum (a saddle) or that did
not converge ended it (the set in DIR is still whole: the states reached and that row); 2 for
bad input, with nothing written (docs/prestrain.md).
"""

from __future__ import annotations

from ..errors import InputError
from .common import PROTOCOLS, add_command, add_data_file_args, coefficients_from_args, log, report_line, say
from .numbers import integer, non_negative, positive, real_list, rtol_type


def register(sub) -> None:
    from ..api.tools import solver_names

    p = add_command(
        sub,
        "prestrain",
        help="shear a periodic network (or load a strip) step by step; the response about each state -> DIR",
        func=cmd_prestrain,
        example="nonaffine prestrain per.data --strain 0.05,0.1,0.2 --omega-range 1e-6 1 13 --out strained",
        description="Follow a quasi-static simple-shear path (each state minimised from the previous "
        "one at the strained box) and compute the affine-solvent response about each state, or load a "
        "strip with static shear stresses on its boundary rows (--protocol boundary --prestress) and compute "
        "the boundary drive's response about each state: "
        "strain_sweep.csv, spectra.csv, results.h5, figures and states/state_NNN.data in DIR. Exit "
        "status 3 when a saddle or a state that did not converge ended the sweep (docs/prestrain.md).",
    )
    add_data_file_args(p)
    p.add_argument("--prune", action="store_true", help="keep only the largest connected component")
    p.add_argument(
        "--strain",
        type=real_list(0.0, low_open=False, what="strains"),
        metavar="G1,G2,...",
        help="strains of the states: non-negative, strictly increasing (0 is prepended if absent; "
        "required with --protocol affine-solvent)",
    )
    p.add_argument(
        "--prestress",
        type=real_list(0.0, low_open=False, what="prestresses"),
        metavar="S1,S2,...",
        help="static shear stresses of the boundary protocol's states (the stress-controlled strip): "
        "non-negative, strictly increasing (0 is prepended if absent; required with --protocol boundary)",
    )
    p.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="affine-solvent",
        help="affine-solvent: the data file read as fully periodic, strain-controlled (--strain); "
        "boundary: the strip under a dead shear load on its boundary rows, stress-controlled (--prestress)",
    )
    p.add_argument(
        "--minimiser",
        default="newton",
        choices=("newton", "lammps"),
        help="newton: the in-process Newton; lammps: the in-process LAMMPS session (change_box, minimize)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--omega",
        type=real_list(0.0, what="frequencies"),
        help="frequencies W1,W2,... of each response (default: the --omega-range sweep)",
    )
    g.add_argument(
        "--omega-range",
        nargs=3,
        metavar=("MIN", "MAX", "N"),
        default=("1e-6", "1e2", "41"),
        help="N log-spaced frequencies",
    )
    p.add_argument("--drag", type=positive, default=1.0, help="zeta = 6 pi a nu, simulation units")
    p.add_argument(
        "--solvent-viscosity", type=non_negative, default=0.0, metavar="ETA", help="eta_s of the affine solvent"
    )
    p.add_argument("--solver", choices=solver_names(), default="auto", help="the response route about each state")
    p.add_argument("--rtol", type=rtol_type, default=1e-6, help="requested relative accuracy of K and the spectra")
    p.add_argument("--gtol", type=positive, default=1e-10, help="converged when max |grad| <= GTOL k l0")
    p.add_argument("--max-iter", type=integer(1), default=200, help="minimiser iterations per state")
    p.add_argument("--predictor", choices=("tangent", "affine"), default="tangent", help="start of each state")
    p.add_argument(
        "--perturbation",
        type=non_negative,
        default=1e-6,
        help="rms random displacement of each start, in median rest lengths (a real minimisation per state)",
    )
    p.add_argument("--seed", type=integer(0), default=0, help="seed of the random starts")
    p.add_argument("--min-step", type=positive, default=1e-5, help="smallest strain step of the jump refinement")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    p.add_argument("-o", "--out", dest="output", required=True, metavar="DIR", help="output folder")


def _refusals(args) -> None:
    """What the protocol cannot mean, before the data file is read."""
    if args.protocol == "boundary":
        if args.strain is not None:
            raise InputError(
                "--strain needs --protocol affine-solvent: the boundary protocol (the strip) is "
                "stress-controlled and takes --prestress LIST"
            )
        if args.prestress is None:
            raise InputError("--prestress LIST is required with --protocol boundary (e.g. --prestress 0.001,0.01)")
        if args.solvent_viscosity != 0:
            raise InputError(
                "--solvent-viscosity belongs to --protocol affine-solvent (the strip's solvent is at rest)"
            )
        return
    if args.prestress is not None:
        raise InputError(
            "--prestress belongs to --protocol boundary (the stress-controlled strip); "
            "--protocol affine-solvent is strain-controlled: give --strain LIST"
        )
    if args.strain is None:
        raise InputError("--strain LIST is required (the strains of the states, e.g. --strain 0.05,0.1)")


def cmd_prestrain(args) -> int:
    from ..api.prestrain import prestrain
    from ..api.tools import read_network_file
    from .network import _omega

    _refusals(args)
    omega = _omega(args)
    boundary = args.protocol == "boundary"
    net = read_network_file(
        args.network, coeffs=coefficients_from_args(args), dimension=args.dimension, periodic=not boundary
    )
    if args.prune:
        net = net.largest_component()
    result = prestrain(
        net,
        None if boundary else args.strain,
        prestress=args.prestress if boundary else None,
        protocol=args.protocol,
        minimiser=args.minimiser,
        omega=omega,
        drag=args.drag,
        solvent_viscosity=args.solvent_viscosity,
        solver=args.solver,
        rtol=args.rtol,
        gtol=args.gtol,
        max_iter=args.max_iter,
        predictor=args.predictor,
        perturbation=args.perturbation,
        seed=args.seed,
        min_step=args.min_step,
        out=args.output,
        source=args.network,
        inputs=[args.network, args.coeffs],
        figures=not args.no_figures,
        report=report_line,
    )
    last = result.states[-1]
    flagged = sum(1 for s in result.states if s.status != "ok")
    upto = f"prestress {last.prestress:.6g} (strain {last.strain:.6g})" if boundary else f"strain {last.strain:.6g}"
    say(f"{args.output}: {len(result.states)} states up to {upto}, {flagged} flagged")
    if not result.complete:
        log.warning(
            "the sweep ended at state %d (strain %.6g): %s; the set written holds the states reached (exit status %d)",
            len(result.states) - 1,
            last.strain,
            last.status,
            result.exit_status,
        )
    return result.exit_status
