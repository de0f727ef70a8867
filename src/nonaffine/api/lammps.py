"""The LAMMPS-facing verbs: minimise, the Hessian by a route (and their cross-validation), the
dynamical matrix as a file, renumbering, the static shear modulus.

Thin wrappers of :mod:`nonaffine.interop` (the command line imports only :mod:`nonaffine.api`).
LAMMPS, ASE and phonopy are optional: they are imported by the function that needs them, so a
missing one is an ``ImportError`` of that call only (:func:`nonaffine.errors.missing_extra`
names the extra to install). Outputs go through a temporary file and a rename: a failed run
leaves nothing behind. Under MPI only rank 0 writes (``rank`` in each result says which).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:  # annotations only: importing this module loads no numpy (nonaffine --help)
    from ..model.network import Network

#: The Hessian routes, "analytic" first: a copy of :data:`nonaffine.interop.routes.ROUTES`, written
#: out so that naming them loads no scipy (tests/test_startup.py checks that the two agree).
HESSIAN_ROUTES: tuple[str, ...] = ("analytic", "lammps", "lammps-colored", "ase", "phonopy")


def check_out_file(path) -> Path:
    """``path`` as the output file of a LAMMPS-facing command: not a folder, in a folder that exists.

    Raises
    ------
    InputError
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p}: is a folder, not an output file")
    if not p.parent.exists():
        raise InputError(f"{p.parent}: no such folder for the output")
    return p


def mpiexec_path() -> str:
    """The ``mpiexec`` of the MPI that LAMMPS uses (the wheel's mpich first); LammpsError if none."""
    from ..interop.lammps.library import find_executable

    return find_executable("mpiexec")


# ------------------------------------------------------------------------------- relax
@dataclass(frozen=True)
class RelaxResult:
    """What :func:`relax_data_file` did.

    Attributes
    ----------
    path : the relaxed data file written (by rank 0)
    report : one line: relaxed energy (from the initial one), force norm, max force, iterations
        (energy in energy units, forces in energy / length); under ``nprocs > 1`` the deck's line
    rank : MPI rank of this process (0 writes and reports)
    """

    path: Path
    report: str
    rank: int = 0


def _coeff_include(coeffs, data: Path, tmp: Path) -> Path | None:
    """The include file LAMMPS reads for ``coeffs`` (None: the data file's own): the
    ``bond_coeff`` / ``angle_coeff`` lines written from the parsed numbers, never the user's
    potentials file itself (docs/interop.md, "What reaches LAMMPS")."""
    if coeffs is None:
        return None
    from ..interop.lammps.coeff_include import write_coefficient_include
    from ..interop.lammps.session import data_file_styles

    return write_coefficient_include(coeffs, tmp / "coeffs.lmp", angle_style=data_file_styles(data)["angle_style"])


