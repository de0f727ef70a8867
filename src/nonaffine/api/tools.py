"""The verbs the command line needs around the response: files in and out, checks before a run,
the response under any protocol and friction, generators, scenes.

Each function is a thin wrapper of a lower layer (the command line imports only
:mod:`nonaffine.api`, :mod:`nonaffine.errors` and itself: tests/test_layers.py). Imports of the
layers below are made inside the functions: ``nonaffine --help`` loads none of the numerics, and
a missing optional dependency is an ``ImportError`` of the command that needs it only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from ..util.strict_numbers import strict_float, strict_int  # noqa: F401  (the options' number syntax)

if TYPE_CHECKING:  # annotations only: importing this module loads no numpy (nonaffine --help)
    from ..model.network import Network


def __getattr__(name: str):
    """``__version__`` on first use (importlib.metadata costs ~70 ms: only ``--version`` pays it)."""
    if name == "__version__":
        from ..util.version import __version__

        return __version__
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: The response routes ``solver=`` accepts, "auto" first: a copy of the keys of
#: :data:`nonaffine.solvers.SOLVERS`, written out so that naming them loads no solver
#: (tests/test_startup.py checks that the two agree).
SOLVER_NAMES: tuple[str, ...] = ("auto", "modal", "direct", "krylov", "pencil", "hydro-krylov")

#: The peptide model's Monte Carlo kernels (default first) and smallest lattice side, copied from
#: :mod:`nonaffine.model.generators.peptide_lattice` (which needs numpy; tests/test_startup.py
#: checks the copy).
PEPTIDE_KERNELS: tuple[str, ...] = ("rejection-free", "metropolis")
PEPTIDE_MIN_SIZE = 3


# ---------------------------------------------------------------------- names for the options
def solver_names() -> tuple[str, ...]:
    """The response routes ``solver=`` accepts, "auto" first (:data:`nonaffine.solvers.SOLVERS`).

    Returns
    -------
    tuple of str, e.g. ``("auto", "modal", "direct", "krylov", "pencil", "hydro-krylov")``.
    """
    return SOLVER_NAMES


class PeptideChoices(NamedTuple):
    """The Monte Carlo kernels of the peptide model and its smallest lattice side."""

    kernels: tuple[str, ...]
    default_kernel: str
    min_size: int


def peptide_choices() -> PeptideChoices:
    """The peptide model's kernel names, its default kernel and its smallest lattice side L
    (:mod:`nonaffine.model.generators.peptide_lattice`; no numpy or numba loaded)."""
    return PeptideChoices(PEPTIDE_KERNELS, PEPTIDE_KERNELS[0], PEPTIDE_MIN_SIZE)


def will_decompose_densely(solver: str, n_dof: int, rtol: float, hydrodynamics: str = "none") -> bool:
    """Whether a spectra computation will make a dense eigen-decomposition (a step without
    progress of its own: the command line shows a spinner for it).

    Parameters
    ----------
    solver : route name or "auto" (:func:`solver_names`)
    n_dof : degrees of freedom of the network (d N)
    rtol : requested relative accuracy of G' and G''
    hydrodynamics : "none" (scalar friction) or "rpy" (the dense pencil when ``solver="pencil"``)
    """
    from ..errors import InputError

    try:
        from ..solvers import choose_solver

        modal = choose_solver(solver, n_dof, rtol=rtol) == "modal"
    except (ImportError, ValueError, InputError):  # hydro-krylov: no scalar route
        modal = solver == "modal"
    return modal or (hydrodynamics != "none" and solver == "pencil")


# --------------------------------------------------------------------- checks before any work
def set_blas_threads(n: int | None) -> None:
    """BLAS threads for every stage (``None``: back to the per-stage defaults of
    :mod:`nonaffine.util.threads`)."""
    from ..util.threads import set_blas_threads as _set

    _set(n)


def check_output_paths(inputs=(), outputs=(), dirs=()) -> None:
    """Refuse output paths that cannot be written, before any work (InputError, one line).

    Parameters
    ----------
    inputs : paths read by the command (None entries ignored): an output may not be one of them
    outputs : output files (None entries ignored)
    dirs : output folders (None entries ignored)

    Raises
    ------
    InputError : an empty name, a folder given as a file, a missing or unwritable folder, a path
        under /proc, /sys or /dev, a non-regular file, an output that is an input, two outputs on
        one file (:func:`nonaffine.outputs.outputset.check_output_paths`).
    """
    from ..outputs.outputset import check_output_paths as _check

    _check(inputs=inputs, outputs=outputs, dirs=dirs)


def frequencies_memory_problem(n: int) -> str | None:
    """Why ``n`` frequencies cannot fit in this machine's memory, or None if they can."""
    from ..util.limits import frequencies_bytes, memory_problem

    return memory_problem(frequencies_bytes(n), f"{n} frequencies")


