"""Partial modes: the slowest K eigenpairs of H by shift-invert Lanczos (ARPACK ``eigsh``).

H - sigma I is factorised once, with a slightly negative shift sigma = -shift_rel lambda_max, so
that it is positive definite even with floppy modes (exact zero eigenvalues), and the Lanczos
iteration runs on (H - sigma)^-1, whose largest eigenvalues are H's smallest. Floppy modes
(|lambda| <= floppy_tol lambda_max, as in the modal route) are found first, all at once, by block
inverse iteration with the same factors; they are counted, returned with lambda = 0, and
projected out of the Lanczos operator. Memory is the
factor plus the (2N, ~2K) Lanczos basis, never (2N)^2.

Letters: d degree of freedom (2N), a mode.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError
from .krylov import factorize_spd, largest_eigenvalue

DEFAULT_FLOPPY_TOL = 1e-10
DEFAULT_SHIFT_REL = 1e-7


@dataclass(frozen=True)
class PartialModes:
    """The slowest modes of H.

    Attributes
    ----------
    lambda_a : (M,) float     eigenvalues, ascending, floppy ones set to exactly 0 (M = n_floppy + K)
    lambda_raw_a : (M,) float eigenvalues as computed
    h_da : (2N, M) float or None   normalised eigenvectors
    floppy_a : (M,) bool      floppy modes
    floppy_tol : float        relative threshold (to lambda_max)
    lambda_max : float        the largest eigenvalue of H (Lanczos estimate, 1e-8 relative)
    shift : float             sigma used (negative)
    residual : float          largest ||H h - lambda h|| / lambda_max over the returned pairs
    seconds : float
    """

    lambda_a: np.ndarray
    lambda_raw_a: np.ndarray
    h_da: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float
    lambda_max: float
    shift: float
    residual: float
    seconds: float

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())

    @property
    def n_modes(self) -> int:
        """Non-floppy modes returned (the K asked for, unless H has fewer)."""
        return int((~self.floppy_a).sum())


def floppy_space(H, solve, lam_max: float, *, floppy_tol: float = DEFAULT_FLOPPY_TOL, block: int = 32,
                 max_iter: int = 60, max_floppy: int | None = None, seed: int = 2) -> np.ndarray:
    """An orthonormal basis (n, n_floppy) of the floppy space, ||H z|| <= floppy_tol lambda_max.

    Block inverse (subspace) iteration with ``solve`` = (H - sigma)^-1, sigma < 0 slightly: the
    floppy directions grow by (lambda_min - sigma) / (-sigma) per step against the rest. A
    single-vector Lanczos (ARPACK) sees a cluster of equal eigenvalues one direction at a time,
    which made the floppy modes of a pruned network (90 at 50,000 dof) cost minutes; a block
    takes them all at once. The block grows while it is nearly all floppy.
    """
    n = H.shape[0]
    max_floppy = n // 4 if max_floppy is None else max_floppy
    rng = np.random.default_rng(seed)
    X = np.linalg.qr(rng.standard_normal((n, min(block, n))))[0]
    thresh = floppy_tol * lam_max
    previous = -1
    for it in range(max_iter):
        X = np.linalg.qr(solve(np.asfortranarray(X)))[0]
        if it % 2 == 0:
            continue
        HX = H @ X
        theta, Y = np.linalg.eigh(X.T @ HX)
        Z, HZ = X @ Y, HX @ Y
        res = np.linalg.norm(HZ - Z * theta[None, :], axis=0)
        floppy = theta <= thresh
        n_f = int(floppy.sum())
        if n_f > max_floppy:
            raise SolverError(f"more than {max_floppy} floppy modes: use the modal route")
        if n_f > X.shape[1] - 8 and X.shape[1] < n:  # the block may not hold them all: widen it
            extra = min(X.shape[1], n - X.shape[1])
            X = np.linalg.qr(np.column_stack([Z, rng.standard_normal((n, extra))]))[0]
            previous = -1
            continue
        # converged: the floppy pairs to the threshold, the count settled, and the pairs just
        # above the threshold resolved well enough to be sure they are not floppy
        near = ~floppy & (theta <= 1e4 * thresh)
        if (n_f == previous and np.all(res[floppy] <= thresh)
                and np.all(res[near] <= 1e-2 * theta[near])):
            return Z[:, floppy]
        previous = n_f
        X = Z
    raise SolverError(f"floppy space not converged in {max_iter} block iterations")


def slowest_modes(H, k: int, *, floppy_tol: float = DEFAULT_FLOPPY_TOL,
                  shift_rel: float = DEFAULT_SHIFT_REL, vectors: bool = True, tol: float = 0.0,
                  max_floppy: int | None = None) -> PartialModes:
    """The k slowest non-floppy eigenpairs of H, and every floppy mode.

    The floppy space comes first, by block inverse iteration (:func:`floppy_space`); Lanczos
    then runs on the shift-inverted operator with the floppy space projected out, where no
    cluster of equal eigenvalues is left.

    Parameters
    ----------
    H : (2N, 2N) sparse symmetric positive semi-definite
    k : int, non-floppy modes wanted
    floppy_tol : float, |lambda| <= floppy_tol lambda_max is floppy
    shift_rel : float, sigma = -shift_rel lambda_max
    vectors : bool, also return eigenvectors
    tol : float, ARPACK tolerance (0: machine precision)
    max_floppy : int or None, give up (SolverError) beyond this many floppy modes (default 2N/4)
    """
    t0 = time.perf_counter()
    H = sp.csc_matrix(H, dtype=float)
    n = H.shape[0]
    lam_max = largest_eigenvalue(H)
    sigma = -shift_rel * lam_max
    lu = factorize_spd(H - sigma * sp.identity(n, format="csc"))
    F = floppy_space(H, lu.solve, lam_max, floppy_tol=floppy_tol, max_floppy=max_floppy)
    n_floppy = F.shape[1]
    if not 0 < k < n - n_floppy - 2:
        raise SolverError(f"need 0 < k < {n - n_floppy - 2} modes (ARPACK, {n_floppy} floppy), "
                          f"got k={k}: use the modal route")

    def deflate(X):
        return X - F @ (F.T @ X) if n_floppy else X

    def op_solve(X):
        return deflate(lu.solve(np.asfortranarray(deflate(X))))

    op = spla.LinearOperator((n, n), matvec=op_solve, matmat=op_solve, dtype=float)
    v0 = deflate(np.random.default_rng(1).standard_normal(n))
    _, h = spla.eigsh(H, k=k, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=tol,
                      ncv=min(n - n_floppy - 1, k + max(40, k // 5)))
    h = np.column_stack([F, h])
    floppy = np.arange(h.shape[1]) < n_floppy
    # Rayleigh quotients: they square the eigenvector error (ARPACK's is relative to the largest
    # 1 / (lambda - sigma))
    Hh = H @ h
    lam = np.einsum("da,da->a", h, Hh)
    order = np.argsort(lam)
    lam, h, Hh, floppy = lam[order], h[:, order], Hh[:, order], floppy[order]
    if (lam < -floppy_tol * lam_max).any():
        warnings.warn(f"negative eigenvalues below -{floppy_tol:g} lambda_max (most negative "
                      f"{lam.min():.3e}): the configuration is not a stable minimum",
                      RuntimeWarning, stacklevel=2)
    res = float(np.max(np.linalg.norm(Hh - h * lam[None, :], axis=0)) / lam_max)
    return PartialModes(lambda_a=np.where(floppy, 0.0, lam), lambda_raw_a=lam,
                        h_da=h if vectors else None, floppy_a=floppy, floppy_tol=floppy_tol,
                        lambda_max=lam_max, shift=sigma, residual=res,
                        seconds=time.perf_counter() - t0)
