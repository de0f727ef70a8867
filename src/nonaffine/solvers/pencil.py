"""The pencil route: the dense reference for a friction operator Z = M^-1 (hydrodynamics).

The steady state (H + i w Z) U = f is solved in its mobility form, which never needs Z,

    (M H + i w) U = M f,

for every frequency of the sweep from one decomposition (docs/hydrodynamics.md):

1. Translations. A network periodic in x with hydrodynamics has M only on force distributions
   with zero net force (:mod:`nonaffine.physics.mobility`), so the drive must be balanced (refused
   otherwise) and the problem is reduced explicitly to that subspace S: a symmetric orthogonal
   reflector R (one Householder reflection per Cartesian component, mapping node 0's unit vector
   onto the rigid translation t_c) splits R^n into T (rigid translations) and S, with
   m = B^T M B, h = B^T H B, B the columns of R that span S. H T = 0 is checked.
2. Pencil. m = L L^T (Cholesky; it fails, and the route refuses, when M is not positive definite
   on S); A = L^T h L = V Lambda V^T is the symmetrised pencil (similar to m^(1/2) h m^(1/2) and
   to m h, with the same eigenvalues, at a third of the cost of m^(1/2)); y_a = L v_a are the
   modes of H y = lambda Z y, Z-normalised (y_a^T m^-1 y_a = 1), lambda_a = 1 / tau_a.
3. Modal sum. With c_a = y_a . f_S, U_S(w) = sum_a y_a c_a / (lambda_a + i w), written without
   cancellation as in :mod:`.modal` (floppy lambda_a = 0 flow: c_a / (i w)). Under a balanced
   drive the network still drifts (M maps zero net force to a mean velocity): the T part of U is
   U_T = T (T^T M B) m^-1 U_S, exactly (no 1 / (i w)), so each mode carries its drift:
   w_a = B y_a + T (T^T M B) L^-T v_a.

Free space (no periodic images) and free-draining frictions do not need the reduction; it is
still made whenever H is translation invariant and the drive balanced, so that no rigid drift
of round-off size divided by w appears at low w (it would in the modal route's floppy
translations); a drive with a net force keeps the translations as floppy modes, as modal does. Reported eigenvalues are
``drag * lambda_a`` = zeta / tau_a, so a free-draining pencil gives H's eigenvalues unchanged.

Floppy. A mode is floppy when |lambda_a| <= floppy_tol lambda_max (lambda = 1 / tau, relative to
the largest), by default the spectrum rule of :func:`.floppy.floppy_threshold` on the pencil's
eigenvalues, as the modal route on H's: round-off level n eps, raised into a clear gap just above
it. Sound here because the eigenvalues are those of one symmetric eigh (A = L^T h L, backward error
about eps ||A|| = eps lambda_max); the forming of A adds about eps ||m|| ||h||, which is 6-150
lambda_max on the 20 x 20 test networks (a = 0.05-0.5) and grows like the side while n grows like
its square: measured, the floppy eigenvalues sit at <= 2e-15 lambda_max, 100x below n eps
(tests/test_hydro.py). The fixed 1e-10 of before counted the bending modes of bending 1e-10
(2e-11 lambda_max) as floppy.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import InputError, SolverError
from ..util.threads import in_stage
from . import policy
from .base import Response, SolveInfo, check_rtol
from .floppy import resolve as resolve_floppy_tol

DEFAULT_FLOPPY_TOL = None  # None: chosen from the pencil's spectrum (.floppy.floppy_threshold)
NEGLIGIBLE_FLOPPY_FORCE = 1e-9
BALANCE_TOL = 1e-10  # |net force| / (sqrt(N) max |f|) above this: the drive is not balanced
MAX_DENSE_DOF = policy.PENCIL_MAX_DOF  # the limit lives in .policy (with its memory estimate)


@dataclass(frozen=True)
class PencilBasis:
    """The decomposed pencil (H, Z = M^-1).

    Attributes
    ----------
    lambda_a : (K,) float       eigenvalues zeta / tau_a (zeta = ``drag``), ascending; floppy ones 0
    rate_a : (K,) float         1 / tau_a (time^-1), floppy ones 0
    rate_raw_a : (K,) float     1 / tau_a as computed
    h_da : (n, K) float         Z-normalised modes y_a (their deformation, in S), full coordinates
    w_da : (n, K) float         the modes as they move: h_da plus each mode's rigid drift
    floppy_a : (K,) bool        floppy modes
    floppy_tol : float          relative threshold used
    drag : float                the reference drag zeta of ``lambda_a``
    reduced : bool              True when the translations were removed (periodic hydrodynamics)
    """

    lambda_a: np.ndarray
    rate_a: np.ndarray
    rate_raw_a: np.ndarray
    h_da: np.ndarray
    w_da: np.ndarray
    floppy_a: np.ndarray
    floppy_tol: float
    drag: float
    reduced: bool

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())


def _mobility_of(friction, n: int, dimension: int | None):
    """(M dense, drag, reduce, dimension) of a friction operator or a dense mobility matrix."""
    if isinstance(friction, np.ndarray):
        if friction.shape != (n, n):
            raise InputError(f"mobility has shape {friction.shape}, the Hessian needs {(n, n)}")
        if dimension is None:
            raise InputError("a bare mobility matrix needs its dimension")
        drag = 1.0 / float(np.mean(np.diag(friction)))
        return np.asarray(friction, float), drag, True, dimension
    if getattr(friction, "kind", None) == "free-draining":
        return np.eye(n) / friction.zeta, float(friction.zeta), False, dimension or 2
    dim = getattr(friction, "dimension", None) or dimension or 2
    return (
        np.asarray(friction.mobility(n), float),
        float(friction.drag),
        bool(getattr(friction, "needs_balanced_drive", False)),
        dim,
    )


def _reflector(n: int, d: int):
    """v (n, d): R = prod_c (I - 2 v_c v_c^T / |v_c|^2) maps e_(node 0, c) to the translation t_c."""
    N = n // d
    v = np.zeros((n, d))
    for c in range(d):
        v[c::d, c] = 1.0 / np.sqrt(N)
        v[c, c] -= 1.0
    return v


def _apply_R(v, X):
    """R X for X (n, k) (R symmetric orthogonal, its d reflections act on disjoint entries)."""
    X = np.array(X, float, copy=True)
    for c in range(v.shape[1]):
        vc = v[:, c]
        nn = vc @ vc
        if nn > 0:
            X -= np.outer(vc, (2.0 / nn) * (vc @ X))
    return X


def _sandwich(v, A):
    """R A R for a dense symmetric A."""
    return _apply_R(v, _apply_R(v, A).T).T


def check_balanced(f_d, dimension: int) -> None:
    """Raise InputError when the drive ``f_d`` has a net force (needed: zero in every component)."""
    f = np.asarray(f_d, float).reshape(-1, dimension)
    net = np.abs(f.sum(axis=0)).max()
    scale = np.sqrt(len(f)) * (np.abs(f).max() or 1.0)
    if net > BALANCE_TOL * scale:
        raise InputError(
            f"hydrodynamics with periodic images needs a balanced drive (zero net force), "
            f"this one has a net force {net:.3g}: balance the bottom forces "
            "(drive.shear_drive(net, balance=True))"
        )


@in_stage("dense")
def decompose(
    H,
    mobility,
    *,
    dimension: int | None = None,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    reduce: bool | None = None,
) -> PencilBasis:
    """Decompose the pencil (H, M^-1) once (module docstring, steps 1-2).

    ``floppy_tol``: |lambda_a| <= floppy_tol lambda_max is floppy; None (default): chosen from the
    pencil's eigenvalues 1 / tau_a by :func:`.floppy.floppy_threshold` (module docstring, "Floppy").

    ``reduce``: remove the rigid translations explicitly (step 1). ``None``: whenever H is
    translation invariant (always required by periodic hydrodynamics); ``False``: keep them as
    floppy modes (needed for a drive with a net force where M allows one).
    """
    n = H.shape[0]
    policy.check_dense(n, "pencil")
    M, drag, needed, d = _mobility_of(mobility, n, dimension)
    Hd = H.toarray() if hasattr(H, "toarray") else np.array(H, float)
    Hd = 0.5 * (Hd + Hd.T)
    if n % d:
        raise InputError(f"{n} degrees of freedom are not {d}D")
    v = _reflector(n, d)
    T = v.copy()
    for c in range(d):
        T[c, c] += 1.0
    leak = np.abs(Hd @ T).max() / max(np.abs(Hd).max(), np.finfo(float).tiny)
    invariant = leak <= 1e-9
    if needed and not invariant:
        raise SolverError(
            f"the Hessian is not translation invariant (|H t| / |H| = {leak:.1e}): the "
            "zero-net-force reduction of periodic hydrodynamics does not apply"
        )
    if needed and reduce is False:
        raise InputError("periodic hydrodynamics needs the translations removed (reduce=False refused)")
    reduce = invariant if reduce is None else bool(reduce)
    if reduce and not invariant:
        raise SolverError(f"the Hessian is not translation invariant (|H t| / |H| = {leak:.1e})")
    if reduce:
        keep = np.ones(n, bool)
        keep[:d] = False  # node 0's entries carry T after the reflection
        Ms = _sandwich(v, M)
        m, drift = Ms[np.ix_(keep, keep)], Ms[np.ix_(~keep, keep)]
        h = _sandwich(v, Hd)[np.ix_(keep, keep)]
        del Ms
    else:
        v, keep, m, drift, h = None, None, M, None, Hd
    m = 0.5 * (m + m.T)
    try:
        L = sla.cholesky(m, lower=True, check_finite=False)
    except sla.LinAlgError as exc:
        raise SolverError(
            "the mobility is not positive definite on the zero-net-force subspace "
            f"({exc}); check the bead radii and the image treatment"
        ) from exc
    A = L.T @ h @ L
    A = 0.5 * (A + A.T)
    rate, V = sla.eigh(A, overwrite_a=True, check_finite=False)
    scale = max(float(np.abs(rate).max()), np.finfo(float).tiny)
    floppy_tol = resolve_floppy_tol(floppy_tol, rate, scale, n)
    floppy = np.abs(rate) <= floppy_tol * scale
    unstable = rate < -floppy_tol * scale
    if unstable.any():
        warnings.warn(
            f"{int(unstable.sum())} negative pencil eigenvalues below -{floppy_tol:g} lambda_max: "
            "the configuration is not a stable minimum",
            RuntimeWarning,
            stacklevel=2,
        )
    Y = L @ V
    if reduce:
        full = np.zeros((n, Y.shape[1]))
        full[keep] = Y
        h_da = _apply_R(v, full)
        full[~keep] = drift @ sla.solve_triangular(L, V, lower=True, trans="T", check_finite=False)
        w_da = _apply_R(v, full)
    else:
        h_da = w_da = Y
    rate_used = np.where(floppy, 0.0, rate)
    return PencilBasis(
        lambda_a=drag * rate_used,
        rate_a=rate_used,
        rate_raw_a=rate,
        h_da=h_da,
        w_da=w_da,
        floppy_a=floppy,
        floppy_tol=floppy_tol,
        drag=drag,
        reduced=reduce,
    )


def mode_coefficients(basis: PencilBasis, c_a, omega_w) -> np.ndarray:
    """c_a / (lambda_a + i w), shape (n_omega, K), cancellation-free (lambda_a = 1 / tau_a)."""
    lam = basis.rate_a[None, :]
    w = np.asarray(omega_w, float)[:, None]
    return c_a[None, :] * (lam - 1j * w) / (lam * lam + w * w)


@in_stage("dense")
def solve(
    problem, omega_w, *, rtol: float | None = None, progress: bool = False, basis: PencilBasis | None = None
) -> Response:
    """U_wd of ``problem`` (any friction operator: ``problem.friction`` is the mobility's source)
    for all ``omega_w`` from one decomposition of the pencil (H, Z). ``basis``: a PencilBasis of
    the same problem to reuse. The floppy threshold is ``problem.floppy_tol``, or
    chosen from the pencil's spectrum where the problem leaves it to the solver (None)."""
    tol = problem.floppy_tol
    U_wd, info, basis = solve_arrays(
        problem.H,
        problem.f_d,
        omega_w,
        mobility=problem.friction,
        rtol=rtol,
        dimension=problem.dimension,
        floppy_tol=tol,
        basis=basis,
    )
    return Response(U_wd=U_wd, info=info, basis=basis)


def solve_arrays(
    H,
    f_d,
    omega_w,
    *,
    mobility,
    rtol: float | None = None,
    dimension: int | None = None,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    basis: PencilBasis | None = None,
):
    """U_wd of (M H + i w) U = M f for all frequencies, on loose arrays. Returns (U_wd, SolveInfo, PencilBasis).

    Parameters
    ----------
    H : (n, n) sparse or dense
        Hessian (energy / length^2).
    f_d : (n,) float
        Drive (force); balanced (zero net force) where M needs it.
    omega_w : (n_omega,) float
        Frequencies (time^-1), > 0.
    mobility : friction operator or (n, n) ndarray
        ScalarFriction, PerNodeFriction, RPYFriction (:mod:`nonaffine.physics.mobility`), or a dense
        mobility treated as defined on zero-net-force vectors only.
    rtol : float or None
        Exact up to round-off; a RuntimeWarning if the residual is above it.
    dimension : int or None
        d of the translations (from the friction when it knows it; default 2).

    Returns
    -------
    U_wd : (n_omega, n) complex; in-phase amplitude Re U, out-of-phase -Im U.
    info : SolveInfo, ``solver="pencil"``; ``error_estimate`` the largest relative residual
        ||M (H U - f) + i w U|| / ||M f||.
    basis : PencilBasis
    """
    t0 = time.perf_counter()
    n = H.shape[0]
    f_d = np.asarray(f_d, float)
    omega_w = np.asarray(omega_w, float)
    if not (omega_w > 0).all():
        raise InputError("the pencil route needs frequencies w > 0")
    M, _, needed, d = _mobility_of(mobility, n, dimension)
    if needed:
        check_balanced(f_d, d)
    try:
        check_balanced(f_d, d)
        balanced = True
    except InputError:
        balanced = False
    if basis is None:
        basis = decompose(H, mobility, dimension=dimension, floppy_tol=floppy_tol, reduce=None if balanced else False)
    elif basis.reduced and not balanced:
        raise InputError("this basis has the translations removed; a drive with a net force needs reduce=False")
    c_a = basis.h_da.T @ f_d  # y_a . f_S (h_da is in S, so f's T part drops out)
    U_wd = mode_coefficients(basis, c_a, omega_w) @ basis.w_da.T
    Mf = M @ f_d
    R_wd = (M @ ((H @ U_wd.T) - f_d[:, None])).T + 1j * omega_w[:, None] * U_wd
    err = float(np.max(np.linalg.norm(R_wd, axis=1)) / (np.linalg.norm(Mf) or 1.0))
    total = float(np.sqrt(np.sum(c_a * c_a))) or 1.0
    floppy_frac = float(np.linalg.norm(c_a[basis.floppy_a]) / total)
    if floppy_frac > NEGLIGIBLE_FLOPPY_FORCE:
        warnings.warn(
            f"the drive has a share {floppy_frac:.2e} on {basis.n_floppy} floppy modes: the "
            "network flows (G' -> 0 as w -> 0)",
            RuntimeWarning,
            stacklevel=2,
        )
    info = SolveInfo(
        solver="pencil",
        error_estimate=err,
        n_factorizations=0,
        n_floppy=basis.n_floppy,
        floppy_tol=basis.floppy_tol,
        floppy_force_fraction=floppy_frac,
        seconds=time.perf_counter() - t0,
        extra=dict(friction=getattr(mobility, "kind", "mobility matrix"), reduced=basis.reduced, drag=basis.drag),
    )
    return U_wd, check_rtol(info, rtol), basis
