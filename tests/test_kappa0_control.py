"""The kappa = 0 control of the sparse route: floppy modes counted exactly (inertia), their delta
at lambda = 0 removed from the KPM moments, against dense eigh on networks with few and many
floppy modes."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.peptide import run_peptide_mc
from nonaffine.model.generators.peptide_fibre import fibre_network
from nonaffine.observables import moduli as obs
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.rigidity import rigid_part
from nonaffine.pipeline.analysis import analyse
from nonaffine.solvers import modal
from nonaffine.solvers import spectral_density as sd
from nonaffine.solvers.policy import Needs


@pytest.fixture(scope="module")
def fibre_net():
    """Welded fibre mapping of a small gel: bending-off makes about a third of its modes floppy."""
    snap = run_peptide_mc(40, 0.525, 10.0, [4096], 1, kernel="rejection-free")[-1]
    net, _ = rigid_part(fibre_network(snap, crosslink="welded", bundle="decoupled"))
    return net


def _networks(fibre_net):
    return {
        "perfect lattice (translations only)": diluted_triangular(16, 16, 1.0, seed=1),
        "diluted p = 0.75": diluted_triangular(24, 24, 0.75, seed=2, intact_boundary=True),
        "diluted p = 0.55 (floppy)": diluted_triangular(24, 24, 0.55, seed=3, intact_boundary=True),
        "fibre gel": fibre_net,
    }


def test_inertia_count_equals_dense_eigh_with_the_floppy_rule(fibre_net):
    counts = {}
    for name, net in _networks(fibre_net).items():
        H0 = assemble_hessian(net, bending_scale=0.0)
        dense = modal.decompose(H0, vectors=False)  # the floppy rule on every eigenvalue
        fc = sd.count_floppy(H0)
        assert fc.n_floppy == dense.n_floppy, name
        # the threshold lies in the same gap as the dense one: nothing between them
        lam = np.abs(dense.lambda_a) / fc.lambda_max
        lo, hi = sorted((fc.floppy_tol, dense.floppy_tol))
        assert not np.any((lam > lo) & (lam <= hi)), name
        counts[name] = (fc.n_floppy, net.n_dof)
    assert counts["perfect lattice (translations only)"][0] == 2
    n_f, n = counts["fibre gel"]
    assert n_f > 0.2 * n  # many floppy modes: the case the control is for
    assert counts["diluted p = 0.55 (floppy)"][0] > counts["diluted p = 0.75"][0]


def test_no_floppy_mode_counts_zero_and_leaves_the_moments_alone():
    H = assemble_hessian(diluted_triangular(12, 12, 1.0, seed=1), bending_scale=0.0)
    H = H + 1e-3 * sp.identity(H.shape[0])  # positive definite: nothing floppy
    fc = sd.count_floppy(H)
    assert fc.n_floppy == 0
    m = sd.chebyshev_moments(H, n_moments=40, n_vectors=4)
    np.testing.assert_array_equal(sd.remove_zero_modes(m, 0).mu_k, m.mu_k)


def test_removed_zero_modes_are_exactly_the_moments_of_the_zero_eigenvalues():
    lam = np.array([0.0, 0.0, 0.0, 0.1, 0.5, 1.0, 2.0, 3.9])
    nz = np.array([0.1, 0.5, 1.0, 2.0, 3.9])
    m = sd.chebyshev_moments(sp.csr_matrix(np.diag(lam)), n_moments=20, n_vectors=8, lambda_max=4.0)
    x = (nz - m.centre) / m.centre
    # Rademacher vectors on a diagonal matrix: the Hutchinson trace is exact
    want = np.array([np.sum(np.cos(k * np.arccos(x))) / lam.size for k in range(20)])
    np.testing.assert_allclose(sd.remove_zero_modes(m, 3).mu_k, want, atol=1e-12)
    with pytest.raises(ValueError):
        sd.remove_zero_modes(m, 9)


def test_kappa0_density_has_no_floppy_hump_and_matches_the_exact_histogram(fibre_net):
    H0 = assemble_hessian(fibre_net, bending_scale=0.0)
    dense = modal.decompose(H0, vectors=False)
    tau = obs.relaxation_times(dense.lambda_a, 1.0)
    edges = np.logspace(-2, 8, 51)
    exact = obs.relaxation_time_distribution(tau, edges=edges)  # fraction of non-floppy modes
    fc = sd.count_floppy(H0)
    n_f = fc.n_floppy
    tv = {}
    for n_vectors in (16, 64):
        d = sd.relaxation_time_density(H0, 1.0, edges=edges, floppy=fc, n_vectors=n_vectors)
        assert d.n_floppy == dense.n_floppy
        w = np.diff(np.log10(edges))
        tv[n_vectors] = 0.5 * np.sum(np.abs(d.histogram.values - exact.values) * w)
        # no hump: the modes KPM puts beyond the slowest real mode are within the stochastic
        # error of the floppy part's trace, sqrt(2 n_f / n_vectors) modes (not ~n_f)
        beyond = edges[:-1] >= 3 * np.nanmax(tau[np.isfinite(tau)])
        ghost = abs(d.counts_b[beyond].sum())
        assert ghost < 3 * np.sqrt(2 * n_f / n_vectors), (n_vectors, ghost, n_f)
    assert tv[64] < 0.05  # measured: see docs/solvers.md "The kappa = 0 control"
    # without the removal the floppy delta smears into the slow bins: the hump the issue saw
    raw = sd.relaxation_time_density(H0, 1.0, edges=edges, n_vectors=64)
    slow = edges[:-1] >= 3 * np.nanmax(tau[np.isfinite(tau)])
    assert raw.counts_b[slow].sum() > 0.05 * n_f


def test_sparse_route_kappa0_counts_floppy_modes_like_the_dense_route(fibre_net):
    edges = np.logspace(-2, 8, 41)
    omega = np.logspace(-6, 1, 5)
    dense = analyse(
        fibre_net, omega, needs=Needs(spectra=True, modes="all", kappa0=True), tau_edges=edges, balance=True
    )
    sparse = analyse(
        fibre_net,
        omega,
        needs=Needs(spectra=True, modes="slowest", slowest=40, kappa0=True),
        tau_edges=edges,
        balance=True,
    )
    assert sparse.route.modes == "slowest" and sparse.kappa0_density is not None
    n_f0 = int(np.count_nonzero(~np.isfinite(dense.kappa0_tau_a)))
    assert sparse.kappa0_density.n_floppy == n_f0 > 0
    # per_decade (fraction of all n modes): the same total weight, n - n_f
    w = np.diff(np.log10(edges))
    tot_s = np.sum(sparse.per_decade(edges, kappa0=True) * w)
    tot_d = np.sum(dense.per_decade(edges, kappa0=True) * w)
    assert tot_s == pytest.approx(tot_d, abs=0.01)


ENSEMBLE = """
[network]
source = "peptide"
size = 40
mcs = 4096
seed = 1
mapping = "fibre"
crosslink = "welded"
bundle = "decoupled"
rigid = true
[drive]
balance = true
[frequencies]
min = 1e-6
max = 1e1
n = 5
[outputs]
figures = []
[ensemble]
seeds = [1]
kappa0 = true
tau_min = 1e-2
tau_max = 1e8
bins = 40
"""


def test_sparse_ensemble_member_stores_the_kappa0_floppy_count(monkeypatch):
    """A member above ENSEMBLE_DENSE_MAX_DOF (lowered here) counts its kappa = 0 floppy modes
    like a dense one, and its kappa = 0 histogram has the same total weight (n - n_f) / n."""
    from nonaffine.pipeline.ensemble import compute_member, members_of
    from nonaffine.pipeline.scene import parse_scene
    from nonaffine.solvers import policy

    sc = parse_scene(ENSEMBLE)
    (m,) = members_of(sc)
    dense = compute_member(sc, m)
    monkeypatch.setattr(policy, "ENSEMBLE_DENSE_MAX_DOF", 100)
    monkeypatch.setattr(policy, "ENSEMBLE_SLOW_MODES", 40)
    sparse = compute_member(sc, m)
    assert dense.ok and sparse.ok, (dense.message, sparse.message)
    assert np.isfinite(sparse.n_floppy_kappa0)
    assert not np.array_equal(sparse.relaxation_kappa0_b, dense.relaxation_kappa0_b)  # KPM, not eigh
    assert sparse.n_floppy_kappa0 == dense.n_floppy_kappa0 > 0.2 * dense.n_dof
    w = np.diff(np.log10(dense.tau_edges_e))
    assert np.sum(sparse.relaxation_kappa0_b * w) == pytest.approx(np.sum(dense.relaxation_kappa0_b * w), abs=0.01)