def lattice_memory_problem(n_nodes: float, what: str) -> str | None:
    """Why a lattice of ``n_nodes`` nodes (described as ``what`` in the message) cannot fit in
    this machine's memory, or None if it can."""
    from ..util.limits import lattice_bytes, memory_problem

    return memory_problem(lattice_bytes(n_nodes), what)


def slow_modes_memory_problem(k: int, n_dof: int) -> str | None:
    """Why ``k`` mode vectors of ``n_dof`` entries (float64) cannot fit in this machine's memory,
    or None if they can."""
    from ..util.limits import memory_problem, slow_modes_bytes

    return memory_problem(slow_modes_bytes(k, n_dof), f"{k} mode vectors of {n_dof} dof")


# ------------------------------------------------------------------------------- files in
def read_coefficients(path=None, *, bond_coeff=(), angle_coeff=()):
    """Bond and angle coefficients for data files without Coeffs sections, or None.

    Parameters
    ----------
    path : a LAMMPS potentials / include file (``bond_coeff`` / ``angle_coeff`` lines), or None
    bond_coeff : lines 'TYPE K R0' (bond_style harmonic), used when ``path`` is None
    angle_coeff : lines 'TYPE K' (angle_style cosine), used when ``path`` is None

    Returns
    -------
    Coefficients, or None when neither a file nor a line is given (the data file's own are used).
    """
    from ..errors import InputError
    from ..interop.io.lammps_data import parse_coeff_options
    from ..interop.io.lammps_data import read_coefficients as _read

    if path and (bond_coeff or angle_coeff):
        raise InputError(
            f"{path}: coefficients come from a potentials file or from bond_coeff / angle_coeff "
            "lines (--coeffs or --bond-coeff / --angle-coeff), not both"
        )
    if path:
        return _read(path)
    if bond_coeff or angle_coeff:
        return parse_coeff_options(list(bond_coeff), list(angle_coeff))
    return None


def read_network_file(
    path, *, coeffs=None, boundary_tol: float | None = None, dimension: int | None = None, periodic: bool = False
) -> Network:
    """A network from a LAMMPS data file.

    Parameters
    ----------
    path : the data file
    coeffs : Coefficients (:func:`read_coefficients`) for a file without Coeffs sections
    boundary_tol : boundary nodes lie within this distance (length units) of the largest /
        smallest y (None: 1e-3 of the median bond length)
    dimension : 2 or 3 (None: 3 when the nodes' z extent exceeds 1e-9 of the x box length)
    periodic : read it as fully periodic (box_y and tilt, for the affine-solvent protocol); a
        network that does not span the cell in every direction is then refused (NetworkError)
    """
    from ..interop.io.lammps_data import read_lammps_data

    if periodic:
        from ..physics.bulk import check_spans

        net = read_lammps_data(path, coeffs=coeffs, boundary_tol=boundary_tol, dimension=dimension, periodic=True)
        check_spans(net)  # a strip file read as periodic is refused
        return net
    return read_lammps_data(path, coeffs=coeffs, boundary_tol=boundary_tol, dimension=dimension)


# ------------------------------------------------------------------------------ files out
def write_network_file(net: Network, path) -> None:
    """Write ``net`` as a LAMMPS data file (full-precision coefficients; atomically)."""
    from ..interop.io.lammps_data import write_lammps_data

    write_lammps_data(net, path)


