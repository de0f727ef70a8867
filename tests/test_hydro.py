"""Hydrodynamic friction (mobility.py) and the dense pencil route (solvers/pencil.py), exactly."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError, SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.mobility import (
    PerNodeFriction,
    RPYFriction,
    _pair_block,
    _rpy_mobility,
    friction_for,
    grpy_coefficients,
    rpy_mobility,
    translation_basis,
    zero_force_spectrum,
)
from nonaffine.physics.problem import ResponseProblem, ScalarFriction
from nonaffine.solvers import modal, pencil


def run(route, H, f_d, omega, *, drag=1.0, read_d=None, mobility=None, dimension=None, floppy_tol=None, **kw):
    """``route.solve`` (the one signature: problem, omegas) on loose arrays; the old tuple back."""
    friction = ScalarFriction(drag) if mobility is None else mobility
    d = dimension or getattr(friction, "dimension", None) or 2
    r = route.solve(
        ResponseProblem(H=H, f_d=f_d, r_d=read_d, friction=friction, dimension=d, floppy_tol=floppy_tol), omega, **kw
    )
    return (r.U_wd, r.info) if route.__name__.endswith(("direct", "krylov")) else (r.U_wd, r.info, r.basis)


W = np.logspace(-8, 4, 13)


def lattice(nx=8, ny=8, p=0.8, kappa=1e-3, seed=2):
    net = diluted_triangular(nx, ny, p, kappa=kappa, seed=seed, intact_boundary=True)
    return net, assemble_hessian(net), shear_drive(net, balance=True)


def drop_translation(U_wd, d=2):
    T = translation_basis(U_wd.shape[1] // d, d)
    return U_wd - (U_wd @ T) @ T.T


# ------------------------------------------------------------------ the tensor


def test_monodisperse_formulas_of_the_conventions():
    a, eta = 0.5, 0.3
    zeta = 6 * np.pi * eta * a
    for r in (0.3, 0.99, 1.0, 1.7, 5.0):
        al, be = grpy_coefficients(r, a, a, eta)
        if r >= 2 * a:
            ref_a = (1 + 2 * a * a / (3 * r * r)) / (8 * np.pi * eta * r)
            ref_b = (1 - 2 * a * a / (r * r)) / (8 * np.pi * eta * r)
        else:
            ref_a, ref_b = (1 - 9 * r / (32 * a)) / zeta, (3 * r / (32 * a)) / zeta
        assert al == pytest.approx(ref_a, rel=1e-13) and be == pytest.approx(ref_b, rel=1e-13, abs=1e-16)
    # continuous at contact, at one bead inside the other, and at r -> 0 (the self term)
    lo, hi = grpy_coefficients([1 - 1e-9, 1 + 1e-9], a, a, eta)
    assert np.allclose(lo[0], lo[1], rtol=1e-7) and np.allclose(hi[0], hi[1], rtol=1e-6, atol=1e-12)
    al, be = grpy_coefficients([0.3 - 1e-9, 0.3 + 1e-9], 0.2, 0.5, eta)
    assert al[0] == pytest.approx(al[1], rel=1e-7) and abs(be[1]) < 1e-12
    assert grpy_coefficients(1e-9, a, a, eta)[0] == pytest.approx(1 / zeta, rel=1e-7)


def test_against_pygrpy_free_space_polydisperse():
    pygrpy = pytest.importorskip("pygrpy.grpy_tensors")
    rng = np.random.default_rng(3)
    r = rng.random((25, 3)) * 2.5  # dense: many overlapping pairs
    a = 0.2 + 0.5 * rng.random(25)
    ref = pygrpy.muTT(r, a).transpose(0, 2, 1, 3).reshape(75, 75)
    for engine in ("numba", "numpy"):
        M = rpy_mobility(r, a, 1.0, engine=engine)
        assert np.abs(M - ref).max() <= 1e-13 * np.abs(ref).max()
    # 2D network in a 3D fluid: the in-plane block
    r2 = r[:, :2]
    ref2 = pygrpy.muTT(np.c_[r2, np.zeros(25)], a)[:, :, :2, :2].transpose(0, 2, 1, 3).reshape(50, 50)
    assert np.abs(rpy_mobility(r2, a, 1.0) - ref2).max() <= 1e-13 * np.abs(ref2).max()


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("box", [None, 3.0])
def test_numba_and_numpy_agree(d, box):
    rng = np.random.default_rng(d)
    r = rng.random((30, d)) * np.array([3.0, 4.0, 1.0][:d])
    a = 0.2 + 0.4 * rng.random(30)
    M1, c1 = _rpy_mobility(r, a, 0.7, box, None, "numba")
    M2, c2 = _rpy_mobility(r, a, 0.7, box, None, "numpy")
    assert np.abs(M1 - M2).max() <= 1e-13 * np.abs(M2).max()
    assert c1 == pytest.approx(c2, rel=1e-8, abs=1e-300)


@pytest.mark.parametrize("seed", range(6))
def test_positive_definite_random_configurations_with_overlaps(seed):
    rng = np.random.default_rng(seed)
    d = 2 + seed % 2
    N = 40
    r = rng.random((N, d)) * np.array([3.0, 3.0, 1.0][:d])  # many pairs with r < 2a
    a = np.full(N, 0.5) if seed < 3 else 0.1 + 0.6 * rng.random(N)  # polydisperse: some beads inside others
    r[1] = r[0] + 1e-3  # almost coincident beads
    lam = np.linalg.eigvalsh(rpy_mobility(r, a, 1.0))
    assert lam.min() > 0
    lam_s = zero_force_spectrum(rpy_mobility(r, a, 1.0, box_x=3.0), d)
    assert lam_s.min() > 0 and lam_s.size == N * d - d


def test_periodic_lattice_positive_definite_on_zero_net_force():
    net, _, _ = lattice(10, 10, p=1.0)
    for a in (0.5, 0.9):  # touching and strongly overlapping neighbours
        fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=a, box_x=net.box_x)
        lam = zero_force_spectrum(fr.mobility(net.n_dof), 2)
        assert lam.min() > 0


# ------------------------------------------------------------------ periodic images


def test_image_sum_converges_with_the_cutoff():
    """||P (M(K) - M(2K)) P|| falls at least as K^-5 (K^-6 expected) and the default K is converged."""
    rng = np.random.default_rng(5)
    N, L = 20, 6.0
    r = rng.random((N, 2)) * np.array([L, 5.0])
    T = translation_basis(N, 2)
    P = np.eye(2 * N) - T @ T.T
    prev, changes = None, []
    for K in (4, 8, 16, 32, 64):
        Mk = P @ rpy_mobility(r, 0.5, 1.0, box_x=L, image_cutoff=K) @ P
        if prev is not None:
            changes.append(np.abs(Mk - prev).max() / np.abs(Mk).max())
        prev = Mk
    print("image cutoff K = 8..64, relative change from K/2:", ["%.1e" % c for c in changes])
    assert all(c1 / c2 > 2**5 for c1, c2 in zip(changes, changes[1:]))
    fr = RPYFriction(r_nc=r, radius_n=np.full(N, 0.5), drag=3 * np.pi, bead_radius=0.5, box_x=L)
    assert fr.images >= 16 and fr.image_change < 1e-5


def test_image_sum_equals_brute_force_on_zero_net_force():
    """The regularised sum, on forces with zero net force, is the plain symmetric image sum's limit."""
    rng = np.random.default_rng(7)
    N, L, eta = 5, 4.0, 1.3
    r = rng.random((N, 2)) * np.array([L, 3.0])
    a = 0.3 + 0.3 * rng.random(N)
    T = translation_basis(N, 2)
    F = rng.standard_normal((2 * N, 3))
    F -= T @ (T.T @ F)
    v = rpy_mobility(r, a, eta, box_x=L) @ F
    d = r[:, None, :] - r[None, :, :]
    acc = np.zeros((N, N, 2, 2))
    K = 20000  # plain sum, no constants, no tail: error ~ |r|^2 / (L^3 K^2)
    e = np.repeat(d[None], 2 * K + 1, axis=0)
    e[..., 0] += (np.arange(-K, K + 1) * L)[:, None, None]
    blk = np.zeros(e.shape[:3] + (2, 2))
    _pair_block(e, a[:, None], a[None, :], eta, blk)
    acc = blk.sum(axis=0)
    v_ref = acc.transpose(0, 2, 1, 3).reshape(2 * N, 2 * N) @ F
    print("brute force", np.abs(v - v_ref).max() / np.abs(v_ref).max())
    assert np.abs(v - v_ref).max() <= 1e-9 * np.abs(v_ref).max()


