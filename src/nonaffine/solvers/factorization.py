"""Sparse factorisations with a backend selector: SuperLU (scipy, always) or MKL PARDISO.

3D fibre networks fill in far more than 2D ones, and SuperLU has no nested-dissection ordering;
PARDISO (MKL's ``mkl_rt``, which the optional extra ``nonaffine[pardiso]`` installs with
pypardiso) orders by METIS nested dissection. docs/solvers.md ("Factorisations") has the
measurements (benchmarks/bench_factorization.py) behind :data:`PARDISO_MIN_DOF`.

- :func:`factorize_spd` (real symmetric positive definite, the krylov route's poles H + s I):
  SuperLU in symmetric mode (MMD on A^T + A, diagonal pivots), or PARDISO mtype 2 (Cholesky).
- :func:`factorize_complex` (complex symmetric, the direct route's H + i w zeta I): SuperLU the
  same way, or PARDISO mtype 6 (complex symmetric, LDL^T). pypardiso's wrapper accepts float64
  only, so this module calls ``pardiso`` in ``mkl_rt`` itself (ctypes; pypardiso is what finds
  and installs the library), which also avoids pypardiso's O(nnz) matrix comparison per solve.
- :func:`factorize_symmetric` (real symmetric, barely definite: the bulk protocol's H + n eps
  ||H|| I, whose floppy directions make the pivots of a Cholesky break down at some sizes):
  SuperLU as for SPD, or PARDISO mtype -2 (LDL^T with Bunch-Kaufman pivoting).

PARDISO settings (iparm, 1-based as in MKL's manual): 2 = 2 (METIS, sequential: deterministic),
10 = 13 (pivots below 1e-13 ||A|| perturbed), 11 = 13 = 0 (no scaling or matching: for complex
symmetric matrices with positive definite real and imaginary parts elimination without
pivoting is stable, as in solvers.direct), 27 = 1 (matrix checker), 35 = 1 (zero-based).
A factorisation with perturbed pivots (iparm 14 > 0) or any PARDISO error is refused with
:class:`~nonaffine.errors.SolverError` (singular or nearly singular), as is SuperLU's "exactly
singular"; ``backend="auto"`` then retries with SuperLU, which is what the routes did before
this module (SuperLU's LU of a barely definite shift, n eps lambda_max, proceeds where a
Cholesky may break down), and reports which backend served (``factor.backend``).

Threads: PARDISO runs with the "sparse" stage's BLAS threads (:func:`nonaffine.util.threads.threads_for`,
one by default), set per call through ``mkl_set_num_threads_local`` and restored after; with one
thread its results are bitwise reproducible (tests/test_factorization.py).

``backend="auto"`` takes PARDISO when it is available and the matrix has at least
PARDISO_MIN_DOF[d] (SPD) or PARDISO_MIN_DOF_COMPLEX[d] (complex) rows, d the network's
dimension (``dimension``; None: 2), else SuperLU;
``"superlu"`` or ``"pardiso"`` force one (``"pardiso"`` without the library raises SolverError).
:data:`DEFAULT_BACKEND` (environment ``NONAFFINE_FACTORIZATION``, read at import) is what the
routes pass. Every factor answers ``solve(b)`` for b of shape (n,) or (n, k), real or complex,
and says its ``backend``.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import sys
from ctypes.util import find_library

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError

BACKENDS = ("auto", "superlu", "pardiso")

PARDISO_MIN_DOF = {2: 10000, 3: 1000}
"""auto, SPD: PARDISO from this many rows on, by the network's dimension (docs/solvers.md,
"Factorisations": in 3D it wins from about 650 dof (SPD) and 1,500 (complex), in 2D from about
10,000); an unknown
dimension takes the 2D (larger) threshold."""

PARDISO_MIN_DOF_COMPLEX = {2: 10000, 3: 1000}
"""auto, complex symmetric: PARDISO (mtype 6) from this many rows on, by dimension."""

DEFAULT_BACKEND = os.environ.get("NONAFFINE_FACTORIZATION", "auto").strip().lower() or "auto"
"""The backend the routes ask for: "auto" unless NONAFFINE_FACTORIZATION says otherwise."""

_ERRORS = {
    -1: "input inconsistent",
    -2: "not enough memory",
    -3: "reordering problem",
    -4: "zero pivot (the matrix is singular or not positive definite)",
    -5: "unclassified internal error",
    -6: "reordering failed",
    -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow",
    -9: "not enough memory for out-of-core",
    -10: "cannot open out-of-core files",
    -11: "out-of-core read/write error",
}


def _find_mkl_rt() -> str | None:
    """The path of MKL's ``mkl_rt``, looked for as pypardiso does (PYPARDISO_MKL_RT, the loader's
    search, the shortest match of ``[Ll]ib*/**/*mkl_rt*`` under the prefixes) but cheaply: first
    the prefixes' own lib folders (where the ``mkl`` wheel puts it) and the ``mkl``
    distribution's file list, and only then the recursive search (:func:`_search_mkl_rt`; 0.9 s
    once per process here, in site-packages' thousands of files)."""
    path = os.environ.get("PYPARDISO_MKL_RT") or find_library("mkl_rt") or find_library("mkl_rt.1")
    if path:
        return path
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        # top-level lib folders: their matches are the shortest the recursive search can find
        # unless a deeper one has a shorter name; the test compares both on this machine
        found = sorted(glob.glob(f"{prefix}/[Ll]ib*/*mkl_rt*"), key=len)
        if found:
            return found[0]
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        files = [f for f in (distribution("mkl").files or ()) if "mkl_rt" in f.name]
        found = sorted((os.path.normpath(str(f.locate())) for f in files), key=len)
        found = [f for f in found if os.path.exists(f)]
        if found:
            return found[0]
    except PackageNotFoundError:
        pass
    return _search_mkl_rt()


