"""The floppy threshold: which eigenvalues of H are zero (docs/conventions.md "Modes").

A mode is floppy when lambda_a <= floppy_tol lambda_max. A fixed default (1e-10 was ours) is
wrong at the extremes: with bending 1e-10 of stretching, real bending modes sit near 1e-11
lambda_max, and a fixed 1e-10 counts them as floppy (G'' 35x off at low w, measured). The
default is chosen from the spectrum instead, by :func:`floppy_threshold`.
"""

from __future__ import annotations

import numpy as np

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
