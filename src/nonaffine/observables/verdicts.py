"""The paper's claims as tests fixed before running (issue 13): bimodality and softening.

Both criteria are written here, with their constants, before any run they judge; changing a
constant after seeing results would make the verdict a fit. The definitions:

**"Bimodal, slow peak gone at kappa = 0"** (:func:`bimodal_verdict`). The density of modes in
log10 tau is a Gaussian kernel estimate of bandwidth ``BANDWIDTH_DECADES`` over the finite
relaxation times, normalised to the fraction of *all* dN modes per decade (floppy modes are in
no peak). Peaks are the local maxima of that density that rise by at least ``PEAK_RISE``
(20 %) above the higher of the two minima that separate them from higher ground
(``scipy.signal.find_peaks`` prominence ``>= PEAK_RISE / (1 + PEAK_RISE)`` of the height);
each peak's basin runs from the minimum of the density between it and the previous peak to the
minimum between it and the next one (the support ends at the outer sides). The **fast peak**
is the fastest peak whose basin holds at least ``MIN_WEIGHT`` (5 %) of the modes. The claim
holds when some peak at ``tau > SLOW_FACTOR`` (10) times the fast peak's tau holds at least 5 %
of the modes in its basin and the kappa = 0 spectrum of the same network has at most
``1 - MIN_LOSS`` (20 %) of that count in the same tau interval (it loses >= 80 %).

This is the issue's definition, literally. Its weak point is noise: with a few hundred modes
in a slow tail the kernel estimate has wiggles of 20 % (a flat tail of 300 modes over four
decades gives a "peak" in some seeds). So the verdict also reports ``significance``: the
height of the slow peak above the lowest density between it and the fast peak, in standard
deviations of the kernel estimate (``var = f R(K) / (N h)``, ``R(K) = 1 / (2 sqrt(pi))``).
It is reported, not used: on the small Broedersz lattices of the tests (12-24 wide, 300-600
nodes) the real second peak has 3-4 sigma and so do the worst noise wiggles of the flat tail,
so no threshold separates them there; pooled ensembles at the paper's size have 10-100 times
more modes in the tail. Read a verdict that holds with significance below 5 as unresolved.
Also reported, not used: ``fast_interior``, whether the fast peak is an interior maximum of
the density (tau_m of :func:`nonaffine.observables.moduli.main_peak`) or the band edge, which the
kernel estimate turns into a peak too (:func:`fast_peak_is_interior`).

**"Softens with age"** (:func:`softening_verdict`). Per seed the log ratio
``ln(G0(t_late) / G0(t_early))`` (both ages of one Monte Carlo run, so the pairs are paired);
the 95 % Student t interval of its mean over at least ``MIN_SEEDS`` (10) seeds, exponentiated.
The claim holds when the interval lies below 1. Why t on the log ratio, not a bootstrap: G0
scatters by a factor 10 between members, roughly log-normally, so the log is the scale where a
mean and a symmetric interval make sense; the t interval is exact for normal data, has no
resampling noise (the verdict is a function of the numbers alone) and, unlike a percentile
bootstrap, does not undercover at n = 10.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BANDWIDTH_DECADES = 0.2
GRID_DECADES = 0.01
PEAK_RISE = 0.2
SLOW_FACTOR = 10.0
MIN_WEIGHT = 0.05
MIN_LOSS = 0.8
MIN_SEEDS = 10
LEVEL = 0.95


def log_tau_density(tau_a, n_modes: int | None = None, *, bandwidth: float = BANDWIDTH_DECADES, grid=None):
    """Kernel density of log10 tau as fraction of ``n_modes`` per decade.

    Parameters
    ----------
    tau_a : (M,) float, relaxation times (inf or NaN for floppy modes, left out)
    n_modes : int, the normaliser (default: all M entries, floppy ones included)
    bandwidth : float, Gaussian kernel width in decades
    grid : (G,) float, log10 tau points (default: the support +- 3 bandwidths, step 0.01)

    Returns
    -------
    (grid (G,), density (G,))
    """
    tau = np.asarray(tau_a, float)
    n = tau.size if n_modes is None else int(n_modes)
    x = np.log10(tau[np.isfinite(tau) & (tau > 0)])
    if grid is None:
        if x.size == 0:
            return np.zeros(0), np.zeros(0)
        grid = np.arange(x.min() - 3 * bandwidth, x.max() + 3 * bandwidth + GRID_DECADES, GRID_DECADES)
    grid = np.asarray(grid, float)
    dens = np.zeros(grid.size)
    for chunk in np.array_split(x, max(1, x.size // 2000)):
        z = (grid[:, None] - chunk[None, :]) / bandwidth
        dens += np.exp(-0.5 * z * z).sum(axis=1)
    return grid, dens / (max(n, 1) * bandwidth * np.sqrt(2 * np.pi))


@dataclass(frozen=True)
class Peak:
    """A peak of the density: position (tau), basin [lo, hi) in tau, fraction of modes in it."""

    tau: float
    lo: float
    hi: float
    weight: float


def density_peaks(tau_a, n_modes: int | None = None) -> list[Peak]:
    """Peaks of the log-tau density with their basins (module docstring), fastest first."""
    from scipy.signal import find_peaks

    tau = np.asarray(tau_a, float)
    n = tau.size if n_modes is None else int(n_modes)
    g, dens = log_tau_density(tau, n)
    if g.size < 3:
        return []
    padded = np.r_[0.0, dens, 0.0]
    idx, props = find_peaks(padded, prominence=0.0)
    idx = idx - 1
    keep = props["prominences"] >= PEAK_RISE / (1 + PEAK_RISE) * dens[idx]
    idx = idx[keep]
    finite = np.log10(tau[np.isfinite(tau) & (tau > 0)])
    bounds = [-np.inf]
    for p, q in zip(idx[:-1], idx[1:]):
        bounds.append(g[p + int(np.argmin(dens[p : q + 1]))])
    bounds.append(np.inf)
    peaks = []
    for k, p in enumerate(idx):
        lo, hi = bounds[k], bounds[k + 1]
        w = np.count_nonzero((finite >= lo) & (finite < hi)) / max(n, 1)
        peaks.append(Peak(tau=float(10 ** g[p]), lo=float(10**lo), hi=float(10**hi), weight=float(w)))
    return peaks


@dataclass(frozen=True)
class BimodalVerdict:
    """Outcome of :func:`bimodal_verdict`; ``holds`` is the verdict, ``reason`` says why."""

    holds: bool
    reason: str
    fast_tau: float
    slow_tau: float
    slow_weight: float
    slow_weight_kappa0: float
    peaks: tuple
    significance: float = float("nan")
    fast_interior: bool = False  # the fast peak is an interior maximum, not the band edge

    @property
    def loss(self) -> float:
        return 1.0 - self.slow_weight_kappa0 / self.slow_weight if self.slow_weight > 0 else float("nan")


def bimodal_verdict(tau_a, tau0_a, *, n_modes: int | None = None) -> BimodalVerdict:
    """Is the relaxation-time density bimodal with a slow peak that vanishes at kappa = 0?

    Parameters
    ----------
    tau_a : (M,) float
        Relaxation times of every mode with bending (inf for floppy ones).
    tau0_a : (M,) float
        The same network's relaxation times at kappa = 0 (inf for floppy ones).
    n_modes : int
        The normaliser of the weights (default ``len(tau_a)``, all dN modes).
    """
    tau = np.asarray(tau_a, float)
    tau0 = np.asarray(tau0_a, float)
    n = tau.size if n_modes is None else int(n_modes)
    nan = float("nan")
    peaks = density_peaks(tau, n)
    big = [p for p in peaks if p.weight >= MIN_WEIGHT]
    if not big:
        return BimodalVerdict(False, "no peak holds 5 % of the modes", nan, nan, nan, nan, tuple(peaks))
    fast = big[0]
    interior = fast_peak_is_interior(tau, n, fast.tau)
    edge = "" if interior else " (the band edge: no interior fast peak)"
    slow = [p for p in big if p.tau > SLOW_FACTOR * fast.tau]
    if not slow:
        return BimodalVerdict(
            False,
            f"no peak holding >= {MIN_WEIGHT:.0%} of the modes at tau > "
            f"{SLOW_FACTOR:g} x the fast peak ({fast.tau:.3g}{edge})",
            fast.tau,
            nan,
            nan,
            nan,
            tuple(peaks),
            fast_interior=interior,
        )
    s = max(slow, key=lambda p: p.weight)
    t0 = tau0[np.isfinite(tau0) & (tau0 > 0)]
    w0 = np.count_nonzero((t0 >= s.lo) & (t0 < s.hi)) / max(n, 1)
    ok = w0 <= (1.0 - MIN_LOSS) * s.weight
    g, dens = log_tau_density(tau, n)
    between = (g >= np.log10(fast.tau)) & (g <= np.log10(s.tau))
    top = float(np.interp(np.log10(s.tau), g, dens))
    dip = float(dens[between].min()) if between.any() else top
    rk = 1.0 / (2.0 * np.sqrt(np.pi))
    z = (top - dip) / np.sqrt(max(top + dip, 1e-300) * rk / (max(n, 1) * BANDWIDTH_DECADES))
    reason = (
        f"fast peak at tau = {fast.tau:.3g}{edge}; "
        f"slow peak at tau = {s.tau:.3g} ({s.weight:.1%} of the modes in "
        f"[{s.lo:.3g}, {s.hi:.3g})) keeps {w0:.1%} at kappa = 0: " + ("loses >= 80 %" if ok else "loses less than 80 %")
    )
    return BimodalVerdict(
        bool(ok), reason, fast.tau, s.tau, s.weight, float(w0), tuple(peaks), float(z), fast_interior=interior
    )


def fast_peak_is_interior(tau_a, n_modes: int, fast_tau: float) -> bool:
    """Is the kernel estimate's fast peak at ``fast_tau`` an interior maximum (tau_m of
    :func:`nonaffine.observables.moduli.main_peak` on bins of ``BANDWIDTH_DECADES`` over the support,
    within two bandwidths of it), rather than the band edge smoothed by the kernel? Reported
    with the verdict (a slow peak measured against a band edge is not against a fast peak);
    the verdict's criterion itself is unchanged."""
    from .moduli import main_peak, relaxation_time_distribution

    tau = np.asarray(tau_a, float)
    x = np.log10(tau[np.isfinite(tau) & (tau > 0)])
    if x.size < 5 or not np.isfinite(fast_tau):
        return False
    nb = max(5, int(np.ceil((x.max() - x.min()) / BANDWIDTH_DECADES)))
    edges = np.logspace(x.min(), x.max(), nb + 1)
    edges[0], edges[-1] = edges[0] * (1 - 1e-12), edges[-1] * (1 + 1e-12)
    tm = main_peak(relaxation_time_distribution(tau, edges=edges))
    return tm is not None and abs(np.log10(tm) - np.log10(fast_tau)) <= 2 * BANDWIDTH_DECADES


