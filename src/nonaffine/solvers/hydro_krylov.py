"""The scalable hydrodynamics route: a Galerkin sweep from mobility products only (no dense M).

Solves (M H + i w) U = M f (docs/hydrodynamics.md) for every frequency of the sweep, as the
dense pencil route (:mod:`.pencil`) does, but from matrix-free products M F
(:meth:`nonaffine.physics.mobility.RPYFriction.mobility_operator`: by FFT for beads on a lattice,
:mod:`nonaffine.physics.mobility_fft`) and sparse factorisations of H + s zeta, so that it runs where
the dense 70,000 x 70,000 M (39 GB) does not fit.

Formulation. Every velocity is the mobility's image of a force with zero net force, U = M F,
F in S (the zero-net-force subspace, on which M is positive definite). For a basis W of a
subspace of S (n x m, M-orthonormal: W^T M W = I) and Y = M W, the Galerkin (Rayleigh-Ritz)
approximation of the pencil (H, Z = M^-1) on span(Y) is

    U(w) = Y Q (Theta + i w)^-1 Q^T Y^T f,       Y^T H Y = Q Theta Q^T,

since Y^T Z Y = W^T M W = I: no Z is ever applied, and the rigid drift of U is exact (U = M F).
The frequency enters only the small diagonal, so one subspace serves the whole sweep, written
mode by mode (cancellation-free) as in the modal route; Ritz values at or below ``floppy_tol``
theta_max only flow (by default the threshold is chosen from the Ritz values, :mod:`.floppy`).

Subspace (force space, built block by block with M-inner-product Gram-Schmidt twice, deflating
dependent vectors):

- polynomial: [f, P r], (H M)^i [f, P r], i = 1..N_POLY (the high-frequency end: U ~ M f / (i w)),
- rational, one real pole s_k per four decades of the swept w zeta: velocities
  x_1 = (H + s_k zeta)^-1 [f, r], x_(j+1) = (H + s_k zeta)^-1 F_j with the forces
  F_j = (P M P)^-1 P x_j from an inner conjugate-gradient solve on S (M is well conditioned
  there). The free-draining shift-invert stands in for the pencil's (H + s Z)^-1 Z; how exact the
  inner solve is only changes the subspace, never the Galerkin equations (Y = M W is recomputed).

Error estimate and stopping: each step adds one power per pole; the estimate is the change of
G' and G'' (through the read-out, gamma* = r . U) between successive subspaces, times
rho / (1 - rho) with rho the ratio of the last two changes clipped to [RHO_MIN, RHO_MAX] (as the
free-draining Krylov route). Stops when it is below SAFETY * rtol at every frequency; the true
relative residual ||M (H U - f) + i w U|| / ||M f|| is computed too (``extra["residual"]``).
Tested against the dense pencil route (tests/test_hydro_krylov.py).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError, SolverError
from .base import Response, SolveInfo
from .floppy import resolve as resolve_floppy_tol
from .pencil import check_balanced

DEFAULT_FLOPPY_TOL = None  # as the dense pencil route: chosen from the Ritz values (.floppy)
N_POLY = 5
POLE_DECADES = 4.0
SAFETY = 0.5
RHO_MIN, RHO_MAX = 0.75, 0.9
INNER_TOL = 1e-8  # inner GMRES: relative residual (its accuracy only shapes the subspace)
INNER_MAXIT = 150
DEFLATE = 1e-14  # relative squared M-norm below which a new direction is dependent
KEEP_THIRD_PASS = 0.5  # M-norm^2 a new unit direction must keep in the last pass against the basis
MAX_DIM = 800


@dataclass(frozen=True)
class RitzBasis:
    """The Ritz pairs of the final subspace (slow and fast modes the drive reaches).

    rate_a : (m,) float, 1 / tau_a (time^-1), floppy ones 0; lambda_a : zeta / tau_a;
    floppy_a : (m,) bool; drag : the reference zeta; dim : subspace dimension.
    """

    rate_a: np.ndarray
    lambda_a: np.ndarray
    floppy_a: np.ndarray
    drag: float
    dim: int


def mobility_operator(friction, n: int):
    """(apply M, drag, kind) of a friction operator: its matrix-free product where it has one."""
    kind = getattr(friction, "kind", None)
    if kind == "free-draining":
        z = float(friction.zeta)
        return (lambda F: np.asarray(F, float) / z), z, kind
    if hasattr(friction, "mobility_operator"):
        return friction.mobility_operator(n), float(friction.drag), kind
    if hasattr(friction, "apply_mobility"):
        return friction.apply_mobility, float(friction.drag), kind
    Mi = friction.mobility(n)
    return (lambda F: Mi @ F), float(friction.drag), kind


def _project(F, d):
    """P F: remove the net force (each Cartesian component's mean) of every column."""
    F = np.array(F, float, copy=True)
    n = F.shape[0]
    G = F.reshape(n // d, d, -1)
    G -= G.mean(axis=0, keepdims=True)
    return G.reshape(F.shape)


def _shift_invert(H, apply_m, lu, s, drag, B, d, tol=INNER_TOL, maxit=INNER_MAXIT):
    """V = (H M + s)^-1 B column by column (the pencil's shift-invert in force variables: M V =
    (H + s Z)^-1 B), by GMRES preconditioned with zeta (H + s zeta)^-1 (``lu``; exact for a
    scalar friction). Returns (V, mobility products)."""
    n = B.shape[0]
    count = [0]

    def op(v):
        count[0] += 1
        return np.asarray(H @ apply_m(v)).ravel() + s * v

    A = spla.LinearOperator((n, n), matvec=op, dtype=float)
    P = spla.LinearOperator((n, n), matvec=lambda b: drag * lu.solve(b), dtype=float)
    V = np.zeros_like(B)
    for c in range(B.shape[1]):
        b = _project(B[:, c], d)
        x0 = P.matvec(b)
        V[:, c], _ = spla.gmres(A, b, x0=x0, M=P, rtol=tol, atol=0.0, restart=maxit, maxiter=1)
    return _project(V, d), count[0]


class _Space:
    """M-orthonormal W (force space), Y = M W and H Y, grown block by block."""

    def __init__(self, H, apply_m, d, n):
        self.H, self.apply_m, self.d = H, apply_m, d
        self.W = np.zeros((n, 0))
        self.Y = np.zeros((n, 0))
        self.HY = np.zeros((n, 0))
        self.products = 0

    @property
    def dim(self):
        return self.W.shape[1]

    def add(self, G):
        """Add the force block G (n, k) (projected on S); returns the new M-orthonormal columns."""
        G = _project(np.atleast_2d(G.T).T, self.d)
        G = G / np.maximum(np.linalg.norm(G, axis=0), np.finfo(float).tiny)
        MG = self.apply_m(G)
        n0 = float(np.einsum("ij,ij->j", G, MG).max())
        for _ in range(2):
            C = self.Y.T @ G
            G = G - self.W @ C
        # M G afresh, not updated as MG - Y C: a mobility product is exact only to its own
        # accuracy (FFT: ~1e-11 relative), and that error, carried in Y and amplified by
        # 1 / sqrt(lam) for a nearly dependent G, grew by 1e3 per block until W^T M W was no
        # longer I (seen: p = 0.8, a = 0.05, 10 x 10; tests/test_hydro_krylov.py)
        MG = self.apply_m(G)
        self.products += 2 * G.shape[1]
        S = G.T @ MG
        S = 0.5 * (S + S.T)
        lam, V = np.linalg.eigh(S)
        keep = lam > DEFLATE * n0
        if not keep.any():
            self.last = slice(self.dim, self.dim)
            return np.zeros((G.shape[0], 0))
        T = V[:, keep] / np.sqrt(lam[keep])
        Wn, Yn = G @ T, MG @ T
        # one more pass against the old basis, then M-orthonormal within the block again. A
        # direction that loses more than half its M-norm^2 in this pass was round-off (the space
        # is numerically invariant there: "twice is enough" failed for it) and is dropped: kept,
        # it grew by 1/sqrt(lam) per power and overflowed (seen: p = 0.8, a = 0.05, 10 x 10)
        C = self.Y.T @ Wn
        Wn, Yn = Wn - self.W @ C, Yn - self.Y @ C
        S = Wn.T @ Yn
        lam, V = np.linalg.eigh(0.5 * (S + S.T))
        keep = lam > KEEP_THIRD_PASS
        if not keep.any():
            self.last = slice(self.dim, self.dim)
            return np.zeros((G.shape[0], 0))
        T = V[:, keep] / np.sqrt(lam[keep])
        Wn, Yn = Wn @ T, Yn @ T
        self.last = slice(self.dim, self.dim + Wn.shape[1])
        self.W = np.hstack([self.W, Wn])
        self.Y = np.hstack([self.Y, Yn])
        self.HY = np.hstack([self.HY, np.asarray(self.H @ Yn)])
        return Wn


def _poles(omega_w, drag, lam_top, floor=1e-12):
    wz = np.asarray(omega_w, float) * drag
    hi = min(wz.max(), lam_top)
    lo = min(max(wz.min(), lam_top * floor), hi)
    n = int(np.ceil(np.log10(hi / lo) / POLE_DECADES - 1e-9))
    if n <= 0:
        return np.array([hi])
    edges = np.geomspace(lo, hi, n + 1)
    return np.sqrt(edges[:-1] * edges[1:])


def _sweep(space, f_d, read_d, omega_w, floppy_tol):
    """(gamma_w, theta, Q, b, floppy) of the Galerkin solution on the current space."""
    A = space.Y.T @ space.HY
    A = 0.5 * (A + A.T)
    theta, Q = np.linalg.eigh(A)
    top = max(float(np.abs(theta).max()), np.finfo(float).tiny)
    tol = resolve_floppy_tol(floppy_tol, theta, top, space.W.shape[0])
    floppy = np.abs(theta) <= tol * top
    th = np.where(floppy, 0.0, theta)
    b = Q.T @ (space.Y.T @ f_d)
    rq = Q.T @ (space.Y.T @ read_d)
    w = np.asarray(omega_w, float)[:, None]
    coef = b[None, :] * (th[None, :] - 1j * w) / (th[None, :] ** 2 + w * w)
    return coef @ rq, th, Q, b, floppy, coef, tol


def _moduli_change(g_new, g_old):
    G1, G0 = 1.0 / g_new, 1.0 / g_old
    e1 = np.abs(G1.real - G0.real) / np.maximum(np.abs(G1.real), np.finfo(float).tiny)
    e2 = np.abs(G1.imag - G0.imag) / np.maximum(np.abs(G1.imag), np.finfo(float).tiny)
    return np.maximum(e1, e2)


def solve(problem, omega_w, *, rtol: float = 1e-6, progress: bool = False, basis=None, **options) -> Response:
    """U_wd of ``problem`` (a ResponseProblem with a non-scalar friction, or a scalar one) from
    mobility products, the one solver signature (``SOLVERS["hydro-krylov"]``).

    ``options``: ``max_dim``, ``residual``, ``strict`` of :func:`solve_arrays`. The floppy
    threshold is ``problem.floppy_tol``, or chosen from the Ritz values where the problem leaves
    it to the solver. ``basis``: must be None (the subspace is built for this drive).
    ``progress``: unused (the sweep reports through its SolveInfo).
    """
    if problem.friction.is_scalar:
        raise InputError(
            'route hydro-krylov is for a non-scalar friction (hydrodynamics = "rpy"); '
            "with a scalar friction use auto, modal, direct or krylov"
        )
    U_wd, info, _ = solve_arrays(
        problem.H,
        problem.f_d,
        omega_w,
        mobility=problem.friction,
        rtol=rtol,
        dimension=problem.dimension,
        floppy_tol=problem.floppy_tol,
        basis=basis,
        read_d=problem.r_d,
        **options,
    )
    return Response(U_wd=U_wd, info=info, basis=None)


def solve_arrays(
    H,
    f_d,
    omega_w,
    *,
    mobility,
    rtol: float | None = 1e-6,
    dimension: int | None = None,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    basis=None,
    read_d=None,
    max_dim: int = MAX_DIM,
    residual: bool = True,
    strict: bool = True,
):
    """U_wd of (M H + i w) U = M f for all frequencies from mobility products. Returns
    (U_wd, SolveInfo, RitzBasis), like :func:`.pencil.solve`.

    Parameters
    ----------
    H : (n, n) sparse, symmetric positive semi-definite, translation invariant (energy / length^2)
    f_d : (n,) float, balanced drive (zero net force; force)
    omega_w : (n_omega,) float, frequencies > 0 (time^-1)
    mobility : friction operator (ScalarFriction, PerNodeFriction or RPYFriction)
    rtol : float, requested relative accuracy of G' and G'' at every frequency (default 1e-6)
    dimension : int or None, d (default: the friction's, else 2)
    floppy_tol : float or None, Ritz values |theta| <= floppy_tol theta_max only flow; None (default):
        chosen from the Ritz values by :func:`.floppy.floppy_threshold` (round-off level n eps)
    basis : must be None (the subspace is rebuilt for every drive)
    read_d : (n,) float or None, the strain read-out r of the error estimate (default: f)
    max_dim : int, subspace dimension at most
    residual : bool, compute the true residual (k more mobility products)
    strict : bool, raise SolverError when the estimate stays above rtol (default); False: warn
        and return the last subspace's solution with its estimate (for convergence studies)

    Returns
    -------
    U_wd : (n_omega, n) complex
    info : SolveInfo, ``solver="hydro-krylov"``; ``error_estimate`` the estimated largest relative
        error of G' or G''; ``extra``: ``residual``, ``dim``, ``products`` (mobility products),
        ``inner_products``, ``poles``, ``friction``
    basis : RitzBasis
    """
    t0 = time.perf_counter()
    if basis is not None:
        raise InputError("the hydro-krylov route builds its subspace per drive: basis must be None")
    if rtol is None:
        rtol = 1e-6
    H = sp.csr_matrix(H)
    n = H.shape[0]
    f_d = np.asarray(f_d, float)
    omega_w = np.asarray(omega_w, float)
    if not (omega_w > 0).all():
        raise InputError("the hydro-krylov route needs frequencies w > 0")
    d = getattr(mobility, "dimension", None) or dimension or 2
    if n % d:
        raise InputError(f"{n} degrees of freedom are not {d}D")
    check_balanced(f_d, d)
    T1 = np.zeros((n, d))
    for c in range(d):
        T1[c::d, c] = 1.0
    leak = abs(H @ T1).max() / max(abs(H).max(), np.finfo(float).tiny)
    if leak > 1e-9:
        raise SolverError(
            f"the Hessian is not translation invariant (|H t| / |H| = {leak:.1e}): the "
            "zero-net-force formulation of the hydro-krylov route does not apply"
        )
    apply_m, drag, kind = mobility_operator(mobility, n)
    read_d = f_d if read_d is None else np.asarray(read_d, float)
    lam_top = float(abs(H).sum(axis=1).max())  # Gershgorin bound of H
    poles = _poles(omega_w, drag, lam_top)  # sigma_k = s_k zeta: H + sigma_k is factorised
    space = _Space(H, apply_m, d, n)
    start = np.column_stack([f_d, read_d])
    block = space.add(start)
    poly = space.last
    for _ in range(N_POLY):
        if block.shape[1] == 0:
            break
        block = space.add(space.HY[:, poly])
        poly = space.last
    I = sp.identity(n, format="csc")
    lus = [
        spla.splu(
            sp.csc_matrix(H + s * I),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options=dict(SymmetricMode=True),
        )
        for s in poles
    ]
    nxt = [start.copy() for _ in poles]  # per pole: the forces its next power acts on
    inner = 0
    history, g_old, est, invariant = [], None, np.inf, False
    while True:
        grew = blocked = False
        for k, lu in enumerate(lus):
            if nxt[k].shape[1] and space.dim + nxt[k].shape[1] > max_dim:
                blocked = True
            if nxt[k].shape[1] == 0 or space.dim + nxt[k].shape[1] > max_dim:
                continue
            F, it = _shift_invert(H, apply_m, lu, poles[k] / drag, drag, nxt[k], d)
            inner += it
            nxt[k] = space.add(F)  # rational Arnoldi: continue from the new orthonormal columns
            grew |= nxt[k].shape[1] > 0
        if block.shape[1] and space.dim + block.shape[1] <= max_dim:  # one more power of H M
            block = space.add(space.HY[:, poly])
            poly = space.last
            grew |= block.shape[1] > 0
        if not grew and not blocked:
            invariant = True  # every new direction deflated: the Galerkin solution is exact
        if not grew and (g_old is not None or invariant):
            break  # nothing new (max_dim, or the space is invariant)
        g, th, Q, b, floppy, coef, _ = _sweep(space, f_d, read_d, omega_w, floppy_tol)
        if g_old is not None:
            history.append(float(_moduli_change(g, g_old).max()))
            # the larger of the last two changes (one step can change G* by accident little)
            last = max(history[-2:])
            rho = (
                RHO_MAX
                if len(history) < 2 or history[-2] == 0
                else float(np.clip(history[-1] / history[-2], RHO_MIN, RHO_MAX))
            )
            est = last * rho / (1.0 - rho)
            if len(history) >= 2 and est <= SAFETY * rtol:
                break
        g_old = g
        if space.dim >= max_dim:
            break
    g, th, Q, b, floppy, coef, tol = _sweep(space, f_d, read_d, omega_w, floppy_tol)  # the final space's
    U_wd = coef @ (space.Y @ Q).T
    res = float("nan")
    if residual or invariant:
        MHY = space.apply_m(space.HY)
        Mf = space.apply_m(f_d)
        X = Q * 1.0
        R = (coef @ (MHY @ X).T) - Mf[None, :] + 1j * omega_w[:, None] * U_wd
        res = float(np.max(np.linalg.norm(R, axis=1)) / (np.linalg.norm(Mf) or 1.0))
    if invariant:  # exact up to round-off: the residual (and the last change, if any) bound it
        est = max(history[-1] if history else 0.0, res, 100 * np.finfo(float).eps)
    c_frac = float(np.linalg.norm(b[floppy]) / (np.linalg.norm(b) or 1.0))
    info = SolveInfo(
        solver="hydro-krylov",
        error_estimate=float(est),
        n_factorizations=len(lus),
        n_floppy=int(floppy.sum()),
        floppy_tol=tol,
        floppy_force_fraction=c_frac,
        seconds=time.perf_counter() - t0,
        extra=dict(
            residual=res,
            dim=space.dim,
            products=space.products,
            inner_products=inner,
            poles=poles.tolist(),
            friction=kind,
            drag=drag,
            steps=len(history) + 1,
            changes=history,
        ),
    )
    if not np.isfinite(est) or est > rtol:
        msg = (
            f"hydro-krylov did not reach rtol {rtol:g}: error estimate {est:.1e} at subspace "
            f"dimension {space.dim} (max_dim {max_dim}); raise max_dim or use the pencil route"
        )
        if strict:
            raise SolverError(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    basis = RitzBasis(rate_a=th, lambda_a=drag * th, floppy_a=floppy, drag=drag, dim=space.dim)
    return U_wd, info, basis
