"""solvers.factorization: the backend selector, and PARDISO against SuperLU to round-off."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg.norm)

from nonaffine.errors import SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import factorization as fz


@pytest.fixture(scope="module", params=["fcc", "triangular"])
def hessian(request):
    if request.param == "fcc":
        net = diluted_fcc(3, 8, 3, 0.7, kappa=1e-3, seed=2, prune=True, intact_boundary=True)
    else:
        net = diluted_triangular(16, 16, 0.7, kappa=1e-3, seed=2, prune=True, intact_boundary=True)
    return assemble_hessian(net).tocsc()


def _rhs(n, k=None, complex_=False, seed=0):
    rng = np.random.default_rng(seed)
    shape = (n,) if k is None else (n, k)
    b = rng.standard_normal(shape)
    return b + 1j * rng.standard_normal(shape) if complex_ else b


def _backward(A, x, b):
    """Normwise backward error ||A x - b|| / (||A||_1 ||x|| + ||b||): round-off ~ 1e-16 n^p."""
    return np.linalg.norm(A @ x - b) / (sp.linalg.norm(A, 1) * np.linalg.norm(x) + np.linalg.norm(b))


def _backends():
    return ["superlu", "pardiso"] if fz.pardiso_available() else ["superlu"]


@pytest.mark.parametrize("backend", _backends())
def test_spd_factor_solves_to_round_off(hessian, backend):
    n = hessian.shape[0]
    A = (hessian + 1e-3 * hessian.diagonal().mean() * sp.identity(n)).tocsc()
    f = fz.factorize_spd(A, backend=backend)
    assert f.backend == backend
    for b in (_rhs(n), _rhs(n, 3)):
        x = f.solve(b)
        assert x.shape == b.shape and not np.iscomplexobj(x)
        assert _backward(A, x, b) < 1e-14
    bc = _rhs(n, complex_=True)
    xc = f.solve(bc)  # a complex right-hand side, by its two parts
    assert np.iscomplexobj(xc) and _backward(A, xc, bc) < 1e-14


@pytest.mark.parametrize("backend", _backends())
def test_complex_symmetric_factor_solves_to_round_off(hessian, backend):
    n = hessian.shape[0]
    for wz in (1e-6, 1e-2, 1e2):
        A = (hessian.astype(complex) + 1j * wz * sp.identity(n)).tocsc()
        f = fz.factorize_complex(A, backend=backend)
        for b in (_rhs(n, complex_=True), _rhs(n, 2, complex_=True)):
            x = f.solve(b)
            assert x.shape == b.shape and _backward(A, x, b) < 1e-14, wz


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_pardiso_agrees_with_superlu(hessian):
    n = hessian.shape[0]
    A = (hessian + 1e-2 * sp.identity(n)).tocsc()
    b = _rhs(n, 2)
    x0 = fz.factorize_spd(A, backend="superlu").solve(b)
    x1 = fz.factorize_spd(A, backend="pardiso").solve(b)
    assert np.abs(x1 - x0).max() < 1e-10 * np.abs(x0).max()
    C = (hessian.astype(complex) + 1e-2j * sp.identity(n)).tocsc()
    bc = _rhs(n, complex_=True)
    y0 = fz.factorize_complex(C, backend="superlu").solve(bc)
    y1 = fz.factorize_complex(C, backend="pardiso").solve(bc)
    assert np.abs(y1 - y0).max() < 1e-10 * np.abs(y0).max()


def test_auto_selects_by_size_dimension_and_availability(monkeypatch):
    A = sp.identity(10, format="csc") * 2.0
    assert fz.factorize_spd(A).backend == "superlu"  # below PARDISO_MIN_DOF
    assert fz.factorize_complex(A.astype(complex), dimension=3).backend == "superlu"
    monkeypatch.setattr(fz, "PARDISO_MIN_DOF", {2: 50, 3: 5})
    monkeypatch.setattr(fz, "PARDISO_MIN_DOF_COMPLEX", {2: 50, 3: 5})
    expected = "pardiso" if fz.pardiso_available() else "superlu"
    assert fz.factorize_spd(A, dimension=3).backend == expected
    assert fz.factorize_complex(A.astype(complex), dimension=3).backend == expected
    assert fz.factorize_spd(A, dimension=2).backend == "superlu"  # 2D: the larger threshold
    assert fz.factorize_spd(A).backend == "superlu"  # unknown dimension: as 2D
    np.testing.assert_allclose(fz.factorize_spd(A, dimension=3).solve(np.ones(10)), 0.5 * np.ones(10), rtol=1e-15)
    monkeypatch.setattr(fz, "DEFAULT_BACKEND", "superlu")  # the module default (NONAFFINE_FACTORIZATION)
    assert fz.factorize_spd(A, dimension=3).backend == "superlu"
    monkeypatch.setattr(fz, "DEFAULT_BACKEND", "auto")
    monkeypatch.setattr(fz, "_mkl", lambda: None)  # the fallback when absent
    assert fz.factorize_spd(A, dimension=3).backend == "superlu"
    with pytest.raises(SolverError, match="pypardiso"):
        fz.factorize_spd(A, backend="pardiso")
    with pytest.raises(SolverError, match="unknown"):
        fz.factorize_spd(A, backend="cholmod")


def _has_mkl_distribution() -> bool:
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        return any("mkl_rt" in f.name for f in distribution("mkl").files or ())
    except PackageNotFoundError:
        return False


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_cheap_mkl_lookup_finds_the_recursive_searchs_library(monkeypatch):
    """The cheap lookup (the prefixes' lib folders, the mkl distribution's files) finds the
    library the recursive search (pypardiso's) finds, and never runs that search here."""
    import os

    monkeypatch.delenv("PYPARDISO_MKL_RT", raising=False)
    slow = fz._search_mkl_rt()
    assert slow is not None
    monkeypatch.setattr(fz, "_search_mkl_rt", lambda: pytest.fail("recursive search used"))
    fast = fz._find_mkl_rt()
    assert os.path.realpath(fast) == os.path.realpath(slow)


@pytest.mark.skipif(not (fz.pardiso_available() and _has_mkl_distribution()), reason="no pip-installed mkl")
def test_mkl_lookup_outside_the_prefix_reads_the_distribution(monkeypatch, tmp_path):
    """With nothing under the prefixes' lib folders the mkl distribution's file list gives the
    same library; with neither, the recursive search is the fallback."""
    import os
    import sys

    monkeypatch.delenv("PYPARDISO_MKL_RT", raising=False)
    slow = fz._search_mkl_rt()
    monkeypatch.setattr(fz, "find_library", lambda name: None)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path))
    assert os.path.realpath(fz._find_mkl_rt()) == os.path.realpath(slow)
    import importlib.metadata as md

    def absent(name):
        raise md.PackageNotFoundError(name)

    monkeypatch.setattr(md, "distribution", absent)
    monkeypatch.setattr(fz, "_search_mkl_rt", lambda: "fallback")
    assert fz._find_mkl_rt() == "fallback"


