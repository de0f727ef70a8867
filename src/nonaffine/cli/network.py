"""``spectra`` and ``modes``: a network's data file -> CSV."""

from __future__ import annotations

from ..errors import InputError
from .common import (
    add_accept_inaccurate,
    add_command,
    add_data_file_args,
    add_protocol_arg,
    coefficients_from_args,
    progress_enabled,
    protocol_refusals,
    say,
    spinner,
)
from .numbers import floppy_tol_type, integer, integer_list, non_negative, positive, real_list, rtol_type


def register(sub) -> None:
    from ..api.tools import solver_names

    s = add_command(
        sub,
        "spectra",
        help="G'(w), G''(w), Gamma(w) of a network -> CSV",
        func=cmd_spectra,
        example="nonaffine spectra net.data --omega-range 1e-4 10 41 --out spectra.csv",
    )
    _add_network_args(s)
    g = s.add_mutually_exclusive_group()
    g.add_argument(
        "--omega",
        type=real_list(0.0, what="frequencies"),
        help="frequencies W1,W2,... (kept in this order; default: the --omega-range sweep)",
    )
    g.add_argument(
        "--omega-range",
        nargs=3,
        metavar=("MIN", "MAX", "N"),
        default=("1e-6", "1e2", "81"),
        help="N log-spaced frequencies",
    )
    s.add_argument(
        "--solver", choices=solver_names(), default="auto", help="auto picks the cheapest route that meets --rtol"
    )
    s.add_argument(
        "--rtol",
        type=rtol_type,
        default=1e-6,
        help="requested relative accuracy of G' and G'' at every frequency, 0 < rtol < 1",
    )
    add_accept_inaccurate(s)
    s.add_argument(
        "--f0", type=positive, default=None, help="force on each boundary node (default: 1; boundary protocol only)"
    )
    s.add_argument("--balance", action="store_true", help="bottom nodes get -f0 n_top/n_bottom (no net force)")
    s.add_argument("--per-node", action="store_true", help="also the paper's literal per-node moduli")
    s.add_argument(
        "--hessian",
        help="use this Hessian (LAMMPS dynamical matrix, binary or text, or .npz; default: assembled analytically)",
    )
    s.add_argument("--experimental-units", action="store_true", help="add omega in rad/s and G in Pa")
    _add_friction_args(s)
    s.add_argument(
        "--solvent-viscosity",
        type=non_negative,
        default=None,
        metavar="ETA",
        help="eta_s of the affine solvent (modulus x time), adds i w eta_s to G* (default: 0, "
        "off; --protocol affine-solvent only)",
    )
    s.add_argument("-o", "--out", required=True, help="output CSV")

    m = add_command(
        sub,
        "modes",
        help="normal modes: eigenvalue, tau, IPR, participation -> CSV",
        func=cmd_modes,
        example="nonaffine modes net.data --out modes.csv --distribution tau.csv",
    )
    _add_network_args(m)
    m.add_argument("--no-vectors", action="store_true", help="eigenvalues only (no IPR)")
    _add_friction_args(m)
    m.add_argument(
        "--slowest",
        type=integer(1),
        metavar="K",
        help="only the K slowest modes (and the floppy ones), by shift-invert Krylov: "
        "for networks too large for the dense decomposition (default: all modes, dense)",
    )
    m.add_argument(
        "--distribution",
        metavar="CSV",
        help="also the relaxation-time distribution P(log10 tau) of all modes (with "
        "--slowest: the slow ones exact, the rest by the kernel polynomial method; default: not written)",
    )
    m.add_argument("-o", "--out", required=True, help="output CSV")


def _add_network_args(p):
    add_data_file_args(p)
    add_protocol_arg(p)
    p.add_argument("--drag", type=positive, default=1.0, help="zeta = 6 pi a nu, simulation units")
    p.add_argument(
        "--boundary-tol",
        type=non_negative,
        help="boundary nodes lie within this distance of the largest / smallest y (default 1e-3 median bond)",
    )
    p.add_argument("--prune", action="store_true", help="keep only the largest connected component")
    p.add_argument(
        "--top", type=integer_list(what="atom IDs"), help="atom IDs of the top boundary (default: the height rule)"
    )
    p.add_argument(
        "--bottom",
        type=integer_list(what="atom IDs"),
        help="atom IDs of the bottom boundary (default: the height rule)",
    )
    p.add_argument(
        "--floppy-tol",
        type=floppy_tol_type,
        default=None,
        help="a mode is floppy if |lambda| <= tol * lambda_max, 0 <= tol < 1 "
        "(default: chosen from the spectrum, docs/solvers.md)",
    )


def _load_network(args):
    """The network of the data file: fully periodic (box_y, tilt) under --protocol affine-solvent."""
    from ..api.tools import read_network_file

    if args.protocol == "affine-solvent":
        # a strip file read as periodic is refused (NetworkError, exit 2)
        net = read_network_file(
            args.network, coeffs=coefficients_from_args(args), dimension=args.dimension, periodic=True
        )
        return net.largest_component() if args.prune else net
    net = read_network_file(
        args.network, coeffs=coefficients_from_args(args), boundary_tol=args.boundary_tol, dimension=args.dimension
    )
    if (args.top is None) != (args.bottom is None):
        raise InputError("--top and --bottom go together")
    if args.top is not None:
        net = net.with_boundary_ids(args.top, args.bottom)
    return net.largest_component() if args.prune else net