def response_provenance(**options):
    """A command's provenance: every option that changes a number, for the writers below
    (:func:`nonaffine.outputs.provenance.provenance_of`; keys that do not apply are left out)."""
    from ..outputs.provenance import provenance_of

    return provenance_of(**options)


def describe_output_file(path) -> list[str]:
    """``nonaffine info FILE``: the provenance lines of a CSV or results.h5 this tool wrote
    (:func:`nonaffine.outputs.provenance.describe`; InputError, one line, for any other file)."""
    from ..outputs.provenance import describe

    return describe(path)


def default_scene_text() -> str:
    """The embedded default scene of ``nonaffine run`` as TOML (``nonaffine scene show``)."""
    from ..pipeline.scene import load_scene

    return load_scene().text


def scene_keys_text() -> str:
    """Every scene key, type, default, units, meaning (:mod:`nonaffine.pipeline.scene_keys`)."""
    from ..pipeline.scene_keys import keys_text

    return keys_text()


def write_spectra_csv(
    path, spectra, source: str, *, experimental_units: bool = False, rtol: float | None = None, provenance=None
) -> None:
    """spectra.csv of a :class:`Spectra` or :class:`BulkSpectra` (atomically).

    Parameters
    ----------
    path : the CSV
    spectra : the result, (n_omega,) columns omega, G', G'', Gamma, ... in simulation units
    source : named in the header (the data file)
    experimental_units : also omega in rad/s and G in Pa (the default unit scales,
        :class:`nonaffine.outputs.common.ExperimentalUnits`)
    rtol : the requested accuracy, named in the header
    provenance : :func:`response_provenance` of the command's options (None: what the value knows)
    """
    from ..outputs.common import ExperimentalUnits
    from ..outputs.tables import write_spectra_csv as _write

    _write(path, spectra, source, ExperimentalUnits() if experimental_units else None, rtol=rtol, provenance=provenance)


def write_modes_csv(path, modes, source: str, *, protocol: str = "boundary", provenance=None) -> None:
    """modes.csv: eigenvalue (energy / length^2), tau (time), IPR, participation and floppy flag
    of each of the (n_modes,) modes; ``protocol`` and ``provenance`` are named in the header."""
    from ..outputs.tables import write_modes_csv as _write

    _write(path, modes, source, protocol=protocol, provenance=provenance)


def write_distribution_csv(path, histogram, source: str, notes=(), provenance=None) -> None:
    """A relaxation-time histogram (tau in time units; fraction of modes per decade) as CSV;
    ``notes`` are further header lines, then ``provenance``."""
    from ..outputs.tables import write_distribution_csv as _write

    _write(path, histogram, source, notes, provenance)


# ------------------------------------------------------------------------------- response
def compute_spectra_general(
    net: Network,
    omega_w,
    *,
    protocol: str = "boundary",
    hydrodynamics: str = "none",
    bead_radius: float = 0.5,
    drag: float = 1.0,
    f0: float | None = None,
    balance: bool = False,
    solver: str = "auto",
    rtol: float = 1e-6,
    floppy_tol: float | None = None,
    hessian=None,
    per_node: bool = False,
    solvent_viscosity: float = 0.0,
    progress: bool = False,
    accept_inaccurate: bool = False,
):
    """G'(w), G''(w), Gamma(w) under either protocol and either friction.

    The boundary drive with free-draining friction is :func:`nonaffine.api.compute_spectra`; the
    affine-solvent protocol and Rotne-Prager-Yamakawa hydrodynamics go through the same analysis
    (:func:`nonaffine.pipeline.analysis.analyse`, which owns the route).

    Parameters
    ----------
    net : Network (fully periodic for ``protocol="affine-solvent"``)
    omega_w : (n_omega,) float, angular frequencies (1 / time)
    protocol : "boundary" or "affine-solvent" (the boundary-drive options f0, balance, per_node
        and ``hydrodynamics="rpy"`` are refused under it)
    hydrodynamics : "none" (zeta I) or "rpy" (needs ``balance``); ``bead_radius`` a (length)
    drag : zeta (force / velocity)
    f0 : force on each boundary node (None: 1)
    balance : bottom nodes get -f0 n_top / n_bottom (no net force)
    solver, rtol, floppy_tol, hessian, per_node : as in :func:`nonaffine.api.compute_spectra`
    solvent_viscosity : eta_s of the affine solvent (modulus x time; 0: off)
    progress : progress bars (not with hydrodynamics)
    accept_inaccurate : keep spectra above ``rtol``, marked (False: AccuracyError; :func:`nonaffine.api.spectra`)

    Returns
    -------
    Spectra (BulkSpectra under the affine-solvent protocol); ``.info`` names the route taken.
    """
    from .response import spectra

    # each branch passes what its route reads (the rest are analyse's defaults, which spectra shares)
    common = dict(
        drag=drag, solver=solver, rtol=rtol, floppy_tol=floppy_tol, hessian=hessian, accept_inaccurate=accept_inaccurate
    )
    if protocol == "affine-solvent":
        return spectra(
            net, omega_w, protocol=protocol, solvent_viscosity=solvent_viscosity, progress=progress, **common
        )
    boundary = dict(balance=balance, per_node=per_node, **common)
    if hydrodynamics == "none":
        return spectra(net, omega_w, f0=1.0 if f0 is None else f0, progress=progress, **boundary)
    return spectra(net, omega_w, hydrodynamics=hydrodynamics, bead_radius=bead_radius, f0=f0, **boundary)