@pytest.mark.parametrize("backend", _backends())
def test_a_singular_matrix_raises_the_typed_error(backend):
    """Both backends refuse a singular matrix with SolverError (PARDISO: its zero pivot, or a
    perturbed pivot of the complex LDL^T; SuperLU: "exactly singular"), never a silent answer."""
    A = sp.csc_matrix(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 2.0]]))
    with pytest.raises(SolverError, match="singular"):
        fz.factorize_spd(A, backend=backend)
    with pytest.raises(SolverError, match="singular"):
        fz.factorize_complex(A.astype(complex), backend=backend)


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_auto_falls_back_to_superlu_where_pardiso_refuses(monkeypatch):
    """A floppy H with no shift: PARDISO's Cholesky refuses it; auto then takes SuperLU, whose
    own refusal (exactly singular) is the typed error too."""
    monkeypatch.setattr(fz, "PARDISO_MIN_DOF", {2: 1, 3: 1})
    A = sp.csc_matrix(np.array([[1.0, -1.0], [-1.0, 1.0 + 1e-300]]))
    with pytest.raises(SolverError, match="PARDISO"):
        fz.factorize_spd(A, backend="pardiso")
    with pytest.raises(SolverError, match="SuperLU"):
        fz.factorize_spd(A)  # auto: PARDISO refused, SuperLU tried and refused too
    B = sp.csc_matrix(np.array([[2.0, -1.0], [-1.0, 2.0]]))
    assert fz.factorize_spd(B).backend == "pardiso"


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_pardiso_is_deterministic_and_follows_the_thread_policy(hessian):
    from nonaffine.util import threads

    n = hessian.shape[0]
    A = (hessian + 1e-3 * sp.identity(n)).tocsc()
    C = (hessian.astype(complex) + 1e-3j * sp.identity(n)).tocsc()
    b = _rhs(n, 2)
    try:
        for nt in (1, 2):
            threads.set_blas_threads(nt)
            fs = [fz.factorize_spd(A, backend="pardiso") for _ in range(2)]
            fc = [fz.factorize_complex(C, backend="pardiso") for _ in range(2)]
            assert fs[0].threads == fc[0].threads == nt == threads.threads_for("sparse")
            assert np.array_equal(fs[0].solve(b), fs[1].solve(b))  # bitwise
            assert np.array_equal(fc[0].solve(b), fc[1].solve(b))
    finally:
        threads.set_blas_threads(None)
    assert fz.factorize_spd(A, backend="pardiso").threads == 1  # the default policy
    lib = fz._mkl()
    old = lib.MKL_Set_Num_Threads_Local(3)  # MKL's own setting is restored after every call
    fz.factorize_spd(A, backend="pardiso").solve(b)
    assert lib.MKL_Set_Num_Threads_Local(old) == 3


