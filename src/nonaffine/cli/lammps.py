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
    from ..interop.routes import ROUTES

    r = add_command(subparsers, "relax", help="minimise a network with LAMMPS -> relaxed data file",
                    func=cmd_relax, example="nonaffine relax net.data --out relaxed.data --np 2")
    add_data_file_args(r)
    r.add_argument("--out", required=True, help="relaxed LAMMPS data file (LAMMPS write_data)")
    r.add_argument("--etol", type=finite, default=0.0, help="minimize etol")
    r.add_argument("--ftol", type=finite, default=1e-10, help="minimize ftol")
    r.add_argument("--maxiter", type=count, default=100000, help="minimize maxiter")
    r.add_argument("--maxeval", type=count, default=1000000, help="minimize maxeval")
    r.add_argument("--np", type=count, default=1, dest="nprocs",
                   help="MPI ranks: run inputs/minimize.lmp under mpiexec (1: in-process)")
    r.add_argument("--writer", choices=("nonaffine", "lammps"), default="nonaffine",
                   help="who writes the relaxed file: nonaffine (full-precision coefficients) "
                        "or LAMMPS write_data (coefficients with 6 digits)")

    h = add_command(subparsers, "hessian", help="the Hessian by one route -> scipy.sparse .npz",
                    func=cmd_hessian, example="nonaffine hessian net.data --source lammps-colored --out H.npz")
    add_data_file_args(h)
    h.add_argument("--boundary-tol", type=finite, help="boundary height tolerance (reader)")
    h.add_argument("--source", choices=ROUTES, default="analytic", help="Hessian route")
    h.add_argument("--out", required=True, help="output .npz (scipy.sparse.save_npz)")
    h.add_argument("--delta", type=positive,
                   help="finite-difference displacement (default 1e-5 x median bond length)")
    h.add_argument("--np", type=count, default=1, dest="nprocs",
                   help="MPI ranks for lammps (the dynmat deck) or lammps-colored")
    h.add_argument("--max-nodes", type=integer(), help="size limit of the dense routes (0: none)")

    c = add_command(subparsers, "crossval", help="every Hessian route against analytic: a table",
                    func=cmd_crossval, example="nonaffine crossval net.data --routes analytic,lammps,ase")
    add_data_file_args(c)
    c.add_argument("--boundary-tol", type=finite, help="boundary height tolerance (reader)")
    c.add_argument("--routes", default=",".join(ROUTES), help="comma-separated routes")
    c.add_argument("--delta", type=positive,
                   help="finite-difference displacement (default 1e-5 x median bond length)")
    c.add_argument("--np", type=count, default=1, dest="nprocs",
                   help="MPI ranks for the lammps route's deck")
    c.add_argument("--max-nodes", type=integer(), help="size limit of the dense routes (0: none)")

    n = add_command(subparsers, "renumber",
                    help="atom IDs 1..N in ascending order (for matrices LAMMPS indexes by ID)",
                    func=cmd_renumber, example="nonaffine renumber pruned.data --out renumbered.data")
    n.add_argument("network", help="LAMMPS data file of the network")
    n.add_argument("--out", required=True, help="the renumbered data file")

    g = add_command(subparsers, "static-shear",
                    help="LAMMPS's static shear modulus of a periodic network beside nonaffine's G(0)",
                    func=cmd_static_shear,
                    example="nonaffine static-shear periodic.data")
    g.add_argument("network", help="LAMMPS data file of a fully periodic network (with an xy xz yz line)")
    g.add_argument("--strain", type=positive, default=1e-5, help="the +- strain of the central difference")
    g.add_argument("--ftol", type=positive, default=1e-15, help="LAMMPS minimize force tolerance")
    g.add_argument("--np", type=count, default=1, dest="nprocs", help="MPI ranks for the deck")


# ------------------------------------------------------------------------------- helpers
def _load(args):
    """(network, data file for LAMMPS): LAMMPS reads the user's file itself unless the
    coefficients come from options (then a data file is written from the network)."""
    from ..interop.io.lammps_data import read_lammps_data

    coeffs = coefficients_from_args(args)
    net = read_lammps_data(args.network, coeffs=coeffs,
                           boundary_tol=getattr(args, "boundary_tol", None),
                           dimension=getattr(args, "dimension", None))
    return net, (Path(args.network) if coeffs is None else None)