def compute_modes_general(
    net: Network,
    *,
    drag: float = 1.0,
    vectors: bool = True,
    floppy_tol: float | None = None,
    protocol: str = "boundary",
    hydrodynamics: str = "none",
    bead_radius: float = 0.5,
):
    """All modes by a dense decomposition, with either friction.

    Free-draining friction: :func:`nonaffine.api.compute_modes` (the modes of H); with
    ``hydrodynamics="rpy"`` the modes of the pencil (H, Z) of the balanced drive's
    friction (``bead_radius`` a in length units; ``protocol`` is then the boundary one).

    Returns
    -------
    Modes: (n_modes,) eigenvalues (energy / length^2), tau (time), IPR when ``vectors``.
    """
    if hydrodynamics == "none":
        from .response import compute_modes

        return compute_modes(net, drag=drag, vectors=vectors, floppy_tol=floppy_tol, protocol=protocol)
    from ..pipeline.analysis import analyse
    from ..solvers.policy import Needs

    return analyse(
        net,
        needs=Needs(spectra=False, modes="all", vectors=vectors),
        drag=drag,
        hydrodynamics=hydrodynamics,
        bead_radius=bead_radius,
        balance=True,
        floppy_tol=floppy_tol,
    ).modes


def compute_slow_modes_with_density(
    net: Network,
    k: int,
    *,
    drag: float = 1.0,
    floppy_tol: float | None = None,
    progress: bool = False,
    protocol: str = "boundary",
    density: bool = False,
):
    """The k slowest non-floppy modes (and the floppy ones) and, with ``density``, the
    relaxation-time density of all modes: these k exact, the rest by the kernel polynomial method.

    The analytic Hessian is assembled once and serves both
    (:func:`nonaffine.api.compute_slow_modes`, :func:`nonaffine.solvers.spectral_density.relaxation_time_density`).

    Parameters
    ----------
    net : Network of n_dof = d N degrees of freedom
    k : number of slow modes, 1 <= k < n_dof - 2 (SolverError "need 0 < k < ..." when the floppy
        modes leave fewer)
    drag : zeta (force / velocity); tau = zeta / lambda (time)
    floppy_tol, progress, protocol : as in :func:`nonaffine.api.compute_slow_modes`

    Returns
    -------
    (Modes, PartialModes, Density or None)
    """
    from ..physics.hessian import assemble_hessian
    from .response import compute_slow_modes

    H = assemble_hessian(net)
    modes, pm = compute_slow_modes(
        net, k, drag=drag, floppy_tol=floppy_tol, hessian=H, progress=progress, protocol=protocol
    )
    if not density:
        return modes, pm, None
    from ..solvers import spectral_density

    return modes, pm, spectral_density.relaxation_time_density(H, drag, slow=pm)


