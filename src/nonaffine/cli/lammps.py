"""``relax``, ``hessian``, ``crossval`` and ``renumber``: LAMMPS and the Hessian routes.

Each command function takes the parsed arguments and returns an exit status; bad input raises
:class:`~nonaffine.errors.InputError` and LAMMPS failures :class:`~nonaffine.errors.LammpsError`
(the command line prints them on one line and exits with status 2). Outputs are written to a
temporary file and renamed, so a failed run leaves nothing behind. Their reports and tables are
the commands' results: on stdout. Under MPI (``mpiexec -n P nonaffine ...``) only rank 0 writes
and prints.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ..errors import InputError, LammpsError
from .common import add_command, add_data_file_args, coefficients_from_args, progress_enabled, spinner
from .numbers import count, finite, integer, positive


def register(subparsers) -> None:
    """Register ``relax``, ``hessian``, ``crossval`` and ``renumber``."""
    from ..api.lammps import HESSIAN_ROUTES as ROUTES

    r = add_command(
        subparsers,
        "relax",
        help="minimise a network with LAMMPS -> relaxed data file",
        func=cmd_relax,
        example="nonaffine relax net.data --out relaxed.data --np 2",
    )
    add_data_file_args(r)
    r.add_argument("-o", "--out", required=True, help="relaxed LAMMPS data file (LAMMPS write_data)")
    r.add_argument("--etol", type=finite, default=0.0, help="minimize etol")
    r.add_argument("--ftol", type=finite, default=1e-10, help="minimize ftol")
    r.add_argument("--maxiter", type=count, default=100000, help="minimize maxiter")
    r.add_argument("--maxeval", type=count, default=1000000, help="minimize maxeval")
    r.add_argument(
        "--np",
        type=count,
        default=1,
        dest="nprocs",
        help="MPI ranks: run inputs/minimize.lmp under mpiexec (1: in-process)",
    )
    r.add_argument(
        "--writer",
        choices=("nonaffine", "lammps"),
        default="nonaffine",
        help="who writes the relaxed file: nonaffine (full-precision coefficients) "
        "or LAMMPS write_data (coefficients with 6 digits)",
    )

    h = add_command(
        subparsers,
        "hessian",
        help="the Hessian by one route -> scipy.sparse .npz",
        func=cmd_hessian,
        example="nonaffine hessian net.data --source lammps-colored --out H.npz",
    )
    add_data_file_args(h)
    h.add_argument(
        "--boundary-tol",
        type=finite,
        help="boundary height tolerance (reader; default: 1e-3 of the median bond length)",
    )
    h.add_argument("--source", choices=ROUTES, default="analytic", help="Hessian route")
    h.add_argument("-o", "--out", required=True, help="output .npz (scipy.sparse.save_npz)")
    h.add_argument("--delta", type=positive, help="finite-difference displacement (default 1e-5 x median bond length)")
    h.add_argument(
        "--np", type=count, default=1, dest="nprocs", help="MPI ranks for lammps (the dynmat deck) or lammps-colored"
    )
    h.add_argument(
        "--max-nodes", type=integer(), help="size limit of the dense routes (0: none; default: each route's own)"
    )

    c = add_command(
        subparsers,
        "crossval",
        help="every Hessian route against analytic: a table",
        func=cmd_crossval,
        example="nonaffine crossval net.data --routes analytic,lammps,ase",
    )
    add_data_file_args(c)
    c.add_argument(
        "--boundary-tol",
        type=finite,
        help="boundary height tolerance (reader; default: 1e-3 of the median bond length)",
    )
    c.add_argument("--routes", default=",".join(ROUTES), help="comma-separated routes")
    c.add_argument("--delta", type=positive, help="finite-difference displacement (default 1e-5 x median bond length)")
    c.add_argument("--np", type=count, default=1, dest="nprocs", help="MPI ranks for the lammps route's deck")
    c.add_argument(
        "--max-nodes", type=integer(), help="size limit of the dense routes (0: none; default: each route's own)"
    )

    n = add_command(
        subparsers,
        "renumber",
        help="atom IDs 1..N in ascending order (for matrices LAMMPS indexes by ID)",
        func=cmd_renumber,
        example="nonaffine renumber pruned.data --out renumbered.data",
    )
    n.add_argument("network", help="LAMMPS data file of the network")
    n.add_argument("-o", "--out", required=True, help="the renumbered data file")

    g = add_command(
        subparsers,
        "static-shear",
        help="LAMMPS's static shear modulus of a periodic network beside nonaffine's G(0)",
        func=cmd_static_shear,
        example="nonaffine static-shear periodic.data",
    )
    g.add_argument("network", help="LAMMPS data file of a fully periodic network (with an xy xz yz line)")
    g.add_argument("--strain", type=positive, default=1e-5, help="the +- strain of the central difference")
    g.add_argument("--ftol", type=positive, default=1e-15, help="LAMMPS minimize force tolerance")
    g.add_argument("--np", type=count, default=1, dest="nprocs", help="MPI ranks for the deck")


# ------------------------------------------------------------------------------- helpers
def _load(args):
    """(network, data file for LAMMPS): LAMMPS reads the user's file itself unless the
    coefficients come from options (then a data file is written from the network)."""
    from ..api.tools import read_network_file

    coeffs = coefficients_from_args(args)
    net = read_network_file(
        args.network,
        coeffs=coeffs,
        boundary_tol=getattr(args, "boundary_tol", None),
        dimension=getattr(args, "dimension", None),
    )
    return net, (Path(args.network) if coeffs is None else None)


def _say(text: str, rank: int = 0) -> None:
    if rank == 0:
        print(text, flush=True)


# ------------------------------------------------------------------------------- relax
def cmd_relax(args) -> int:
    """Minimise ``args.network`` with LAMMPS; write ``args.out``; report energy and force norm
    (:func:`nonaffine.api.lammps.relax_data_file`: ``--writer nonaffine``, the default, keeps
    full-precision coefficients; ``--writer lammps`` LAMMPS's own file)."""
    from ..api.lammps import relax_data_file

    res = relax_data_file(
        args.network,
        args.out,
        coeffs_file=args.coeffs,
        bond_coeff=args.bond_coeff,
        angle_coeff=args.angle_coeff,
        dimension=getattr(args, "dimension", None),
        etol=args.etol,
        ftol=args.ftol,
        maxiter=args.maxiter,
        maxeval=args.maxeval,
        nprocs=args.nprocs,
        writer=args.writer,
    )
    _say(f"{res.path}: {res.report}", res.rank)
    return 0


# ------------------------------------------------------------------------------- hessian
def _relaunch_mpi(args, argv_tail: list[str]) -> int:
    """Run ``nonaffine <argv_tail>`` under ``mpiexec -n args.nprocs`` and pass on its report."""
    from ..api.lammps import mpiexec_path

    cmd = [mpiexec_path(), "-n", str(args.nprocs), sys.executable, "-m", "nonaffine.cli", *argv_tail]
    env = dict(os.environ, NONAFFINE_MPI_CHILD="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        errs = [
            ln.removeprefix("nonaffine: error: ")
            for ln in proc.stderr.splitlines()
            if ln.startswith("nonaffine: error: ")
        ]
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise LammpsError(f"under mpiexec -n {args.nprocs}: {errs[0] if errs else last}")
    sys.stdout.write(proc.stdout)
    return 0


def _hessian_argv(args) -> list[str]:
    tail = ["hessian", str(args.network), "--source", args.source, "--out", str(args.out)]
    if args.coeffs:
        tail += ["--coeffs", args.coeffs]
    for b in args.bond_coeff:
        tail += ["--bond-coeff", b]
    for a in args.angle_coeff:
        tail += ["--angle-coeff", a]
    if args.boundary_tol is not None:
        tail += ["--boundary-tol", repr(args.boundary_tol)]
    if getattr(args, "dimension", None) is not None:
        tail += ["--dimension", str(args.dimension)]
    if args.delta is not None:
        tail += ["--delta", repr(args.delta)]
    if args.max_nodes is not None:
        tail += ["--max-nodes", str(args.max_nodes)]
    return tail


def cmd_hessian(args) -> int:
    """Compute the Hessian by ``args.source`` and save it as ``.npz``."""
    from ..api.lammps import check_out_file, hessian_by_route, save_hessian

    out = check_out_file(args.out)
    if args.nprocs > 1 and args.source in ("ase", "phonopy", "analytic"):
        raise InputError(f"--np: the {args.source} route runs on one process")
    if args.nprocs > 1 and args.source == "lammps-colored" and not os.environ.get("NONAFFINE_MPI_CHILD"):
        if not Path(args.network).is_file():
            raise InputError(f"{args.network}: no such data file")
        return _relaunch_mpi(args, _hessian_argv(args))
    net, data = _load(args)
    nprocs = args.nprocs if args.source == "lammps" else 1
    with spinner(f"Hessian by the {args.source} route", progress_enabled(args) and args.source != "analytic"):
        H, info = hessian_by_route(
            net, args.source, data=data, nprocs=nprocs, delta=args.delta, max_nodes=args.max_nodes
        )
    if info.rank == 0:
        save_hessian(out, H)
    extra = ""
    if info.n_force_calls is not None:
        extra = f", {info.n_force_calls} force evaluations"
    colours = getattr(info.detail, "n_colours", None)
    if colours is not None:
        extra += f" ({colours} colours)"
    ranks = max(info.nprocs, nprocs)
    _say(
        f"{out}: {H.shape[0]} x {H.shape[1]} Hessian, {H.nnz} non-zeros, route {args.source}"
        f"{extra}, {info.seconds:.2f} s" + (f" on {ranks} MPI ranks" if ranks > 1 else ""),
        info.rank,
    )
    return 0


# ------------------------------------------------------------------------------- crossval
def cmd_crossval(args) -> int:
    """Print the cross-validation table; exit 1 if any route exceeds its tolerance or fails,
    or if no route was compared with analytic at all (all skipped: a pass would be empty)."""
    from ..api.lammps import HESSIAN_ROUTES as ROUTES
    from ..api.lammps import crossval

    routes = [r.strip() for r in args.routes.split(",") if r.strip()]
    bad = [r for r in routes if r not in ROUTES]
    if bad or not routes:
        raise InputError(f"--routes: unknown route(s) {', '.join(bad) or '(none)'} (choose from {', '.join(ROUTES)})")
    net, data = _load(args)
    with spinner(f"Hessian routes {', '.join(routes)}", progress_enabled(args)):
        cv = crossval(net, routes=routes, data=data, nprocs=args.nprocs, delta=args.delta, max_nodes=args.max_nodes)
    _say(
        f"{args.network}: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} "
        f"triplets; Hessian routes against analytic (relative max-norm error)",
        cv.rank,
    )
    _say(cv.format(), cv.rank)
    failed = [r.route for r in cv.rows if r.status in ("FAIL", "error")]
    if failed:
        _say(f"crossval: FAILED: {', '.join(failed)}", cv.rank)
    elif cv.n_compared == 0:  # every route other than analytic was skipped or not asked for
        _say(
            "crossval: FAILED: nothing was compared with the analytic Hessian (every other "
            "route was skipped or not asked for)",
            cv.rank,
        )
        return 1
    else:
        _say("crossval: all routes agree", cv.rank)
    return 0 if not failed else 1


# ------------------------------------------------------------------------------- renumber
def cmd_renumber(args) -> int:
    """Write the data file with atom IDs 1..N (the k-th smallest ID becomes k), nothing else
    changed: LAMMPS ``dynamical_matrix`` run on the result (``inputs/dynmat.lmp``) gives a
    matrix that ``spectra OUT --hessian`` reads for the same atoms, in the same order."""
    from ..api.lammps import renumber

    out = Path(args.out)
    net = renumber(args.network, out)  # refused before anything is written if it does not read
    ids = net.atom_id_n
    _say(f"{out}: {net.n_nodes} atoms, IDs {ids.min()}..{ids.max()} renumbered 1..{net.n_nodes}")
    return 0


def cmd_static_shear(args) -> int:
    """Shear the periodic box in LAMMPS (inputs/static_shear.lmp: change_box xy, minimize, the
    xy virial stress at +-strain) and print its modulus beside G(0) of the affine-solvent
    protocol (docs/bulk.md)."""
    from ..api.lammps import static_shear

    res = static_shear(args.network, strain=args.strain, ftol=args.ftol, nprocs=args.nprocs)
    print(res.summary())
    return 0