def relax_data_file(
    data,
    out,
    *,
    coeffs_file=None,
    bond_coeff=(),
    angle_coeff=(),
    dimension: int | None = None,
    etol: float = 0.0,
    ftol: float = 1e-10,
    maxiter: int = 100000,
    maxeval: int = 1000000,
    nprocs: int = 1,
    writer: str = "nonaffine",
) -> RelaxResult:
    """Minimise the network of the data file ``data`` with LAMMPS and write the relaxed file ``out``.

    ``writer="nonaffine"`` (the default) writes ``out`` from the network as read plus LAMMPS's
    relaxed positions: LAMMPS's ``write_data`` prints coefficients with ``%g`` (6 digits), so a
    network with disordered rest lengths would no longer be force-free after a round trip;
    ``writer="lammps"`` keeps LAMMPS's own file.

    Parameters
    ----------
    data : LAMMPS data file
    out : relaxed data file (written through a temporary folder beside it)
    coeffs_file, bond_coeff, angle_coeff : coefficients for a file without Coeffs sections
        (:func:`nonaffine.api.tools.read_coefficients`)
    dimension : 2 or 3 (None: as read; 2 for ``writer="lammps"``)
    etol, ftol, maxiter, maxeval : LAMMPS ``minimize`` (energy tolerance, force tolerance in
        energy / length, iterations, force evaluations)
    nprocs : MPI ranks (1: in this process; more: inputs/minimize.lmp under mpiexec)

    Returns
    -------
    RelaxResult
    """
    from ..interop.io.lammps_data import read_lammps_data, write_lammps_data
    from ..interop.lammps.session import LammpsSession, box_holding_nodes
    from .tools import read_coefficients

    out = check_out_file(out)
    source, data = data, Path(data)
    if not data.is_file():
        raise InputError(f"{data}: no such data file")
    coeffs = read_coefficients(coeffs_file, bond_coeff=bond_coeff, angle_coeff=angle_coeff)
    # the data file is read (and so checked) on every route, before LAMMPS sees it
    read = read_lammps_data(source, coeffs=coeffs, boundary_tol=None, dimension=dimension)
    dim = read.dimension if writer == "nonaffine" else (dimension or 2)
    net: Network | None = read if writer == "nonaffine" else None  # the writer's network, if ours
    from ..outputs.outputset import work_dir

    with work_dir(out, "relax") as tmp:  # beside the output; a killed run's is removed next time
        include = _coeff_include(coeffs, data, Path(tmp))
        lammps_out = Path(tmp) / "relaxed.data"
        rank = 0
        if nprocs > 1:
            from ..interop.lammps.deck import run_deck
            from ..interop.lammps.paths import deck_path

            v = {
                "data": data.resolve(),
                "out": lammps_out.resolve(),
                "etol": etol,
                "ftol": ftol,
                "maxiter": maxiter,
                "maxeval": maxeval,
                "dim": dim,
            }
            if include is not None:
                v["coeffs"] = include
            res = run_deck(deck_path("minimize.lmp"), v, nprocs=nprocs)
            line = (res.printed("nonaffine: relaxed") or ["nonaffine: (no report)"])[-1]
            report = f"{line.removeprefix('nonaffine: ')} ({nprocs} MPI ranks, {res.seconds:.2f} s)"
            r_nc = read_lammps_data(lammps_out).r_nc if net is not None else None
        else:
            with LammpsSession(data, coeffs=coeffs, dimension=dim) as s:
                e0 = s.energy()
                m = s.minimize(etol=etol, ftol=ftol, maxiter=maxiter, maxeval=maxeval)
                if net is None:
                    s.write_data(lammps_out)
                rank, r_nc = s.rank, m.r_nc
            report = (
                f"relaxed energy {m.energy:.10g} (from {e0:.10g}), force norm "
                f"{m.fnorm:.3e}, max force {m.fmax:.3e}, {m.iterations} iterations"
            )
        if rank == 0:
            if net is not None:
                write_lammps_data(box_holding_nodes(net.with_positions(r_nc)), out)
            else:
                os.replace(lammps_out, out)
    return RelaxResult(out, report, rank)


# ------------------------------------------------------------------------------- Hessians
def hessian_by_route(
    net: Network, route: str, *, data=None, nprocs: int = 1, delta: float | None = None, max_nodes: int | None = None
):
    """The Hessian of ``net`` by one route, and how it was made.

    Parameters
    ----------
    net : Network of N nodes in d dimensions
    route : one of :data:`HESSIAN_ROUTES`
    data : the data file LAMMPS reads itself (None: one is written from ``net``)
    nprocs : MPI ranks of the route (lammps: the dynmat deck; lammps-colored under mpiexec)
    delta : finite-difference displacement (length; None: 1e-5 x the median bond length)
    max_nodes : size limit of the dense routes (0: none; None: the route's default)

    Returns
    -------
    (H, RouteInfo): H the (d N, d N) ``csr_matrix`` in energy / length^2, node order = ascending
    atom ID; RouteInfo with seconds, force calls, MPI rank and ranks, route detail.
    """
    from ..interop.routes import hessian_from_route

    return hessian_from_route(net, route, data=data, nprocs=nprocs, delta=delta, max_nodes=max_nodes)


