"""The relaxation-time distribution at large size: kernel polynomial method (KPM), with the
slowest modes exact.

The eigenvalue count of H in [a, b] is estimated from Chebyshev moments of the spectral density,

    mu_k = tr T_k(X) / n,   X = (H - c) / c,  c = lambda_max (1 + 1e-6) / 2   (spectrum in [-1, 1]),

each trace by Hutchinson's estimator with Rademacher vectors z (tr A ~ mean z^T A z), two moments
per matrix product (mu_2k = 2 <T_k z, T_k z> - mu_0, mu_2k+1 = 2 <T_k+1 z, T_k z> - mu_1), and the
Jackson kernel g_k against Gibbs oscillations. The count below x = cos(theta) is then

    N(x) = (n / pi) [ g_0 mu_0 (pi - theta) - 2 sum_k g_k mu_k sin(k theta) / k ].

A polynomial resolves lambda_max / M near the top of the spectrum but only about
sqrt(lambda lambda_max) / M near lambda -> 0, where the slow modes, the floppy modes and the
long relaxation times are. So the slowest modes (from :mod:`.partial`) are counted exactly,
N(lambda) = K_below(lambda) for lambda <= lambda_cut (the largest slow eigenvalue), and above it
N(lambda) = K_cut + N_kpm(lambda) - N_kpm(lambda_cut): the floppy cluster never enters.

Without slow modes (the kappa = 0 control, where bending-off makes a third of the fibre
mapping's modes floppy, far too many for :func:`.partial.floppy_space`) the floppy modes are
counted exactly by Sylvester's law of inertia (:func:`count_floppy`: negative pivots of the
LDL^T of H - s I, with s from the project's floppy rule, :mod:`.floppy`), and their delta at
lambda = 0 is removed from the moments before the kernel: n_f eigenvalues at lambda = 0 sit at
x = -1, where T_k(-1) = (-1)^k, so mu_k -> mu_k - (n_f / n) (-1)^k (:func:`remove_zero_modes`).
Left alone, the Jackson kernel smears that delta into a hump over the slowest decades (measured
on the L = 256 fibre gels: 1e-9 to 1e-3 s). What is left of it is the stochastic error of the
floppy part's Hutchinson trace, about sqrt(2 n_f / n_vectors) modes.

Letters: d degree of freedom, v random vector, k moment, e bin edge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError

try:  # scipy's CSR times dense-block kernel, Y += A X (what A @ X calls): see _chebyshev_step
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
except ImportError:  # pragma: no cover - a scipy without it: the plain products
    _csr_matvecs = None
from ..util.histogram import Histogram, log_bins
from ..util.threads import in_stage
from .floppy import GAP_RATIO, ROUNDOFF_SPREAD, roundoff_level
from .partial import PartialModes, count_below, largest_eigenvalue


@dataclass(frozen=True)
class ChebyshevMoments:
    """mu_k (n_moments,) of the density of H scaled by ``centre``: X = (H - centre) / centre."""

    mu_k: np.ndarray
    centre: float
    n: int
    n_vectors: int
    seconds: float


def jackson(n_moments: int) -> np.ndarray:
    """Jackson kernel g_k, k = 0..M-1 (Weisse et al., Rev. Mod. Phys. 78, 275 (2006), eq. 71)."""
    M = n_moments
    k = np.arange(M)
    q = np.pi / (M + 1)
    return ((M - k + 1) * np.cos(q * k) + np.sin(q * k) / np.tan(q)) / (M + 1)


@in_stage("sparse")
def chebyshev_moments(
    H, *, n_moments: int = 400, n_vectors: int = 24, lambda_max: float | None = None, seed: int = 0
) -> ChebyshevMoments:
    """Stochastic Chebyshev moments of H's spectral density (n_moments even; cost n_moments / 2
    block products with an (n, n_vectors) block)."""
    t0 = time.perf_counter()
    H = sp.csr_matrix(H, dtype=float)
    n = H.shape[0]
    lam_max = largest_eigenvalue(H) if lambda_max is None else float(lambda_max)
    c = 0.5 * lam_max * (1 + 1e-6)
    rng = np.random.default_rng(seed)
    Z = rng.choice([-1.0, 1.0], size=(n, n_vectors))
    # X = (H - c) / c as one sparse matrix and the recurrence in place: one sparse product and
    # no temporaries per step (measured on the L = 256 member, 62,862 dof, 400 moments of 32
    # vectors: 3.6 CPU s against 6.2 for (H V - c V) / c; the moments agree to 2e-14)
    X = (sp.csr_matrix(H, copy=True) - c * sp.identity(n, format="csr")).tocsr()
    X.data /= c

    def dot(A, B):  # <A, B> over all vectors: one BLAS ddot (numpy's einsum took 1.4x as long)
        return float(np.dot(A.ravel(), B.ravel()))

    half = n_moments // 2
    mu = np.zeros(2 * half)
    T0, T1 = Z, np.ascontiguousarray(X @ Z)
    X2 = X
    X2.data *= 2  # 2 X for the recurrence (exact: a power of 2)
    mu[0] = 1.0
    mu[1] = dot(Z, T1) / (n * n_vectors)
    for k in range(1, half):
        # T_k . T_k and T_k+1 . T_k give mu_2k and mu_2k+1
        mu[2 * k] = 2 * dot(T1, T1) / (n * n_vectors) - mu[0]
        T2 = _chebyshev_step(X2, T1, T0)  # 2 X T1 - T0, in T0's memory
        mu[2 * k + 1] = 2 * dot(T2, T1) / (n * n_vectors) - mu[1]
        T0, T1 = T1, T2
    return ChebyshevMoments(mu_k=mu, centre=c, n=n, n_vectors=n_vectors, seconds=time.perf_counter() - t0)


def _chebyshev_step(X2, T1: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """T2 = X2 T1 - T0 (X2 = 2 X, CSR) written over T0 and returned: scipy's CSR kernel
    accumulates Y += X2 T1 into Y = -T0 (``csr_matvecs``, scipy's own routine behind
    ``X2 @ T1``), so no (n, v) temporary is allocated and zeroed and no extra passes are made
    (measured at 62,862 dof with 32 vectors: 9.5 ms a step against 13.3 for (X @ T1) * 2 - T0).
    Falls back to the plain products where scipy's private kernel is not there."""
    if (
        _csr_matvecs is None
        or not (T0.flags.c_contiguous and T1.flags.c_contiguous)
        or T0.dtype != np.float64
        or T1.dtype != np.float64
        or X2.dtype != np.float64
        or X2.indptr.dtype != X2.indices.dtype
    ):
        T2 = X2 @ T1
        T2 -= T0
        return T2
    np.negative(T0, out=T0)
    _csr_matvecs(X2.shape[0], X2.shape[1], T1.shape[1], X2.indptr, X2.indices, X2.data, T1.ravel(), T0.ravel())
    return T0