def _search_mkl_rt() -> str | None:
    """The recursive search (pypardiso's fallback): the shortest ``[Ll]ib*/**/*mkl_rt*`` path
    under sys.prefix, then sys.base_prefix."""
    for prefix in (sys.prefix, sys.base_prefix):
        found = sorted(glob.glob(f"{prefix}/[Ll]ib*/**/*mkl_rt*", recursive=True), key=len)
        if found:
            return found[0]
    return None


@functools.lru_cache(maxsize=1)
def _mkl():
    """mkl_rt with ``pardiso`` typed, or None when pypardiso / MKL is not installed.

    pypardiso (the extra that installs mkl_rt) is looked up, not imported: its import makes a
    solver, which searches site-packages recursively for mkl_rt (0.6 s)."""
    import importlib.util

    if importlib.util.find_spec("pypardiso") is None:
        return None
    path = _find_mkl_rt()
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(path)
    except OSError:
        return None
    p_i32 = ctypes.POINTER(ctypes.c_int32)
    lib.pardiso.argtypes = [
        ctypes.c_void_p,
        p_i32,
        p_i32,
        p_i32,
        p_i32,
        p_i32,
        ctypes.c_void_p,
        p_i32,
        p_i32,
        p_i32,
        p_i32,
        p_i32,
        p_i32,
        ctypes.c_void_p,
        ctypes.c_void_p,
        p_i32,
    ]
    lib.pardiso.restype = None
    lib.MKL_Set_Num_Threads_Local.argtypes = [ctypes.c_int]
    lib.MKL_Set_Num_Threads_Local.restype = ctypes.c_int
    return lib


def pardiso_available() -> bool:
    return _mkl() is not None


def _csr_upper(A, dtype):
    """The upper triangle of A in CSR with every diagonal entry stored (PARDISO needs them for
    symmetric types), sorted, 32-bit indices."""
    A = sp.coo_matrix(A, dtype=dtype)
    n = A.shape[0]
    up = A.row <= A.col
    d = np.arange(n)
    M = sp.coo_matrix(
        (
            np.concatenate([A.data[up], np.zeros(n, dtype)]),
            (np.concatenate([A.row[up], d]), np.concatenate([A.col[up], d])),
        ),
        shape=A.shape,
    ).tocsr()
    M.sum_duplicates()
    M.sort_indices()
    return M


class _SuperLU:
    backend = "superlu"

    def __init__(self, A, dtype):
        self.dtype = dtype
        try:
            self._lu = spla.splu(
                sp.csc_matrix(A, dtype=dtype),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True),
            )
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise SolverError(f"SuperLU: {exc} (the matrix is singular)") from None
        self.memory = None

    def solve(self, b):
        b = np.asarray(b)
        if np.iscomplexobj(b) and self.dtype is float:
            return self._lu.solve(np.ascontiguousarray(b.real)) + 1j * self._lu.solve(np.ascontiguousarray(b.imag))
        return self._lu.solve(np.asarray(b, dtype=self.dtype))