# --- the routes with PARDISO against SuperLU -------------------------------------------------

OMEGA = np.logspace(-7, 3, 60)


def _route(route, H, drive, omega, dimension, **kw):
    from nonaffine.physics.problem import ResponseProblem, ScalarFriction

    p = ResponseProblem(H=H, f_d=drive.f_d, r_d=drive.r_d, friction=ScalarFriction(1.0), dimension=dimension)
    return route.solve(p, omega, **kw)


def _moduli(U_wd, r_d):
    g = U_wd @ r_d
    g1, g2 = g.real, -g.imag
    return g1 / (g1 * g1 + g2 * g2), g2 / (g1 * g1 + g2 * g2)


def _rel_err(U, U_ref, r_d):
    a1, a2 = _moduli(U, r_d)
    b1, b2 = _moduli(U_ref, r_d)
    return np.maximum(np.abs(a1 / b1 - 1), np.abs(a2 / b2 - 1))


@pytest.fixture(scope="module", params=["fcc", "triangular"])
def network(request):
    """3D: 4x16x4 FCC cells (about 1,500 dof, above auto's 3D threshold); 2D: about 2,000 dof
    (forced, below auto's 2D threshold)."""
    from nonaffine.physics.drive import shear_drive

    if request.param == "fcc":
        net = diluted_fcc(4, 16, 4, 0.65, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    else:
        net = diluted_triangular(32, 32, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    return net, assemble_hessian(net).tocsc(), shear_drive(net), net.dimension


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_krylov_with_pardiso_meets_rtol_and_its_estimate_bounds_the_error(network, rtol):
    """krylov's poles factorised by PARDISO: within rtol of direct (SuperLU, exact) at every
    frequency, the estimate above the error, and the same G', G'' as with SuperLU poles to
    the rtol contract (both within rtol of the truth)."""
    from nonaffine.solvers import direct, krylov

    net, H, drive, d = network
    sel = np.arange(0, OMEGA.size, 4)
    ref = _route(direct, H, drive, OMEGA[sel], d, factorization="superlu")
    assert ref.info.extra["factorization"] == "superlu"
    runs = {}
    for be in ("superlu", "pardiso"):
        r = _route(krylov, H, drive, OMEGA, d, rtol=rtol, factorization=be)
        assert set(r.info.extra["backends"]) == {be}
        err = _rel_err(r.U_wd[sel], ref.U_wd, drive.r_d)
        assert err.max() <= rtol
        assert err.max() <= max(r.info.error_estimate, 1e-10)  # 1e-10: direct's own round-off
        runs[be] = r
    assert _rel_err(runs["pardiso"].U_wd, runs["superlu"].U_wd, drive.r_d).max() <= 2 * rtol
    again = _route(krylov, H, drive, OMEGA, d, rtol=rtol, factorization="pardiso")
    assert np.array_equal(again.U_wd, runs["pardiso"].U_wd)  # deterministic, bitwise


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_direct_with_pardiso_equals_superlu_to_round_off(network):
    """direct's complex factorisations by PARDISO (mtype 6): the same U as SuperLU's to
    round-off, both parts (the split solve included), and a round-off residual."""
    from nonaffine.solvers import direct

    net, H, drive, d = network
    omega = np.logspace(-9, 3, 7)
    a = _route(direct, H, drive, omega, d, factorization="superlu")
    b = _route(direct, H, drive, omega, d, factorization="pardiso")
    assert b.info.extra["factorization"] == "pardiso"
    assert b.info.error_estimate < 1e-12 and a.info.error_estimate < 1e-12
    assert _rel_err(b.U_wd, a.U_wd, drive.r_d).max() < 1e-9
    # node by node where H + i w zeta is well conditioned (at low w the internal floppy parts
    # carry round-off / (w zeta), different for any two factorisations, and G', G'' do not see it)
    well = omega >= 1e-3
    scale = np.abs(a.U_wd[well]).max(axis=1, keepdims=True)
    assert np.all(np.abs(b.U_wd[well] - a.U_wd[well]) < 1e-10 * scale)


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_routes_take_pardiso_by_default_only_where_it_wins(network, monkeypatch):
    """auto: 3D above PARDISO_MIN_DOF[3] -> PARDISO for both routes; 2D below PARDISO_MIN_DOF[2]
    -> SuperLU; and the module default (NONAFFINE_FACTORIZATION) overrides auto."""
    from nonaffine.solvers import direct, krylov

    net, H, drive, d = network
    want = "pardiso" if H.shape[0] >= fz.PARDISO_MIN_DOF[d] else "superlu"
    assert want == ("pardiso" if d == 3 else "superlu")
    k = _route(krylov, H, drive, OMEGA, d, rtol=1e-6)
    assert set(k.info.extra["backends"]) == {want}
    assert _route(direct, H, drive, OMEGA[:2], d).info.extra["factorization"] == want
    monkeypatch.setattr(fz, "DEFAULT_BACKEND", "superlu")
    assert set(_route(krylov, H, drive, OMEGA, d, rtol=1e-6).info.extra["backends"]) == {"superlu"}


# ------------------------------------------------------------------ the bulk protocol's shift
@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_barely_definite_shift_needs_the_pivoted_factor():
    """The bulk protocol's H + n eps ||H|| I of a periodic 3D network (3 floppy translations):
    PARDISO's Cholesky (factorize_spd) stops with a zero pivot at 12,288 dof; the Bunch-Kaufman
    LDL^T of factorize_symmetric solves it to round-off."""
    from test_bulk import periodic_3d

    from nonaffine.solvers import krylov
    from nonaffine.solvers.floppy import roundoff_level

    H = sp.csc_matrix(assemble_hessian(periodic_3d(n=16, amp=0.1)))
    n = H.shape[0]
    A = H + roundoff_level(n) * krylov.gershgorin_bound(H) * sp.identity(n, format="csc")
    with pytest.raises(SolverError, match="zero pivot"):
        fz.factorize_spd(A, backend="pardiso", dimension=3)
    lu = fz.factorize_symmetric(A, dimension=3)
    assert lu.backend == "pardiso"
    b = np.random.default_rng(0).standard_normal((n, 2))
    x = lu.solve(b)
    assert _backward(A, x, b) < 1e-14
    assert (
        fz.factorize_symmetric(sp.csc_matrix(np.diag([1.0, 2.0])), dimension=3).backend == "superlu"
    )  # below the threshold


@pytest.mark.skipif(not fz.pardiso_available(), reason="pypardiso not installed")
def test_bulk_static_part_takes_pardiso_in_3d_and_agrees_with_superlu(monkeypatch):
    """The affine-solvent sweep's static solve u* = H^+ Xi passes the network's dimension: a
    1,536-dof periodic 3D network takes PARDISO (auto), and G(0), G', G'' equal SuperLU's
    within the estimated errors."""
    from test_bulk import periodic_3d

    from nonaffine.api import compute_bulk_spectra

    net = periodic_3d(n=8, amp=0.1)
    w = np.logspace(-4, 2, 7)
    a, _ = compute_bulk_spectra(net, w, solver="krylov")
    monkeypatch.setattr(fz, "DEFAULT_BACKEND", "superlu")
    b, _ = compute_bulk_spectra(net, w, solver="krylov")
    assert a.info.extra["static_factorization"] == "pardiso"
    assert b.info.extra["static_factorization"] == "superlu"
    assert a.G_static < 0.9 * a.G_aff  # non-affine: the static part did something
    assert abs(a.G_static - b.G_static) <= a.info.extra["G_static_error"] + b.info.extra["G_static_error"]
    mag = np.hypot(b.G_storage_w, b.G_loss_w)
    for x, y in ((a.G_storage_w, b.G_storage_w), (a.G_loss_w, b.G_loss_w)):
        assert np.all(np.abs(x - y) <= (a.error_w + b.error_w) * mag)
