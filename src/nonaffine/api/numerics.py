"""The linear algebra under the verbs (``na.numerics``): Hessian, drive, friction, and the
solvers and eigen-solvers on loose arrays, for studies that go below ``na.spectra``.

``na.spectra`` and ``na.modes`` choose the route (:mod:`nonaffine.solvers.policy`); these call one
route as told. Thin wrappers of :mod:`nonaffine.physics` and :mod:`nonaffine.solvers`: the same
numbers. Units: H in energy / length^2, forces in force, omega in 1 / time, zeta in force /
velocity; d N degrees of freedom (x, y[, z] interleaved per node).
"""

from __future__ import annotations

import numpy as np

from ..physics.mobility import DEFAULT_BEAD_RADIUS

#: the energy terms :func:`assemble_hessian` knows, by name
TERM_NAMES = ("stretch", "bend")


def _terms(terms):
    from ..physics import terms as T

    out = []
    for t in terms:
        if isinstance(t, str):
            if t not in TERM_NAMES:
                from ..errors import InputError

                raise InputError(f"unknown energy term {t!r}; choose from {', '.join(TERM_NAMES)}")
            t = getattr(T, t)
        out.append(t)
    return tuple(out)


def assemble_hessian(net, r_nc=None, *, terms=TERM_NAMES, bending_scale: float = 1.0):
    """The analytic Hessian of ``net``, or of some of its energy terms.

    Parameters
    ----------
    net : Network
    r_nc : (N, d) float, optional
        The configuration it is taken at (default: the network's own positions).
    terms : sequence of {"stretch", "bend"}
        The energy terms summed (default both: the full H; ``("stretch",)`` is H at kappa = 0).
    bending_scale : float
        Multiplies every bending block (0 switches bending off).

    Returns
    -------
    scipy.sparse.csr_matrix
        Symmetric, (d N, d N), energy / length^2.
    """
    from ..physics.hessian import assemble_hessian as _assemble

    return _assemble(net, r_nc, terms=_terms(terms), bending_scale=bending_scale)


def shear_drive(net, f0: float = 1.0, *, balance: bool = False):
    """The paper's boundary shear drive of ``net``: +f0 on every top node, -f0 on every bottom one.

    Parameters
    ----------
    net : Network
        With top and bottom boundary sets and a periodic box length in x.
    f0 : float
        Force per boundary node, > 0.
    balance : bool
        Give each bottom node -f0 n_top / n_bottom, so that the net force is zero.

    Returns
    -------
    Drive
        ``f_d`` (d N,) the force, ``r_d`` (d N,) the strain read-out (gamma* = r_d . U),
        ``sigma`` the stress amplitude (force / length in 2D), ``height``, ``y_mid``, ...
    """
    from ..physics.drive import shear_drive as _shear_drive

    return _shear_drive(net, f0, balance=balance)


def friction(net, *, drag: float = 1.0, hydrodynamics: str = "none", bead_radius: float = DEFAULT_BEAD_RADIUS):
    """The friction operator Z of ``net``'s nodes in the solvent.

    Parameters
    ----------
    net : Network
    drag : float
        zeta, force / velocity.
    hydrodynamics : {"none", "rpy"}
        Free-draining Z = zeta I, or the periodic Rotne-Prager-Yamakawa mobility (x periodic,
        eta = zeta / (6 pi a)).
    bead_radius : float
        a, lattice spacings (RPY).

    Returns
    -------
    ScalarFriction or RPYFriction
        The operator :func:`solve_pencil` and :func:`solve_hydro_krylov` take as ``mobility``.
    """
    from ..physics.mobility import friction_for

    return friction_for(net.r_nc, drag=drag, hydrodynamics=hydrodynamics, bead_radius=bead_radius, box_x=net.box_x)


