"""Partial modes by the shift-invert block Krylov method against the dense decomposition."""

import numpy as np
import pytest

from nonaffine.api import compute_modes, compute_slow_modes
from nonaffine.errors import SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import modal, partial


@pytest.mark.parametrize("kappa", [1e-3, 0.0])
def test_slowest_modes_match_dense(kappa):
    net = diluted_triangular(24, 24, 0.72, kappa=kappa, seed=2, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    k = 40
    dense = modal.decompose(H)
    pm = partial.slowest_modes(H, k)
    nf = dense.n_floppy
    assert pm.n_floppy == nf and pm.n_modes == k
    np.testing.assert_allclose(pm.lambda_a[nf:], dense.lambda_a[nf : nf + k], rtol=1e-9)
    assert np.all(pm.lambda_a[:nf] == 0)
    assert pm.residual < 1e-10
    assert pm.lambda_max == pytest.approx(dense.lambda_a[-1], rel=1e-8)


def test_many_floppy_modes_grow_the_request():
    """No bending and heavy dilution: more floppy modes than asked for."""
    net = diluted_triangular(14, 14, 0.62, kappa=0.0, seed=4)
    H = assemble_hessian(net)
    dense = modal.decompose(H)
    assert dense.n_floppy > 10
    pm = partial.slowest_modes(H, 10)
    assert pm.n_floppy == dense.n_floppy
    nf = dense.n_floppy
    np.testing.assert_allclose(pm.lambda_a[nf:], dense.lambda_a[nf : nf + 10], rtol=1e-8)


def test_compute_slow_modes_gives_times_and_ipr_as_the_dense_route(floppy_network):
    net = floppy_network
    full = compute_modes(net, drag=0.5)
    slow, pm = compute_slow_modes(net, 12, drag=0.5)
    nf = full.n_floppy
    assert slow.n_floppy == nf
    np.testing.assert_allclose(slow.tau_a[nf:], full.tau_a[nf : nf + 12], rtol=1e-9)
    # IPR is defined per mode: compare the non-degenerate ones
    lam = full.lambda_a[nf : nf + 13]
    gap = np.minimum(np.diff(lam)[:-1], np.diff(lam)[1:]) if lam.size > 2 else lam
    ok = np.concatenate([[np.diff(lam)[0] > 1e-6 * lam[0]], gap > 1e-6 * lam[1:-1]])
    np.testing.assert_allclose(slow.ipr_a[nf:][ok], full.ipr_a[nf : nf + 12][ok], rtol=1e-6)
    assert np.all(np.isinf(slow.tau_a[:nf]))


def test_bad_requests_raise(floppy_network):
    H = assemble_hessian(floppy_network)
    with pytest.raises(SolverError):
        partial.slowest_modes(H, 0)
    with pytest.raises(SolverError):
        partial.slowest_modes(H, H.shape[0])


def test_block_krylov_many_modes_with_a_small_block_and_its_limit():
    """A quarter of the spectrum (200 modes of 1,100 dof): every pair, and the error when the
    basis may not grow far enough."""
    net = diluted_triangular(24, 24, 0.72, kappa=1e-3, seed=2, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    dense = modal.decompose(H)
    nf = dense.n_floppy
    pm = partial.slowest_modes(H, 200, block=5)
    np.testing.assert_allclose(pm.lambda_a[nf:], dense.lambda_a[nf : nf + 200], rtol=1e-9)
    assert pm.residual < 1e-10 and pm.basis_dim >= 200
    lam_max = dense.lambda_a[-1]
    lu = partial.factorize_spd((H + 1e-7 * lam_max * partial.sp.identity(H.shape[0])).tocsc())
    F = partial.floppy_space(H, lu.solve, lam_max)
    with pytest.raises(SolverError, match="not converged"):
        partial.block_krylov_slowest(H, lu.solve, 200, F, res_tol=1e-11 * lam_max, block=5, max_dim=300)
