"""Observables from responses and modes: moduli, non-affinity, relaxation spectra, fits.

Conventions (docs/conventions.md): gamma* = r . U, G' + i G'' = sigma / gamma*, so
G' = sigma gamma' / |gamma|^2 and G'' = sigma gamma'' / |gamma|^2 with gamma' = Re gamma*,
gamma'' = -Im gamma*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.drive import Drive
from ..util.histogram import Histogram, log_bins  # noqa: F401  (moved; re-exported)

ROUND_OFF_FRACTION = 1e-12


# ------------------------------------------------------------------------------------ moduli
def complex_strain(drive: Drive, U_wd: np.ndarray) -> np.ndarray:
    """gamma*(w), shape (n_omega,)."""
    return U_wd @ drive.r_d


def moduli(drive: Drive, gamma_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G'(w), G''(w)) from the complex strain.

    gamma is first brought to [1/2, 1) by the power of two of its larger part (exact), so
    |gamma|^2 neither over- nor underflows where G itself is a finite double."""
    gamma_w = np.asarray(gamma_w)
    big = np.maximum(np.abs(gamma_w.real), np.abs(gamma_w.imag))
    e = np.frexp(np.where(np.isfinite(big) & (big > 0), big, 1.0))[1]
    g1 = np.ldexp(gamma_w.real, -e)
    g2 = -np.ldexp(gamma_w.imag, -e)
    mag2 = g1 * g1 + g2 * g2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.ldexp(drive.sigma * g1 / mag2, -e), np.ldexp(drive.sigma * g2 / mag2, -e)