def _coeff_include(args, tmp: Path) -> Path | None:
    """A LAMMPS include file for the coefficient options (LAMMPS reads the data file itself)."""
    if args.coeffs:
        p = Path(args.coeffs)
        if not p.is_file():
            raise InputError(f"{p}: no such coefficients file")
        return p.resolve()
    if not (args.bond_coeff or args.angle_coeff):
        return None
    from ..interop.io.lammps_data import format_coefficients, parse_coeff_options

    text = format_coefficients(parse_coeff_options(args.bond_coeff, args.angle_coeff))
    # coefficient lines only: re-issuing angle_style would drop the file's angle coefficients
    lines = [ln for ln in text.splitlines() if ln.split()[:1] in (["bond_coeff"], ["angle_coeff"])]
    p = tmp / "coeffs.lmp"
    p.write_text("\n".join(lines) + "\n")
    return p


def _say(text: str, rank: int = 0) -> None:
    if rank == 0:
        print(text, flush=True)


def _check_out(path) -> Path:
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p}: is a folder, not an output file")
    if not p.parent.exists():
        raise InputError(f"{p.parent}: no such folder for the output")
    return p


# ------------------------------------------------------------------------------- relax
def cmd_relax(args) -> int:
    """Minimise ``args.network`` with LAMMPS; write ``args.out``; report energy and force norm.

    The relaxed file is written by nonaffine's writer (``--writer nonaffine``, the default) from
    the network as read plus LAMMPS's relaxed positions: LAMMPS's ``write_data`` prints bond
    and angle coefficients with ``%g`` (6 significant digits), so a network with disordered
    rest lengths would no longer be force-free after a round trip. ``--writer lammps`` keeps
    LAMMPS's own file.
    """
    from ..interop.io.lammps_data import read_lammps_data, write_lammps_data
    from ..interop.lammps.session import LammpsSession, box_holding_nodes

    out = _check_out(args.out)
    data = Path(args.network)
    if not data.is_file():
        raise InputError(f"{data}: no such data file")
    net = None
    if args.writer == "nonaffine":
        net, _ = _load(args)
    dim = net.dimension if net is not None else (getattr(args, "dimension", None) or 2)
    from ..outputs.outputset import work_dir

    with work_dir(out, "relax") as tmp:  # beside the output; a killed run's is removed next time
        coeffs = _coeff_include(args, Path(tmp))
        lammps_out = Path(tmp) / "relaxed.data"
        rank = 0
        if args.nprocs > 1:
            from ..interop.lammps.deck import run_deck
            from ..interop.lammps.paths import deck_path

            v = {"data": data.resolve(), "out": lammps_out.resolve(), "etol": args.etol,
                 "ftol": args.ftol, "maxiter": args.maxiter, "maxeval": args.maxeval, "dim": dim}
            if coeffs is not None:
                v["coeffs"] = coeffs
            res = run_deck(deck_path("minimize.lmp"), v, nprocs=args.nprocs)
            line = (res.printed("nonaffine: relaxed") or ["nonaffine: (no report)"])[-1]
            report = (f"{line.removeprefix('nonaffine: ')} ({args.nprocs} MPI ranks, "
                      f"{res.seconds:.2f} s)")
            r_nc = read_lammps_data(lammps_out).r_nc if net is not None else None
        else:
            with LammpsSession(data, coeffs=coeffs, dimension=dim) as s:
                e0 = s.energy()
                m = s.minimize(etol=args.etol, ftol=args.ftol, maxiter=args.maxiter,
                               maxeval=args.maxeval)
                if net is None:
                    s.write_data(lammps_out)
                rank, r_nc = s.rank, m.r_nc
            report = (f"relaxed energy {m.energy:.10g} (from {e0:.10g}), force norm "
                      f"{m.fnorm:.3e}, max force {m.fmax:.3e}, {m.iterations} iterations")
        if rank == 0:
            if net is not None:
                write_lammps_data(box_holding_nodes(net.with_positions(r_nc)), out)
            else:
                os.replace(lammps_out, out)
        _say(f"{out}: {report}", rank)
    return 0