@dataclass(frozen=True)
class SofteningVerdict:
    """Outcome of :func:`softening_verdict`: ratio = exp(mean log ratio) and its 95 % interval."""

    verdict: str  # "softens", "stiffens", "undecided" or "too few seeds"
    ratio: float
    low: float
    high: float
    n: int

    @property
    def softens(self) -> bool:
        return self.verdict == "softens"


def softening_verdict(G0_early, G0_late, *, min_seeds: int = MIN_SEEDS, level: float = LEVEL) -> SofteningVerdict:
    """Does G0 fall from the early to the late age? Paired by seed (module docstring).

    ``G0_early``, ``G0_late`` (S,): G0 of the same seeds at the two ages (NaN or <= 0 for a
    failed member: that seed is left out).
    """
    from scipy import stats

    a = np.asarray(G0_early, float)
    b = np.asarray(G0_late, float)
    if a.shape != b.shape:
        raise ValueError(f"G0 arrays must pair seeds: shapes {a.shape} and {b.shape}")
    ok = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
    r = np.log(b[ok] / a[ok])
    n = int(r.size)
    if n < max(min_seeds, 2):
        m = float(np.exp(r.mean())) if n else float("nan")
        return SofteningVerdict("too few seeds", m, float("nan"), float("nan"), n)
    mean, se = float(r.mean()), float(r.std(ddof=1) / np.sqrt(n))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * se
    lo, hi = np.exp(mean - half), np.exp(mean + half)
    verdict = "softens" if hi < 1 else "stiffens" if lo > 1 else "undecided"
    return SofteningVerdict(verdict, float(np.exp(mean)), float(lo), float(hi), n)