def per_node_moduli(net, drive: Drive, U_wd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's literal per-node moduli, <sigma / gamma'_i> and <sigma / gamma''_i>.

    gamma_i = U_ix / (y_i - Y_M) over the top and bottom boundary nodes. Named alternative only:
    it diverges where some gamma_i nears zero. The paper writes f0 for the applied stress.
    """
    boundary = np.concatenate([net.top_n, net.bottom_n])
    dy = net.r_nc[boundary, 1] - drive.y_mid
    gam = U_wd[:, net.dimension * boundary] / dy[None, :]
    with np.errstate(divide="ignore"):
        return (drive.sigma / gam.real).mean(axis=1), (drive.sigma / (-gam.imag)).mean(axis=1)


@dataclass(frozen=True)
class NonAffinity:
    """Gamma(w) = mean_i |U_i,perp|^2 / |U_i|^2 and the weighted sum_i |U_i,perp|^2 / sum_i |U_i|^2.

    U_i,perp is the part transverse to the drive: U_iy in 2D, (U_iy, U_iz) in 3D.
    ``n_excluded_w`` counts the nodes left out as round-off (|U_i| < 1e-12 max_j |U_j|).
    """

    mean_w: np.ndarray
    weighted_w: np.ndarray
    n_excluded_w: np.ndarray


def nonaffinity(U_wd: np.ndarray, dim: int = 2) -> NonAffinity:
    """Gamma(w) of responses ``U_wd`` (n_omega, dN) with ``dim`` = d components per node."""
    nw = U_wd.shape[0]
    U = U_wd.reshape(nw, -1, dim)
    ax2 = np.abs(U[:, :, 0]) ** 2
    ay2 = (np.abs(U[:, :, 1:]) ** 2).sum(axis=2)  # transverse to the drive: y (and z)
    tot = ax2 + ay2
    keep = tot > (ROUND_OFF_FRACTION**2) * tot.max(axis=1, keepdims=True)
    ratio = np.where(keep, ay2 / np.where(keep, tot, 1.0), 0.0)
    mean = ratio.sum(axis=1) / np.maximum(keep.sum(axis=1), 1)
    weighted = ay2.sum(axis=1) / np.where(tot.sum(axis=1) > 0, tot.sum(axis=1), 1.0)
    return NonAffinity(mean_w=mean, weighted_w=weighted, n_excluded_w=(~keep).sum(axis=1))


# ------------------------------------------------------------------------------------- modes
def relaxation_times(lambda_a: np.ndarray, drag: float) -> np.ndarray:
    """tau_a = zeta / lambda_a; inf for floppy modes (lambda_a == 0)."""
    with np.errstate(divide="ignore"):
        return np.where(lambda_a > 0, drag / np.where(lambda_a > 0, lambda_a, 1.0), np.inf)


def inverse_participation(h_da: np.ndarray, dim: int = 2) -> np.ndarray:
    """IPR_a = sum_i |h_ai|^4 / (sum_i |h_ai|^2)^2 with |h_ai|^2 node i's squared length.

    ``h_da`` (dN, M) holds ``dim`` = d components per node.
    """
    n = h_da.shape[0] // dim
    p_na = (h_da.reshape(n, dim, -1) ** 2).sum(axis=1) if n else h_da
    return (p_na**2).sum(axis=0) / (p_na.sum(axis=0) ** 2)


def participation_ratio(ipr_a: np.ndarray, n_nodes: int) -> np.ndarray:
    """PR_a = 1 / (N IPR_a): 1 for a uniform mode, 1/N for a mode on one node."""
    return 1.0 / (n_nodes * ipr_a)


def relaxation_time_distribution(tau_a: np.ndarray, n_bins: int = 40, edges=None) -> Histogram:
    """P(log10 tau): the fraction of non-floppy modes per decade of tau."""
    t = tau_a[np.isfinite(tau_a)]
    edges = log_bins(t, n_bins) if edges is None else np.asarray(edges)
    counts, _ = np.histogram(t, bins=edges)
    width = np.diff(np.log10(edges))
    values = counts / max(t.size, 1) / width
    centres = np.sqrt(edges[1:] * edges[:-1])
    return Histogram(edges, centres, values, "fraction of modes per decade of tau")


def binned_mean(x_a: np.ndarray, y_a: np.ndarray, edges: np.ndarray) -> Histogram:
    """Mean of y in log bins of x (NaN for empty bins), e.g. IPR against tau."""
    ok = np.isfinite(x_a)
    idx = np.digitize(x_a[ok], edges) - 1
    n = edges.size - 1
    inside = (idx >= 0) & (idx < n)
    s = np.bincount(idx[inside], weights=y_a[ok][inside], minlength=n)
    c = np.bincount(idx[inside], minlength=n)
    with np.errstate(invalid="ignore"):
        mean = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return Histogram(edges, np.sqrt(edges[1:] * edges[:-1]), mean, "mean in bin")


PEAK_RISE = 0.2  # a peak stands at least 20 % above the density on each side of it


def main_peak(hist: Histogram, *, rise: float = PEAK_RISE) -> float | None:
    """tau_m: the fast peak, the fastest interior maximum of the density in log tau, or None.

    The density (``hist.values``, per decade of tau) is read over its support, the bins from the
    first to the last non-empty one. Its two edge bins may be only partly covered by the modes
    (common bins of an ensemble), so they never count as evidence of a rise. A bin ``k`` is a
    peak when

    - ``k`` is not an edge bin, its value is at least that of the fast edge bin and higher than
      every bin between the fast edge and ``k`` (so a maximum at the band edge, a falling
      density, gives None, and so does a bump on a tail that falls from the band edge), and
    - the density rises into ``k``: some bin strictly between the fast edge and ``k`` lies below
      ``values[k] / (1 + rise)``, and falls after it: some bin strictly between ``k`` and the slow
      edge lies below that too before any bin is higher than ``k`` (a plateau gives None).

    tau_m is the centre of the fastest such bin: the fast peak also where a slow peak is higher
    (issue 13: tau_m is the fast peak, never the band edge). The result depends on the binning:
    a peak narrower than two bins is not resolved and gives None.

    Parameters
    ----------
    hist : Histogram
        Density in log10 tau, ``values`` (n,) >= 0 on log bins ``edges`` (n+1,), tau in time units.
    rise : float
        Relative height the peak must have above a bin on each side (default 0.2).

    Returns
    -------
    float or None
        tau_m in the time units of ``hist.edges``; None where the density has no interior maximum.
    """
    v = np.asarray(hist.values, float)
    idx = np.flatnonzero(np.isfinite(v) & (v > 0))
    if idx.size < 5:
        return None
    i0, i1 = int(idx[0]), int(idx[-1])
    w = np.where(np.isfinite(v), v, 0.0)
    best = -np.inf  # highest interior bin so far, from the fast side
    for k in range(i0 + 1, i1):
        if not w[k] > best:
            continue
        best = w[k]
        if w[k] < w[i0]:
            continue
        low = w[k] / (1.0 + rise)
        if not w[i0 + 1 : k].size or w[i0 + 1 : k].min() >= low:
            continue
        after = w[k + 1 : i1]
        higher = np.flatnonzero(after > w[k])
        stop = int(higher[0]) if higher.size else after.size
        if stop and after[:stop].min() < low:
            return float(hist.centres[k])
    return None


# ------------------------------------------------------------------------------ derived fits
@dataclass(frozen=True)
class SpectrumFit:
    """Derived numbers of a G'(w) sweep, and precisely how they were found.

    - ``G0``: G' at the lowest swept frequency (the plateau); ``plateau_variation`` is the
      relative change of G' over the lowest decade of the sweep (small means a true plateau).
    - ``Gamma0``: Gamma at the lowest swept frequency.
    - ``delta``: least-squares slope of ln G' against ln w over the rise window: the swept
      points where ln G' lies between ``lo`` and ``hi`` (default 20 % and 80 %) of the way from
      ln G0 to ln max G'. ``fit_omega_min``/``fit_omega_max`` give that window.
    - ``omega_star``: where the fitted power law A w^delta meets the plateau G0.
    NaN where the sweep shows no rise (fewer than 3 points in the window).
    """

    G0: float
    Gamma0: float
    plateau_variation: float
    delta: float
    omega_star: float
    fit_omega_min: float
    fit_omega_max: float
    fit_points: int
    window: tuple[float, float]


def fit_spectrum(omega_w, G_storage_w, Gamma_w=None, *, window=(0.2, 0.8)) -> SpectrumFit:
    order = np.argsort(omega_w)
    w = np.asarray(omega_w, float)[order]
    G = np.asarray(G_storage_w, float)[order]
    G0 = float(G[0])
    Gamma0 = float(np.asarray(Gamma_w)[order][0]) if Gamma_w is not None else float("nan")
    low = w <= w[0] * 10
    plateau_var = float(abs(G[low][-1] - G0) / abs(G0)) if low.sum() > 1 and G0 else float("nan")
    nan = float("nan")
    if not (G0 > 0 and np.all(G > 0)):
        return SpectrumFit(G0, Gamma0, plateau_var, nan, nan, nan, nan, 0, tuple(window))
    lg, lg0, lgmax = np.log(G), np.log(G0), np.log(G.max())
    if lgmax - lg0 < 1e-6:
        return SpectrumFit(G0, Gamma0, plateau_var, nan, nan, nan, nan, 0, tuple(window))
    s = (lg - lg0) / (lgmax - lg0)
    sel = (s >= window[0]) & (s <= window[1])
    if sel.sum() < 3:
        return SpectrumFit(G0, Gamma0, plateau_var, nan, nan, nan, nan, int(sel.sum()), tuple(window))
    delta, b = np.polyfit(np.log(w[sel]), lg[sel], 1)
    omega_star = float(np.exp((lg0 - b) / delta))
    return SpectrumFit(
        G0,
        Gamma0,
        plateau_var,
        float(delta),
        omega_star,
        float(w[sel].min()),
        float(w[sel].max()),
        int(sel.sum()),
        tuple(window),
    )
