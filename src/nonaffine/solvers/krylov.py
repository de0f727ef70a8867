"""The Krylov route: every frequency from one rational Krylov subspace (shift-invert, real poles).

A few real poles s_k > 0 (so H + s_k is positive definite even with floppy modes) are
factorised once each, by :func:`.factorization.factorize_spd` (a real sparse LU in SuperLU's
symmetric mode, about 0.6 of the complex factorisation of H + i w zeta that the direct route
needs per frequency, or MKL PARDISO's Cholesky where it is installed and wins: 3D from 1,000
dof, 2D from 10,000; ``factorization`` forces one). The subspace

    V = span{ (H + s_k)^-j [f, r],  H^i [f, r] }     j = 1..p_k, i = 0..N_POLY

(f the force, r the read-out, both in the block so that the strain r . U converges as fast as U)
is built with block Gram-Schmidt, twice (full reorthogonalisation), and deflation of dependent
vectors. H is projected to T = V^T H V = Q Theta Q^T (small and dense), and for every frequency

    U(w) = V Q (Theta + i w zeta)^-1 Q^T V^T f,

with the in-phase and out-of-phase parts written mode by mode as in the modal route, so neither
is a difference of nearly equal numbers at any w. Ritz values at or below ``floppy_tol``
theta_max are floppy: treated as exactly zero like the modal route does. The default floppy_tol
(None) is chosen from the Ritz values themselves at every step by
:func:`.floppy.floppy_threshold` (the rational Krylov space holds the slowest modes the drive and
the read-out reach, floppy ones included), and what counting them floppy may cost (their true
eigenvalue up to |theta| + n eps lambda_max) is added to the error estimate.

Poles: the swept band (clipped to [tol, 1] lambda_max, tol the given floppy_tol or, by default,
the round-off level n eps) cut into log-intervals of at most
four decades, one pole at each centre: two poles for 1e-7..1e3 at lambda_max ~ 6. A solve with
the factors costs ~1/40 of a factorisation, so each pole gets up to ``max_power`` = 30 powers
before a new pole is placed at the worst frequency.

Error estimate and stopping: every pole gets one more power per step until the error estimate
of G' and of G'' is below ``SAFETY * rtol`` at every frequency. The estimate is the change
between two successive subspaces corrected for slow convergence: with the contraction rho
(the ratio of the last two changes, clipped to [RHO_MIN, RHO_MAX]) the error left is
rho / (1 - rho) times the change. The returned solution is the later subspace's; tests check
the estimate against ``direct``. The true residual ||(H + i w zeta) U - f|| / ||f|| is
computed for every frequency (without forming it) and reported too.

Above the spectrum, w zeta >= SERIES_RATIO lambda_max, the Neumann series
(:func:`high_frequency_series`) replaces the subspace: exact to round-off node by node, which the
per-node non-affinity needs (the subspace gives the tiny deep amplitudes only an absolute
accuracy), and a few dozen sparse products for all those frequencies together. lambda_max is
bounded by the Gershgorin bound for the subspace's stopping test and by the top Ritz pair at the
end; a guard falls back to the subspace where the series' residual is not round-off.

Letters: d degree of freedom (2N), m basis vector, j Ritz pair, w frequency, k pole.
"""

from __future__ import annotations

import logging
import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError
from ..util.threads import in_stage
from . import direct
from . import factorization as fz
from .base import Response, SolveInfo, scalar_drag
from .floppy import roundoff_level
from .krylov_space import RHO_MAX, RHO_MIN, SAFETY, Basis, FieldWatch, Projection, ritz_lambda_max
from .modal import (
    NEGLIGIBLE_FLOPPY_FORCE,  # below it ||P_floppy f|| / ||f|| is round-off
)

_log = logging.getLogger("nonaffine.krylov")  # progress lines (the CLI's handler shows them)

DEFAULT_FLOPPY_TOL = None  # None: chosen from the Ritz values (.floppy.floppy_threshold)
POLE_RATIO = 1e4  # each initial pole serves up to four decades of w zeta (measured: fewer
# factorisations and more solves per pole are the cheaper trade; one solve is ~1/40 of a factorisation)
SERIES_RATIO = 1.2  # the high-frequency series serves w zeta >= SERIES_RATIO lambda_max
SERIES_TOL = 1e-20  # its last term, relative to |f| (with the 1 / (w zeta) the amplitudes get)
SERIES_ERROR = 20 * np.finfo(float).eps  # the series' error estimate of G', G'': round-off of
# its sums (measured: up to 4 eps against direct, tests/test_defaults_extremes.py)
FIELD_STEPS = 20  # growth steps for the field (``field_error``) after G', G'' converged; then exact solves
N_POLY = 5  # H^i [f, r], i = 1..N_POLY: the high-frequency expansion to (lambda / w zeta)^5