# ------------------------------------------------------------------ friction operators


def test_friction_for_and_interfaces():
    net, _, _ = lattice(6, 6)
    assert isinstance(friction_for(net.r_nc, drag=2.0), ScalarFriction)
    pn = friction_for(net.r_nc, drag=2.0, radius_n=np.linspace(0.25, 1.0, net.n_nodes))
    assert isinstance(pn, PerNodeFriction) and pn.kind == "per-node" and not pn.is_scalar
    X = np.random.default_rng(0).standard_normal((net.n_dof, 3))
    assert np.allclose(pn.apply(X), pn.matrix(net.n_dof) @ X)
    assert np.allclose(pn.mobility(net.n_dof) @ pn.apply(X), X)
    assert pn.zeta_n[-1] == pytest.approx(4.0) and pn.zeta_n[0] == pytest.approx(1.0)
    rpy = friction_for(net.r_nc, drag=2.0, hydrodynamics="rpy", box_x=net.box_x)
    assert rpy.kind == "rpy" and not rpy.is_scalar and rpy.needs_balanced_drive
    assert rpy.eta == pytest.approx(2.0 / (6 * np.pi * 0.5))
    assert "RPY" in rpy.describe() and "images" in rpy.describe()
    with pytest.raises(SolverError):
        rpy.matrix(net.n_dof)
    free = friction_for(net.r_nc, drag=2.0, hydrodynamics="rpy")
    assert np.allclose(np.diag(free.mobility(net.n_dof)) * 2.0, 1.0, rtol=1e-14)
    assert np.allclose(free.apply(free.apply_mobility(X)), X)
    with pytest.raises(InputError):
        friction_for(net.r_nc, drag=2.0, hydrodynamics="oseen")
    with pytest.raises(InputError):
        friction_for(net.r_nc, drag=2.0, bead_radius=0.0)


