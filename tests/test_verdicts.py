"""The verdict criteria of issue 13 on synthetic data, and the unit-free comparison."""

import numpy as np
import pytest
from scipy import stats

from nonaffine.observables.verdicts import (
    PAPER_G0_PA,
    PAPER_OMEGA_STAR,
    bimodal_verdict,
    density_peaks,
    log_tau_density,
    omega_at_rise,
    softening_verdict,
    units_comparison,
)


def _lognormal(rng, centre, n, sigma=0.3):
    return 10 ** (np.log10(centre) + sigma * rng.standard_normal(n))


def _two_peaks(slow_fraction=0.2, slow_at=1e3, n=4000, seed=0, sigma=0.3):
    rng = np.random.default_rng(seed)
    n_slow = int(round(slow_fraction * n))
    return np.r_[_lognormal(rng, 1.0, n - n_slow, sigma), _lognormal(rng, slow_at, n_slow, sigma)], n_slow


def test_density_is_normalised_to_all_modes():
    rng = np.random.default_rng(1)
    tau = np.r_[_lognormal(rng, 1.0, 900), np.full(100, np.inf)]  # 10 % floppy
    g, d = log_tau_density(tau)
    assert d.sum() * (g[1] - g[0]) == pytest.approx(0.9, rel=1e-3)


def test_two_peaks_with_slow_one_gone_at_kappa0_holds():
    tau, n_slow = _two_peaks()
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf  # bending modes become floppy
    v = bimodal_verdict(tau, tau0)
    assert v.holds, v.reason
    assert v.fast_tau == pytest.approx(1.0, rel=0.1) and v.slow_tau == pytest.approx(1e3, rel=0.1)
    assert v.slow_weight == pytest.approx(0.2, abs=0.01) and v.slow_weight_kappa0 == 0.0
    assert v.loss == 1.0


@pytest.mark.parametrize("kept,holds", [(0.15, True), (0.25, False)])
def test_loss_threshold_is_80_percent(kept, holds):
    tau, n_slow = _two_peaks()
    tau0 = tau.copy()
    k = int(round(kept * n_slow))
    tau0[-n_slow + k :] = np.inf  # all but a fraction `kept` of the slow modes become floppy
    v = bimodal_verdict(tau, tau0)
    assert v.holds is holds, v.reason


def test_slow_peak_that_survives_kappa0_fails():
    tau, _ = _two_peaks()
    v = bimodal_verdict(tau, tau)
    assert not v.holds and "less than 80" in v.reason


def test_small_slow_peak_fails_and_five_percent_passes():
    tau, n_slow = _two_peaks(slow_fraction=0.03)
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf
    assert not bimodal_verdict(tau, tau0).holds
    tau, n_slow = _two_peaks(slow_fraction=0.07)
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf
    assert bimodal_verdict(tau, tau0).holds


def test_peak_not_ten_times_slower_fails():
    tau, n_slow = _two_peaks(slow_at=6.0, sigma=0.08)  # a separate peak, only 6 x slower
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf
    peaks = density_peaks(tau)
    assert len(peaks) == 2  # resolved as two peaks ...
    assert not bimodal_verdict(tau, tau0).holds  # ... but not a slow peak


def test_unimodal_with_long_tail_fails():
    rng = np.random.default_rng(3)
    tau = np.r_[_lognormal(rng, 1.0, 30000), 10 ** rng.uniform(1, 5, 3000)]  # a flat tail, 9 %
    tau0 = tau.copy()
    tau0[30000:] = np.inf
    v = bimodal_verdict(tau, tau0)
    assert not v.holds, v.reason


def test_significance_is_high_for_a_clear_peak():
    tau, n_slow = _two_peaks()
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf
    assert bimodal_verdict(tau, tau0).significance > 10


def test_weights_count_floppy_modes_in_the_denominator():
    tau, n_slow = _two_peaks(slow_fraction=0.06, n=1000)
    tau0 = tau.copy()
    tau0[-n_slow:] = np.inf
    assert bimodal_verdict(tau, tau0).holds
    # with as many floppy modes again, the slow peak holds 3 % of all modes: no longer enough
    floppy = np.full(1000, np.inf)
    assert not bimodal_verdict(np.r_[tau, floppy], np.r_[tau0, floppy]).holds


