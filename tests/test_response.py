"""The response against exact results: Kelvin-Voigt, the perfect lattice, solver agreement, limits."""

import numpy as np
import pytest

from nonaffine.api import compute_spectra
from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.triangular import ROW_HEIGHT
from nonaffine.model.network import Network
from nonaffine.physics.hessian import assemble_hessian

SOLVERS = ("modal", "direct")
OMEGA = np.logspace(-5, 4, 37)


def two_node_spring(k=3.0, l0=0.8, h=1.0, box_x=2.5):
    """A vertical spring under tension between a bottom and a top node."""
    return Network(
        r_nc=[[0.3, 0.0], [0.3, h]],
        box_x=box_x,
        i_b=[0],
        j_b=[1],
        k_b=[k],
        l0_b=[l0],
        i_t=[],
        j_t=[],
        k_t=[],
        c_t=[],
        top_n=[1],
        bottom_n=[0],
    )


@pytest.mark.parametrize("solver", SOLVERS)
def test_single_spring_is_kelvin_voigt(solver):
    k, l0, h, L, zeta = 3.0, 0.8, 1.0, 2.5, 0.7
    net = two_node_spring(k, l0, h, L)
    s, _ = compute_spectra(net, OMEGA, drag=zeta, solver=solver)
    tension = k * (h - l0)
    # relative x motion: zeta dDelta/dt + 2 (T/h) Delta = 2 f0; gamma = Delta / h; sigma = f0 / L
    G_expected = h * tension / (h * L)
    eta_expected = zeta * h / (2 * L)
    np.testing.assert_allclose(s.G_storage_w, G_expected, rtol=1e-12)
    np.testing.assert_allclose(s.G_loss_w, eta_expected * OMEGA, rtol=1e-12)


def lattice_exact(omega, k, zeta, rows):
    """G*(w) of the perfect triangular strip: each row moves as one, a chain of rows.

    Per node, adjacent rows couple by k/2 in x (two bonds of k/4). With s_j = j - S, S = (M-1)/2,
    X_j = A sinh(q s_j), cosh q = 1 + i w zeta / k, and the free top row gives
    G* = (k/2) S h (sinh(q (S+1)) - sinh(q S)) / sinh(q S), h the row height.
    """
    S = (rows - 1) / 2
    q = np.arccosh(1 + 1j * omega * zeta / k)
    return 0.5 * k * S * ROW_HEIGHT * (np.sinh(q * (S + 1)) - np.sinh(q * S)) / np.sinh(q * S)


def lattice_chain(omega, k, zeta, rows, f0=1.0):
    """The same reduction solved as a tridiagonal system (independent of the closed form)."""
    out = []
    S = (rows - 1) / 2
    for w in omega:
        A = np.zeros((rows, rows), complex)
        for j in range(rows):
            A[j, j] = 1j * w * zeta
            for nb in (j - 1, j + 1):
                if 0 <= nb < rows:
                    A[j, j] += k / 2
                    A[j, nb] -= k / 2
        f = np.zeros(rows)
        f[0], f[-1] = -f0, f0
        X = np.linalg.solve(A, f)
        gamma = 0.5 * (X[-1] - X[0]) / (S * ROW_HEIGHT)
        out.append(f0 / gamma)
    return np.array(out)


@pytest.mark.parametrize("solver", SOLVERS)
def test_perfect_lattice_is_affine_and_matches_chain_of_rows(solver):
    k, zeta, rows = 2.0, 1.3, 8  # even: no row sits on the mid line with exactly zero motion
    net = diluted_triangular(8, rows, 1.0, mu=k, kappa=0.0)
    s, _ = compute_spectra(net, OMEGA, drag=zeta, solver=solver)
    assert s.G_aff == pytest.approx(np.sqrt(3) / 4 * k, rel=1e-14)
    assert s.G_storage_w[0] == pytest.approx(np.sqrt(3) / 4 * k, rel=1e-8)
    assert np.max(s.nonaffinity_w) < 1e-20
    exact = lattice_exact(OMEGA, k, zeta, rows)
    np.testing.assert_allclose(lattice_chain(OMEGA, k, zeta, rows), exact, rtol=1e-9)
    np.testing.assert_allclose(s.G_storage_w, exact.real, rtol=1e-9)
    np.testing.assert_allclose(s.G_loss_w, exact.imag, rtol=1e-9)