def factorize_spd(A):
    """Real sparse LU of a symmetric positive definite matrix, in SuperLU's symmetric mode
    (what partial and bulk use; the krylov poles go through :mod:`.factorization`).

    A symmetric ordering and diagonal pivots make this several times cheaper than the default
    COLAMD ordering (measured at 50,000 dof: 0.6 s against 1.5 s).
    """
    return spla.splu(
        sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
    )


def gershgorin_bound(H) -> float:
    """An upper bound of the largest eigenvalue of the symmetric H: the largest absolute row sum."""
    return float(abs(H).sum(axis=1).max())


def initial_poles(
    omega_w, drag: float, lambda_top: float, ratio: float = POLE_RATIO, floor: float = 1e-14
) -> np.ndarray:
    """Real poles for the swept w zeta, clipped to [floor lambda_top, lambda_top]: the band cut
    into log-intervals of at most ``ratio``, a pole at each one's geometric centre (the solver
    passes its floppy threshold as ``floor``: slower modes count as floppy). A pole at the top
    of the band as well (the stiff modes) cost one more factorisation for no fewer solves
    (measured at 50,000 dof)."""
    wz = np.asarray(omega_w, float) * drag
    hi = min(wz.max(), lambda_top)
    lo = min(max(wz.min(), lambda_top * floor), hi)
    n = int(np.ceil(np.log(hi / lo) / np.log(ratio) - 1e-9))
    if n <= 0:
        return np.array([hi])
    edges = np.geomspace(lo, hi, n + 1)
    return np.sqrt(edges[:-1] * edges[1:])


def _moduli_shape(gamma_w):
    """(G', G'') up to the common factor sigma: gamma' / |gamma|^2, gamma'' / |gamma|^2."""
    g1, g2 = gamma_w.real, -gamma_w.imag
    mag2 = g1 * g1 + g2 * g2
    return g1 / mag2, g2 / mag2


def high_frequency_series(H, f_d, omega_w, drag, lam_top, *, chunk: int = 32, max_terms: int = 400):
    """U_wd at w zeta > lam_top >= lambda_max by the Neumann series

        U = (H + i w zeta)^-1 f = (1 / (i w zeta)) sum_k (i q B)^k f,   B = H / lam_top,
        q = lam_top / (w zeta) < 1,

    so Re U = (1 / w zeta) sum_{k odd} (-1)^((k-1)/2) q^k B^k f and
    -Im U = (1 / w zeta) sum_{k even} (-1)^(k/2) q^k B^k f: the small in-phase part is a sum, not
    a difference. The vectors B^k f (||B|| <= 1, no overflow) are made once for all these
    frequencies, one sparse product each, and summed in chunks of ``chunk`` terms by dense
    products, until the next term of the slowest frequency, q_max^k ||B^k f||, is below
    SERIES_TOL ||f|| (they fall as (lambda_max / w zeta)^k).

    Node by node, B^k f vanishes at nodes more than k bonds from the driven ones, so a node d
    bonds deep, which moves ~q^d, is summed from its own leading term: every node gets its own
    relative accuracy (the per-node non-affinity weighs the tiny deep amplitudes as much as the
    large ones; a subspace gives them only an absolute accuracy relative to max |U|).

    Returns (U_wd, number of terms).
    """
    wz_w = np.asarray(omega_w, float) * drag
    f_d = np.asarray(f_d, float)
    Ur = np.zeros((wz_w.size, f_d.size))
    Ui = np.zeros((wz_w.size, f_d.size))
    if wz_w.size == 0:
        return Ur + 0j, 0
    q_w = lam_top / wz_w
    q_max = float(q_w.max())
    if not q_max < 1:
        raise ValueError("the high-frequency series needs w zeta > lambda_max")
    Hs = H / lam_top
    b = f_d.copy()
    stop = SERIES_TOL * (np.linalg.norm(f_d) or 1.0)
    k_done, done = 0, False
    while not done and k_done < max_terms:
        rows = []
        while len(rows) < chunk:
            with np.errstate(under="ignore"):
                if q_max ** (k_done + len(rows)) * np.linalg.norm(b) <= stop:
                    done = True
                    break
            rows.append(b)
            b = Hs @ b
        if not rows:
            break
        k = np.arange(k_done, k_done + len(rows))
        B_kd = np.array(rows)
        with np.errstate(under="ignore"):
            c_wk = q_w[:, None] ** k[None, :] / wz_w[:, None]
        sign_k = np.where(k % 4 < 2, 1.0, -1.0)  # (-1)^floor(k/2)
        odd = k % 2 == 1
        Ur += (c_wk * np.where(odd, sign_k, 0.0)[None, :]) @ B_kd
        Ui -= (c_wk * np.where(odd, 0.0, sign_k)[None, :]) @ B_kd
        k_done += len(rows)
    U_wd = np.empty(Ur.shape, complex)
    U_wd.real, U_wd.imag = Ur, Ui
    return U_wd, k_done