def solve_pencil(H, f_d, omega_w, *, mobility, rtol: float | None = None, dimension: int | None = None, **options):
    """(M H + i w) U = M f at every frequency by the dense pencil (H, Z): any friction, exact.

    Wraps :func:`nonaffine.solvers.pencil.solve_arrays`.

    Parameters
    ----------
    H : (n, n) sparse or dense
        Hessian, energy / length^2.
    f_d : (n,) float
        Drive, force (balanced where the mobility needs it).
    omega_w : (n_omega,) float
        Frequencies > 0, 1 / time.
    mobility : friction operator
        From :func:`friction`.
    rtol : float, optional
        The accuracy the error estimate is compared with.
    dimension : int, optional
        d (default: the friction's, else 2).
    **options
        ``floppy_tol``, ``basis`` (a PencilBasis to reuse).

    Returns
    -------
    (U_wd, info, basis)
        U_wd (n_omega, n) complex displacements; SolveInfo; the PencilBasis (``rate_a``
        relaxation rates 1 / tau, ``floppy_a``).
    """
    from ..solvers import pencil

    return pencil.solve_arrays(H, f_d, omega_w, mobility=mobility, rtol=rtol, dimension=dimension, **options)


def solve_hydro_krylov(H, f_d, omega_w, *, mobility, rtol: float | None = 1e-6, read_d=None, **options):
    """(M H + i w) U = M f at every frequency from mobility products (matrix-free): large networks
    with hydrodynamics.

    Wraps :func:`nonaffine.solvers.hydro_krylov.solve_arrays`.

    Parameters
    ----------
    H : (n, n) sparse
        Hessian, symmetric positive semi-definite, translation invariant.
    f_d : (n,) float
        Balanced drive, force.
    omega_w : (n_omega,) float
        Frequencies > 0, 1 / time.
    mobility : friction operator
        From :func:`friction`.
    rtol : float
        Requested relative accuracy of G' and G'' at every frequency.
    read_d : (n,) float, optional
        The read-out the accuracy is measured on (the drive's ``r_d``).
    **options
        ``dimension``, ``floppy_tol``, ``basis``, ``max_dim``, ``residual``, ``strict``.

    Returns
    -------
    (U_wd, info, basis)
        U_wd (n_omega, n) complex; SolveInfo; the RitzBasis (``rate_a``, ``floppy_a``).
    """
    from ..solvers import hydro_krylov

    return hydro_krylov.solve_arrays(H, f_d, omega_w, mobility=mobility, rtol=rtol, read_d=read_d, **options)


def solve_krylov(H, f_d, omega_w, *, drag: float, rtol: float = 1e-6, read_d=None, **options):
    """(H + i w zeta) U = f at every frequency from one rational Krylov subspace (free-draining).

    Wraps :func:`nonaffine.solvers.krylov.solve_arrays`.

    Parameters
    ----------
    H : (n, n) sparse
        Hessian, symmetric positive semi-definite.
    f_d : (n,) float
        Drive, force.
    omega_w : (n_omega,) float
        Frequencies, 1 / time.
    drag : float
        zeta, force / velocity.
    rtol : float
        Requested relative accuracy of G' and G'' at every frequency.
    read_d : (n,) float, optional
        The read-out the accuracy is measured on (the drive's ``r_d``).
    **options
        ``floppy_tol``, ``poles``, ``max_dim``, ``progress``, ``factorization``, ``dimension``, ...

    Returns
    -------
    (U_wd, info)
        U_wd (n_omega, n) complex; SolveInfo (``solver``, ``error_estimate``).
    """
    from ..solvers import krylov

    return krylov.solve_arrays(H, f_d, omega_w, drag=drag, rtol=rtol, read_d=read_d, **options)


def decompose(H, *, floppy_tol: float | None = None, vectors: bool = True):
    """Dense eigen-decomposition of the symmetric H.

    Wraps :func:`nonaffine.solvers.modal.decompose` (refused above the dense memory limit).

    Parameters
    ----------
    H : (n, n) sparse or dense
        Symmetric, energy / length^2.
    floppy_tol : float or None
        |lambda| <= floppy_tol lambda_max is floppy; None: chosen from the spectrum.
    vectors : bool
        Also the eigenvectors.

    Returns
    -------
    ModalBasis
        ``lambda_a`` (n,) ascending (floppy ones exactly 0), ``lambda_raw_a``, ``h_da`` (n, n)
        or None, ``floppy_a`` (n,) bool, ``floppy_tol``.
    """
    from ..solvers import modal

    return modal.decompose(H, floppy_tol=floppy_tol, vectors=vectors)


def largest_eigenvalue(H, *, tol: float = 1e-8) -> float:
    """lambda_max of the symmetric H by Lanczos.

    Parameters
    ----------
    H : (n, n) sparse or dense
    tol : float
        Relative tolerance of the Lanczos iteration.

    Returns
    -------
    float
        The largest eigenvalue, energy / length^2.
    """
    from ..solvers.partial import largest_eigenvalue as _largest

    return _largest(H, tol=tol)