def _rel(a, b):
    return np.max(np.abs(a - b) / np.abs(b))


def test_modal_and_direct_agree_with_floppy_parts(floppy_network):
    net = floppy_network
    omega = np.logspace(-7, 3, 41)
    m, basis = compute_spectra(net, omega, solver="modal")
    d, _ = compute_spectra(net, omega, solver="direct")
    assert m.info.n_floppy > 0, "the fixture must have floppy parts"
    assert m.info.floppy_force_fraction < 1e-10
    assert _rel(m.G_storage_w, d.G_storage_w) < 1e-8
    assert _rel(m.G_loss_w, d.G_loss_w) < 1e-8
    assert np.max(np.abs(m.nonaffinity_w - d.nonaffinity_w)) < 1e-8
    assert m.info.error_estimate < 1e-10 and d.info.error_estimate < 1e-10


def test_modal_and_direct_agree_when_floppy_modes_are_driven(flowing_network):
    """The network flows: G' -> 0 as w -> 0. The direct route carries round-off eigenvalues
    (~eps lambda_max) of the floppy modes, an error ~ eps lambda_max / (w zeta)^2 in G'; above
    w = 1e-4 it is below 1e-8."""
    net = flowing_network
    omega = np.logspace(-4, 3, 29)
    with pytest.warns(RuntimeWarning, match="flows"):
        m, _ = compute_spectra(net, omega, solver="modal")
    d, _ = compute_spectra(net, omega, solver="direct")
    assert m.info.floppy_force_fraction > 1e-3
    assert _rel(m.G_storage_w, d.G_storage_w) < 1e-8
    assert _rel(m.G_loss_w, d.G_loss_w) < 1e-8
    assert np.max(np.abs(m.nonaffinity_w - d.nonaffinity_w)) < 1e-8


@pytest.mark.parametrize("solver", SOLVERS)
def test_high_and_low_frequency_limits(floppy_network, solver):
    net = floppy_network
    zeta = 0.5
    H = assemble_hessian(net)
    omega = np.array([1e-9, 1e-8, 1e6, 1e7])
    s, _ = compute_spectra(net, omega, drag=zeta, solver=solver)
    r, f, sigma = s.drive.r_d, s.drive.f_d, s.drive.sigma
    rf = r @ f
    # w -> infinity: U = f/(i w zeta) - H f/(i w zeta)^2 + ...
    np.testing.assert_allclose(s.G_loss_w[2:] / omega[2:], sigma * zeta / rf, rtol=1e-5)
    np.testing.assert_allclose(s.G_storage_w[2:], sigma * (r @ (H @ f)) / rf**2, rtol=1e-5)
    # w -> 0 (no drive on floppy modes): U -> H^+ f, the static pseudo-inverse solve
    Hd = H.toarray()
    U0 = np.linalg.lstsq(Hd, f, rcond=1e-12)[0]
    G0 = sigma / (r @ U0)
    assert s.G_storage_w[0] == pytest.approx(G0, rel=1e-6)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_storage_modulus_never_decreases(seed):
    net = diluted_triangular(14, 12, 0.7, kappa=1e-2, seed=seed, prune=True, intact_boundary=seed != 3)
    omega = np.logspace(-8, 4, 121)
    s, _ = compute_spectra(net, omega, solver="modal")
    dG = np.diff(s.G_storage_w)
    assert np.all(dG >= -1e-10 * s.G_storage_w[1:])
    assert s.G_storage_w[-1] > 2 * s.G_storage_w[0]
