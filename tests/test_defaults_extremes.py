"""Default settings at the extremes (issue 9 item 2): modal, krylov and auto with NO tolerance
arguments agree with direct to rtol = 1e-6 in G' and G'' over w = 1e-12..1e12 times the fastest
rate, on networks with bending from 1e-2 down to 0 of stretching, floppy dangling parts and
floating pieces; every route's error estimate is at least its true error; the floppy threshold
is chosen from the spectrum (solvers.floppy) and reported; direct itself is checked against an
exact solve in 40-digit arithmetic."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from extreme_networks import FLOWING, NETWORKS, lattice, sweep

from nonaffine.api import compute_modes, compute_spectra
from nonaffine.errors import AccuracyError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import floppy, partial
from nonaffine.solvers.krylov import factorize_spd

RTOL = 1e-6  # the default
ROUTES = ("modal", "krylov", "auto")


def rel(a, b):
    return np.abs(a - b) / np.abs(b)


@pytest.fixture(scope="module", params=list(NETWORKS))
def case(request):
    net = NETWORKS[request.param]()
    omega = sweep(net)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ref, _ = compute_spectra(net, omega, solver="direct", nonaffinity=False)
    return request.param, net, omega, ref


@pytest.mark.parametrize("route", ROUTES)
def test_default_routes_agree_with_direct_and_estimate_honestly(case, route):
    name, net, omega, ref = case
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no warning either: the estimate meets rtol
        s, _ = compute_spectra(net, omega, solver=route, nonaffinity=False)
    e1, e2 = rel(s.G_storage_w, ref.G_storage_w), rel(s.G_loss_w, ref.G_loss_w)
    assert e1.max() <= RTOL and e2.max() <= RTOL, (name, route, e1.max(), e2.max())
    true_w = np.maximum(e1, e2)
    assert s.info.error_estimate >= true_w.max(), (name, route, s.info.error_estimate, true_w.max())
    assert s.info.error_estimate <= RTOL
    if s.info.solver == "modal":  # frequency by frequency too, above round-off (direct's own)
        # direct's own round-off is about eps cond(H + i w zeta): up to ~1e-11 relative at
        # bending 1e-10 (measured: modal and direct differ by 9e-12 there, modal's estimate 3e-12);
        # below that the comparison is between two round-offs, not against a true value
        err_w = s.info.extra["error_w"]
        above = true_w > 1e-11
        assert np.all(err_w[above] >= true_w[above]), (name, route)
    # the threshold is the spectrum's, reported, and below the softest real mode
    assert np.isfinite(s.info.floppy_tol) and s.info.floppy_tol < 1e-10


@pytest.mark.parametrize("route", ("modal", "krylov"))
def test_a_flowing_network_g_loss_agrees_and_the_estimate_covers_g_storage(route):
    """The drive moves floppy modes: G'' to rtol; G' at the lowest w depends on round-off
    eigenvalues (direct keeps them, the others set them to zero), and the estimate says so."""
    ((name, build),) = FLOWING.items()
    net = build()
    omega = sweep(net)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ref, _ = compute_spectra(net, omega, solver="direct", nonaffinity=False, accept_inaccurate=True)
        s, _ = compute_spectra(net, omega, solver=route, nonaffinity=False, accept_inaccurate=True)
    e1, e2 = rel(s.G_storage_w, ref.G_storage_w), rel(s.G_loss_w, ref.G_loss_w)
    assert e2.max() <= RTOL
    assert s.info.error_estimate >= max(e1.max(), e2.max())
    assert e1.max() > RTOL  # the case is real: G' does differ, and the estimate covers it
    with pytest.raises(AccuracyError):  # the contract: refused unless accepted
        compute_spectra(net, omega, solver=route, nonaffinity=False)
    with pytest.warns(RuntimeWarning, match="above the requested rtol"):
        compute_spectra(net, omega, solver=route, nonaffinity=False, accept_inaccurate=True)


def test_the_fixed_old_threshold_was_wrong_and_an_explicit_one_still_works():
    """Bending 1e-10: the old fixed 1e-10 counts real bending modes as floppy (G'' 35x off at
    low w); the chosen threshold does not. An explicit floppy_tol is used as given, and the
    error estimate then says how wrong it is."""
    net = lattice(1e-10)
    omega = sweep(net, n=13)
    ref, _ = compute_spectra(net, omega, solver="direct", nonaffinity=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        old, _ = compute_spectra(
            net, omega, solver="modal", floppy_tol=1e-10, nonaffinity=False, accept_inaccurate=True
        )
    assert old.info.floppy_tol == 1e-10 and old.info.n_floppy > 2
    true = max(rel(old.G_storage_w, ref.G_storage_w).max(), rel(old.G_loss_w, ref.G_loss_w).max())
    assert true > 10 and old.info.error_estimate >= true
    new, _ = compute_spectra(net, omega, solver="modal", nonaffinity=False)
    assert new.info.n_floppy == 2  # the two translations only
    lam = np.sort(np.abs(np.linalg.eigvalsh(assemble_hessian(net).toarray())))
    lam_max = lam[-1]
    assert lam[1] <= new.info.floppy_tol * lam_max < lam[2]  # round-off below, real modes above


def test_policy_round_off_gap_and_no_gap():
    n, lam_max = 1000, 1.0
    r = floppy.roundoff_level(n)
    assert r == pytest.approx(n * np.finfo(float).eps)
    # round-off zeros and a real mode far above: tol = the round-off level
    assert floppy.floppy_threshold([1e-17, -3e-16, 1e-11, 1e-3], lam_max, n) == r
    # round-off spread just above n eps, then a clear gap: tol in the gap
    tol = floppy.floppy_threshold([1e-16, 4e-13, 1e-8, 1e-3], lam_max, n)
    assert 4e-13 < tol < 1e-8
    # no clear gap just above the round-off level: nothing above it is floppy
    assert floppy.floppy_threshold([1e-16, 4e-13, 9e-13, 5e-12, 1e-3], lam_max, n) == r
    # an explicit threshold wins
    assert floppy.resolve(1e-10, [0.0, 1.0], 1.0, n) == 1e-10


def test_partial_rigidity_and_modes_use_the_same_policy():
    net = lattice(1e-10)
    H = assemble_hessian(net)
    modes = compute_modes(net, vectors=False)
    lam_max = partial.largest_eigenvalue(H)
    lu = factorize_spd(H + 1e-7 * lam_max * sp.identity(H.shape[0], format="csc"))
    F, tol = partial.floppy_space(H, lu.solve, lam_max, return_tol=True)
    assert F.shape[1] == modes.n_floppy == 2
    assert tol == pytest.approx(modes.floppy_tol)
    pm = partial.slowest_modes(H, 4)
    assert pm.n_floppy == 2 and pm.floppy_tol < 1e-10
    # the four slowest real modes are the bending ones near 1e-11 lambda_max, as eigh says
    lam = np.sort(np.linalg.eigvalsh(H.toarray()))
    # (to eigh's own round-off, eps lambda_max absolute: 1e-6 relative at these)
    np.testing.assert_allclose(pm.lambda_raw_a[~pm.floppy_a], lam[2:6], rtol=1e-5, atol=1e-14 * lam_max)


def _exact_moduli(H, f, r, sigma, omega, dps=40):
    """G', G'' from (H + i w) U = f solved in dps-digit arithmetic (H taken as exact)."""
    import mpmath as mp

    mp.mp.dps = dps
    A0 = mp.matrix(H.toarray().tolist())
    fm = mp.matrix(f.tolist())
    out1, out2 = [], []
    for w in omega:
        A = A0 + mp.mpc(0, w) * mp.eye(A0.rows)
        U = mp.lu_solve(A, fm)
        g = sum(r[i] * U[i] for i in range(len(r)))
        g1, g2 = g.real, -g.imag
        out1.append(float(sigma * g1 / (g1**2 + g2**2)))
        out2.append(float(sigma * g2 / (g1**2 + g2**2)))
    return np.array(out1), np.array(out2)


