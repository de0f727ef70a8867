"""The modal route: dense eigen-decomposition of H, then the exact mode sum (the reference).

Mode by mode (docs/conventions.md), with f_a = h_a . f and tau_a = zeta / lambda_a:

    u'_a  = f_a lambda_a / (lambda_a^2 + (w zeta)^2)
    u''_a = f_a w zeta   / (lambda_a^2 + (w zeta)^2)

which is Re and -Im of f_a / (lambda_a + i w zeta), written so that neither part is a difference
of nearly equal numbers at any w. Floppy modes (|lambda_a| <= floppy_tol * lambda_max) are given
lambda_a = 0: they only flow, u'_a = 0 and u''_a = f_a / (w zeta), as in the paper. The default
floppy_tol is chosen from the spectrum (:func:`.floppy.floppy_threshold`: the round-off level
n eps, or a clear gap just above it), never a fixed number.

Error estimate (``SolveInfo.error_estimate``): the largest relative error of G' or G'' over the
frequencies, from the strain read-out r . U, as the sum of

* the next refinement correction r . (H + i w zeta)^-1 R of the residual R left after
  refinement, times MODAL_SAFETY (the refinement's own error estimate), and eps times the sum
  of the modes' |r_a U_a| (the round-off of the mode sum);
* what counting a mode floppy may cost if it is not: a floppy mode's true eigenvalue is at most
  its computed |lambda_a| plus the round-off level n eps lambda_max (:func:`floppy_bound`), and
  its term f_a / (i w zeta) is off by at most what that eigenvalue would change
  (:func:`floppy_error`);

each error of gamma* = gamma' - i gamma'' converted to G' = sigma gamma' / |gamma|^2 and
G'' = sigma gamma'' / |gamma|^2 as |d gamma| / |gamma'| + 2 |d gamma| / |gamma| (and with
gamma''). ``extra["residual"]`` keeps the relative residual ||(H + i w zeta) U - f|| / ||f||.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import SolverError
from ..util.threads import in_stage
from . import policy
from .base import Response, SolveInfo, check_rtol, scalar_drag
from .floppy import resolve as resolve_floppy_tol
from .floppy import roundoff_level

DEFAULT_FLOPPY_TOL = None  # None: chosen from the spectrum (.floppy.floppy_threshold)
MODAL_SAFETY = 10.0  # the refinement's next correction, times this, estimates what is left
MAX_REFINE = 3  # refinement steps at most (one unless the error estimate is above rtol / 10)
NEGLIGIBLE_FLOPPY_FORCE = 1e-9  # ||P_floppy f|| / ||f|| above this: the drive makes the network flow
MAX_DENSE_DOF = policy.DENSE_EIGEN_MAX_DOF  # the limit lives in .policy (with its memory estimate)


@dataclass(frozen=True)
class ModalBasis:
    """Eigenpairs of H.

    Attributes
    ----------
    lambda_a : (M,) float     eigenvalues, ascending; floppy ones set to exactly 0
    lambda_raw_a : (M,) float eigenvalues as computed
    h_da : (2N, M) float or None   normalised eigenvectors (None when not asked for)
    floppy_a : (M,) bool      floppy modes
    floppy_tol : float        relative threshold used (the one given, or the one chosen from
                              the spectrum by :func:`.floppy.floppy_threshold`)
    """

    lambda_a: np.ndarray
    lambda_raw_a: np.ndarray
    h_da: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())


@in_stage("dense")
def decompose(H, *, floppy_tol: float | None = DEFAULT_FLOPPY_TOL, vectors: bool = True) -> ModalBasis:
    """Dense eigen-decomposition of the symmetric matrix ``H`` (sparse or dense).

    ``floppy_tol``: |lambda| <= floppy_tol lambda_max is floppy; None (default): chosen from
    the spectrum (:func:`.floppy.floppy_threshold`)."""
    n = H.shape[0]
    policy.check_dense(n, "eigh" if vectors else "eigvalsh")
    A = H.toarray() if hasattr(H, "toarray") else np.asarray(H, dtype=float)
    A = 0.5 * (A + A.T)
    if vectors:
        lam, h = sla.eigh(A, overwrite_a=True, check_finite=False)
    else:
        lam, h = sla.eigh(A, eigvals_only=True, overwrite_a=True, check_finite=False), None
    scale = max(float(np.abs(lam).max()), np.finfo(float).tiny)
    floppy_tol = resolve_floppy_tol(floppy_tol, lam, scale, n)
    floppy = np.abs(lam) <= floppy_tol * scale
    unstable = lam < -floppy_tol * scale
    if unstable.any():
        warnings.warn(
            f"{int(unstable.sum())} negative eigenvalues below -{floppy_tol:g} lambda_max "
            f"(most negative {lam.min():.3e}): the configuration is not a stable minimum",
            RuntimeWarning,
            stacklevel=2,
        )
    lam_used = np.where(floppy, 0.0, lam)
    return ModalBasis(lambda_a=lam_used, lambda_raw_a=lam, h_da=h, floppy_a=floppy, floppy_tol=floppy_tol)


def mode_coefficients(basis: ModalBasis, f_a: np.ndarray, omega_w: np.ndarray, drag: float) -> np.ndarray:
    """Complex amplitudes U_a(w) = f_a / (lambda_a + i w zeta), shape (n_omega, M), cancellation-free."""
    lam = basis.lambda_a[None, :]
    wz = (np.asarray(omega_w, float) * drag)[:, None]
    denom = lam * lam + wz * wz
    return f_a[None, :] * (lam - 1j * wz) / denom


@in_stage("dense")
def solve(
    problem,
    omega_w,
    *,
    rtol: float | None = None,
    progress: bool = False,
    basis: ModalBasis | None = None,
    refine: bool = True,
) -> Response:
    """U_wd of ``problem`` (a scalar-friction ResponseProblem) for all ``omega_w`` by the mode sum.

    ``basis``: a ModalBasis of ``problem.H`` to reuse (returned in ``Response.basis``);
    ``rtol``, ``refine``: as :func:`solve_arrays`. ``progress`` is accepted for the common
    signature (the mode sum has no long loop to report).
    """
    drag = scalar_drag(problem, "modal")
    U_wd, info, basis = solve_arrays(
        problem.H,
        problem.f_d,
        omega_w,
        drag=drag,
        rtol=rtol,
        floppy_tol=problem.floppy_tol,
        basis=basis,
        refine=refine,
        read_d=problem.r_d,
    )
    return Response(U_wd=U_wd, info=info, basis=basis)


def solve_arrays(
    H,
    f_d,
    omega_w,
    *,
    drag: float,
    rtol: float | None = None,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    basis: ModalBasis | None = None,
    refine: bool = True,
    read_d=None,
):
    """The kernel of :func:`solve` on loose arrays. Returns (U_wd, SolveInfo, basis).

    ``rtol``: exact up to round-off; a RuntimeWarning if the error estimate (of G' and G'',
    read out by ``read_d``, default f; module docstring) is above it.

    With ``refine`` (default) one step of iterative refinement follows (up to MAX_REFINE while
    the error estimate is above rtol / 10), the modal operator applied to the sparse residual: it brings the absolute error of nodes whose amplitude is
    many orders below the largest (deep inside the network at high w) from eps max|U| down to
    about eps times their own size, which the non-affinity needs.
    """
    t0 = time.perf_counter()
    if basis is None:
        basis = decompose(H, floppy_tol=floppy_tol, vectors=True)
    if basis.h_da is None:
        raise SolverError("the modal solver needs eigenvectors")
    omega_w = np.asarray(omega_w, float)
    f_a = basis.h_da.T @ f_d
    U_wd = mode_coefficients(basis, f_a, omega_w, drag) @ basis.h_da.T
    norm_f = np.linalg.norm(f_d) or 1.0
    r_d = f_d if read_d is None else np.asarray(read_d, float)
    R_wd = _residual_vectors(H, f_d, omega_w, drag, U_wd, basis)
    for step in range(MAX_REFINE if refine else 0):
        # more steps only while the estimate is above rtol / 10 (eigh's eigenvectors of soft
        # modes can leave 1e-7 in G'' at low w after one step: tests/test_rigidity.py networks)
        U_wd -= _apply_modal(basis, R_wd, omega_w, drag)
        R_wd = _residual_vectors(H, f_d, omega_w, drag, U_wd, basis)
        if rtol is None or step == MAX_REFINE - 1:
            break
        err_w = _error_estimate(basis, f_a, r_d, R_wd, U_wd, omega_w, drag)
        if not err_w.max() > 0.1 * rtol:
            break
    residual_w = np.linalg.norm(R_wd, axis=1) / norm_f
    err_w = _error_estimate(basis, f_a, r_d, R_wd, U_wd, omega_w, drag)
    floppy_frac = float(np.linalg.norm(f_a[basis.floppy_a]) / norm_f)
    if floppy_frac > NEGLIGIBLE_FLOPPY_FORCE:
        warnings.warn(
            f"the drive has a share {floppy_frac:.2e} on {basis.n_floppy} floppy modes: the "
            "network flows (G' -> 0 as w -> 0)",
            RuntimeWarning,
            stacklevel=2,
        )
    info = SolveInfo(
        solver="modal",
        error_estimate=float(err_w.max()),
        n_factorizations=0,
        n_floppy=basis.n_floppy,
        floppy_tol=basis.floppy_tol,
        floppy_force_fraction=floppy_frac,
        seconds=time.perf_counter() - t0,
        extra=dict(residual=float(residual_w.max()), residual_w=residual_w, error_w=err_w),
    )
    return U_wd, check_rtol(info, rtol), basis


def _apply_modal(basis: ModalBasis, R_wd, omega_w, drag):
    """(H + i w zeta)^-1 applied to each row of R_wd by the mode sum, floppy lambda as 0."""
    P_wa = R_wd @ basis.h_da
    lam = basis.lambda_a[None, :]
    wz = (omega_w * drag)[:, None]
    return (P_wa * (lam - 1j * wz) / (lam * lam + wz * wz)) @ basis.h_da.T


def _residual_vectors(H, f_d, omega_w, drag, U_wd, basis):
    """(H + i w zeta) U - f per frequency, with floppy eigenvalues counted as zero (as solved)."""
    HU = (H @ U_wd.T).T
    h_f = basis.h_da[:, basis.floppy_a]
    if h_f.shape[1]:  # remove the round-off H h_a lambda_raw part the solve deliberately ignores
        HU = HU - ((U_wd @ h_f) * basis.lambda_raw_a[basis.floppy_a]) @ h_f.T
    return HU + 1j * (omega_w[:, None] * drag) * U_wd - f_d[None, :]


def moduli_error(gamma_w, d1_w, d2_w=None):
    """Relative errors of G' and G'' (n_omega,) each, against the true values, from error
    bounds d1 of gamma' and d2 of gamma'' (d2 = d1 if not given). G' = sigma gamma' / |gamma|^2,
    so to first order dG'/G' <= d1 / |gamma'| + 2 |d gamma| / |gamma|; the true gamma' may be as
    small as |gamma'| - d1, so that is the denominator (inf where the bound reaches the value:
    then nothing is known)."""
    d2_w = d1_w if d2_w is None else d2_w
    g1, g2 = np.abs(gamma_w.real), np.abs(gamma_w.imag)
    mag = np.abs(gamma_w)
    dmag = np.hypot(d1_w, d2_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo1, lo2, lom = g1 - d1_w, g2 - d2_w, mag - dmag
        e1 = np.where((lo1 > 0) & (lom > 0), d1_w / lo1 + 2 * dmag / lom, np.inf)
        e2 = np.where((lo2 > 0) & (lom > 0), d2_w / lo2 + 2 * dmag / lom, np.inf)
    return np.where(np.isnan(e1), np.inf, e1), np.where(np.isnan(e2), np.inf, e2)


def floppy_error(lam_bound, r_a, f_a, omega_w, drag):
    """Bounds (d1, d2), each (n_omega,), of the errors of gamma' and gamma'' from treating as
    floppy (lambda = 0) modes whose true eigenvalue may be up to ``lam_bound`` (scalar, or one
    per mode): the term f_a / (i w zeta) against f_a / (lam + i w zeta) differs by
    f_a lam / (lam^2 + (w zeta)^2) in the real part and f_a lam^2 / (w zeta (lam^2 + (w zeta)^2))
    in the imaginary part (both grow with lam up to w zeta), summed with |r_a|."""
    wz = np.asarray(omega_w, float)[:, None] * drag
    if np.size(r_a) == 0:
        return np.zeros(wz.shape[0]), np.zeros(wz.shape[0])
    b = np.broadcast_to(np.asarray(lam_bound, float), np.shape(r_a))[None, :]
    s = np.abs(r_a * f_a)[None, :]
    lam = np.minimum(b, wz)  # the real part's bound is largest at lam = w zeta
    d1 = np.sum(s * lam / (lam**2 + wz**2), axis=1)
    d2 = np.sum(s * b**2 / (wz * (b**2 + wz**2)), axis=1)
    return d1, d2


def floppy_bound(lambda_raw_a, lambda_max: float, n: int):
    """How large the true eigenvalue of a mode counted floppy may be: its computed |lambda| plus
    the round-off level n eps lambda_max (per mode)."""
    return np.abs(lambda_raw_a) + roundoff_level(n) * lambda_max


def _error_estimate(basis: ModalBasis, f_a, r_d, R_wd, U_wd, omega_w, drag):
    """The largest relative error of G' and G'' per frequency (module docstring)."""
    eps = np.finfo(float).eps
    gamma_w = U_wd @ r_d
    corr_w = _apply_modal(basis, R_wd, omega_w, drag) @ r_d
    r_a = basis.h_da.T @ r_d
    C_wa = mode_coefficients(basis, f_a, omega_w, drag)
    scale = max(float(np.abs(basis.lambda_raw_a).max()), np.finfo(float).tiny)
    fl = basis.floppy_a
    f1, f2 = floppy_error(floppy_bound(basis.lambda_raw_a[fl], scale, r_d.size), r_a[fl], f_a[fl], omega_w, drag)
    d1 = MODAL_SAFETY * np.abs(corr_w.real) + eps * (np.abs(C_wa.real) @ np.abs(r_a)) + f1
    d2 = MODAL_SAFETY * np.abs(corr_w.imag) + eps * (np.abs(C_wa.imag) @ np.abs(r_a)) + f2
    e1, e2 = moduli_error(gamma_w, d1, d2)
    return np.maximum(e1, e2)