# ------------------------------------------------------------------ the pencil route


def test_free_draining_pencil_equals_modal():
    net, H, dr = lattice(10, 10)
    U0, i0, b0 = run(modal, H, dr.f_d, W, drag=2.0)
    U1, i1, b1 = run(pencil, H, dr.f_d, W, mobility=ScalarFriction(2.0))
    assert i1.solver == "pencil" and i1.error_estimate < 1e-11
    # modal keeps the two translations as floppy modes: under a balanced drive their coefficient
    # is round-off, divided by w; the pencil removes them exactly (its drift here is 0)
    err = np.abs(U1 - drop_translation(U0)).max(axis=1) / np.abs(U0).max(axis=1)
    assert err.max() < 1e-10
    assert np.abs(U1 @ translation_basis(net.n_nodes, 2)).max() < 1e-12 * np.abs(U1).max()
    lam0 = b0.lambda_a[~b0.floppy_a]
    lam1 = b1.lambda_a[~b1.floppy_a]
    assert lam1.size == lam0.size and np.abs(lam1 - lam0).max() < 1e-10 * lam0.max()
    assert b0.n_floppy - b1.n_floppy == 2  # the translations


def test_free_draining_pencil_unbalanced_drive_keeps_translations():
    net, H, _ = lattice(8, 8)
    f = np.zeros(net.n_dof)
    f[2 * net.top_n] = 1.0  # a net force: the network drifts, as in the modal route
    with pytest.warns(RuntimeWarning, match="floppy"):
        U0, _, _ = run(modal, H, f, W[6:], drag=1.5)
    with pytest.warns(RuntimeWarning, match="floppy"):
        U1, _, b1 = run(pencil, H, f, W[6:], mobility=ScalarFriction(1.5))
    assert not b1.reduced and np.abs(U1 - U0).max() < 1e-10 * np.abs(U0).max()