@pytest.mark.parametrize("kappa", [1e-10, 0.0])
def test_direct_is_right_at_the_extremes_against_extended_precision(kappa):
    """The reference checked: a small network with dangling parts (undriven), bending 1e-10 and 0,
    w = 1e-12..1e12 x the fastest rate; direct against an exact 40-digit solve of the same H."""
    pytest.importorskip("mpmath")
    net = diluted_triangular(6, 5, 0.8, kappa=kappa, seed=2, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    d = shear_drive(net, 1.0)
    omega = sweep(net, n=13)
    g1, g2 = _exact_moduli(H, d.f_d, d.r_d, d.sigma, omega)
    s, _ = compute_spectra(net, omega, solver="direct", nonaffinity=False)
    assert rel(s.G_storage_w, g1).max() <= RTOL and rel(s.G_loss_w, g2).max() <= RTOL
    m, _ = compute_spectra(net, omega, solver="modal", nonaffinity=False)
    assert rel(m.G_storage_w, g1).max() <= RTOL and rel(m.G_loss_w, g2).max() <= RTOL


def test_default_scene_no_longer_pins_the_threshold():
    from importlib.resources import files

    from nonaffine.pipeline.scene import load_scene

    text = files("nonaffine").joinpath("data/default_scene.toml").read_text()
    assert "floppy_tol" not in text.split("[solver]")[1].split("[")[0]
    assert load_scene(files("nonaffine").joinpath("data/default_scene.toml")).solver.floppy_tol is None
    assert load_scene().solver.floppy_tol is None
    # an explicit one still works
    from nonaffine.pipeline.scene import parse_scene

    assert parse_scene("[solver]\nfloppy_tol = 1e-12\n").solver.floppy_tol == 1e-12


@pytest.mark.parametrize("method", ["dense", "shift-invert"])
def test_rigid_part_counts_floppy_by_the_same_policy(method):
    """Bending 1e-10: the bending modes at 1e-11 lambda_max are real, so the rigid part keeps
    their nodes (only the translations are floppy); at bending 0 the dangling parts go. Both
    ways of finding the floppy space agree, and the report gives the threshold chosen."""
    from nonaffine.physics.rigidity import rigid_part

    soft = lattice(1e-10)
    kept, report = rigid_part(soft, method=method)
    assert kept.n_nodes == soft.n_nodes and report.floppy_per_iteration == (2,)
    assert report.floppy_tol < 1e-10
    hinged = lattice(0.0)
    kept, report = rigid_part(hinged, method=method)
    assert kept.n_nodes < hinged.n_nodes and report.n_floppy_final == 2
    assert report.floppy_tol == pytest.approx(floppy.roundoff_level(2 * kept.n_nodes), rel=1.0)