# ------------------------------------------------------------------------------- softening
def test_softening_t_interval_matches_scipy_and_decides():
    rng = np.random.default_rng(5)
    early = 10 ** rng.normal(-2, 0.5, 12)
    late = early * np.exp(rng.normal(np.log(0.5), 0.3, 12))
    v = softening_verdict(early, late)
    r = np.log(late / early)
    lo, hi = stats.t.interval(0.95, r.size - 1, loc=r.mean(), scale=stats.sem(r))
    assert v.low == pytest.approx(np.exp(lo)) and v.high == pytest.approx(np.exp(hi))
    assert v.ratio == pytest.approx(np.exp(r.mean()))
    assert v.verdict == "softens" and v.softens and v.n == 12
    assert softening_verdict(late, early).verdict == "stiffens"


def test_softening_undecided_and_too_few_seeds():
    rng = np.random.default_rng(6)
    early = 10 ** rng.normal(-2, 0.5, 12)
    late = early * np.exp(rng.normal(0.0, 1.0, 12))
    assert softening_verdict(early, late).verdict == "undecided"
    soft = early * 0.3
    assert softening_verdict(early[:9], soft[:9]).verdict == "too few seeds"
    # failed members (NaN) are left out pairwise, so 11 of 12 remain
    e = early.copy()
    e[0] = np.nan
    v = softening_verdict(e, early * np.exp(rng.normal(np.log(0.5), 0.1, 12)))
    assert v.n == 11 and v.verdict == "softens"
    with pytest.raises(ValueError):
        softening_verdict(early, late[:5])


# ------------------------------------------------------------------------------------ units
def test_units_comparison_on_a_sharp_power_law():
    w = np.logspace(-8, 2, 201)
    G0, w0, delta = 2e-3, 1e-5, 0.7
    G = G0 * np.maximum(1.0, (w / w0) ** delta)
    u = units_comparison(w, G, mcs=4**6, drag=1.0)
    assert u.G0_sim == pytest.approx(G0)
    assert u.omega_star_fit == pytest.approx(w0, rel=1e-6)
    assert u.omega_star_rise == pytest.approx(w0 * 1.5 ** (1 / delta), rel=1e-3)
    assert not u.disagree  # 1.5^(1/0.7) = 1.8 < 2
    assert u.ratio_fit == pytest.approx(3 * np.pi * G0 / w0)
    assert u.paper_ratio == pytest.approx(PAPER_G0_PA[4**6] / (1e-3 * PAPER_OMEGA_STAR[4**6]))
    assert u.E_f_for_G0 == pytest.approx(700.0 / G0)
    assert u.E_f_for_omega == pytest.approx(240.0 * 3 * np.pi * 1e-3 / w0)
    assert u.k_for_G0 == pytest.approx(u.E_f_for_G0 * 2e-8)
    # the ratio is free of the scale: a network with E_f_sim = 4 (G x4, w x4) gives the same
    u4 = units_comparison(4 * w, 4 * G, E_f_sim=4.0)
    assert u4.ratio_fit == pytest.approx(u.ratio_fit) and u4.E_f_for_G0 == pytest.approx(u.E_f_for_G0)


def test_units_flags_disagreeing_omega_star():
    w = np.logspace(-8, 2, 201)
    G = 1e-3 * np.maximum(1.0, (w / 1e-5) ** 0.3)  # shallow: G' = 1.5 G0 only at 3.9 w0
    u = units_comparison(w, G)
    assert u.disagree
    assert omega_at_rise(w, np.full(w.size, 1.0)) != omega_at_rise(w, np.full(w.size, 1.0))  # NaN


def test_fast_peak_at_the_band_edge_is_reported_as_such():
    """The kernel estimate makes a peak of a density that falls from the band edge; the verdict
    says whether its fast peak is an interior maximum (observables.main_peak) or that edge."""
    rng = np.random.default_rng(3)
    tau, _ = _two_peaks()
    assert bimodal_verdict(tau, tau).fast_interior
    edge = 10 ** rng.exponential(0.8, 4000)  # highest at tau = 1, the fastest mode, then falling
    v = bimodal_verdict(edge, edge)
    assert not v.fast_interior and "band edge" in v.reason