def test_per_node_drag_equals_a_scaled_direct_solve():
    net, H, dr = lattice(8, 8)
    rng = np.random.default_rng(1)
    fr = PerNodeFriction(zeta_n=0.5 + rng.random(net.n_nodes), drag=1.0)
    U, info, _ = run(pencil, H, dr.f_d, W, mobility=fr)
    Z = fr.matrix(net.n_dof)
    for k in (3, 6, 9, 12):
        Ud = sp.linalg.spsolve((H + 1j * W[k] * Z).tocsc(), dr.f_d)
        assert np.abs(U[k] - Ud).max() < 1e-9 * np.abs(Ud).max()


def periodic_rpy(net, a=0.5, drag=2.0, radius_n=None):
    return friction_for(net.r_nc, drag=drag, hydrodynamics="rpy", bead_radius=a, box_x=net.box_x, radius_n=radius_n)


def test_rpy_pencil_against_a_dense_solve_per_frequency():
    net, H, dr = lattice(8, 8)
    fr = periodic_rpy(net)
    U, info, basis = run(pencil, H, dr.f_d, W, mobility=fr)
    assert info.error_estimate < 1e-11 and basis.reduced
    M, Hd = fr.mobility(net.n_dof), H.toarray()
    for k in range(4, 13, 2):  # below, the dense solve's own conditioning (translations ~ i w) limits it
        Ud = np.linalg.solve(M @ Hd + 1j * W[k] * np.eye(net.n_dof), M @ dr.f_d)
        assert np.abs(U[k] - Ud).max() < 1e-9 * np.abs(Ud).max()
    # the modes: M H w_a = rate_a w_a, and h_a Z-normalised on S
    A = basis.w_da[:, ~basis.floppy_a]
    assert np.abs(M @ (Hd @ A) - A * basis.rate_a[~basis.floppy_a]).max() < 1e-9 * np.abs(M @ Hd @ A).max()


def test_rpy_refuses_an_unbalanced_drive():
    net, H, _ = lattice(8, 8)
    f = np.zeros(net.n_dof)
    f[2 * net.top_n] = 1.0
    with pytest.raises(InputError, match="balanced"):
        run(pencil, H, f, W, mobility=periodic_rpy(net))


@pytest.mark.parametrize("polydisperse", [False, True])
def test_dissipated_power_nonnegative_and_balanced(polydisperse):
    """Re(conj(i w U) . f) = F^H M F >= 0 with F = f - H U the force on the fluid (= i w Z U)."""
    net, H, dr = lattice(8, 8)
    rng = np.random.default_rng(4)
    radius = 0.2 + 0.8 * rng.random(net.n_nodes) if polydisperse else None
    fr = periodic_rpy(net, radius_n=radius)
    w = np.logspace(-10, 6, 33)
    U, _, _ = run(pencil, H, dr.f_d, w, mobility=fr)
    M = fr.mobility(net.n_dof)
    P_in = np.real(np.conj(1j * w[:, None] * U) @ dr.f_d)
    F = dr.f_d[None, :] - (H @ U.T).T
    P_fluid = np.real(np.einsum("wd,de,we->w", np.conj(F), M, F))
    assert (P_in > 0).all()
    assert np.allclose(P_in, P_fluid, rtol=1e-8, atol=0)