def true_residuals(H, f_d, omega_w, drag, U_wd) -> np.ndarray:
    """||(H + i w zeta) U - f|| per frequency: one sparse product per frequency, real arithmetic."""
    HUr = (H @ np.ascontiguousarray(U_wd.real.T)).T
    HUi = (H @ np.ascontiguousarray(U_wd.imag.T)).T
    wz = (np.asarray(omega_w, float) * drag)[:, None]
    Rr = HUr - wz * U_wd.imag - f_d[None, :]
    Ri = HUi + wz * U_wd.real
    return np.sqrt(np.sum(Rr * Rr, axis=1) + np.sum(Ri * Ri, axis=1))


@in_stage("sparse")
def solve(problem, omega_w, *, rtol: float = 1e-6, progress: bool = False, basis=None, **options) -> Response:
    """U_wd of ``problem`` (scalar friction) from one rational Krylov subspace.

    ``options``: the growth controls of :func:`solve_arrays` (``poles``, ``pole_ratio``,
    ``max_power``, ``max_poles``, ``max_dim``, ``series_ratio``) and ``factorization``.
    ``basis``: unused (the subspace is built for the drive and read-out of this problem).
    """
    drag = scalar_drag(problem, "krylov")
    options.setdefault("dimension", problem.dimension)
    U_wd, info = solve_arrays(
        problem.H,
        problem.f_d,
        omega_w,
        drag=drag,
        rtol=rtol,
        read_d=problem.r_d,
        floppy_tol=problem.floppy_tol,
        progress=progress,
        **options,
    )
    return Response(U_wd=U_wd, info=info, basis=None)


