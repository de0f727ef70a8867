"""The relaxation-time distribution by KPM (slow modes exact) against the exact histogram."""

import numpy as np
import pytest

from nonaffine.model.generators import diluted_triangular
from nonaffine.observables import moduli as obs
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import modal, partial
from nonaffine.solvers import spectral_density as sd


@pytest.fixture(scope="module")
def net_exact():
    net = diluted_triangular(36, 36, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    basis = modal.decompose(H, vectors=False)
    return H, basis


def distances(hist, exact):
    w = np.diff(np.log10(exact.edges))
    tv = 0.5 * np.sum(np.abs(hist.values - exact.values) * w)  # total variation, 0..1
    return tv, np.abs(hist.values - exact.values).max() / exact.values.max()


def test_kpm_with_slow_modes_matches_the_exact_histogram(net_exact):
    H, basis = net_exact
    zeta = 0.7
    tau = obs.relaxation_times(basis.lambda_a, zeta)
    slow = partial.slowest_modes(H, 100)
    d = sd.relaxation_time_density(H, zeta, slow=slow, n_moments=400, n_vectors=96)
    exact = obs.relaxation_time_distribution(tau, edges=d.histogram.edges)
    tv, peak = distances(d.histogram, exact)
    assert tv < 0.01 and peak < 0.02  # measured 0.005 and 0.008 (2,592 dof)
    assert d.n_floppy == basis.n_floppy
    # bins entirely below the cut are counted exactly
    exact_bins = d.histogram.edges[:-1] >= zeta / d.lambda_cut
    assert exact_bins.sum() > 3
    np.testing.assert_allclose(d.histogram.values[exact_bins], exact.values[exact_bins], rtol=1e-12)
    assert obs.main_peak(d.histogram) == pytest.approx(obs.main_peak(exact))


def test_kpm_alone_is_close_and_improves_with_vectors(net_exact):
    H, basis = net_exact
    tau = obs.relaxation_times(basis.lambda_a, 1.0)
    exact = obs.relaxation_time_distribution(tau, 30)
    few = sd.relaxation_time_density(H, 1.0, edges=exact.edges, n_vectors=8)
    many = sd.relaxation_time_density(H, 1.0, edges=exact.edges, n_vectors=128)
    tv_few, _ = distances(few.histogram, exact)
    tv_many, _ = distances(many.histogram, exact)
    assert tv_many < 0.02
    assert tv_many < tv_few


def test_moments_are_traces_of_chebyshev_polynomials(net_exact):
    """With all n unit vectors the Hutchinson trace is exact; here: moments of a small diagonal."""
    lam = np.array([0.0, 0.1, 0.5, 1.0, 2.0, 3.9])
    H = np.diag(lam)
    import scipy.sparse as sp

    m = sd.chebyshev_moments(sp.csr_matrix(H), n_moments=10, n_vectors=4000, lambda_max=4.0, seed=3)
    x = (lam - m.centre) / m.centre
    exact = np.array([np.mean(np.cos(k * np.arccos(x))) for k in range(10)])
    np.testing.assert_allclose(m.mu_k, exact, atol=0.05)
    # the count below lambda integrates the damped density: 0 below the spectrum, n above it
    assert sd.kpm_count_below(m, [0.0])[0] == pytest.approx(0.0, abs=1e-12)
    assert sd.kpm_count_below(m, [2 * m.centre])[0] == pytest.approx(6.0, rel=1e-12)


def _reference_moments(H, n_moments, n_vectors, lam_max, seed):
    """The Chebyshev recurrence written out with dense products (the estimator's definition)."""
    n = H.shape[0]
    c = 0.5 * lam_max * (1 + 1e-6)
    Z = np.random.default_rng(seed).choice([-1.0, 1.0], size=(n, n_vectors))
    X = (H.toarray() - c * np.eye(n)) / c
    T = [Z, X @ Z]
    for _ in range(n_moments):
        T.append(2 * X @ T[-1] - T[-2])
    return np.array([np.sum(Z * T[k]) / (n * n_vectors) for k in range(n_moments)])


@pytest.mark.parametrize("kernel", ["in place", "fallback"])
def test_in_place_recurrence_gives_the_moments_of_the_definition(kernel, monkeypatch):
    """The recurrence written over T_k-1 (scipy's CSR kernel accumulating into -T_k-1) and the
    fallback with plain products give the moments of the written-out recurrence to round-off
    (a wrong sign, a missing factor 2 or an overwritten block would be off by O(1))."""
    if kernel == "fallback":
        monkeypatch.setattr(sd, "_csr_matvecs", None)
    net = diluted_triangular(10, 10, 0.7, kappa=1e-3, seed=2, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    lam_max = partial.largest_eigenvalue(H)
    m = sd.chebyshev_moments(H, n_moments=60, n_vectors=5, lambda_max=lam_max, seed=4)
    np.testing.assert_allclose(m.mu_k, _reference_moments(H, 60, 5, lam_max, 4), rtol=0, atol=1e-12)
    # a diagonal H: Hutchinson with +-1 vectors is exact (z_i^2 = 1)
    lam = np.linspace(0.0, 3.0, 50)
    import scipy.sparse as sp

    m = sd.chebyshev_moments(sp.diags(lam).tocsr(), n_moments=400, n_vectors=3, lambda_max=3.0)
    x = (lam - m.centre) / m.centre
    exact = np.array([np.mean(np.cos(k * np.arccos(x))) for k in range(400)])
    np.testing.assert_allclose(m.mu_k, exact, rtol=0, atol=1e-12)
