"""Observables against exact small cases: IPR, relaxation-time histograms, fits, non-affinity."""

import numpy as np
import pytest

from nonaffine.api import compute_modes
from nonaffine.model.generators import diluted_triangular
from nonaffine.observables import moduli as obs


def test_ipr_limits():
    n = 7
    local = np.zeros((2 * n, 1))
    local[4, 0] = 1.0  # node 2, x
    uniform = np.ones((2 * n, 1)) / np.sqrt(2 * n)
    assert obs.inverse_participation(local)[0] == pytest.approx(1.0)
    assert obs.inverse_participation(uniform)[0] == pytest.approx(1.0 / n)
    assert obs.participation_ratio(obs.inverse_participation(uniform), n)[0] == pytest.approx(1.0)


def test_relaxation_distribution_counts_and_peak():
    tau = np.concatenate([np.full(30, 1e-2), np.full(10, 1e2), [np.inf]])
    h = obs.relaxation_time_distribution(tau, n_bins=8)
    width = np.diff(np.log10(h.edges))
    assert np.sum(h.values * width) == pytest.approx(1.0)  # fractions of the 40 finite modes
    k = int(np.argmax(h.values))
    assert h.edges[k] <= 1e-2 <= h.edges[k + 1]
    assert k == 0 and obs.main_peak(h) is None  # the highest bin is the band edge: no interior peak


def test_fit_recovers_plateau_power_law_and_threshold():
    w = np.logspace(-6, 2, 161)
    G0, w_star, delta = 0.2, 1e-3, 0.6
    G = G0 * (1 + (w / w_star) ** delta)  # plateau, then G0 (w / w*)^delta
    f = obs.fit_spectrum(w, G)
    assert f.G0 == G[0]  # G' at the lowest swept frequency, by definition
    assert f.G0 == pytest.approx(G0, rel=0.02)
    assert f.delta == pytest.approx(delta, rel=0.08)  # the window starts near the crossover
    assert 0.5 < f.omega_star / w_star < 2
    assert f.fit_omega_min < f.fit_omega_max and f.fit_points >= 3


def test_fit_reports_nan_without_a_rise():
    w = np.logspace(-3, 0, 10)
    f = obs.fit_spectrum(w, np.full(10, 2.0))
    assert f.G0 == 2.0 and np.isnan(f.delta) and np.isnan(f.omega_star)


def test_nonaffinity_of_pure_shear_and_pure_transverse():
    U = np.zeros((2, 8), complex)
    U[0, 0::2] = 1 + 1j  # x only
    U[1, 1::2] = 2.0  # y only
    U[1, 2] = 1e-20  # a round-off node is still counted in the y-only state
    na = obs.nonaffinity(U)
    assert na.mean_w[0] == 0 and na.mean_w[1] == pytest.approx(1.0)
    U2 = np.zeros((1, 6), complex)
    U2[0, 0] = 1.0
    U2[0, 3] = 1e-14  # far below c = 1e-6 of the largest: weight (1e-14 / c)^2, and counted
    na2 = obs.nonaffinity(U2)
    assert na2.n_excluded_w[0] == 2 and na2.mean_w[0] == pytest.approx(1e-16, rel=1e-9)


def test_a_node_crossing_the_cut_moves_gamma_continuously():
    """The weights are smooth: a node moving through c max|U| changes Gamma by a little per
    step, never by a jump of 1/N (the old hard cut), and the count flips exactly at c."""
    c = obs.NONAFFINITY_FLOOR
    amps = c * np.geomspace(0.5, 2.0, 201)
    U = np.zeros((amps.size, 6), complex)
    U[:, 0] = U[:, 2] = 1.0  # two nodes moving along x
    U[:, 5] = amps  # the third moves along y, near the cut
    na = obs.nonaffinity(U)
    assert np.abs(np.diff(na.mean_w)).max() < 2e-3  # a hard cut jumps by 1/3 here
    assert na.mean_w[0] == pytest.approx(0.2 / 2.2) and na.mean_w[-1] == pytest.approx(0.8 / 2.8)
    np.testing.assert_array_equal(na.n_excluded_w, (amps < c).astype(int))


def test_nonaffinity_error_bounds_a_perturbed_field():
    """nonaffinity_error(U, e) bounds |Gamma(U + dU) - Gamma(U)| for every node's |dU_i| <= e."""
    rng = np.random.default_rng(3)
    n = 200
    scale = np.geomspace(1, 1e-9, n)  # amplitudes over nine decades, across the cut
    U = (rng.standard_normal((3, 2 * n)) + 1j * rng.standard_normal((3, 2 * n))) * np.repeat(scale, 2)
    for e in (1e-12, 1e-9, 1e-6):
        bound = obs.nonaffinity_error(U, np.full(3, e))
        for _ in range(20):
            dU = rng.standard_normal(U.shape) + 1j * rng.standard_normal(U.shape)
            dU *= e / np.linalg.norm(dU.reshape(3, n, 2), axis=2).repeat(2, axis=1)
            a, b = obs.nonaffinity(U), obs.nonaffinity(U + dU)
            assert (np.abs(b.mean_w - a.mean_w) <= bound.mean_w).all()
            assert (np.abs(b.weighted_w - a.weighted_w) <= bound.weighted_w).all()
            exact = bound.n_uncertain_w == 0
            assert (b.n_excluded_w[exact] == a.n_excluded_w[exact]).all()


def test_modes_without_vectors_have_same_eigenvalues():
    net = diluted_triangular(8, 8, 0.8, kappa=1e-2, seed=4, prune=True)
    a = compute_modes(net, drag=2.0)
    b = compute_modes(net, drag=2.0, vectors=False)
    assert b.ipr_a is None
    np.testing.assert_allclose(a.lambda_a, b.lambda_a, atol=1e-12 * a.lambda_a.max())
    ok = a.lambda_a > 0
    np.testing.assert_allclose(a.tau_a[ok], 2.0 / a.lambda_a[ok])
    assert np.all(np.isinf(a.tau_a[a.floppy_a]))