def solve_arrays(
    H,
    f_d,
    omega_w,
    *,
    drag: float,
    rtol: float = 1e-6,
    read_d=None,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    poles=None,
    pole_ratio: float = POLE_RATIO,
    max_power: int = 30,
    max_poles: int = 12,
    max_dim: int = 600,
    series_ratio: float | None = SERIES_RATIO,
    progress: bool = False,
    factorization: str | None = None,
    dimension: int | None = None,
    field_error=None,
):
    """U_wd for all frequencies from one rational Krylov subspace, on loose arrays. Returns (U_wd, SolveInfo).

    Parameters
    ----------
    H : (2N, 2N) sparse, symmetric positive semi-definite
    f_d : (2N,) float, the force amplitude
    omega_w : (n_omega,) float, angular frequencies
    drag : float, zeta
    rtol : float
        Requested relative accuracy of G' and G'' (each, at every frequency), read out through
        ``read_d`` (default: the compliance f . U).
    read_d : (2N,) float or None, the strain read-out r (gamma* = r . U)
    floppy_tol : float or None, Ritz values |theta| <= floppy_tol lambda_max are floppy; None
        (default): chosen from the Ritz values by :func:`.floppy.floppy_threshold` (reported in
        ``SolveInfo.floppy_tol``), and the poles reach down to the round-off level n eps
    poles : sequence of float or None, initial real poles (default: :func:`initial_poles`, one at
        the centre of each log-interval of at most ``pole_ratio`` across the swept w zeta)
    max_power, max_poles, max_dim : limits of the growth; SolverError when rtol is not met.
    series_ratio : frequencies with w zeta >= series_ratio lambda_max (the top Ritz pair's bound,
        :func:`.krylov_space.ritz_lambda_max`) are served
        by the high-frequency series instead (:func:`high_frequency_series`: exact node by node,
        a few dozen sparse products for all of them); None: the subspace serves every frequency.
    factorization : "auto", "superlu", "pardiso" or None (:data:`.factorization.DEFAULT_BACKEND`)
        the backend of the poles' factorisations (:func:`.factorization.factorize_spd`);
        ``dimension`` (2, 3 or None) sets auto's size threshold.
    field_error : callable or None
        What the caller reads off the whole field besides the strain (the per-node non-affinity):
        ``field_error(U_sd, e_s)`` -> (n,) the error of those numbers per frequency if no
        component block of U is off by more than e_s. Given, the subspace also grows until that
        error is below rtol, with e_s the field's error estimate (the 2-norm change of U between
        the last two subspaces, corrected for slow convergence as G' and G'' are, over SAFETY;
        where the series serves, the rigorous ||residual|| / (w zeta)), and it is part of
        ``error_estimate`` (``extra["field_error_w"]``, ``extra["field_abs_error_w"]``).

    The returned SolveInfo has ``error_estimate`` the largest estimated relative error of G' or
    G'' (the change between the last two subspaces times rho / (1 - rho), plus what counting
    the floppy Ritz values as zero may cost; SERIES_ERROR, round-off, where the series serves);
    ``extra`` holds ``residual`` (the largest relative residual ||(H + i w zeta) U - f|| / ||f||
    of the returned U), ``residual_w`` per frequency, ``error_w`` (the estimate per frequency),
    ``poles``, ``powers`` (solves per pole), ``backends`` (the factorisation backend of each
    pole), ``dim``, ``history`` (the estimate after each
    growth step) and ``series`` (how many frequencies the series served). ``n_floppy`` counts
    the floppy Ritz values, the floppy modes the subspace reaches (not all of H's:
    :mod:`.partial` counts those); ``floppy_force_fraction`` is the drive's share on them, and
    above 1e-9 a RuntimeWarning says the network flows (then the floppy parts are kept,
    u'' = f_a / (w zeta), as in the modal route; below it they are round-off and dropped).

    Growth: at each step every pole gets one more power (growing only the poles nearest to the
    unconverged frequencies was cheaper but stalled unseen: 1.5e-5 against an estimate of 1e-8,
    tests); when every pole has had ``max_power`` powers, a new pole at the worst frequency.

    The guarantee covers G' and G'' (the strain read-out), and with ``field_error`` what that
    callable reads off the field. Without it the whole field U is only as accurate as
    ``residual`` says, absolutely (the per-node non-affinity was off by 5.8e-3 on a 24 x 24
    lattice, issue 21).
    """
    t0 = time.perf_counter()
    H = sp.csc_matrix(H, dtype=float)
    n = H.shape[0]
    f_d = np.asarray(f_d, float)
    r_d = f_d if read_d is None else np.asarray(read_d, float)
    omega_w = np.asarray(omega_w, float)
    if not rtol > 0:
        raise SolverError(f"rtol must be positive, got {rtol}")
    norm_f = np.linalg.norm(f_d) or 1.0
    lam_bound = gershgorin_bound(H)
    wz_w = omega_w * drag
    # the subspace leaves to the series the frequencies above series_ratio times the Gershgorin
    # bound; at the end the series takes over down to series_ratio times the sharper Ritz bound
    series_w = (wz_w >= series_ratio * lam_bound) if series_ratio is not None else np.zeros(omega_w.size, bool)
    lam_top = lam_bound
    loop_w = ~series_w  # the frequencies the subspace's stopping test watches
    omega_sub = omega_w[loop_w] if loop_w.any() else omega_w[:1]
    pole_floor = roundoff_level(n) if floppy_tol is None else floppy_tol
    if poles is None:
        poles = initial_poles(omega_sub, drag, lam_top, pole_ratio, floor=pole_floor)
    poles = [float(s) for s in poles]
    if min(poles) <= 0:
        raise SolverError(f"poles must be positive (H + s must be definite), got {min(poles)}")
    eye = sp.identity(n, format="csc")
    basis = Basis(H, 64)
    start = np.column_stack([f_d, r_d])
    blk = basis.add(start)  # polynomial part: H^i [f, r], i = 0..N_POLY, as Krylov blocks
    for _ in range(N_POLY):
        if blk.shape[1]:
            blk = basis.add(H @ blk)
    lus, last, powers = [], [], []

    def add_pole(s):
        lus.append(fz.factorize_spd(H + s * eye, backend=factorization, dimension=dimension))
        last.append(start)
        powers.append(0)
        return grow(len(lus) - 1)

    def grow(k):
        Y = lus[k].solve(np.asfortranarray(last[k]))
        new = basis.add(Y)
        # the next power acts on the new directions (same span as (H + s)^-(j+1) [f, r])
        last[k] = new if new.shape[1] else Y / np.linalg.norm(Y, axis=0)
        powers[k] += 1
        return new.shape[1]

    for s in poles:
        add_pole(s)
    target = SAFETY * rtol
    prev, history, invariant = None, [], False
    est_s = np.full(omega_sub.size, np.inf)  # the error estimate per frequency
    change_s = np.full(omega_sub.size, np.nan)  # the change of the step before
    field = FieldWatch(field_error, omega_sub.size, FIELD_STEPS)
    while True:
        proj = Projection(basis, f_d, r_d, floppy_tol, lam_bound)
        drop_floppy = proj.floppy_force(norm_f) < NEGLIGIBLE_FLOPPY_FORCE
        C_sj = proj.coefficients(omega_sub, drag, drop_floppy)
        gamma_s = C_sj @ proj.r_j
        G1, G2 = _moduli_shape(gamma_s)
        floor_s = np.maximum(*proj.floppy_error(omega_sub, drag, gamma_s, drop_floppy))
        if prev is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                ch = np.maximum(np.abs(G1 - prev[0]) / np.abs(G1), np.abs(G2 - prev[1]) / np.abs(G2))
                ch = np.where(np.isfinite(ch), ch, np.inf)
                # geometric convergence at rate rho: the error left is rho / (1 - rho) times the
                # change; rho from the last two changes, at least RHO_MIN, at most RHO_MAX
                rho = np.clip(ch / change_s, RHO_MIN, RHO_MAX)
                rho = np.where(np.isfinite(rho), rho, RHO_MAX)
            est_s = ch * rho / (1 - rho)
            change_s = ch
        field.step(proj, C_sj)
        if prev is not None:
            history.append(float(est_s.max()))
            if progress:
                _log.info("krylov: dim %d, poles %d, estimate %.2e", basis.m, len(lus), est_s.max())
            if est_s.max() <= target and field.done(proj, C_sj, rtol, basis.m >= max_dim):
                break
            if basis.m >= max_dim:
                raise SolverError(
                    f"krylov: rtol {rtol:g} not met with {basis.m} vectors and "
                    f"{len(lus)} poles (largest error estimate {est_s.max():.2e})"
                )
        first = prev is None
        prev = (G1, G2)
        if not first and min(powers) >= max_power and len(lus) < max_poles:
            # every pole has had its powers: a new one at the worst frequency
            worst = int(np.argmax(est_s if field.est_s is None else field.est_s))
            s = max(omega_sub[worst] * drag, pole_floor * lam_top)
            poles.append(s)
            if not add_pole(s):  # all its directions deflated: the subspace cannot grow here, and
                break  # an unchanged subspace's zero change is no estimate (the last one stands)
            change_s[:] = np.nan  # a new pole: a new sequence
            continue
        added = sum(grow(k) for k in range(len(lus)))
        if not added:  # every direction deflated: the subspace is invariant, U exact
            invariant = True
            est_s = np.full(omega_sub.size, 10 * np.finfo(float).eps)  # round-off only
            field.invariant(proj, C_sj, n)
            break
    n_terms = 0
    if series_ratio is not None and lam_bound > 0:
        lam_top = min(lam_bound, ritz_lambda_max(H, basis.active @ proj.Q[:, -1], proj.theta_j[-1]))
        series_w = (wz_w >= series_ratio * lam_top) & (wz_w > lam_top)
    U_wd = np.empty((omega_w.size, n), complex)
    res_w = np.empty(omega_w.size)
    sub_w = ~series_w
    if series_w.any():
        Hr = H.tocsr()  # symmetric: CSR products are the faster ones
        with np.errstate(over="ignore", invalid="ignore"):
            U_wd[series_w], n_terms = high_frequency_series(Hr, f_d, omega_w[series_w], drag, lam_top)
            res_w[series_w] = true_residuals(Hr, f_d, omega_w[series_w], drag, U_wd[series_w]) / norm_f
        # a guard: the series converges only above lambda_max; where it did not, the subspace
        bad = np.flatnonzero(series_w)[~(res_w[series_w] <= 1e-12)]
        if bad.size and not np.all(wz_w[bad] >= series_ratio * lam_bound):
            series_w[bad[wz_w[bad] < series_ratio * lam_bound]] = False
            sub_w = ~series_w
    if sub_w.any():
        C_sj = proj.coefficients(omega_w[sub_w], drag, drop_floppy)
        U_wd[sub_w] = proj.displacements(C_sj)
        res_w[sub_w] = proj.residual_norms(C_sj, omega_w[sub_w], drag, f_d) / norm_f
    err_w = np.full(omega_w.size, SERIES_ERROR)
    if loop_w.any():  # the subspace's convergence, plus what the floppy count may cost
        # reported as est / SAFETY: the stopping test (est <= SAFETY rtol) then reads "reported
        # estimate <= rtol", and the margin covers the contraction model's misses (measured: the
        # bare est was 1.06x below the true error on a lattice at bending 1e-10)
        err_w[loop_w] = est_s / SAFETY + floor_s
    err_w[series_w] = SERIES_ERROR
    field_w = e_field_w = None
    n_exact = 0
    if field.on:
        field_w, e_field_w = np.zeros(omega_w.size), np.zeros(omega_w.size)
        e_field_w[loop_w] = field.e_s
        # rigorous where the series serves: ||(H + i w zeta)^-1|| <= 1 / (w zeta) for H >= 0
        e_field_w[series_w] = res_w[series_w] * norm_f / wz_w[series_w]
        field_w[:] = field_error(U_wd, e_field_w)
        redo = np.flatnonzero(field_w > rtol)
        if redo.size:  # the subspace's field is not good enough there: one exact solve each
            U_wd[redo], _ = direct.solve_arrays(H, f_d, omega_w[redo], drag=drag, factorization=factorization)
            res_w[redo] = true_residuals(H.tocsr(), f_d, omega_w[redo], drag, U_wd[redo]) / norm_f
            # an exact solve is the reference: its field carries round-off only (the residual
            # over w zeta would be a bound, a useless one at low w)
            e_field_w[redo] = 16 * np.finfo(float).eps * np.linalg.norm(U_wd[redo], axis=1)
            field_w[redo] = field_error(U_wd[redo], e_field_w[redo])
            err_w[redo] = np.maximum(res_w[redo], 10 * np.finfo(float).eps)
            n_exact = redo.size
        err_w = np.maximum(err_w, field_w)
    floppy_frac = proj.floppy_force(norm_f)
    if not drop_floppy:
        warnings.warn(
            f"the drive has a share {floppy_frac:.2e} on floppy modes: the network flows (G' -> 0 as w -> 0)",
            RuntimeWarning,
            stacklevel=2,
        )
    if err_w.max() > rtol:
        warnings.warn(
            f"krylov: achieved error estimate {err_w.max():.1e} is above the requested rtol "
            f"{rtol:g} (round-off, or floppy modes driven at w zeta near their threshold "
            f"{proj.floppy_tol:.1e} lambda_max)",
            RuntimeWarning,
            stacklevel=2,
        )
    info = SolveInfo(
        solver="krylov",
        error_estimate=float(err_w.max()),
        n_factorizations=len(lus) + n_exact,
        n_floppy=int(proj.floppy_j.sum()),
        floppy_tol=proj.floppy_tol,
        floppy_force_fraction=floppy_frac,
        seconds=time.perf_counter() - t0,
        extra=dict(
            residual=float(res_w.max()),
            residual_w=res_w,
            error_w=err_w,
            poles=poles,
            powers=list(powers),
            dim=basis.m,
            history=history,
            invariant=invariant,
            series=int(series_w.sum()),
            series_terms=n_terms,
            lambda_top=lam_top,
            backends=[lu.backend for lu in lus],
            field_error_w=field_w,
            field_abs_error_w=e_field_w,
            field_exact_solves=n_exact,
            factorization="real SPD factorisation of H + s, one per pole: "
            + ", ".join(sorted(set(lu.backend for lu in lus))),
        ),
    )
    return U_wd, info
