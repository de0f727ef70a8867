"""The Krylov route against direct solves and the modal reference: accuracy, its own error
estimate, the residual it reports, floppy modes, the cost in factorisations, and the wiring."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine import solvers
from nonaffine.api import compute_spectra
from nonaffine.errors import AccuracyError, InputError, SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.problem import ResponseProblem, ScalarFriction
from nonaffine.solvers import direct, krylov, partial


def run(route, H, f_d, omega, *, drag=1.0, read_d=None, mobility=None, dimension=None, floppy_tol=None, **kw):
    """``route.solve`` (the one signature: problem, omegas) on loose arrays; the old tuple back."""
    friction = ScalarFriction(drag) if mobility is None else mobility
    d = dimension or getattr(friction, "dimension", None) or 2
    r = route.solve(
        ResponseProblem(H=H, f_d=f_d, r_d=read_d, friction=friction, dimension=d, floppy_tol=floppy_tol), omega, **kw
    )
    return (r.U_wd, r.info) if route.__name__.endswith(("direct", "krylov")) else (r.U_wd, r.info, r.basis)


OMEGA = np.logspace(-7, 3, 100)


def moduli_shape(U_wd, r_d):
    g = U_wd @ r_d
    g1, g2 = g.real, -g.imag
    return g1 / (g1 * g1 + g2 * g2), g2 / (g1 * g1 + g2 * g2)


def rel_err(U, U_ref, r_d):
    a1, a2 = moduli_shape(U, r_d)
    b1, b2 = moduli_shape(U_ref, r_d)
    return np.maximum(np.abs(a1 / b1 - 1), np.abs(a2 / b2 - 1))


@pytest.fixture(scope="module")
def medium():
    """About 5,000 dof, bending 1e-3 of stretching, internal floppy parts (not driven)."""
    net = diluted_triangular(50, 50, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    return net, H, shear_drive(net)


@pytest.fixture(scope="module")
def medium_direct(medium):
    net, H, d = medium
    sel = np.arange(0, OMEGA.size, 3)
    U, info = run(direct, H, d.f_d, OMEGA[sel], drag=1.0)
    return sel, U


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_krylov_meets_rtol_against_direct_and_its_estimate_bounds_the_error(medium, medium_direct, rtol):
    net, H, d = medium
    sel, U_ref = medium_direct
    U, info = run(krylov, H, d.f_d, OMEGA, drag=1.0, rtol=rtol, read_d=d.r_d)
    err = rel_err(U[sel], U_ref, d.r_d)
    assert err.max() <= rtol
    assert info.error_estimate <= rtol  # reported: twice the stopping test's estimate (<= SAFETY rtol)
    # the estimate (the largest change between the last two subspaces) bounds the largest error
    assert err.max() <= max(info.error_estimate, 1e-10)  # 1e-10: direct's own round-off
    assert info.solver == "krylov" and info.n_factorizations <= 6


def test_reported_residual_is_the_true_residual(medium):
    net, H, d = medium
    U, info = run(krylov, H, d.f_d, OMEGA, drag=1.0, rtol=1e-6, read_d=d.r_d)
    R = (H @ U.T).T + 1j * OMEGA[:, None] * U - d.f_d[None, :]
    true = np.linalg.norm(R, axis=1) / np.linalg.norm(d.f_d)
    np.testing.assert_allclose(info.extra["residual_w"], true, rtol=1e-3, atol=1e-10)  # 1e-10: round-off
    assert true.max() > 1e-6  # the comparison is not only at the round-off floor


def test_grows_until_rtol_and_adds_poles_when_few_are_given(medium, medium_direct):
    """One pole far from the swept band: the route must add poles at the worst frequencies."""
    net, H, d = medium
    sel, U_ref = medium_direct
    U, info = run(krylov, H, d.f_d, OMEGA, drag=1.0, rtol=1e-6, read_d=d.r_d, poles=[1.0], max_power=4)
    assert len(info.extra["poles"]) > 1
    assert rel_err(U[sel], U_ref, d.r_d).max() <= 1e-6


def test_limits_raise_when_rtol_cannot_be_met(medium):
    net, H, d = medium
    with pytest.raises(SolverError, match="not met"):
        run(krylov, H, d.f_d, OMEGA, drag=1.0, rtol=1e-9, read_d=d.r_d, max_dim=20)
    with pytest.raises(SolverError):
        run(krylov, H, d.f_d, OMEGA, drag=1.0, poles=[-1.0])


def test_krylov_matches_modal_with_floppy_parts(floppy_network):
    net = floppy_network
    omega = np.logspace(-9, 5, 57)
    m, _ = compute_spectra(net, omega, solver="modal")
    # krylov ends a hair above rtol here (1.0e-8): kept on request, checked against modal below
    k, _ = compute_spectra(net, omega, solver="krylov", rtol=1e-8, accept_inaccurate=True)
    assert m.info.n_floppy > 0
    assert k.info.floppy_force_fraction < 1e-9
    np.testing.assert_allclose(k.G_storage_w, m.G_storage_w, rtol=1e-8)
    np.testing.assert_allclose(k.G_loss_w, m.G_loss_w, rtol=1e-8)
    # the non-affinity uses the whole field: where the high-frequency series serves
    # (w zeta >= 1.2 lambda_max) node by node to round-off; elsewhere the subspace converges the
    # field until the bound of Gamma's error is below rtol, or solves exactly (it was off by
    # 1.6e-3 just below 1.2 lambda_max before issue 21)
    dG = np.abs(k.nonaffinity_w - m.nonaffinity_w)
    lam_max = partial.largest_eigenvalue(assemble_hessian(net))
    series = omega >= krylov.SERIES_RATIO * lam_max * (1 + 1e-6)
    assert k.info.extra["series"] == series.sum() > 0
    assert dG[series].max() < 1e-12
    assert (dG <= k.info.extra["field_error_w"]).all() and dG.max() <= 1e-8
    np.testing.assert_array_equal(k.n_excluded_w, m.n_excluded_w)


def test_krylov_warns_when_the_drive_has_floppy_modes(flowing_network):
    net = flowing_network
    omega = np.logspace(-4, 3, 29)
    with pytest.warns(RuntimeWarning, match="flows"):
        m, _ = compute_spectra(net, omega, solver="modal")
    with pytest.warns(RuntimeWarning, match="flows"):
        k, _ = compute_spectra(net, omega, solver="krylov", rtol=1e-8, accept_inaccurate=True)
    assert k.info.floppy_force_fraction > 1e-3
    np.testing.assert_allclose(k.G_storage_w, m.G_storage_w, rtol=1e-6)
    np.testing.assert_allclose(k.G_loss_w, m.G_loss_w, rtol=1e-6)


def test_fewer_factorisations_than_frequencies(medium):
    """The cost target: the sweep needs a few real factorisations, not one per frequency."""
    net, H, d = medium
    U, info = run(krylov, H, d.f_d, OMEGA, drag=1.0, rtol=1e-6, read_d=d.r_d)
    assert info.n_factorizations <= 5
    assert info.extra["dim"] < 120


def test_auto_chooses_by_size_and_rtol():
    assert solvers.choose_solver("auto", 1000) == "modal"
    assert solvers.choose_solver("auto", 50_000) == "krylov"
    assert solvers.choose_solver("auto", 50_000, rtol=1e-12) == "direct"
    assert solvers.choose_solver("krylov", 10) == "krylov"
    with pytest.raises(ValueError):
        solvers.choose_solver("fastest", 10)


def test_compute_spectra_dispatches_and_checks_rtol(floppy_network):
    omega = np.logspace(-3, 2, 7)
    s, basis = compute_spectra(floppy_network, omega, solver="krylov", rtol=1e-5)
    assert s.info.solver == "krylov" and basis is None
    assert s.info.error_estimate <= 1e-5
    with pytest.raises(InputError, match="rtol"):
        compute_spectra(floppy_network, omega, solver="krylov", rtol=0.0)


def test_an_invariant_subspace_ends_the_growth_with_the_exact_answer():
    """A diagonal H with a floppy mode the drive misses: the subspace closes after a few vectors."""
    lam = np.array([0.0, 1.0, 2.0, 3.0])
    f = np.array([0.0, 1.0, 1.0, 0.5])
    omega = np.logspace(-3, 3, 7)
    U, info = run(krylov, sp.csc_matrix(np.diag(lam)), f, omega, drag=1.0, rtol=1e-14)
    exact = f / (lam[None, :] + 1j * omega[:, None])
    exact[:, 0] = 0
    np.testing.assert_allclose(U, exact, atol=1e-14)
    assert info.extra["invariant"] and info.error_estimate < 1e-14 and info.extra["dim"] == 3


def test_acceptance_25000_nodes_two_real_factorisations_at_1e_6():
    """Issue 5 at its size: a 100-frequency sweep (1e-7..1e3) of a ~25,000-node network with
    bending, auto -> krylov, within 1e-6 of direct solves, from two real factorisations (each
    ~0.6 of one complex factorisation) and a few dozen solves with them. The cost in seconds,
    the whole command against one complex factorisation in the same run, is measured by
    benchmarks/bench_sweep_command.py (docs/solvers.md), not asserted here."""
    net = diluted_triangular(158, 158, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    assert 24_000 < net.n_nodes < 26_000
    H = assemble_hessian(net).tocsc()
    # G* alone: asked for the per-node non-affinity too, krylov also converges the field and
    # solves exactly where it cannot (49 of these 100 frequencies, tests/test_columns_rtol.py)
    k, _ = compute_spectra(net, OMEGA, solver="auto", rtol=1e-6, hessian=H, nonaffinity=False)
    assert k.info.solver == "krylov" and k.info.n_factorizations == 2
    assert sum(k.info.extra["powers"]) <= 60 and k.info.extra["series"] > 0
    sel = np.array([0, 55, 70, 99])
    d, _ = compute_spectra(net, OMEGA[sel], solver="direct", hessian=H)
    err = max(np.max(np.abs(k.G_storage_w[sel] / d.G_storage_w - 1)), np.max(np.abs(k.G_loss_w[sel] / d.G_loss_w - 1)))
    assert err <= 1e-6 and err <= k.info.error_estimate


@pytest.mark.parametrize("solver", ["modal", "direct"])
def test_every_route_takes_rtol_and_the_exact_ones_warn_below_their_round_off(floppy_network, solver):
    omega = np.logspace(-3, 2, 5)
    s, _ = compute_spectra(floppy_network, omega, solver=solver, rtol=1e-6)
    assert s.info.solver == solver and s.info.error_estimate < 1e-6
    with pytest.raises(AccuracyError):  # the contract: refused unless accepted
        compute_spectra(floppy_network, omega, solver=solver, rtol=1e-30)
    with pytest.warns(RuntimeWarning, match="above the requested rtol"):
        compute_spectra(floppy_network, omega, solver=solver, rtol=1e-30, accept_inaccurate=True)


def test_high_frequency_series_is_exact_node_by_node_and_the_guard_catches_divergence(medium):
    """The series against direct solves above lambda_max, every node to its own relative
    accuracy; and a too-small lambda_top (the series diverges) is caught by the solver's guard."""
    net, H, d = medium
    lam_max = partial.largest_eigenvalue(H)
    omega = lam_max * np.array([1.3, 10.0, 1e4])
    U, terms = krylov.high_frequency_series(H.tocsr(), d.f_d, omega, 1.0, lam_max * (1 + 1e-8))
    U_ref, _ = run(direct, H, d.f_d, omega, drag=1.0)
    big = np.abs(U_ref) > 1e-10 * np.abs(U_ref).max(axis=1, keepdims=True)
    assert np.max(np.abs(U.real - U_ref.real)[big] / np.abs(U_ref)[big]) < 1e-8
    assert 30 < terms <= 400
    # the in-phase part, 1e-4 of |U| at the top frequency, to its own relative accuracy
    g = U @ d.r_d
    g_ref = U_ref @ d.r_d
    np.testing.assert_allclose(g.real, g_ref.real, rtol=1e-9)
    with np.errstate(over="ignore", invalid="ignore"):
        w_low = np.array([0.8 * lam_max])  # below lambda_max, with lambda_top under-estimated
        U_bad, _ = krylov.high_frequency_series(H.tocsr(), d.f_d, w_low, 1.0, 0.5 * lam_max)
        R = H @ U_bad[0] + 1j * w_low[0] * U_bad[0] - d.f_d
    assert not np.linalg.norm(R) <= 1e-12 * np.linalg.norm(d.f_d)  # diverged: the guard's case


def test_series_guard_falls_back_to_the_subspace_where_the_series_diverges(medium, monkeypatch):
    """A top Ritz pair that under-estimates lambda_max (forced here to 0.8 of it) lets the
    series try frequencies below lambda_max, where it diverges: the guard must keep the
    subspace's solution there, and the moduli stay right."""
    net, H, d = medium
    lam_max = partial.largest_eigenvalue(H)
    monkeypatch.setattr(krylov, "ritz_lambda_max", lambda *a: 0.8 * lam_max)
    omega = lam_max * np.array([0.5, 0.97, 0.99, 1.05, 1.3, 3.0])  # series tried from 0.96
    U, info = run(krylov, H, d.f_d, omega, drag=1.0, rtol=1e-6, read_d=d.r_d)
    assert info.extra["series"] == 3  # 1.05, 1.3 and 3 lambda_max: the two below fell back
    U_ref, _ = run(direct, H, d.f_d, omega, drag=1.0)
    assert rel_err(U, U_ref, d.r_d).max() <= 1e-6
    assert np.all(np.isfinite(U))