def remove_zero_modes(moments: ChebyshevMoments, n_zero: int) -> ChebyshevMoments:
    """The moments without ``n_zero`` eigenvalues at lambda = 0 (x = -1, T_k(-1) = (-1)^k).

    Exact for eigenvalues exactly 0; a floppy eigenvalue |lambda| <= tol lambda_max sits at
    theta = pi - O(sqrt(tol)) instead of pi, far inside the kernel's resolution pi / M for the
    thresholds of :mod:`.floppy` (tol <= 1e-7 gives sqrt(2 tol) = 4.5e-4 against pi / 400 = 8e-3).
    """
    n_zero = int(n_zero)
    if not 0 <= n_zero <= moments.n:
        raise ValueError(f"n_zero must be in 0..{moments.n}, got {n_zero}")
    k = np.arange(moments.mu_k.size)
    mu = moments.mu_k - (n_zero / moments.n) * np.where(k % 2 == 0, 1.0, -1.0)
    return ChebyshevMoments(
        mu_k=mu, centre=moments.centre, n=moments.n, n_vectors=moments.n_vectors, seconds=moments.seconds
    )


@dataclass(frozen=True)
class FloppyCount:
    """The exact number of floppy modes of H by inertia counts (:func:`count_floppy`).

    ``n_floppy`` eigenvalues |lambda| <= ``floppy_tol`` lambda_max (relative ``floppy_tol``, the
    project's rule: docs/conventions.md "Modes"); ``ladder`` the counts N(s) of eigenvalues below
    s = f r lambda_max, r = n eps, as ((f, N), ...): flat where the spectrum has its gap.
    """

    n_floppy: int
    floppy_tol: float
    lambda_max: float
    ladder: tuple
    seconds: float


LADDER = (1.0, ROUNDOFF_SPREAD, 100.0, ROUNDOFF_SPREAD * GAP_RATIO / 10, ROUNDOFF_SPREAD * GAP_RATIO)


