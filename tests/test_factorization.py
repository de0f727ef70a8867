"""solvers.factorization: the backend selector, and PARDISO against SuperLU to round-off."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg.norm)

from nonaffine.errors import SolverError
from nonaffine.generators import diluted_triangular
from nonaffine.generators.fcc import diluted_fcc
from nonaffine.hessian import assemble_hessian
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


def test_auto_selects_by_size_and_availability(monkeypatch):
    A = sp.identity(10, format="csc") * 2.0
    assert fz.factorize_spd(A).backend == "superlu"  # below PARDISO_MIN_DOF
    monkeypatch.setattr(fz, "PARDISO_MIN_DOF", 5)
    expected = "pardiso" if fz.pardiso_available() else "superlu"
    assert fz.factorize_spd(A).backend == expected
    assert fz.factorize_complex(A.astype(complex)).backend == "superlu"  # no clear win measured
    np.testing.assert_allclose(fz.factorize_spd(A).solve(np.ones(10)), 0.5 * np.ones(10), rtol=1e-15)
    monkeypatch.setattr(fz, "pardiso_available", lambda: False)  # the fallback when absent
    assert fz.factorize_spd(A).backend == "superlu"
    with pytest.raises(SolverError, match="pypardiso"):
        fz.factorize_spd(A, backend="pardiso")
    with pytest.raises(SolverError, match="unknown"):
        fz.factorize_spd(A, backend="cholmod")
