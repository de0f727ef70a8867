"""The slowest modes' one-pass Gram-Schmidt (kernel "one-pass", the default) held against the
reference kernel (every s-step group orthogonalised twice, as before issue 24): the same floppy
count, eigenvalues within 1e-10 relative, the same slow subspace (angle within the residuals
over the gap), orthonormal vectors; the one pass is taken, and without it the reference's
numbers come back to the bit."""

import extreme_networks as X
import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import partial, slow_krylov


def _networks():
    nets = {name: f for name, f in X.NETWORKS.items()}
    nets["diluted 28x28 p=0.75 kappa=1e-6"] = lambda: diluted_triangular(
        28, 28, 0.75, kappa=1e-6, seed=5, prune=True, intact_boundary=True
    )
    nets["diluted 30x30 p=0.85 kappa=1e-3"] = lambda: diluted_triangular(
        30, 30, 0.85, kappa=1e-3, seed=2, prune=True, intact_boundary=True
    )
    return nets


NETWORKS = _networks()


def _largest_angle(A, B):
    """sin of the largest principal angle between the spans of the orthonormal A and B:
    ||B - A A^T B||_2 (not from the cosines, whose round-off gives sqrt(eps) = 1.5e-8)."""
    return float(np.linalg.norm(B - A @ (A.T @ B), 2))


@pytest.mark.parametrize("name", list(NETWORKS))
def test_one_pass_against_the_reference(name):
    H = sp.csc_matrix(assemble_hessian(NETWORKS[name]()))
    k = min(80, H.shape[0] // 6)
    ref = partial.slowest_modes(H, k, kernel="reference")
    new = partial.slowest_modes(H, k, kernel="one-pass")
    assert new.n_floppy == ref.n_floppy
    np.testing.assert_array_equal(new.floppy_a, ref.floppy_a)
    assert new.floppy_tol == ref.floppy_tol
    slow = ~ref.floppy_a
    # 1e-10 relative; eigenvalues near 1e-10 lambda_max (bending 1e-10) are Rayleigh quotients
    # good to residual^2 / gap only, hence the absolute floor (as against dense eigh)
    np.testing.assert_allclose(new.lambda_raw_a[slow], ref.lambda_raw_a[slow], rtol=1e-10, atol=1e-13 * ref.lambda_max)
    h = new.h_da
    assert np.abs(h.T @ h - np.eye(h.shape[1])).max() < 1e-12
    assert new.residual <= partial.DEFAULT_RES_TOL
    # each spans the slowest n_floppy + k to ||R||_F / gap (Davis-Kahan sin theta: R the block's
    # residual H h - h diag(lambda), the gap from dense eigh's next eigenvalue to the returned
    # ones), so the two spans are within the sum of the two bounds
    A = H.toarray()
    lam = np.linalg.eigvalsh(A)
    top = h.shape[1]
    bound = 0.0
    for pm in (ref, new):
        gap = lam[top] - pm.lambda_raw_a.max()
        assert gap > 0
        bound += np.linalg.norm(A @ pm.h_da - pm.h_da * pm.lambda_raw_a[None, :]) / gap
    assert _largest_angle(ref.h_da, h) <= bound + 1e-12


def test_the_one_pass_is_taken(monkeypatch):
    """The one-pass kernel skips the rank-revealing first pass of most groups: fewer
    Householder QRs than the reference for the same basis."""
    H = sp.csc_matrix(assemble_hessian(NETWORKS["diluted 30x30 p=0.85 kappa=1e-3"]()))
    calls = {"n": 0}
    orig = slow_krylov._qr_keep

    def counting(*a, **kw):
        calls["n"] += 1
        return orig(*a, **kw)

    monkeypatch.setattr(slow_krylov, "_qr_keep", counting)
    counts = {}
    dims = {}
    for kernel in partial.KERNELS:
        calls["n"] = 0
        dims[kernel] = partial.slowest_modes(H, 120, kernel=kernel).basis_dim
        counts[kernel] = calls["n"]
    assert dims["one-pass"] == dims["reference"]
    assert counts["one-pass"] < counts["reference"]


def test_without_the_one_pass_the_reference_comes_back(monkeypatch):
    """ONE_PASS_MAX = 0: no group qualifies, so every group takes the two passes: the
    reference's modes to the bit."""
    H = sp.csc_matrix(assemble_hessian(NETWORKS["diluted 28x28 p=0.75 kappa=1e-6"]()))
    ref = partial.slowest_modes(H, 60, kernel="reference")
    monkeypatch.setattr(partial, "ONE_PASS_MAX", 0.0)
    new = partial.slowest_modes(H, 60, kernel="one-pass")
    np.testing.assert_array_equal(new.lambda_raw_a, ref.lambda_raw_a)
    np.testing.assert_array_equal(new.h_da, ref.h_da)


def test_unknown_kernel():
    H = sp.csc_matrix(assemble_hessian(NETWORKS["diluted 28x28 p=0.75 kappa=1e-6"]()))
    with pytest.raises(ValueError, match="kernel"):
        partial.slowest_modes(H, 10, kernel="arpack")