def _omega(args):
    """The frequencies of the command line, a (n_omega,) float array."""
    import numpy as np  # here, not at the top: nonaffine --help loads no numpy

    from ..api.tools import strict_float, strict_int

    if args.omega is not None:
        return np.array(args.omega)
    lo, hi, n = args.omega_range
    try:
        lo, hi, n = strict_float(lo), strict_float(hi), strict_int(n)
    except ValueError:
        raise InputError(f"--omega-range needs MIN MAX N, got {' '.join(args.omega_range)}") from None
    if not (0 < lo < hi and np.isfinite(hi) and n >= 1):
        raise InputError(f"--omega-range needs 0 < MIN < MAX (finite) and N >= 1, got {lo} {hi} {n}")
    from ..api.tools import frequencies_memory_problem

    problem = frequencies_memory_problem(n)
    if problem:
        raise InputError(f"--omega-range: {problem}")
    return np.logspace(np.log10(lo), np.log10(hi), n)


def _provenance(args, **more):
    """The provenance of the command's outputs: its network and friction options and ``more``
    (:func:`nonaffine.api.tools.response_provenance` keeps the keys that apply)."""
    from ..api.tools import response_provenance

    if args.coeffs:
        coefficients = f"the potentials file {args.coeffs}"
    elif args.bond_coeff or args.angle_coeff:
        lines = [f"bond_coeff {c}" for c in args.bond_coeff] + [f"angle_coeff {c}" for c in args.angle_coeff]
        coefficients = "options: " + "; ".join(lines)
    else:
        coefficients = "the data file's Coeffs sections"
    if args.protocol != "boundary":
        boundary = None
    elif args.top is not None:
        boundary = f"atom IDs: top {','.join(map(str, args.top))}; bottom {','.join(map(str, args.bottom))}"
    elif args.boundary_tol is not None:
        boundary = f"the height rule, tolerance {args.boundary_tol!r}"
    else:
        boundary = "the height rule, tolerance 1e-3 of the median bond length"
    return response_provenance(
        source=args.network,
        protocol=args.protocol,
        hydrodynamics=args.hydrodynamics,
        drag=args.drag,
        bead_radius=args.bead_radius,
        bending_scale=1.0,
        floppy_tol=args.floppy_tol,
        coefficients=coefficients,
        dimension=args.dimension or "from the data",
        prune=args.prune,
        boundary=boundary,
        **more,
    )


# ---------------------------------------------------------------------------------- commands
def _add_friction_args(p) -> None:
    p.add_argument(
        "--hydrodynamics",
        choices=("none", "rpy"),
        default="none",
        help="friction: free-draining zeta I, or Rotne-Prager-Yamakawa hydrodynamics (needs "
        "--balance for spectra; the dense pencil up to 1,000 nodes, hydro-krylov above: docs/hydrodynamics.md)",
    )
    p.add_argument(
        "--bead-radius",
        type=positive,
        default=0.5,
        help="bead radius a for --hydrodynamics rpy (length units; eta = zeta / (6 pi a))",
    )


def _hydro_refusals(args) -> None:
    if args.hydrodynamics == "none":
        if getattr(args, "solver", "auto") == "hydro-krylov":
            raise InputError(
                "--solver hydro-krylov is for --hydrodynamics rpy; with a scalar friction use "
                "auto, modal, direct or krylov"
            )
        return
    if getattr(args, "solver", "auto") not in ("auto", "pencil", "hydro-krylov"):
        raise InputError(
            f"--solver {args.solver} supports only scalar friction; with --hydrodynamics rpy "
            "use auto, pencil or hydro-krylov"
        )
    if hasattr(args, "balance") and not args.balance:
        raise InputError("--hydrodynamics rpy needs --balance (a drive with zero net force)")
    if getattr(args, "slowest", None) is not None:
        raise InputError("--slowest is not available with --hydrodynamics rpy (the pencil route gives all modes)")