# ------------------------------------------------------------------------------------ units
PAPER_G0_PA = {4**6: 700.0, 4**9: 400.0}  # plateau, Pa (3D-scaled by the paper)
PAPER_OMEGA_STAR = {4**6: 240.0, 4**9: 90.0}  # rad/s
W_STAR_FACTOR = 1.5  # second definition: the frequency where G' = 1.5 G0
W_STAR_DISAGREE = 2.0  # flag when the two w* differ by more than this factor


def omega_at_rise(omega_w, G_w, factor: float = W_STAR_FACTOR) -> float:
    """The lowest frequency where G' reaches ``factor`` G0 (G0 = G' at the lowest frequency),
    interpolated linearly in log G' against log w; NaN if G' never gets there."""
    order = np.argsort(omega_w)
    w = np.asarray(omega_w, float)[order]
    G = np.asarray(G_w, float)[order]
    if not (G[0] > 0) or not np.all(np.isfinite(G)):
        return float("nan")
    target = factor * G[0]
    above = np.flatnonzero(G >= target)
    if above.size == 0 or above[0] == 0:
        return float("nan")
    i = int(above[0])
    x0, x1 = np.log(w[i - 1]), np.log(w[i])
    y0, y1 = np.log(G[i - 1]), np.log(G[i])
    return float(np.exp(x0 + (np.log(target) - y0) * (x1 - x0) / (y1 - y0)))