# ------------------------------------------------------------------------------- hessian
def _relaunch_mpi(args, argv_tail: list[str]) -> int:
    """Run ``nonaffine <argv_tail>`` under ``mpiexec -n args.nprocs`` and pass on its report."""
    from ..interop.lammps.library import find_executable

    cmd = [find_executable("mpiexec"), "-n", str(args.nprocs), sys.executable, "-m",
           "nonaffine.cli", *argv_tail]
    env = dict(os.environ, NONAFFINE_MPI_CHILD="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        errs = [ln.removeprefix("nonaffine: error: ") for ln in proc.stderr.splitlines()
                if ln.startswith("nonaffine: error: ")]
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
    from ..interop.routes import hessian_from_route, save_npz_atomic

    out = _check_out(args.out)
    if args.nprocs > 1 and args.source in ("ase", "phonopy", "analytic"):
        raise InputError(f"--np: the {args.source} route runs on one process")
    if args.nprocs > 1 and args.source == "lammps-colored" and not os.environ.get(
            "NONAFFINE_MPI_CHILD"):
        if not Path(args.network).is_file():
            raise InputError(f"{args.network}: no such data file")
        return _relaunch_mpi(args, _hessian_argv(args))
    net, data = _load(args)
    nprocs = args.nprocs if args.source == "lammps" else 1
    with spinner(f"Hessian by the {args.source} route", progress_enabled(args) and args.source != "analytic"):
        H, info = hessian_from_route(net, args.source, data=data, nprocs=nprocs, delta=args.delta,
                                     max_nodes=args.max_nodes)
    if info.rank == 0:
        save_npz_atomic(out, H)
    extra = ""
    if info.n_force_calls is not None:
        extra = f", {info.n_force_calls} force evaluations"
    colours = getattr(info.detail, "n_colours", None)
    if colours is not None:
        extra += f" ({colours} colours)"
    ranks = max(info.nprocs, nprocs)
    _say(f"{out}: {H.shape[0]} x {H.shape[1]} Hessian, {H.nnz} non-zeros, route {args.source}"
         f"{extra}, {info.seconds:.2f} s" + (f" on {ranks} MPI ranks" if ranks > 1 else ""),
         info.rank)
    return 0


# ------------------------------------------------------------------------------- crossval
def cmd_crossval(args) -> int:
    """Print the cross-validation table; exit 1 if any route exceeds its tolerance or fails,
    or if no route was compared with analytic at all (all skipped: a pass would be empty)."""
    from ..interop.routes import ROUTES, crossval

    routes = [r.strip() for r in args.routes.split(",") if r.strip()]
    bad = [r for r in routes if r not in ROUTES]
    if bad or not routes:
        raise InputError(f"--routes: unknown route(s) {', '.join(bad) or '(none)'} "
                         f"(choose from {', '.join(ROUTES)})")
    net, data = _load(args)
    limits = None
    if args.max_nodes is not None:
        limits = {r: (args.max_nodes or None) for r in ("lammps", "ase", "phonopy")}
    with spinner(f"Hessian routes {', '.join(routes)}", progress_enabled(args)):
        cv = crossval(net, routes=tuple(routes), data=data, nprocs=args.nprocs, delta=args.delta,
                      max_nodes=limits)
    _say(f"{args.network}: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} "
         f"triplets; Hessian routes against analytic (relative max-norm error)", cv.rank)
    _say(cv.format(), cv.rank)
    failed = [r.route for r in cv.rows if r.status in ("FAIL", "error")]
    if failed:
        _say(f"crossval: FAILED: {', '.join(failed)}", cv.rank)
    elif cv.n_compared == 0:  # every route other than analytic was skipped or not asked for
        _say("crossval: FAILED: nothing was compared with the analytic Hessian (every other "
             "route was skipped or not asked for)", cv.rank)
        return 1
    else:
        _say("crossval: all routes agree", cv.rank)
    return 0 if not failed else 1


# ------------------------------------------------------------------------------- renumber
def cmd_renumber(args) -> int:
    """Write the data file with atom IDs 1..N (the k-th smallest ID becomes k), nothing else
    changed: LAMMPS ``dynamical_matrix`` run on the result (``inputs/dynmat.lmp``) gives a
    matrix that ``spectra OUT --hessian`` reads for the same atoms, in the same order."""
    from ..util.atomic import atomic_path
    from ..interop.io.lammps_data import read_lammps_data
    from ..interop.lammps.renumber import renumber_data_file

    out = _check_out(args.out)
    src = Path(args.network)
    net = read_lammps_data(src)  # a file that does not read is refused before anything is written
    if out.exists() and out.resolve() == src.resolve():
        raise InputError(f"{out}: is the input file; choose another name for the output")
    with atomic_path(out) as tmp:
        renumber_data_file(src, tmp, net.atom_id_n)
    ids = net.atom_id_n
    _say(f"{out}: {net.n_nodes} atoms, IDs {ids.min()}..{ids.max()} renumbered 1..{net.n_nodes}")
    return 0


def cmd_static_shear(args) -> int:
    """Shear the periodic box in LAMMPS (inputs/static_shear.lmp: change_box xy, minimize, the
    xy virial stress at +-strain) and print its modulus beside G(0) of the affine-solvent
    protocol (docs/bulk.md)."""
    from ..interop.lammps.static_shear import static_shear

    res = static_shear(Path(args.network), strain=args.strain, ftol=args.ftol, nprocs=args.nprocs)
    print(res.summary())
    return 0
