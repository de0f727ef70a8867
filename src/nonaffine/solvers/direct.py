"""The direct route: one sparse LU factorisation of (H + i w zeta I) per frequency (the baseline).

Memory is proportional to the nonzeros of the factors, never (2N)^2.

Small parts without cancellation (``split=True``, the default). The complex solve U = A^-1 f,
A = H + i w zeta, gives each part to eps |U|, so the in-phase part at high w (Re U / |U| ~
lambda / w zeta) and the out-of-phase part at low w (~ w zeta / lambda) lose digits. With the
same factors a second solve (only where one part is below SPLIT_BELOW of the other) gives

    y = Re A^-1 conj(U) = (H^2 + (w zeta)^2)^-1 f,

and exactly U'' = -Im U = w zeta y (the small part at low w) and Re U = H y (at high w, from
H U'' = w zeta U'). Both are then accurate relative to their own size.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from tqdm.auto import tqdm

from ..util.threads import in_stage
from . import factorization as fz
from .base import Response, SolveInfo, check_rtol, scalar_drag

SPLIT_BELOW = 1e-6  # recompute a part of U smaller than this fraction of the other (split=True)


def factorize(A):
    """Sparse LU of the complex symmetric A = H + i w zeta I.

    A has a positive semi-definite real part and a positive definite imaginary part; for complex
    symmetric matrices with positive definite real and imaginary parts elimination without
    pivoting is stable (N. J. Higham, Math. Comp. 67, 1591 (1998)), and the residual checked
    below and the stability tests confirm it here. So: SuperLU in symmetric mode (diagonal
    pivots) with a minimum-degree ordering of A^T + A, measured 2.7 times faster than COLAMD on
    a 25,000-node network (0.91 s against 2.6-3.1 s for one factorisation). This is the
    SuperLU backend of :func:`.factorization.factorize_complex`, which the route calls (PARDISO
    mtype 6 where it is installed and wins: 3D from 1,000 dof, 2D from 10,000).
    """
    return spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))


@in_stage("sparse")
def solve(
    problem,
    omega_w,
    *,
    rtol: float | None = None,
    progress: bool = False,
    basis=None,
    split: bool = True,
    factorization: str | None = None,
) -> Response:
    """U_wd of ``problem`` (scalar friction) by one sparse LU per frequency (``basis``: unused,
    the route keeps nothing reusable). ``split`` as in :func:`solve_arrays`, judged on the
    compliance f . U (as every caller did before the problem value existed: judging on the
    read-out r instead changes the last digits where r is not proportional to f, an unbalanced
    drive with n_top != n_bottom). The affine-solvent problem is judged on its read-out u*, the
    number its G* is made of (nonaffine.physics.bulk)."""
    drag = scalar_drag(problem, "direct")
    U_wd, info = solve_arrays(
        problem.H,
        problem.f_d,
        omega_w,
        drag=drag,
        rtol=rtol,
        progress=progress,
        split=split,
        read_d=problem.r_d if problem.protocol == "affine-solvent" else None,
        factorization=factorization,
        dimension=problem.dimension,
    )
    return Response(U_wd=U_wd, info=info, basis=None)


def solve_arrays(
    H,
    f_d,
    omega_w,
    *,
    drag: float,
    rtol: float | None = None,
    progress: bool = False,
    split: bool = True,
    read_d=None,
    factorization: str | None = None,
    dimension: int | None = None,
):
    """U_wd by sparse solves, on loose arrays. Returns (U_wd, SolveInfo).

    ``rtol``: exact up to round-off; a RuntimeWarning if the residual is above it.

    ``split``: compute the small part of U (see the module docstring) by a second solve;
    which part is small is judged from the read-out ``read_d`` (default f) of U.

    ``factorization``: "auto", "superlu", "pardiso" or None (the module default,
    :data:`.factorization.DEFAULT_BACKEND`); ``dimension`` (2, 3 or None) sets auto's size
    threshold. ``info.extra["factorization"]`` says which backend served.
    """
    t0 = time.perf_counter()
    H = sp.csc_matrix(H, dtype=complex)
    n = H.shape[0]
    eye = sp.identity(n, dtype=complex, format="csc")
    omega_w = np.asarray(omega_w, float)
    U_wd = np.empty((omega_w.size, n), complex)
    f = np.asarray(f_d, complex)
    worst = 0.0
    backends = set()
    nf = np.linalg.norm(f) or 1.0
    for w, omega in enumerate(tqdm(omega_w, desc="direct solves", unit="freq", disable=not progress)):
        A = (H + (1j * omega * drag) * eye).tocsc()
        lu = fz.factorize_complex(A, backend=factorization, dimension=dimension)
        backends.add(lu.backend)
        U = lu.solve(f)
        if split:
            U = _split_parts(H, lu, U, omega * drag, f if read_d is None else read_d)
        U_wd[w] = U
        worst = max(worst, float(np.linalg.norm(A @ U_wd[w] - f) / nf))
    info = SolveInfo(
        solver="direct",
        error_estimate=worst,
        n_factorizations=omega_w.size,
        seconds=time.perf_counter() - t0,
        extra=dict(factorization=", ".join(sorted(backends))),
    )
    return U_wd, check_rtol(info, rtol)


def _split_parts(H, lu, U, wz, r_d):
    """U with the part that is below SPLIT_BELOW of the other (judged on the read-out r . U)
    recomputed from y = (H^2 + wz^2)^-1 f: -Im U = wz y, or Re U = H y.

    Only there: elsewhere the plain solve already gives both parts of the read-out to 1e-10 and
    keeps each node's own accuracy, which H y (a sum over neighbours) does not for the nodes deep
    inside the network at high w."""
    g = r_d @ U
    small_real = abs(g.real) < SPLIT_BELOW * abs(g.imag)
    small_imag = abs(g.imag) < SPLIT_BELOW * abs(g.real)
    if not (small_real or small_imag):
        return U
    y = lu.solve(np.conj(U)).real  # (H^2 + wz^2)^-1 f, real up to round-off
    if small_real:
        return (H @ y).real + 1j * U.imag
    return U.real - 1j * wz * y