@dataclass(frozen=True)
class UnitsComparison:
    """G0 / (nu w*) free of E_f, and the E_f that reproduces each of the paper's numbers.

    Conversion (docs/conventions.md "Units"): lattice spacing = slab thickness = 2a,
    zeta = 6 pi a nu, so a simulation modulus G_sim (units of E_f_sim) is G_sim E_f / E_f_sim Pa
    and a simulation frequency w_sim (units of E_f_sim / zeta_sim) is
    w_sim zeta_sim / E_f_sim x E_f / (3 pi nu) rad/s. Hence

        ratio = G0 [Pa] / (nu w* [rad/s]) = 3 pi G0_sim / (w*_sim zeta_sim),

    free of E_f and nu. (The paper's 700 Pa is 3D-scaled with 8 / (15 l_c); with
    l_c = a = 10 nm that is 16 a / (15 l_c) = 1.07 times our slab 2a: the ratios differ by 7 %.)
    """

    G0_sim: float
    omega_star_fit: float
    omega_star_rise: float
    ratio_fit: float
    ratio_rise: float
    paper_ratio: float
    E_f_for_G0: float  # Pa: E_f that gives the paper's plateau
    E_f_for_omega: float  # Pa: E_f that gives the paper's w* (from the fit crossing)
    k_for_G0: float  # N/m: k = E_f 2a of one contact (layer) at E_f_for_G0
    disagree: bool  # the two w* differ by more than W_STAR_DISAGREE

    def row(self) -> dict:
        return dict(self.__dict__)


def units_comparison(
    omega_w,
    G_w,
    *,
    mcs: int = 4**6,
    drag: float = 1.0,
    E_f_sim: float = 1.0,
    viscosity: float = 1e-3,
    bead_radius: float = 1e-8,
) -> UnitsComparison:
    """Compare one G'(w) sweep (simulation units) with the paper's plateau and w* at ``mcs``.

    ``omega_w`` (W,) in 1 / time, ``G_w`` (W,) in the network's modulus units; ``drag`` zeta_sim,
    ``E_f_sim`` the fibre modulus the network was built with.
    """
    from .moduli import fit_spectrum

    fit = fit_spectrum(omega_w, G_w)
    return units_from_fit(
        float(fit.G0),
        float(fit.omega_star),
        omega_at_rise(omega_w, G_w),
        mcs=mcs,
        drag=drag,
        E_f_sim=E_f_sim,
        viscosity=viscosity,
        bead_radius=bead_radius,
    )


def units_from_fit(
    G0: float,
    omega_star_fit: float,
    omega_star_rise: float,
    *,
    mcs: int = 4**6,
    drag: float = 1.0,
    E_f_sim: float = 1.0,
    viscosity: float = 1e-3,
    bead_radius: float = 1e-8,
) -> UnitsComparison:
    """:class:`UnitsComparison` from a sweep's plateau ``G0`` and its two w* (simulation units).

    The paper's numbers exist at t = 4^6 and 4^9 only: at other ``mcs`` the paper ratio and the
    calibrated E_f are NaN.
    """
    G0, w_fit, w_rise = float(G0), float(omega_star_fit), float(omega_star_rise)
    ratio = lambda w: 3 * np.pi * G0 / (w * drag) if w > 0 else float("nan")  # noqa: E731
    nan = float("nan")
    G_paper, w_paper = PAPER_G0_PA.get(int(mcs), nan), PAPER_OMEGA_STAR.get(int(mcs), nan)
    E_G = G_paper * E_f_sim / G0 if G0 > 0 else nan
    E_w = w_paper * 3 * np.pi * viscosity * E_f_sim / (w_fit * drag) if w_fit > 0 else nan
    return UnitsComparison(
        G0,
        w_fit,
        w_rise,
        ratio(w_fit),
        ratio(w_rise),
        G_paper / (viscosity * w_paper),
        E_G,
        E_w,
        E_G * 2 * bead_radius,
        omega_star_disagree(w_fit, w_rise),
    )


def omega_star_disagree(w_fit: float, w_rise: float) -> bool:
    """The two w* differ by more than ``W_STAR_DISAGREE`` (False where either is missing)."""
    both = np.isfinite(w_fit) and np.isfinite(w_rise) and w_fit > 0 and w_rise > 0
    return bool(both and max(w_fit / w_rise, w_rise / w_fit) > W_STAR_DISAGREE)