# ----------------------------------------------------------------------------- generators
def generate_triangular(nx: int, ny: int, p: float, **options) -> Network:
    """A diluted triangular lattice (:func:`nonaffine.model.generators.diluted_triangular`;
    ``options``: mu, kappa, seed, cut_fibres, prune, intact_boundary, periodic, phantom)."""
    from ..model.generators import diluted_triangular

    return diluted_triangular(nx, ny, p, **options)


def generate_fcc(nx: int, ny: int, nz: int, p: float, **options) -> Network:
    """A diluted FCC lattice, 3D (:func:`nonaffine.model.generators.fcc.diluted_fcc`; ``options``:
    mu, kappa, seed, prune, intact_boundary)."""
    from ..model.generators.fcc import diluted_fcc

    return diluted_fcc(nx, ny, nz, p, **options)


def generate_mikado3d(box, length: float, density: float, **options) -> Network:
    """Random rods crosslinked at close approaches, 3D (:func:`nonaffine.model.generators.mikado3d.mikado3d`;
    ``box`` (3,) lengths, ``density`` rods per unit volume; ``options``: mu, kappa, seed, capture, prune)."""
    from ..model.generators.mikado3d import mikado3d

    return mikado3d(box, length, density, **options)


def generate_peptide_files(
    size: int, coverage: float, xi: float, mcs: int, snapshots, seed: int, out, **options
) -> list:
    """Grow a peptide gel and write one LAMMPS data file per snapshot
    (:func:`nonaffine.pipeline.generate.generate_peptide`, whose keyword ``options`` these are).

    Returns
    -------
    list of Path, the files written, in time order.
    """
    from ..pipeline.generate import generate_peptide

    return generate_peptide(size, coverage, xi, mcs, snapshots, seed, out, **options)


# --------------------------------------------------------------------------------- scenes
def run_scene_file(path, out_dir, *, report=None, progress: bool = False, accept_inaccurate: bool = False):
    """Run the TOML scene at ``path`` (None: the embedded default) into the folder ``out_dir``
    (:func:`nonaffine.pipeline.run.run_scene`; ``report`` receives one line per step).
    ``accept_inaccurate`` sets the scene's ``[solver] accept_inaccurate`` (a result above rtol
    kept and marked, not refused with AccuracyError).

    Returns
    -------
    RunResult
    """
    from ..pipeline.run import run_scene
    from ..pipeline.scene import load_scene

    scene = _accepting(load_scene(path), accept_inaccurate)
    return run_scene(scene, out_dir, report=report, progress=progress)


def _accepting(scene, accept_inaccurate: bool):
    """``scene`` with ``[solver] accept_inaccurate = true`` when asked (else as it is)."""
    from dataclasses import replace

    if not accept_inaccurate:
        return scene
    return replace(scene, solver=replace(scene.solver, accept_inaccurate=True))


def run_ensemble_file(
    path,
    out_dir,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    report=None,
    progress: bool = False,
    accept_inaccurate: bool = False,
):
    """Run the ``[ensemble]`` of the TOML scene at ``path`` into ``out_dir``, on dask unless
    ``serial`` (:func:`nonaffine.pipeline.ensemble.run_ensemble`); an empty scene is refused
    (SceneError). A member whose error estimate is above rtol is a failed member unless
    ``accept_inaccurate`` (or the scene's ``[solver] accept_inaccurate``).

    Returns
    -------
    EnsembleRun
    """
    from ..errors import SceneError
    from ..pipeline.ensemble import run_ensemble
    from ..pipeline.scene import load_scene

    scene = _accepting(load_scene(path), accept_inaccurate)
    if not scene.text.strip():
        raise SceneError(path, None, "empty scene")
    return run_ensemble(
        scene, out_dir, scheduler=scheduler, workers=workers, serial=serial, report=report, progress=progress
    )


def connects_boundaries(net: Network) -> bool:
    """True if a path of bonds joins the bottom and top boundary of ``net`` (True without
    boundary rows): a generated lattice that fails this has nothing to shear."""
    from ..model.network import connects_boundaries as _connects

    return _connects(net)
