"""The modal route: dense eigen-decomposition of H, then the exact mode sum (the reference).

Mode by mode (CONVENTIONS.md), with f_a = h_a . f and tau_a = zeta / lambda_a:

    u'_a  = f_a lambda_a / (lambda_a^2 + (w zeta)^2)
    u''_a = f_a w zeta   / (lambda_a^2 + (w zeta)^2)

which is Re and -Im of f_a / (lambda_a + i w zeta), written so that neither part is a difference
of nearly equal numbers at any w. Floppy modes (lambda_a <= floppy_tol * lambda_max) are given
lambda_a = 0: they only flow, u'_a = 0 and u''_a = f_a / (w zeta), as in the paper.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import SolverError
from .base import SolveInfo, check_rtol

DEFAULT_FLOPPY_TOL = 1e-10
NEGLIGIBLE_FLOPPY_FORCE = 1e-9  # ||P_floppy f|| / ||f|| above this: the drive makes the network flow
# A dense decomposition needs about 3 (2N)^2 doubles with vectors: 20,000 dof is ~10 GB, the
# practical limit on this class of machine (NOTES-interop.md).
MAX_DENSE_DOF = 20000


@dataclass(frozen=True)
class ModalBasis:
    """Eigenpairs of H.

    Attributes
    ----------
    lambda_a : (M,) float     eigenvalues, ascending; floppy ones set to exactly 0
    lambda_raw_a : (M,) float eigenvalues as computed
    h_da : (2N, M) float or None   normalised eigenvectors (None when not asked for)
    floppy_a : (M,) bool      floppy modes
    floppy_tol : float        relative threshold used
    """

    lambda_a: np.ndarray
    lambda_raw_a: np.ndarray
    h_da: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())


def decompose(H, *, floppy_tol: float = DEFAULT_FLOPPY_TOL, vectors: bool = True) -> ModalBasis:
    """Dense eigen-decomposition of the symmetric matrix ``H`` (sparse or dense)."""
    n = H.shape[0]
    if n > MAX_DENSE_DOF:
        gb = (3 if vectors else 1) * 8 * n * n / 1e9
        raise SolverError(
            f"a dense eigen-decomposition of {n} degrees of freedom needs about {gb:.0f} GB "
            f"(limit {MAX_DENSE_DOF} dof): use a sparse solver, and for modes the slowest K "
            "(scene [solver] slowest_modes = K, or nonaffine modes --slowest K)")
    A = H.toarray() if hasattr(H, "toarray") else np.asarray(H, dtype=float)
    A = 0.5 * (A + A.T)
    if vectors:
        lam, h = sla.eigh(A, overwrite_a=True, check_finite=False)
    else:
        lam, h = sla.eigh(A, eigvals_only=True, overwrite_a=True, check_finite=False), None
    scale = max(float(np.abs(lam).max()), np.finfo(float).tiny)
    floppy = np.abs(lam) <= floppy_tol * scale
    unstable = lam < -floppy_tol * scale
    if unstable.any():
        warnings.warn(
            f"{int(unstable.sum())} negative eigenvalues below -{floppy_tol:g} lambda_max "
            f"(most negative {lam.min():.3e}): the configuration is not a stable minimum",
            RuntimeWarning, stacklevel=2)
    lam_used = np.where(floppy, 0.0, lam)
    return ModalBasis(lambda_a=lam_used, lambda_raw_a=lam, h_da=h, floppy_a=floppy, floppy_tol=floppy_tol)


def mode_coefficients(basis: ModalBasis, f_a: np.ndarray, omega_w: np.ndarray, drag: float) -> np.ndarray:
    """Complex amplitudes U_a(w) = f_a / (lambda_a + i w zeta), shape (n_omega, M), cancellation-free."""
    lam = basis.lambda_a[None, :]
    wz = (np.asarray(omega_w, float) * drag)[:, None]
    denom = lam * lam + wz * wz
    return f_a[None, :] * (lam - 1j * wz) / denom


def solve(H, f_d, omega_w, *, drag: float, rtol: float | None = None,
          floppy_tol: float = DEFAULT_FLOPPY_TOL, basis: ModalBasis | None = None, refine: bool = True):
    """U_wd for all frequencies by the mode sum. Returns (U_wd, SolveInfo, basis).

    ``rtol``: exact up to round-off; a RuntimeWarning if the residual is above it.

    With ``refine`` (default) one step of iterative refinement follows, the modal operator
    applied to the sparse residual: it brings the absolute error of nodes whose amplitude is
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
    if refine:
        R_wd = _residual_vectors(H, f_d, omega_w, drag, U_wd, basis)
        U_wd -= _apply_modal(basis, R_wd, omega_w, drag)
    norm_f = np.linalg.norm(f_d) or 1.0
    R_wd = _residual_vectors(H, f_d, omega_w, drag, U_wd, basis)
    err = float(np.max(np.linalg.norm(R_wd, axis=1)) / norm_f)
    floppy_frac = float(np.linalg.norm(f_a[basis.floppy_a]) / norm_f)
    if floppy_frac > NEGLIGIBLE_FLOPPY_FORCE:
        warnings.warn(f"the drive has a share {floppy_frac:.2e} on {basis.n_floppy} floppy modes: the "
                      "network flows (G' -> 0 as w -> 0)", RuntimeWarning, stacklevel=2)
    info = SolveInfo(solver="modal", error_estimate=err, n_factorizations=0,
                     n_floppy=basis.n_floppy, floppy_tol=basis.floppy_tol,
                     floppy_force_fraction=floppy_frac, seconds=time.perf_counter() - t0)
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
