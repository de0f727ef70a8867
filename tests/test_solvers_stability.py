"""Numerical stability at the extremes: G' and G'' each to 1e-6 relative against the modal
reference, for w from 1e-12 to 1e12 in units of the fastest relaxation rate, bending rigidity
from 0 to 1e-10 of stretching, near the rigidity threshold, with floppy parts and disconnected
pieces; the asymptotic limits; the floppy-force warning."""

import warnings

import numpy as np
import pytest

from nonaffine.api import compute_spectra
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import partial

RTOL = 1e-6
FAST = ("direct", "krylov")


def sweep(net, decades=12, n=49):
    """Frequencies from 1e-decades to 1e+decades times the fastest relaxation rate lambda_max / zeta."""
    lam_max = partial.largest_eigenvalue(assemble_hessian(net))
    return lam_max * np.logspace(-decades, decades, n)


def assert_moduli_close(s, ref, rtol=RTOL):
    np.testing.assert_allclose(s.G_storage_w, ref.G_storage_w, rtol=rtol, atol=0)
    np.testing.assert_allclose(s.G_loss_w, ref.G_loss_w, rtol=rtol, atol=0)


def no_warnings_compute(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        return compute_spectra(*args, **kw)


@pytest.fixture(scope="module")
def stiff():
    """Bending 1e-3, two floppy translations (undriven), 800 dof."""
    return diluted_triangular(20, 20, 0.8, kappa=1e-3, seed=1, prune=True, intact_boundary=True)


@pytest.mark.parametrize("solver", FAST)
def test_24_decades_of_frequency(stiff, solver):
    omega = sweep(stiff)
    ref, _ = no_warnings_compute(stiff, omega, solver="modal", drag=1.0)
    s, _ = no_warnings_compute(stiff, omega, solver=solver, drag=1.0, rtol=1e-7)
    assert_moduli_close(s, ref)
    # the parts are tiny at the ends: G' / |G*| ~ 1e-12 at the top, G'' / |G*| ~ 1e-12 at the bottom
    assert s.G_storage_w[-1] / s.G_loss_w[-1] < 1e-10 and s.G_loss_w[0] / s.G_storage_w[0] < 1e-8


@pytest.mark.parametrize("solver", ("modal",) + FAST)
def test_asymptotic_limits_at_the_extremes(stiff, solver):
    zeta = 0.5
    H = assemble_hessian(stiff)
    omega = sweep(stiff, n=9)[[0, 1, -2, -1]] / zeta  # 1e-12, 1e-9, 1e9, 1e12
    s, _ = compute_spectra(stiff, omega, drag=zeta, solver=solver, rtol=1e-7)
    r, f, sigma = s.drive.r_d, s.drive.f_d, s.drive.sigma
    rf = r @ f
    # w -> infinity: U = f / (i w zeta) - H f / (i w zeta)^2 + ..., corrections (lambda / w zeta)^2
    np.testing.assert_allclose(s.G_loss_w[2:] / omega[2:], sigma * zeta / rf, rtol=1e-9)
    np.testing.assert_allclose(s.G_storage_w[2:], sigma * (r @ (H @ f)) / rf**2, rtol=1e-7)
    # w -> 0: G' -> sigma / (r . H^+ f), G'' / w -> sigma zeta r . H^+2 f / (r . H^+ f)^2
    lam, h = np.linalg.eigh(H.toarray())
    keep = lam > 1e-10 * lam[-1]
    fa, ra = h[:, keep].T @ f, h[:, keep].T @ r
    g0, g1 = ra @ (fa / lam[keep]), ra @ (fa / lam[keep] ** 2)
    np.testing.assert_allclose(s.G_storage_w[:2], sigma / g0, rtol=1e-8)
    np.testing.assert_allclose(s.G_loss_w[:2] / omega[:2], sigma * zeta * g1 / g0**2, rtol=1e-6)


@pytest.mark.parametrize("kappa", [0.0, 1e-10, 1e-6])
@pytest.mark.parametrize("solver", FAST)
def test_bending_rigidity_from_zero_to_tiny(kappa, solver):
    """kappa = 1e-10 puts bending modes at 1e-10 lambda_max: floppy_tol must sit below them."""
    net = diluted_triangular(20, 20, 0.8, kappa=kappa, seed=1, prune=True, intact_boundary=True)
    tol = 1e-13
    omega = sweep(net)
    ref, basis = no_warnings_compute(net, omega, solver="modal", floppy_tol=tol)
    if kappa == 1e-10:  # the bending modes are resolved, not floppy
        assert 1e-11 < basis.lambda_a[basis.n_floppy] / basis.lambda_a[-1] < 1e-9
    s, _ = no_warnings_compute(net, omega, solver=solver, floppy_tol=tol, rtol=1e-7)
    assert_moduli_close(s, ref)


@pytest.mark.parametrize("solver", FAST)
def test_near_the_rigidity_threshold(solver):
    """p close to the central-force threshold (about 0.66) with weak bending: slow modes spread
    over many decades."""
    net = diluted_triangular(22, 22, 0.67, kappa=1e-6, seed=5, prune=True, intact_boundary=True)
    omega = sweep(net, decades=9, n=37)
    ref, basis = no_warnings_compute(net, omega, solver="modal", floppy_tol=1e-13)
    assert basis.lambda_a[basis.n_floppy] / basis.lambda_a[-1] < 1e-6
    s, _ = no_warnings_compute(net, omega, solver=solver, floppy_tol=1e-13, rtol=1e-7)
    assert_moduli_close(s, ref)


def with_floating_pieces(net):
    """The network plus a floating triangle (3 rigid-body modes) and a lone node (2), unbonded
    to the rest and off the boundary rows."""
    from dataclasses import replace

    n = net.n_nodes
    y = 0.5 * (net.y_top + net.y_bottom)
    extra = np.array([[0.3, y + 0.2], [1.3, y + 0.2], [0.8, y + 0.2 + np.sqrt(3) / 2], [2.6, y - 0.4]])
    return replace(
        net,
        r_nc=np.vstack([net.r_nc, extra]),
        i_b=np.concatenate([net.i_b, [n, n + 1, n + 2]]),
        j_b=np.concatenate([net.j_b, [n + 1, n + 2, n]]),
        k_b=np.concatenate([net.k_b, [1.0, 1.0, 1.0]]),
        l0_b=np.concatenate([net.l0_b, [1.0, 1.0, 1.0]]),
        atom_id_n=None,
        mass_n=None,
    )


@pytest.mark.parametrize("solver", FAST)
def test_disconnected_pieces_and_floppy_parts(solver):
    """Not pruned, plus floating pieces: rigid-body modes and dangling parts, none driven."""
    net = with_floating_pieces(diluted_triangular(20, 20, 0.62, kappa=1e-3, seed=2, prune=False, intact_boundary=True))
    assert net.largest_component().n_nodes == net.n_nodes - 4
    omega = sweep(net, decades=10, n=41)
    ref, basis = no_warnings_compute(net, omega, solver="modal")
    assert basis.n_floppy >= 2 + 3 + 2  # translations, the triangle, the lone node
    assert ref.info.floppy_force_fraction < 1e-12
    s, _ = no_warnings_compute(net, omega, solver=solver, rtol=1e-7)
    assert_moduli_close(s, ref)


@pytest.mark.parametrize("solver", ("modal", "krylov"))
def test_warns_when_the_drive_moves_floppy_modes(flowing_network, solver):
    omega = np.logspace(-4, 3, 15)
    with pytest.warns(RuntimeWarning, match="flows"):
        s, _ = compute_spectra(flowing_network, omega, solver=solver, rtol=1e-7)
    assert s.info.floppy_force_fraction > 1e-3
    assert s.info.n_floppy > 0
    # flowing: G' falls towards 0 at low w while G'' / w stays finite (a viscous liquid)
    assert s.G_storage_w[0] < 1e-2 * s.G_storage_w[-1] and s.G_storage_w[0] < s.G_storage_w[1]


def test_no_warning_when_floppy_modes_are_not_driven(floppy_network):
    s, _ = no_warnings_compute(floppy_network, np.logspace(-6, 2, 9), solver="krylov")
    assert s.info.n_floppy > 0 and s.info.floppy_force_fraction < 1e-9
