"""The slowest modes with grouped (s-step) blocks against dense eigh: none missed (clusters of
equal eigenvalues larger than the block, floppy modes, bending 1e-10), residuals within the
tolerance, eigenvectors orthonormal, and the same pairs as one block per Gram-Schmidt."""

import extreme_networks as X
import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import factorization as fz
from nonaffine.solvers import partial


def _check_against_dense(H, k, pm):
    """Every pair as eigh's: the floppy count, the k slowest eigenvalues, the residuals, the
    orthonormality, and each eigenvalue cluster's subspace (a missed mode or a vector outside
    the invariant subspace fails)."""
    A = H.toarray()
    lam, U = np.linalg.eigh(A)
    lam_max = lam[-1]
    nf = pm.n_floppy
    assert nf == int((lam <= pm.floppy_tol * lam_max).sum())
    assert pm.n_modes == k
    got = pm.lambda_raw_a[~pm.floppy_a]
    np.testing.assert_allclose(got, lam[nf : nf + k], rtol=1e-9, atol=1e-13 * lam_max)
    h = pm.h_da
    assert np.abs(h.T @ h - np.eye(h.shape[1])).max() < 1e-12
    res = np.linalg.norm(A @ h - h * pm.lambda_raw_a[None, :], axis=0)
    assert res.max() <= partial.DEFAULT_RES_TOL * lam_max
    # the returned vectors span eigh's slowest nf + k (up to a cluster cut at the edge)
    top = nf + k
    edge = lam[top] - lam[top - 1] > 1e-6 * lam[top]
    if edge:
        P = U[:, :top]
        assert np.linalg.norm(h - P @ (P.T @ h), axis=0).max() < 1e-8


@pytest.mark.parametrize("steps", [1, 3, partial.DEFAULT_STEPS])
@pytest.mark.parametrize("name", list(X.NETWORKS))
def test_grouped_blocks_find_every_slow_mode(name, steps, monkeypatch):
    """The default-extremes networks (bending 1e-2 to 0, floppy dangling and floating parts),
    one block per Gram-Schmidt and grouped ones."""
    H = assemble_hessian(X.NETWORKS[name]())
    k = 60
    orig = partial.block_krylov_slowest

    def with_steps(*a, **kw):
        kw["steps"] = steps
        return orig(*a, **kw)

    monkeypatch.setattr(partial, "block_krylov_slowest", with_steps)
    _check_against_dense(H, k, partial.slowest_modes(H, k))


def test_cluster_larger_than_the_block():
    """Ten identical disconnected copies: every eigenvalue 10-fold (more than the block of 8
    solves sees at once), the floppy ones too; all 60 modes and their subspaces found."""
    net = diluted_triangular(12, 12, 0.8, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    H = sp.block_diag([assemble_hessian(net)] * 10, format="csc")
    _check_against_dense(H, 60, partial.slowest_modes(H, 60))


def test_regular_lattice_degenerate_pairs_and_many_modes():
    """The undiluted lattice (degenerate pairs by symmetry), a third of its spectrum."""
    net = diluted_triangular(20, 20, 1.0, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    _check_against_dense(H, 250, partial.slowest_modes(H, 250))


def test_groups_keep_the_space_of_single_blocks():
    """Grouped and single blocks give the same pairs to the solver tolerance, and the growth
    bound shortens the groups: with it, 8 blocks per group still converge."""
    net = diluted_triangular(28, 28, 0.75, kappa=1e-6, seed=5, prune=True, intact_boundary=True)
    H = sp.csc_matrix(assemble_hessian(net))
    lam_max = partial.largest_eigenvalue(H)
    sigma = -partial.DEFAULT_SHIFT_REL * lam_max
    lu = partial.factorize_spd(H - sigma * sp.identity(H.shape[0], format="csc"))
    F = partial.floppy_space(H, lu.solve, lam_max)
    out = {}
    for steps, norm in ((1, None), (8, -1.0 / sigma)):
        theta, V, res, _ = partial.block_krylov_slowest(
            H.tocsr(), lu.solve, 120, F, res_tol=1e-11 * lam_max, steps=steps, solve_norm=norm
        )
        assert res.max() <= 1e-11 * lam_max
        assert np.abs(V.T @ V - np.eye(V.shape[1])).max() < 1e-12
        assert np.abs(F.T @ V).max() < 1e-12
        out[steps] = theta
    np.testing.assert_allclose(out[8], out[1], rtol=1e-9)


@pytest.mark.skipif(not fz.pardiso_available(), reason="PARDISO (nonaffine[pardiso]) not installed")
def test_pardiso_factor_gives_the_same_modes(monkeypatch):
    """The factorisation backend does not change the modes (PARDISO forced on a small H)."""
    H = assemble_hessian(X.NETWORKS["lattice 20x20 p=0.8, bending 1e-6"]())
    monkeypatch.setattr(fz, "DEFAULT_BACKEND", "pardiso")
    _check_against_dense(H, 60, partial.slowest_modes(H, 60))