def floppy_threshold(lambda_low, lambda_max: float, n: int) -> float:
    """The project's relative floppy threshold (docs/conventions.md "Modes"): floppy when
    |lambda| <= threshold x lambda_max.

    Parameters
    ----------
    lambda_low : (M,) float
        The lowest eigenvalues of H (at least the floppy ones and a few above), any order.
    lambda_max : float
        The largest eigenvalue of H (> 0).
    n : int
        The order of H (the round-off level is n eps lambda_max).

    Returns
    -------
    float
        The relative threshold.
    """
    from ..solvers.floppy import floppy_threshold as _threshold

    return _threshold(lambda_low, lambda_max, n)


def count_floppy(H, *, lambda_max: float | None = None, floppy_tol: float | None = None):
    """The floppy modes of H counted exactly, by Sylvester's law of inertia (sparse LDL^T).

    Parameters
    ----------
    H : (n, n) sparse
        Symmetric positive semi-definite.
    lambda_max : float, optional
        The largest eigenvalue (default: by Lanczos).
    floppy_tol : float or None
        Relative threshold; None: the project's rule, read in counts.

    Returns
    -------
    FloppyCount
        ``n_floppy``, ``floppy_tol``, ``lambda_max``, ``ladder`` ((f, N(s)) counts), ``seconds``.
    """
    from ..solvers.spectral_density import count_floppy as _count

    return _count(H, lambda_max=lambda_max, floppy_tol=floppy_tol)


def relaxation_time_density(
    H,
    drag: float = 1.0,
    *,
    edges=None,
    n_bins: int = 40,
    slow_lambda_a=None,
    slow_floppy_a=None,
    lambda_max: float | None = None,
    floppy=None,
):
    """P(log10 tau) of all modes of H (tau = zeta / lambda) by the kernel polynomial method.

    Wraps :func:`nonaffine.solvers.spectral_density.relaxation_time_density`; the slowest
    modes, where known, are counted exactly.

    Parameters
    ----------
    H : (n, n) sparse
        Symmetric positive semi-definite.
    drag : float
        zeta, force / velocity.
    edges : (n_bins + 1,) float, optional
        Bin edges in tau, ascending (default: log bins from zeta / lambda_max to the longest tau).
    n_bins : int
        Bins when ``edges`` is not given.
    slow_lambda_a, slow_floppy_a : (M,) float and (M,) bool, optional
        The slowest eigenvalues of H (floppy ones 0, ascending) and which are floppy: counted
        exactly, and they give the floppy count; with them give ``lambda_max``.
    lambda_max : float, optional
        The largest eigenvalue of H (with ``slow_lambda_a``; else by Lanczos).
    floppy : FloppyCount, optional
        The exact floppy count (:func:`count_floppy`), instead of slow modes: its modes are
        removed, so the density holds the non-floppy ones.

    Returns
    -------
    Density
        ``histogram`` (fraction of non-floppy modes per decade, (n_bins,)), ``counts_b``
        (n_bins,) modes per bin, ``n_floppy``, ``n_exact``, ``moments``.
    """
    from ..solvers import partial
    from ..solvers.spectral_density import relaxation_time_density as _density

    slow = None
    if slow_lambda_a is not None:
        if lambda_max is None or slow_floppy_a is None:
            raise ValueError("slow_lambda_a needs slow_floppy_a and lambda_max")
        lam = np.asarray(slow_lambda_a, float)
        slow = partial.PartialModes(
            lambda_a=lam,
            lambda_raw_a=lam,
            h_da=None,
            floppy_a=np.asarray(slow_floppy_a, bool),
            floppy_tol=np.nan,
            lambda_max=float(lambda_max),
            shift=np.nan,
            residual=np.nan,
            seconds=0.0,
        )
    return _density(H, drag, slow=slow, edges=edges, n_bins=n_bins, floppy=floppy)


__all__ = [
    "TERM_NAMES",
    "assemble_hessian",
    "count_floppy",
    "decompose",
    "floppy_threshold",
    "friction",
    "largest_eigenvalue",
    "relaxation_time_density",
    "shear_drive",
    "solve_hydro_krylov",
    "solve_krylov",
    "solve_pencil",
]