def _count(H, s: float) -> int:
    """count_below at s, nudged by 1e-3 relative if a pivot is exactly zero; SolverError if the
    factorisation fails twice."""
    for f in (1.0, 1.001, 0.999):
        c = count_below(H, s * f)
        if c is not None:
            return c
    raise SolverError(f"inertia count at s = {s:.3e} failed (singular or non-finite LDL^T pivots)")


@in_stage("sparse")
def count_floppy(H, *, lambda_max: float | None = None, floppy_tol: float | None = None) -> FloppyCount:
    """The floppy modes of the symmetric positive semi-definite H, counted exactly by
    Sylvester's law of inertia, with the threshold of :func:`.floppy.floppy_threshold`.

    N(s) = the number of eigenvalues below s = the negative pivots of the LDL^T of H - s I
    (:func:`.partial.count_below`). With r = n eps (the round-off level), the rule of
    :func:`.floppy.floppy_threshold` reads in counts (ROUNDOFF_SPREAD = 10, GAP_RATIO = 1e3):

    * N(10 r) = N(r): no eigenvalue in (r, 10 r], tol = r, n_f = N(r);
    * otherwise the largest eigenvalue lo <= 10 r is round-off if the next one is >= 1e3 lo:
      certainly when N(1e4 r) = N(10 r) (then n_f = N(10 r), and tol, the middle of the gap,
      is reported as 10 r, its lower bound); certainly not when N(1e3 r) > N(10 r) (n_f = N(r));
      in between, lo is located by bisection of the counts in (r, 10 r] to 2 % and the gap
      tested at 1e3 lo.

    An explicit ``floppy_tol`` is used as given: n_f = N(floppy_tol lambda_max). The counts of
    the ladder must not decrease (SolverError otherwise: the unpivoted LDL^T was inaccurate).
    Cost: about six sparse LDL^T factorisations (0.01 s at 5,000 dof in 2D).
    """
    import time

    t0 = time.perf_counter()
    n = H.shape[0]
    lam_max = largest_eigenvalue(H) if lambda_max is None else float(lambda_max)
    r = roundoff_level(n)
    if floppy_tol is not None:
        tol = float(floppy_tol)
        c = _count(H, tol * lam_max)
        return FloppyCount(c, tol, lam_max, ((tol / r, c),), time.perf_counter() - t0)
    ladder = tuple((f, _count(H, f * r * lam_max)) for f in LADDER)
    counts = [c for _, c in ladder]
    if any(b < a for a, b in zip(counts[:-1], counts[1:])):
        raise SolverError(f"inertia counts decrease with the shift ({ladder}): the LDL^T is not reliable here")
    N = dict(ladder)
    lo_f, hi_f = 1.0, ROUNDOFF_SPREAD
    if N[ROUNDOFF_SPREAD] == N[1.0]:
        n_f, tol = N[1.0], r
    elif N[ROUNDOFF_SPREAD * GAP_RATIO] == N[ROUNDOFF_SPREAD]:
        n_f, tol = N[ROUNDOFF_SPREAD], ROUNDOFF_SPREAD * r
    elif N[ROUNDOFF_SPREAD * GAP_RATIO / 10] > N[ROUNDOFF_SPREAD]:
        n_f, tol = N[1.0], r
    else:  # lo in (r, 10 r]: bisect in log to a factor 1.02, then test the gap above it
        target = N[ROUNDOFF_SPREAD]
        while hi_f / lo_f > 1.02:
            mid = np.sqrt(lo_f * hi_f)
            if _count(H, mid * r * lam_max) >= target:
                hi_f = mid
            else:
                lo_f = mid
        lo = np.sqrt(lo_f * hi_f)
        gap = _count(H, GAP_RATIO * lo * r * lam_max) == target
        n_f, tol = (target, hi_f * r) if gap else (N[1.0], r)
    return FloppyCount(int(n_f), float(tol), lam_max, ladder, time.perf_counter() - t0)


def kpm_count_below(moments: ChebyshevMoments, lam_x) -> np.ndarray:
    """Estimated number of eigenvalues below each lambda in ``lam_x`` (Jackson-damped)."""
    x = np.clip((np.asarray(lam_x, float) - moments.centre) / moments.centre, -1.0, 1.0)
    theta = np.arccos(x)[:, None]
    M = moments.mu_k.size
    g = jackson(M)
    k = np.arange(1, M)
    s = (g[1:] * moments.mu_k[1:] * np.sin(k * theta) / k).sum(axis=1)
    return moments.n / np.pi * (g[0] * moments.mu_k[0] * (np.pi - theta[:, 0]) - 2 * s)