def cmd_spectra(args) -> int:
    from ..api.tools import compute_spectra_general, will_decompose_densely, write_spectra_csv

    protocol_refusals(args)
    net = _load_network(args)
    hessian = None
    if args.hessian:
        from ..api.lammps import read_hessian_file

        hessian = read_hessian_file(args.hessian, net)
    omega = _omega(args)
    progress = progress_enabled(args)
    _hydro_refusals(args)
    dense = will_decompose_densely(args.solver, net.n_dof, args.rtol, args.hydrodynamics)
    with spinner(f"dense eigen-decomposition ({net.n_dof} dof)", progress and dense):
        spectra = compute_spectra_general(
            net,
            omega,
            protocol=args.protocol,
            hydrodynamics=args.hydrodynamics,
            bead_radius=args.bead_radius,
            drag=args.drag,
            f0=args.f0,
            balance=args.balance,
            solver=args.solver,
            rtol=args.rtol,
            floppy_tol=args.floppy_tol,
            hessian=hessian,
            per_node=args.per_node,
            solvent_viscosity=args.solvent_viscosity or 0.0,
            progress=progress and not dense,
            accept_inaccurate=args.accept_inaccurate,
        )
    prov = _provenance(
        args,
        f0=1.0 if args.f0 is None else args.f0,
        balance=args.balance,
        solvent_viscosity=args.solvent_viscosity or 0.0,
        solver=args.solver,
        rtol=args.rtol,
        hessian=args.hessian or "analytic",
    )
    write_spectra_csv(
        args.out,
        spectra,
        args.network,
        experimental_units=args.experimental_units,
        rtol=args.rtol,
        provenance=prov,
    )
    i = spectra.info
    floppy = (
        f"drive share on floppy modes {i.floppy_force_fraction:.1e}"
        if i.solver == "krylov"
        else f"{i.n_floppy} floppy modes (drive share {i.floppy_force_fraction:.1e})"
    )
    if args.protocol == "affine-solvent":
        say(
            f"{args.out}: {spectra.omega_w.size} frequencies, protocol affine-solvent, solver {i.solver}, "
            f"error estimate {spectra.error_w.max():.1e} of |G*|, G_A = {spectra.G_aff:.6g}, "
            f"G(0) = {spectra.G_static:.6g}, {floppy}"
        )
        return 0
    say(
        f"{args.out}: {spectra.omega_w.size} frequencies, solver {i.solver}, "
        f"error estimate {i.error_estimate:.1e}, {floppy}"
    )
    return 0


def cmd_modes(args) -> int:
    from ..api.tools import compute_modes_general, write_distribution_csv, write_modes_csv

    protocol_refusals(args)
    _hydro_refusals(args)
    net = _load_network(args)
    rpy = args.hydrodynamics != "none"
    which = f"the {args.slowest} slowest" if args.slowest is not None else "all"
    prov = _provenance(
        args,
        modes=which + (", of the pencil (H, Z)" if rpy else ""),
        vectors=not args.no_vectors,
        balance=True if rpy else None,  # the pencil of the balanced drive's friction
    )
    if args.slowest is not None:
        modes, what = _slowest(args, net, prov)
    else:
        with spinner(f"dense eigen-decomposition ({net.n_dof} dof)", progress_enabled(args)):
            modes = compute_modes_general(
                net,
                drag=args.drag,
                vectors=not args.no_vectors,
                floppy_tol=args.floppy_tol,
                protocol=args.protocol,
                hydrodynamics=args.hydrodynamics,
                bead_radius=args.bead_radius,
            )
        what = f"{modes.lambda_a.size} modes, {modes.n_floppy} floppy"
        if args.distribution:
            write_distribution_csv(
                args.distribution,
                modes.distribution(),
                args.network,
                [
                    f"all {modes.lambda_a.size - modes.n_floppy} non-floppy modes, exact (dense decomposition)",
                    f"{modes.n_floppy} floppy modes (tau = inf) left out",
                ],
                prov,
            )
    write_modes_csv(args.out, modes, args.network, protocol=args.protocol, provenance=prov)
    say(f"{args.out}: {what}" + (f"; distribution in {args.distribution}" if args.distribution else ""))
    return 0


def _slowest(args, net, prov):
    """``modes --slowest K``: the K slowest modes (and, with --distribution, the KPM density)."""
    from ..api.tools import compute_slow_modes_with_density, slow_modes_memory_problem, write_distribution_csv
    from ..errors import SolverError

    k = args.slowest
    if not 1 <= k < net.n_dof - 2:
        raise InputError(
            f"--slowest needs 1 <= K < {net.n_dof - 2} (the network has {net.n_dof} degrees of freedom), got {k}"
        )
    problem = slow_modes_memory_problem(k, net.n_dof)
    if problem:
        raise InputError(f"--slowest {k}: {problem}")
    try:
        modes, pm, dens = compute_slow_modes_with_density(
            net,
            k,
            drag=args.drag,
            floppy_tol=args.floppy_tol,
            progress=progress_enabled(args),
            protocol=args.protocol,
            density=bool(args.distribution),
        )
    except SolverError as exc:
        if str(exc).startswith("need 0 < k <"):  # K too large once the floppy modes are counted
            raise InputError(f"--slowest {k}: {exc}") from None
        raise
    if args.distribution:
        write_distribution_csv(
            args.distribution,
            dens.histogram,
            args.network,
            [
                f"all {net.n_dof - pm.n_floppy} non-floppy modes: the {dens.n_exact} slowest exact, the rest by "
                f"the kernel polynomial method ({dens.moments.mu_k.size} moments, "
                f"{dens.moments.n_vectors} random vectors)",
                f"{pm.n_floppy} floppy modes (tau = inf) left out",
            ],
            prov,
        )
    return modes, f"the {pm.n_modes} slowest modes and {pm.n_floppy} floppy"
