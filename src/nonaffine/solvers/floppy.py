"""The floppy threshold: which eigenvalues of H are zero (docs/conventions.md "Modes").

A mode is floppy when lambda_a <= floppy_tol lambda_max. A fixed default (1e-10 was ours) is
wrong at the extremes: with bending 1e-10 of stretching, real bending modes sit near 1e-11
lambda_max, and a fixed 1e-10 counts them as floppy (G'' 35x off at low w, measured). The
default is chosen from the spectrum instead, by :func:`floppy_threshold`.

A floppy space found once can serve again for the same H: :class:`FloppySpace` (the rigid
part's last round finds it, :func:`.partial.slowest_modes` takes it instead of finding it again,
only for the same H, checked by :func:`hessian_digest`, and the same requested threshold).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

EPS = float(np.finfo(float).eps)
# A clear gap: the softest real mode at least this factor above the largest round-off one.
GAP_RATIO = 1e3
# Round-off eigenvalues spread a little above n eps lambda_max (dense eigh on some networks);
# a gap is looked for up to this factor above it, never higher.
ROUNDOFF_SPREAD = 10.0


def roundoff_level(n: int) -> float:
    """n eps: the relative size of the eigenvalues that round-off gives the floppy modes of an
    n x n matrix (eigh's backward error is about eps ||H|| times a modest function of n)."""
    return max(int(n), 1) * EPS


def floppy_threshold(lambda_low, lambda_max: float, n: int) -> float:
    """The default relative floppy threshold tol (floppy: |lambda| <= tol lambda_max).

    Parameters
    ----------
    lambda_low : (M,) float
        The lowest eigenvalues of H (all of them, or at least the floppy ones and a few real
        ones above: the slowest Ritz values of an inverse iteration do), any order, same units
        as ``lambda_max``.
    lambda_max : float
        The largest eigenvalue of H (> 0).
    n : int
        The order of H (degrees of freedom): the round-off level is n eps lambda_max.

    Returns
    -------
    float
        tol, relative to lambda_max. The policy:

        * the round-off level r = n eps: every |lambda| <= r lambda_max is floppy (nothing in
          double precision tells such a mode from a zero one);
        * if some eigenvalues lie just above it (up to ROUNDOFF_SPREAD r) and a clear gap
          (a factor GAP_RATIO or more between consecutive |lambda|) follows them, they are
          round-off too: tol is the geometric middle of that gap;
        * otherwise tol = r: where there is no clear gap, nothing above the round-off level is
          floppy. The softest real mode is then never counted as floppy unless it is below
          n eps lambda_max (bending below about 1e-13 of stretching at 1,000 dof).
    """
    r = roundoff_level(n)
    if not lambda_max > 0:
        return r
    x = np.sort(np.abs(np.asarray(lambda_low, float)) / lambda_max)
    above = x[(x > r)]
    if above.size < 2 or above[0] > ROUNDOFF_SPREAD * r:
        return r
    tol = r
    for lo, hi in zip(above[:-1], above[1:]):
        if lo > ROUNDOFF_SPREAD * r:
            break
        if hi >= GAP_RATIO * lo:
            tol = float(np.sqrt(lo * hi))
            break
    return tol


def resolve(floppy_tol: float | None, lambda_low, lambda_max: float, n: int) -> float:
    """The explicit ``floppy_tol`` if given, else :func:`floppy_threshold`."""
    if floppy_tol is not None:
        return float(floppy_tol)
    return floppy_threshold(lambda_low, lambda_max, n)


def hessian_digest(H) -> str:
    """A digest of the sparse matrix H exactly (shape, index types, the arrays of its canonical
    CSR form; BLAKE2b): equal digests mean the same matrix to the last bit. Two equal matrices
    stored differently (index dtypes, explicit zeros) may get different digests: a reuse keyed
    on it is then refused, which costs time, never correctness. 13 ms for the 830,028 entries of
    the L = 256 member's H."""
    A = sp.csr_matrix(H, dtype=float)
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    h = hashlib.blake2b(digest_size=20)
    h.update(repr((A.shape, A.indptr.dtype.str, A.indices.dtype.str, A.data.dtype.str)).encode())
    for a in (A.indptr, A.indices, A.data):
        h.update(np.ascontiguousarray(a).data)
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class FloppySpace:
    """The floppy space of one Hessian, kept so that it is found once per H.

    Attributes
    ----------
    basis_da : (n, n_floppy)   orthonormal basis (:func:`.partial.floppy_space`)
    floppy_tol : float         the relative threshold used (given or chosen from the spectrum)
    requested_tol : float or None   the ``floppy_tol`` asked for (None: chosen)
    lambda_max : float         lambda_max of H (:func:`.partial.largest_eigenvalue`: deterministic,
                               so the same H gives the same number to the last bit)
    digest : str               :func:`hessian_digest` of H
    """

    basis_da: np.ndarray
    floppy_tol: float
    requested_tol: float | None
    lambda_max: float
    digest: str

    @property
    def n_floppy(self) -> int:
        return int(self.basis_da.shape[1])

    def serves(self, H, floppy_tol: float | None) -> bool:
        """True if this is the floppy space of exactly ``H`` with the same requested threshold
        (anything else, e.g. the kappa = 0 control's H or another bending_scale: False)."""
        same_tol = (floppy_tol is None and self.requested_tol is None) or (
            floppy_tol is not None and self.requested_tol is not None and float(floppy_tol) == float(self.requested_tol)
        )
        return same_tol and H.shape == (self.basis_da.shape[0],) * 2 and hessian_digest(H) == self.digest