def save_hessian(path, H) -> None:
    """Save the sparse (n, n) Hessian ``H`` as ``.npz`` (``scipy.sparse.save_npz``), atomically."""
    from ..interop.routes import save_npz_atomic

    save_npz_atomic(path, H)


def read_hessian_file(path, net: Network):
    """The Hessian of ``net`` from a file: a LAMMPS dynamical matrix (binary, text or gzip, mass
    weighting undone with ``net.mass_n``) or a ``.npz`` of :func:`save_hessian`.

    Returns
    -------
    (d N, d N) ``csr_matrix`` in energy / length^2, in the network's node order, symmetrised.

    Raises
    ------
    DynmatError : the file does not fit the network (size, atom IDs, symmetry, values)
    """
    from ..interop.io.lammps_dynmat import load_hessian_file

    return load_hessian_file(path, net)


def crossval(
    net: Network,
    *,
    routes=HESSIAN_ROUTES,
    data=None,
    nprocs: int = 1,
    delta: float | None = None,
    max_nodes: int | None = None,
):
    """Every route in ``routes`` against ``analytic`` (relative max-norm error of H).

    Parameters
    ----------
    net, data, nprocs, delta : as in :func:`hessian_by_route`
    routes : route names (an unknown one is an InputError)
    max_nodes : size limit of the dense routes lammps, ase and phonopy (0: none; None: their defaults)

    Returns
    -------
    Crossval: ``rows`` (route, status PASS / FAIL / skipped / error, error, note), ``n_compared``,
    ``rank``, ``format()`` the table.
    """
    from ..interop.routes import crossval as _crossval

    limits = None
    if max_nodes is not None:
        limits = {r: (max_nodes or None) for r in ("lammps", "ase", "phonopy")}
    return _crossval(net, routes=tuple(routes), data=data, nprocs=nprocs, delta=delta, max_nodes=limits)


# ------------------------------------------------------------------------ renumber, static shear
def renumber(source, out) -> Network:
    """Write the data file ``source`` to ``out`` with atom IDs 1..N (the k-th smallest ID becomes
    k), nothing else changed, atomically.

    LAMMPS ``dynamical_matrix`` run on the result gives a matrix that :func:`read_hessian_file`
    reads for the same atoms, in the same order.

    Returns
    -------
    The network of ``source`` as read (its ``atom_id_n`` the IDs before renumbering).

    Raises
    ------
    InputError : ``out`` is a folder, in no folder, or the input itself
    """
    from ..interop.io.lammps_data import read_lammps_data
    from ..interop.lammps.renumber import renumber_data_file
    from ..util.atomic import atomic_path

    out = check_out_file(out)
    src = Path(source)
    net = read_lammps_data(src)  # a file that does not read is refused before anything is written
    if out.exists() and out.resolve() == src.resolve():
        raise InputError(f"{out}: is the input file; choose another name for the output")
    with atomic_path(out) as tmp:
        renumber_data_file(src, tmp, net.atom_id_n)
    return net


def static_shear(data, *, strain: float = 1e-5, ftol: float = 1e-15, nprocs: int = 1):
    """LAMMPS's static shear modulus of a fully periodic network beside G(0) of the
    affine-solvent protocol (inputs/static_shear.lmp: change_box xy, minimize, the xy virial
    stress at +-strain; :func:`nonaffine.interop.lammps.static_shear.static_shear`).

    Parameters
    ----------
    data : LAMMPS data file with an ``xy xz yz`` line
    strain : the +- strain of the central difference (dimensionless)
    ftol : LAMMPS minimize force tolerance (energy / length)
    nprocs : MPI ranks for the deck

    Returns
    -------
    StaticShearResult (``summary()``: both moduli, in modulus units)
    """
    from ..interop.lammps.static_shear import static_shear as _static_shear

    return _static_shear(Path(data), strain=strain, ftol=ftol, nprocs=nprocs)
