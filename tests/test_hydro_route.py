"""hydro-krylov as a route: the one signature, the policy's non-scalar branch, its error
estimate against the dense pencil, and the pencil's spectrum-based floppy threshold."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError, SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.mobility import PerNodeFriction, friction_for
from nonaffine.physics.problem import ResponseProblem, ScalarFriction
from nonaffine.solvers import SOLVERS, Needs, Response, choose_route, modal, pencil, policy
from nonaffine.solvers.floppy import roundoff_level

W = np.logspace(-8, 2, 31)


def problem(nx, kappa, p=0.8, seed=1, a=0.5, prune=False):
    net = diluted_triangular(nx, nx, p, kappa=kappa, seed=seed, intact_boundary=True, prune=prune)
    H, dr = assemble_hessian(net), shear_drive(net, balance=True)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=a, box_x=net.box_x)
    return net, ResponseProblem(H=H, f_d=dr.f_d, r_d=dr.r_d, friction=fr, dimension=2)


def moduli(P, U_wd):
    g = U_wd @ P.r_d
    G = 1.0 / g
    return G.real, G.imag


def rel_error(P, U_ref, U):
    (a1, a2), (b1, b2) = moduli(P, U_ref), moduli(P, U)
    return np.maximum(np.abs(b1 - a1) / np.abs(a1), np.abs(b2 - a2) / np.abs(a2))


# ------------------------------------------------------------------ the estimate against the pencil


@pytest.mark.parametrize("nx", [8, 12, 18])
@pytest.mark.parametrize("kappa", [1e-2, 1e-6])
@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
def test_estimate_bounds_the_error_against_the_pencil(nx, kappa, rtol):
    """The contract of docs/solvers.md for krylov: the estimate is at least the largest true
    relative error of G' or G'' over the sweep, and at most rtol; the pencil is the reference."""
    net, P = problem(nx, kappa)
    ref = SOLVERS["pencil"](P, W, rtol=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = SOLVERS["hydro-krylov"](P, W, rtol=rtol)
    assert isinstance(res, Response) and res.basis is None and res.info.solver == "hydro-krylov"
    err = rel_error(P, ref.U_wd, res.U_wd)
    assert err.max() <= res.info.error_estimate <= rtol, (err.max(), res.info.error_estimate)
    assert res.info.extra["residual"] < 1e-3  # the velocities too, not only the read-out


def test_hydro_krylov_route_refuses_scalar_friction_and_a_basis():
    net, P = problem(6, 1e-2)
    Ps = ResponseProblem(H=P.H, f_d=P.f_d, r_d=P.r_d, friction=ScalarFriction(1.0))
    with pytest.raises(InputError, match="non-scalar friction"):
        SOLVERS["hydro-krylov"](Ps, W, rtol=1e-6)
    with pytest.raises(InputError, match="basis must be None"):
        SOLVERS["hydro-krylov"](P, W, rtol=1e-6, basis=object())
    unbalanced = ResponseProblem(H=P.H, f_d=np.ones(net.n_dof), r_d=P.r_d, friction=P.friction)
    with pytest.raises(InputError, match="balanced drive"):
        SOLVERS["hydro-krylov"](unbalanced, W, rtol=1e-6)


# ------------------------------------------------------------------ the policy


def fake(n_nodes, friction):
    n = 2 * n_nodes
    return ResponseProblem(H=sp.identity(n, format="csc"), f_d=np.ones(n), r_d=None, friction=friction)


def per_node(n_nodes):
    return PerNodeFriction(zeta_n=np.ones(n_nodes), drag=1.0)


def test_auto_takes_the_pencil_up_to_its_limit_and_hydro_krylov_above():
    k = policy.AUTO_PENCIL_MAX_DOF // 2
    r = choose_route(fake(k, per_node(k)), 1e-6)
    assert r.solver == "pencil" and r.dense and r.modes == "none"
    r = choose_route(fake(k + 1, per_node(k + 1)), 1e-6)
    assert r.solver == "hydro-krylov" and not r.dense and r.memory_bytes == 0.0 and "auto limit" in r.reason
    # far above the pencil's hard limit, spectra still go: no dense attempt
    big = policy.PENCIL_MAX_DOF
    r = choose_route(fake(big, per_node(big)), 1e-6)
    assert r.solver == "hydro-krylov" and not r.dense
    # below what an iterative stopping test certifies, auto keeps the exact pencil where it fits
    assert choose_route(fake(k + 1, per_node(k + 1)), 1e-12).solver == "pencil"
    # modes exist only from the pencil: auto takes it for both where it fits
    r = choose_route(fake(k + 1, per_node(k + 1)), 1e-6, Needs(modes="all"))
    assert r.solver == "pencil" and r.modes == "pencil" and r.dense


def test_named_routes_with_a_non_scalar_friction():
    k = policy.AUTO_PENCIL_MAX_DOF // 2
    assert choose_route(fake(k, per_node(k)), 1e-6, solver="hydro-krylov").solver == "hydro-krylov"
    assert choose_route(fake(k + 1, per_node(k + 1)), 1e-6, solver="pencil").solver == "pencil"
    r = choose_route(fake(k, per_node(k)), 1e-6, Needs(modes="all"), solver="hydro-krylov")
    assert r.solver == "hydro-krylov" and r.modes == "pencil" and r.dense  # modes from the pencil
    for name in ("modal", "direct", "krylov"):
        with pytest.raises(InputError, match=f"route {name} supports only scalar friction.*hydro-krylov"):
            choose_route(fake(k, per_node(k)), 1e-6, solver=name)


def test_above_the_pencil_limit_modes_and_a_named_pencil_are_refused():
    n = policy.PENCIL_MAX_DOF // 2 + 1
    with pytest.raises(
        InputError,
        match=r"modes with per-node friction come only from the dense pencil.*"
        r"limit 12000 dof.*hydro-krylov",
    ):
        choose_route(fake(n, per_node(n)), 1e-6, Needs(modes="all"))
    with pytest.raises(InputError, match="modes with"):
        choose_route(fake(n, per_node(n)), 1e-6, Needs(spectra=False, modes="all"))
    with pytest.raises(SolverError, match=r"limit 12000 dof\): for spectra use solver = \"hydro-krylov\""):
        choose_route(fake(n, per_node(n)), 1e-6, solver="pencil")


def test_hydro_krylov_refused_with_scalar_friction():
    with pytest.raises(InputError, match="route hydro-krylov is for a non-scalar friction"):
        choose_route(fake(10, ScalarFriction(1.0)), 1e-6, solver="hydro-krylov")
    with pytest.raises(InputError, match="route hydro-krylov is for a non-scalar friction"):
        policy.choose_solver("hydro-krylov", 20)


def test_off_lattice_rpy_has_no_matrix_free_product_above_the_dense_limit():
    n = policy.DENSE_EIGEN_MAX_DOF // 2 + 1
    rng = np.random.default_rng(0)
    r = rng.random((n, 2)) * 150.0
    fr = friction_for(r, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=150.0)
    with pytest.raises(InputError, match="no matrix-free mobility product"):
        choose_route(fake(n, fr), 1e-6)


# ------------------------------------------------------------------ the pencil's floppy threshold


@pytest.mark.parametrize("make", ["dangling", "bending0", "bending1e-10"])
def test_pencil_floppy_threshold_from_the_spectrum(make):
    """Dangling floppy parts (p = 0.7, bending 0) and a lattice at bending 0 and 1e-10: the pencil's
    floppy count is modal's less the d translations it removes, its round-off floppy eigenvalues
    sit well below the threshold (the rule is sound), and at bending 1e-10 no bending mode
    (2e-11 lambda_max) is counted floppy, as the fixed 1e-10 did."""
    p, kappa = {"dangling": (0.7, 0.0), "bending0": (0.8, 0.0), "bending1e-10": (0.8, 1e-10)}[make]
    net, P = problem(20, kappa, p=p, prune=True)
    basis = pencil.decompose(P.H, P.friction, dimension=2)
    mb = modal.decompose(P.H)
    assert basis.n_floppy == mb.n_floppy - 2
    n = net.n_dof
    assert basis.floppy_tol >= roundoff_level(n) and basis.floppy_tol < 1e-11
    x = np.abs(basis.rate_raw_a) / np.abs(basis.rate_raw_a).max()
    assert x[basis.floppy_a].max(initial=0.0) <= 1e-2 * basis.floppy_tol  # round-off, far below the threshold
    assert x[~basis.floppy_a].min() >= 1e2 * basis.floppy_tol  # real modes, far above
    old = int((x <= 1e-10).sum())
    if make == "bending1e-10":
        assert old > basis.n_floppy  # the fixed threshold counted bending modes as floppy
    res = SOLVERS["pencil"](P, W, rtol=1e-6)
    assert res.info.floppy_tol == basis.floppy_tol and res.info.n_floppy == basis.n_floppy


@pytest.mark.parametrize(
    "name",
    [
        "lattice 20x20 p=0.8, bending 1e-10",
        "lattice 20x20 p=0.8, bending 0",
        "dangling floppy parts (p=0.7, bending 0)",
        "floating pieces (bending 1e-6)",
    ],
)
def test_hydro_krylov_on_the_extreme_networks(name):
    """The networks of docs/solvers.md's agreement table (floppy dangling parts, floating pieces,
    bending 1e-10 and 0) with RPY: hydro-krylov's estimate bounds its error against the pencil,
    and no warning (the drive does not reach the floppy parts)."""
    from extreme_networks import NETWORKS

    net = NETWORKS[name]()
    H, dr = assemble_hessian(net), shear_drive(net, balance=True)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=net.box_x)
    P = ResponseProblem(H=H, f_d=dr.f_d, r_d=dr.r_d, friction=fr)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = SOLVERS["pencil"](P, W, rtol=1e-8)
        res = SOLVERS["hydro-krylov"](P, W, rtol=1e-6)
    err = rel_error(P, ref.U_wd, res.U_wd)
    assert err.max() <= res.info.error_estimate <= 1e-6
