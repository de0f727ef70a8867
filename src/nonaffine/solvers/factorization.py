"""Sparse factorisations with a backend selector: SuperLU (scipy, always) or MKL PARDISO.

3D fibre networks fill in far more than 2D ones, and SuperLU has no nested-dissection ordering;
PARDISO (through ``pypardiso``, the optional extra ``nonaffine[pardiso]``) orders by METIS
nested dissection. docs/solvers.md ("Factorisations") has the measurements
(benchmarks/bench_factorization.py) behind :data:`PARDISO_MIN_DOF`.

- :func:`factorize_spd` (real symmetric positive definite, the krylov route's H + s I):
  SuperLU exactly as ``solvers.krylov.factorize_spd`` (symmetric mode, MMD on A^T + A, diagonal
  pivots), or PARDISO mtype 2 (real SPD, Cholesky) from the upper triangle.
- :func:`factorize_complex` (complex symmetric, the direct route's H + i w zeta I): SuperLU
  exactly as ``solvers.direct.factorize``, or, since pypardiso takes float64 only, PARDISO
  mtype 11 on the equivalent real system of twice the size,
  [[Re A, -Im A], [Im A, Re A]] [Re x; Im x] = [Re b; Im b].

``backend="auto"`` takes PARDISO for an SPD matrix when it is importable and the matrix has at
least PARDISO_MIN_DOF rows, else SuperLU; for a complex matrix SuperLU (no clear win measured); ``"superlu"`` or ``"pardiso"`` force one (``"pardiso"``
without the package raises SolverError). Every factor answers ``solve(b)`` for b of shape (n,)
or (n, k) and says its ``backend``; tests/test_factorization.py checks both against each other
to round-off. PARDISO here runs with MKL's threads (MKL_NUM_THREADS); SuperLU with none.
"""

from __future__ import annotations

import glob
import os
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError

PARDISO_MIN_DOF = 3000
"""auto, SPD: PARDISO from this many rows on (measured against SuperLU: FCC 1.8x faster at
1,536 dof, 3.4x at 5,184, 7.8x at 12,288, with 2-3x less memory; triangular 1.0x at 6,270,
2.3x at 49,874: docs/solvers.md). Complex matrices: auto is always SuperLU (PARDISO's real 2N
system measured 0.4-0.8x SuperLU's speed except 1.3x at 12,288 dof of FCC)."""

def pardiso_available() -> bool:
    try:
        import pypardiso  # noqa: F401
    except ImportError:
        return False
    return True


def _pardiso_solver(mtype: int):
    """A fresh PARDISO handle. pypardiso searches sys.prefix for mkl_rt on every handle (about
    2 s here); the first path found is kept in PYPARDISO_MKL_RT (its documented override)."""
    import pypardiso

    if "PYPARDISO_MKL_RT" not in os.environ:
        found = sorted(glob.glob(f"{sys.prefix}/[Ll]ib*/**/*mkl_rt*", recursive=True), key=len)
        if found:
            os.environ["PYPARDISO_MKL_RT"] = found[0]
    ps = pypardiso.PyPardisoSolver(mtype=mtype)
    return ps


class _SuperLU:
    backend = "superlu"

    def __init__(self, A, dtype):
        self.dtype = dtype
        self._lu = spla.splu(sp.csc_matrix(A, dtype=dtype), permc_spec="MMD_AT_PLUS_A",
                             diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))

    def solve(self, b):
        b = np.asarray(b)
        if np.iscomplexobj(b) and self.dtype is float:
            return self._lu.solve(np.ascontiguousarray(b.real)) + 1j * self._lu.solve(np.ascontiguousarray(b.imag))
        return self._lu.solve(np.asarray(b, dtype=self.dtype))


class _PardisoSPD:
    backend = "pardiso"

    def __init__(self, A):
        self._A = sp.triu(sp.csr_matrix(A, dtype=float), format="csr")
        self._A.sort_indices()
        self._ps = _pardiso_solver(2)
        self._ps.factorize(self._A)
        self.n = A.shape[0]

    def solve(self, b):
        b = np.asarray(b)
        if np.iscomplexobj(b):
            return self.solve(b.real) + 1j * self.solve(b.imag)
        return self._ps.solve(self._A, np.ascontiguousarray(b, dtype=float))

    def __del__(self):
        try:
            self._ps.free_memory(everything=True)
        except Exception:  # interpreter shutdown
            pass


class _PardisoComplex:
    backend = "pardiso"

    def __init__(self, A):
        A = sp.csr_matrix(A, dtype=complex)
        self.n = A.shape[0]
        re, im = A.real, A.imag
        self._R = sp.bmat([[re, -im], [im, re]], format="csr")
        self._R.sort_indices()
        self._ps = _pardiso_solver(11)
        self._ps.factorize(self._R)

    def solve(self, b):
        b = np.asarray(b, dtype=complex)
        rhs = np.concatenate([b.real, b.imag], axis=0)
        x = self._ps.solve(self._R, np.ascontiguousarray(rhs))
        return x[: self.n] + 1j * x[self.n:]

    def __del__(self):
        try:
            self._ps.free_memory(everything=True)
        except Exception:  # interpreter shutdown
            pass


def _choose(backend: str, n: int, n_min: int | None) -> str:
    """The backend to use; ``n_min`` None: auto never picks PARDISO."""
    if backend not in ("auto", "superlu", "pardiso"):
        raise SolverError(f"unknown factorisation backend {backend!r} (auto, superlu, pardiso)")
    if backend == "pardiso" and not pardiso_available():
        raise SolverError("factorisation backend 'pardiso' needs pypardiso (pip install 'nonaffine[pardiso]')")
    if backend == "auto":
        return "pardiso" if n_min is not None and n >= n_min and pardiso_available() else "superlu"
    return backend


def factorize_spd(A, *, backend: str = "auto"):
    """Factor the real SPD matrix A (n, n); returns an object with ``solve(b)``, ``backend``."""
    if _choose(backend, A.shape[0], PARDISO_MIN_DOF) == "pardiso":
        return _PardisoSPD(A)
    return _SuperLU(A, float)


def factorize_complex(A, *, backend: str = "auto"):
    """Factor the complex symmetric A (n, n) (H + i w zeta I); ``solve(b)``, ``backend``."""
    if _choose(backend, A.shape[0], None) == "pardiso":
        return _PardisoComplex(A)
    return _SuperLU(A, complex)
