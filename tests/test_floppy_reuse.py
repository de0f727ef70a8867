"""The rigid part's floppy space, passed on to the slowest modes (issue 13, item 5): taken only
for the very H it belongs to (not the kappa = 0 control's, not another bending scale or floppy
threshold, not a matrix one bit away), and then the same modes as finding it again: the floppy
count, the eigenvalues against dense eigh, the subspaces, and the member's numbers."""

import numpy as np
import pytest

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.rigidity import rigid_part
from nonaffine.pipeline.analysis import analyse
from nonaffine.solvers import partial
from nonaffine.solvers.floppy import FloppySpace, hessian_digest
from nonaffine.solvers.policy import Needs


def _floppy_net():
    """A diluted lattice with dangling and floating parts: many floppy modes (not only the two
    translations), shift-invert size (> 400 dof)."""
    return diluted_triangular(14, 14, 0.62, kappa=1e-3, seed=4, prune=False, intact_boundary=True)


def _space(H):
    return partial.floppy_modes(H, max_floppy=H.shape[0] // 2, return_space=True)


def test_reused_space_gives_dense_eighs_modes_without_searching(monkeypatch):
    H = assemble_hessian(_floppy_net())
    space = _space(H)
    assert space.n_floppy > 2 and space.digest == hessian_digest(H)
    fresh = partial.slowest_modes(H, 40)
    monkeypatch.setattr(partial, "floppy_space", lambda *a, **k: pytest.fail("searched again"))
    reused = partial.slowest_modes(H, 40, floppy=space)
    assert reused.floppy_reused and not fresh.floppy_reused
    assert reused.lambda_max == fresh.lambda_max  # the same Lanczos on the same H
    lam, U = np.linalg.eigh(H.toarray())
    nf = int((lam <= reused.floppy_tol * lam[-1]).sum())
    assert reused.n_floppy == fresh.n_floppy == nf
    np.testing.assert_allclose(
        reused.lambda_raw_a[~reused.floppy_a], lam[nf : nf + 40], rtol=1e-9, atol=1e-13 * lam[-1]
    )
    np.testing.assert_allclose(reused.lambda_a, fresh.lambda_a, rtol=1e-9, atol=1e-14 * lam[-1])
    h = reused.h_da
    assert np.abs(h.T @ h - np.eye(h.shape[1])).max() < 1e-12
    assert reused.residual <= partial.DEFAULT_RES_TOL
    F = U[:, :nf]  # eigh's floppy space, and the slow modes' subspace
    assert np.linalg.norm(h[:, reused.floppy_a] - F @ (F.T @ h[:, reused.floppy_a]), 2) < 1e-8
    P = U[:, : nf + 40]
    assert np.linalg.norm(h - P @ (P.T @ h), axis=0).max() < 1e-8


@pytest.mark.parametrize("other", ["kappa0", "bending_scale", "one_ulp", "floppy_tol"])
def test_space_of_another_matrix_or_threshold_is_not_taken(other, monkeypatch):
    net = _floppy_net()
    H = assemble_hessian(net)
    space = _space(H)
    tol = None
    if other == "kappa0":
        H2 = assemble_hessian(net, bending_scale=0.0)
    elif other == "bending_scale":
        H2 = assemble_hessian(net, bending_scale=0.5)
    elif other == "one_ulp":
        H2 = H.copy()
        H2.data[H2.data.size // 2] = np.nextafter(H2.data[H2.data.size // 2], np.inf)
    else:
        H2, tol = H, 1e-10
    assert not space.serves(H2, tol)
    expected = partial.slowest_modes(H2, 30, floppy_tol=tol)
    calls = []
    orig = partial.floppy_space
    monkeypatch.setattr(partial, "floppy_space", lambda *a, **k: calls.append(1) or orig(*a, **k))
    got = partial.slowest_modes(H2, 30, floppy_tol=tol, floppy=space)
    assert calls and not got.floppy_reused  # found again, as without the space
    np.testing.assert_array_equal(got.lambda_a, expected.lambda_a)
    np.testing.assert_array_equal(got.h_da, expected.h_da)


def test_digest_is_of_the_matrix_not_its_storage():
    H = assemble_hessian(_floppy_net())
    assert hessian_digest(H.tocsc()) == hessian_digest(H) == hessian_digest(H.copy())
    space = _space(H)
    assert space.serves(H.tocsc(), None)
    assert not space.serves(H[:-2, :-2], None)


def test_a_reused_space_keeps_the_floppy_limit():
    H = assemble_hessian(_floppy_net())
    space = _space(H)
    with pytest.raises(Exception, match="floppy modes: use the modal route"):
        partial.slowest_modes(H, 10, floppy=space, max_floppy=space.n_floppy - 1)


def test_rigid_part_hands_its_space_to_the_analysis(monkeypatch):
    """The rigid part's last floppy space is that of the analysis' H (bending 1): the slowest
    modes take it; the analysis with bending_scale 0.5 or the kappa = 0 control do not; the
    numbers equal those of the analysis that finds it again."""
    net, rep = rigid_part(
        diluted_triangular(16, 16, 0.7, kappa=1e-3, seed=3, prune=True, intact_boundary=True), method="shift-invert"
    )
    space = rep.floppy_space
    assert isinstance(space, FloppySpace) and space.digest == hessian_digest(assemble_hessian(net))
    omega = np.logspace(-6, 1, 15)
    needs = Needs(spectra=True, modes="slowest", slowest=40, vectors=True, kappa0=True)
    kw = {"needs": needs, "balance": True, "tau_edges": np.logspace(-2, 6, 17)}
    a = analyse(net, omega, floppy_space=space, **kw)
    b = analyse(net, omega, **kw)
    assert a.slow.floppy_reused and not b.slow.floppy_reused
    np.testing.assert_array_equal(a.spectra.G_storage_w, b.spectra.G_storage_w)
    assert a.slow.n_floppy == b.slow.n_floppy == rep.n_floppy_final
    np.testing.assert_allclose(a.slow.lambda_a, b.slow.lambda_a, rtol=1e-9, atol=1e-14 * a.slow.lambda_max)
    np.testing.assert_allclose(a.density.counts_b, b.density.counts_b, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(a.kappa0_density.counts_b, b.kappa0_density.counts_b)
    c = analyse(net, omega, floppy_space=space, bending_scale=0.5, **kw)
    assert not c.slow.floppy_reused


def test_pruned_round_does_not_leave_a_stale_space():
    """A network whose first round removes floppy movers (the spectral step: graph off): the
    space kept is the last round's, of the returned network."""
    raw = diluted_triangular(16, 16, 0.62, kappa=1e-3, seed=4, prune=False, intact_boundary=True)
    net, rep = rigid_part(raw, method="shift-invert", graph=False)
    assert net.n_nodes < raw.n_nodes and rep.iterations >= 2
    assert rep.floppy_space.digest == hessian_digest(assemble_hessian(net))
    _, rep_dense = rigid_part(raw, method="dense")
    assert rep_dense.floppy_space is None  # dense route: nothing to hand on


def test_member_with_the_rigid_space_equals_the_member_without(monkeypatch):
    """compute_member passes the rigid part's space on (the slow-modes route forced on a small
    network); its numbers equal those of the member that finds the floppy space again."""
    from test_ensemble import TRIANGULAR

    import nonaffine.pipeline.ensemble as E
    from nonaffine.pipeline.scene import parse_scene
    from nonaffine.solvers import policy

    scene = parse_scene(TRIANGULAR.replace("nx = 10", "nx = 16").replace("ny = 10", "ny = 16"))
    m = E.members_of(scene)[0]
    monkeypatch.setattr(policy, "ENSEMBLE_DENSE_MAX_DOF", 10)
    monkeypatch.setattr(policy, "ENSEMBLE_SLOW_MODES", 40)
    seen = []
    orig = partial.slowest_modes
    monkeypatch.setattr(partial, "slowest_modes", lambda *a, **k: seen.append(orig(*a, **k)) or seen[-1])
    with_space = E.compute_member(scene, m)
    monkeypatch.setattr(FloppySpace, "serves", lambda self, H, tol: False)
    without = E.compute_member(scene, m)
    assert [s.floppy_reused for s in seen] == [True, False]
    assert with_space.ok and without.ok
    for name in ("G0", "omega_star", "delta", "n_floppy", "n_floppy_kappa0", "tau_m"):
        np.testing.assert_equal(getattr(with_space, name), getattr(without, name))
    np.testing.assert_array_equal(with_space.relaxation_kappa0_b, without.relaxation_kappa0_b)
    np.testing.assert_allclose(with_space.relaxation_b, without.relaxation_b, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(with_space.ipr_b, without.ipr_b, rtol=1e-6, equal_nan=True)


def test_reused_product_of_the_last_check_is_h_times_the_vectors():
    """slowest_modes takes H X of the Krylov routine's last check instead of making it again: the
    Rayleigh quotients are those of H @ h to the bit, and so the residual."""
    H = assemble_hessian(_floppy_net())
    pm = partial.slowest_modes(H, 40)
    h = pm.h_da
    Hh = H.tocsr() @ h
    np.testing.assert_array_equal(pm.lambda_raw_a, np.einsum("da,da->a", h, Hh))
    res = float(np.max(np.linalg.norm(Hh - h * pm.lambda_raw_a[None, :], axis=0)) / pm.lambda_max)
    assert pm.residual == pytest.approx(res, rel=1e-13)  # the norms' summation order may differ