def test_small_bead_limit_recovers_free_draining():
    """a -> 0 at fixed zeta: M_ij ~ (3a / 4r) / zeta -> 0 off the diagonal."""
    net, H, dr = lattice(10, 10)
    zeta = 2.0
    U0, _, b0 = run(modal, H, dr.f_d, W, drag=zeta)
    U1, _, b1 = run(pencil, H, dr.f_d, W, mobility=periodic_rpy(net, a=1e-9, drag=zeta))
    g0, g1 = U0 @ dr.r_d, U1 @ dr.r_d
    assert np.abs(g1 - g0).max() < 1e-6 * np.abs(g0).max()
    lam0 = b0.lambda_a[~b0.floppy_a]
    lam1 = b1.lambda_a[~b1.floppy_a]
    assert np.abs(lam1 - lam0).max() < 1e-6 * lam0.max()
    # and at a = 0.5 the hydrodynamics is not negligible (the test can fail)
    _, _, b2 = run(pencil, H, dr.f_d, W, mobility=periodic_rpy(net, a=0.5, drag=zeta))
    assert np.abs(b2.lambda_a[~b2.floppy_a] - lam0).max() > 1e-2 * lam0.max()


@pytest.mark.parametrize(
    "r, a1, a2, d", [(3.0, 0.5, 0.5, 2), (0.7, 0.5, 0.5, 2), (1.1, 0.3, 0.9, 3), (0.4, 0.3, 0.9, 3)]
)
def test_two_beads_one_spring_relaxation_rate(r, a1, a2, d):
    """rate = k (mu_11 + mu_22 - 2 mu_12,parallel) for the bond direction (2 k (mu_s - mu_par) if equal)."""
    rng = np.random.default_rng(0)
    n_hat = rng.standard_normal(d)
    n_hat /= np.linalg.norm(n_hat)
    r_nc = np.stack([np.zeros(d), r * n_hat]) + 0.3
    k = 1.7
    nn = np.outer(n_hat, n_hat)
    H = np.kron(np.array([[1.0, -1.0], [-1.0, 1.0]]), k * nn)
    eta = 0.4
    zeta = 6 * np.pi * eta * a1
    fr = RPYFriction(r_nc=r_nc, radius_n=np.array([a1, a2]), drag=zeta, bead_radius=a1)
    basis = pencil.decompose(H, fr)
    al, be = grpy_coefficients(r, a1, a2, eta)
    mu_par = al + be
    rate = k * (1 / (6 * np.pi * eta * a1) + 1 / (6 * np.pi * eta * a2) - 2 * mu_par)
    moving = basis.rate_a[~basis.floppy_a]
    assert moving.size == 1 and moving[0] == pytest.approx(rate, rel=1e-12)
    assert basis.lambda_a[~basis.floppy_a][0] == pytest.approx(zeta * rate, rel=1e-12)
    if a1 == a2 and r >= 2 * a1:
        mu_par_ref = (1 - 2 * a1 * a1 / (3 * r * r)) / (4 * np.pi * eta * r)
        assert mu_par == pytest.approx(mu_par_ref, rel=1e-13)


def test_pencil_refuses_what_it_cannot_do():
    net, H, dr = lattice(6, 6)
    bad = np.eye(net.n_dof)
    bad[0, 0] = -1.0
    with pytest.raises(SolverError, match="positive definite"):
        run(pencil, H, dr.f_d, W, mobility=bad, dimension=2)
    with pytest.raises(InputError):
        run(pencil, H, dr.f_d, np.array([0.0, 1.0]), mobility=ScalarFriction(1.0))
    tethered = H + sp.identity(net.n_dof) * 1e-3
    with pytest.raises(SolverError, match="translation invariant"):
        run(pencil, tethered, dr.f_d, W, mobility=periodic_rpy(net))