@dataclass(frozen=True)
class Density:
    """The relaxation-time distribution and what made it.

    ``histogram`` has the normalisation of :func:`observables.relaxation_time_distribution`
    (fraction of non-floppy modes per decade of tau); ``counts_e`` the cumulative counts of
    non-floppy modes with tau above each edge; ``lambda_cut`` below which counts are exact.
    """

    histogram: Histogram
    counts_b: np.ndarray
    lambda_cut: float
    n_exact: int
    n_floppy: int
    moments: ChebyshevMoments
    floppy_count: FloppyCount | None = None


@in_stage("sparse")
def relaxation_time_density(
    H,
    drag: float = 1.0,
    *,
    slow: PartialModes | None = None,
    edges=None,
    n_bins: int = 40,
    n_moments: int = 400,
    n_vectors: int = 32,
    seed: int = 0,
    floppy: FloppyCount | None = None,
) -> Density:
    """P(log10 tau) of all modes of H, tau = zeta / lambda, by KPM with the slow modes exact.

    Parameters
    ----------
    H : (n, n) sparse symmetric positive semi-definite
    drag : zeta
    slow : the slowest modes (:func:`partial.slowest_modes`): counted exactly, and they give
        the floppy count and the longest tau; without them every count is KPM's and the
        floppy count is taken as 0 (then give ``edges``, or the bins start at 1e-8 lambda_max),
        unless ``floppy`` is given
    floppy : the exact floppy count (:func:`count_floppy`), without ``slow``: its n_f modes at
        lambda = 0 are removed from the moments before the kernel (:func:`remove_zero_modes`),
        so the density holds only the non-floppy modes, normalised by n - n_f
    edges : bin edges in tau (ascending), default log bins from zeta/lambda_max to the longest tau
    """
    n = H.shape[0]
    if slow is not None and floppy is not None:
        raise ValueError("give slow modes or a floppy count, not both (the slow modes count the floppy ones)")
    lam_max = (
        slow.lambda_max if slow is not None else floppy.lambda_max if floppy is not None else largest_eigenvalue(H)
    )
    mom = chebyshev_moments(H, n_moments=n_moments, n_vectors=n_vectors, lambda_max=lam_max, seed=seed)
    if floppy is not None:
        mom = remove_zero_modes(mom, floppy.n_floppy)
    if slow is not None:
        lam_slow = slow.lambda_a[~slow.floppy_a]
        n_floppy = slow.n_floppy
        lam_cut = float(lam_slow.max()) if lam_slow.size else 0.0
        lam_min = float(lam_slow.min()) if lam_slow.size else 1e-8 * lam_max
    else:
        lam_slow, lam_cut, lam_min = np.empty(0), 0.0, 1e-8 * lam_max
        n_floppy = floppy.n_floppy if floppy is not None else 0
    if edges is None:
        edges = log_bins(np.array([drag / lam_max, drag / lam_min]), n_bins)
    edges = np.asarray(edges, float)
    lam_e = drag / edges  # descending in lambda
    below_cut = np.searchsorted(np.sort(lam_slow), lam_e, side="left").astype(float)
    kpm = kpm_count_below(mom, np.maximum(lam_e, lam_cut)) - kpm_count_below(mom, [lam_cut])[0]
    # non-floppy modes with lambda < lambda_e (tau > tau_e); above the cut: exact K plus KPM's rise
    count_e = np.where(lam_e <= lam_cut, below_cut, lam_slow.size + kpm)
    counts_b = count_e[:-1] - count_e[1:]
    n_nonfloppy = max(n - n_floppy, 1)
    width = np.diff(np.log10(edges))
    how = (
        "slow modes exact"
        if slow is not None
        else f"{n_floppy} floppy modes counted and removed"
        if floppy is not None
        else "KPM alone"
    )
    hist = Histogram(
        edges,
        np.sqrt(edges[1:] * edges[:-1]),
        counts_b / n_nonfloppy / width,
        f"fraction of non-floppy modes per decade of tau (KPM, {how})",
    )
    return Density(
        histogram=hist,
        counts_b=counts_b,
        lambda_cut=lam_cut,
        n_exact=int(lam_slow.size),
        n_floppy=n_floppy,
        moments=mom,
        floppy_count=floppy,
    )