class _Pardiso:
    """One PARDISO handle (its own ``pt``) holding the factor of one symmetric matrix."""

    backend = "pardiso"

    def __init__(self, A, mtype: int, threads: int):
        self._lib = _mkl()
        self.mtype = mtype
        self.dtype = complex if mtype == 6 else float
        self.threads = int(threads)
        M = _csr_upper(A, self.dtype)
        self.n = M.shape[0]
        self._a = M.data
        self._ia = M.indptr.astype(np.int32)
        self._ja = M.indices.astype(np.int32)
        self._pt = np.zeros(64, np.int64)
        self.iparm = np.zeros(64, np.int32)
        for i, v in {1: 1, 2: 2, 8: 0, 10: 13, 11: 0, 13: 0, 18: -1, 21: 1, 27: 1, 35: 1}.items():
            self.iparm[i - 1] = v  # 1-based, as MKL's manual numbers them
        self._alive = False
        self._call(12, np.zeros((self.n, 1), self.dtype))
        self._alive = True
        perturbed = int(self.iparm[13])
        if perturbed:
            self.free()
            raise SolverError(f"PARDISO: {perturbed} perturbed pivots (the matrix is singular or nearly so)")
        self.memory = 1024 * int(max(self.iparm[14], self.iparm[15] + self.iparm[16]))  # bytes
        self.fill = int(self.iparm[17])

    def _call(self, phase: int, b):
        lib = self._lib
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.c_int32
        p_i32 = ctypes.POINTER(ctypes.c_int32)
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        old = lib.MKL_Set_Num_Threads_Local(self.threads)
        try:
            lib.pardiso(
                self._pt.ctypes.data,
                ctypes.byref(i32(1)),
                ctypes.byref(i32(1)),
                ctypes.byref(i32(self.mtype)),
                ctypes.byref(i32(phase)),
                ctypes.byref(i32(self.n)),
                self._a.ctypes.data,
                self._ia.ctypes.data_as(p_i32),
                self._ja.ctypes.data_as(p_i32),
                None,
                ctypes.byref(i32(nrhs)),
                self.iparm.ctypes.data_as(p_i32),
                ctypes.byref(i32(0)),
                b.ctypes.data,
                x.ctypes.data,
                ctypes.byref(err),
            )
        finally:
            lib.MKL_Set_Num_Threads_Local(old)
        if err.value != 0:
            if phase != -1:
                self.free()
            raise SolverError(f"PARDISO error {err.value}: {_ERRORS.get(err.value, 'unknown')}")
        return x

    def solve(self, b):
        b = np.asarray(b)
        if self.dtype is float and np.iscomplexobj(b):
            return self.solve(b.real) + 1j * self.solve(b.imag)
        if not self._alive:
            raise SolverError("PARDISO factor already freed")
        if b.shape[0] != self.n or b.ndim > 2:
            raise ValueError(f"right-hand side of shape {b.shape} for a matrix of {self.n} rows")
        return np.ascontiguousarray(self._call(33, np.asfortranarray(b, dtype=self.dtype)))

    def free(self):
        """Release PARDISO's memory for this factor (also done when it is garbage-collected)."""
        if self._alive or self._pt.any():
            self._alive = False
            try:
                self._call(-1, np.zeros((self.n, 1), self.dtype))
            except SolverError:
                pass

    def __del__(self):
        try:
            self.free()
        except Exception:  # interpreter shutdown
            pass


def _choose(backend: str, n: int, n_min: int) -> str:
    """The backend to use for an n x n matrix (auto: PARDISO from n_min rows on)."""
    backend = (backend or "auto").lower()
    if backend not in BACKENDS:
        raise SolverError(f"unknown factorisation backend {backend!r} ({', '.join(BACKENDS)})")
    if backend == "pardiso" and not pardiso_available():
        raise SolverError("factorisation backend 'pardiso' needs pypardiso (pip install 'nonaffine[pardiso]')")
    if backend == "auto":
        return "pardiso" if n >= n_min and pardiso_available() else "superlu"
    return backend


def _threads() -> int:
    from ..util.threads import threads_for

    return threads_for("sparse")


def _factor(A, backend, thresholds, dimension, mtype, dtype):
    backend = DEFAULT_BACKEND if backend is None else backend
    chosen = _choose(backend, A.shape[0], thresholds[3 if dimension == 3 else 2])
    if chosen == "pardiso":
        try:
            return _Pardiso(A, mtype, _threads())
        except SolverError:
            if (backend or "auto").lower() != "auto":
                raise
    return _SuperLU(A, dtype)


def factorize_spd(A, *, backend: str | None = None, dimension: int | None = None):
    """Factor the real symmetric positive definite A (n, n), sparse.

    ``backend``: "auto", "superlu" or "pardiso" (None: :data:`DEFAULT_BACKEND`); ``dimension``:
    the network's (2 or 3, None: 2), which sets auto's threshold. Returns an object with
    ``solve(b)`` (b (n,) or (n, k), real or complex) and ``backend``. SolverError if A is
    singular (with "auto", a PARDISO refusal falls back to SuperLU first)."""
    return _factor(A, backend, PARDISO_MIN_DOF, dimension, 2, float)


def factorize_complex(A, *, backend: str | None = None, dimension: int | None = None):
    """Factor the complex symmetric A (n, n) (H + i w zeta I); as :func:`factorize_spd`."""
    return _factor(A, backend, PARDISO_MIN_DOF_COMPLEX, dimension, 6, complex)


def factorize_symmetric(A, *, backend: str | None = None, dimension: int | None = None):
    """Factor the real symmetric A (n, n), positive definite only barely (a floppy H shifted by
    n eps ||H||, as :func:`nonaffine.physics.bulk.pseudo_solve_sparse` does) or indefinite.

    PARDISO mtype -2 (Bunch-Kaufman LDL^T) instead of the Cholesky of :func:`factorize_spd`:
    on such a shift the Cholesky stopped with a zero pivot (error -4) on a 12,288-dof periodic
    3D network where the LDL^T factor solved to a backward error of 9e-16 (docs/solvers.md,
    "Factorisations"). Thresholds, fallback and refusals as :func:`factorize_spd`."""
    return _factor(A, backend, PARDISO_MIN_DOF, dimension, -2, float)
