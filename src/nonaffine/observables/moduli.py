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

NONAFFINITY_FLOOR = 1e-6  # c of the non-affinity's node weights (docs/conventions.md)
ROUND_OFF_FRACTION = NONAFFINITY_FLOOR  # the old name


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
    """Gamma(w) = sum_i s_i rho_i / sum_i s_i and the weighted sum_i |U_i,perp|^2 / sum_i |U_i|^2.

    rho_i = |U_i,perp|^2 / |U_i|^2, U_i,perp the part transverse to the drive: U_iy in 2D,
    (U_iy, U_iz) in 3D; s_i = |U_i|^2 / (|U_i|^2 + c^2 max_j |U_j|^2) with c = NONAFFINITY_FLOOR
    (docs/conventions.md): 1 for every node that moves, going smoothly to 0 for nodes below c of
    the largest amplitude. ``n_excluded_w`` counts the nodes with s_i < 1/2 (|U_i| < c max_j |U_j|).
    """

    mean_w: np.ndarray
    weighted_w: np.ndarray
    n_excluded_w: np.ndarray


def _amplitudes(U_wd: np.ndarray, dim: int):
    """(|U_i|^2, |U_i,perp|^2), each (n_omega, N)."""
    U = U_wd.reshape(U_wd.shape[0], -1, dim)
    perp2 = (np.abs(U[:, :, 1:]) ** 2).sum(axis=2)  # transverse to the drive: y (and z)
    return np.abs(U[:, :, 0]) ** 2 + perp2, perp2


def _weights(tot, top):
    """s_i = a_i^2 / (a_i^2 + c^2 M^2), M = max_j a_j (``top``, (n_omega, 1)); 0 where M = 0."""
    floor2 = (NONAFFINITY_FLOOR * top) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(floor2 > 0, tot / (tot + floor2), 0.0)


def nonaffinity(U_wd: np.ndarray, dim: int = 2) -> NonAffinity:
    """Gamma(w) of responses ``U_wd`` (n_omega, dN) with ``dim`` = d components per node."""
    tot, perp2 = _amplitudes(np.asarray(U_wd), dim)
    top = np.sqrt(tot.max(axis=1, keepdims=True)) if tot.size else np.zeros((tot.shape[0], 1))
    s = _weights(tot, top)
    ratio = np.where(tot > 0, perp2 / np.where(tot > 0, tot, 1.0), 0.0)
    sum_s = s.sum(axis=1)
    mean = (s * ratio).sum(axis=1) / np.where(sum_s > 0, sum_s, 1.0)
    weighted = perp2.sum(axis=1) / np.where(tot.sum(axis=1) > 0, tot.sum(axis=1), 1.0)
    excluded = (tot < (NONAFFINITY_FLOOR * top) ** 2).sum(axis=1)
    return NonAffinity(mean_w=mean, weighted_w=weighted, n_excluded_w=excluded)


@dataclass(frozen=True)
class NonAffinityError:
    """Bounds of the errors of :func:`nonaffinity` given a bound ``e_w`` of every node's error.

    - ``mean_w``: of Gamma (absolute; Gamma is a fraction in [0, 1]);
    - ``weighted_w``: of the weighted non-affinity (absolute);
    - ``n_uncertain_w``: nodes whose side of the cut |U_i| = c max_j |U_j| the bound leaves open
      (``n_excluded_w`` is exact where this is 0).
    """

    mean_w: np.ndarray
    weighted_w: np.ndarray
    n_uncertain_w: np.ndarray

    def worst(self) -> np.ndarray:
        """One number per frequency: the larger bound, or 1 where the count is uncertain."""
        return np.where(self.n_uncertain_w > 0, 1.0, np.maximum(self.mean_w, self.weighted_w))


def nonaffinity_error(U_wd: np.ndarray, e_w, dim: int = 2) -> NonAffinityError:
    """How far :func:`nonaffinity` of ``U_wd`` may be from that of the exact field, if no node's
    displacement (a d-vector) is off by more than ``e_w`` (n_omega,) at each frequency.

    Per node, a change delta of u_i changes rho_i by at most 4 |delta| / |u_i| (and by at most 1);
    the weight s(a, M) = a^2 / (a^2 + c^2 M^2) by at most e (max |ds/da| + max |ds/dM|) over
    a in [a_i - e, a_i + e] (M, the largest amplitude, moves by at most e too):
    ds/da = 2 a c^2 M^2 / (a^2 + c^2 M^2)^2, at most 0.65 / (c M) (at a = c M / sqrt 3) and
    falling above it, and |ds/dM| = 2 s (1 - s) / M <= 2 (1 - s(a_i - e)) / M. So

        |dGamma| <= (sum_i s_i min(1, 4 e / a_i) + sum_i min(1, ds_i)) / (sum_i s_i - sum_i ds_i),

    a bound in which a node far below c M counts with weight (a / c M)^2: its direction, which
    round-off decides, cannot move Gamma by more than about e / (c M) per node. The weighted
    non-affinity is the same ratio for the whole field: at most 4 e sqrt(N) / ||U||.
    """
    e_w = np.asarray(e_w, float)
    tot, _ = _amplitudes(np.asarray(U_wd), dim)
    a = np.sqrt(tot)
    top = a.max(axis=1, keepdims=True) if a.size else np.zeros((a.shape[0], 1))
    e = e_w[:, None]
    s = _weights(tot, top)
    c = NONAFFINITY_FLOOR
    with np.errstate(invalid="ignore", divide="ignore"):
        drho = np.where(a > 0, np.minimum(1.0, 4 * e / a), 1.0)
        low = np.maximum(a - e, 0.0)
        cm = c * top
        dsda = np.where(low > cm / np.sqrt(3), 2 * low * cm**2 / (low**2 + cm**2) ** 2, 0.65 / cm)
        dsdm = 2 * (1 - low**2 / (low**2 + cm**2)) / top
        ds = np.where(top > 0, np.minimum(1.0, e * (dsda + dsdm)), 1.0)
        num = (s * drho).sum(axis=1) + ds.sum(axis=1)
        den = s.sum(axis=1) - ds.sum(axis=1)
        mean = np.where(den > 0, np.minimum(1.0, num / den), 1.0)
        norm = np.sqrt(tot.sum(axis=1))
        weighted = np.where(norm > 0, np.minimum(1.0, 4 * e_w * np.sqrt(a.shape[1]) / norm), 1.0)
    uncertain = (np.abs(a - c * top) <= e * (1 + c)).sum(axis=1)
    return NonAffinityError(mean_w=mean, weighted_w=weighted, n_uncertain_w=uncertain)


def nonaffinity_field_check(dim: int):
    """The callable a solver's ``field_error`` option takes (:func:`nonaffine.solvers.krylov.solve_arrays`):
    (U (n_omega, dN), e (n_omega,)) -> the worst error bound of the non-affinity columns per frequency."""

    def check(U_wd, e_w):
        return nonaffinity_error(U_wd, e_w, dim).worst()

    return check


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
