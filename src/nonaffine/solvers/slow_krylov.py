"""The block Krylov kernel of :func:`.partial.slowest_modes`: the k smallest eigenpairs of H on
the complement of its floppy space, from the Krylov space of the shift-inverted operator, by
Rayleigh-Ritz with H (:func:`block_krylov_slowest`), and the residual norms of its pairs.

Two kernels (``one_pass``): every s-step group of blocks orthogonalised against the basis twice
(block classical Gram-Schmidt; the reference, as before issue 24), or once when the group's
measured coefficients against the basis and its Gram matrix's distance from I are within
``ONE_PASS_MAX`` (then a second pass only repeats round-off: docs/solvers.md, "The member
analysis, issue 24"). Dense linear algebra on the caller's H and solve; nothing here knows
about networks.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from ..errors import SolverError
from .orthogonal import cholesky_qr as _cholesky_qr
from .orthogonal import qr_keep as _qr_keep

DEFAULT_STEPS = 8  # at most this many blocks made per Gram-Schmidt against the basis, while
GROWTH_MAX = 1e-5  # the bound on a basis component they can have grown stays below this
# (block_krylov_slowest; on the L = 256 member 3-6 blocks per group, mostly 3: 8 blocks in every
# group, without the bound, did not converge in 1,800 vectors)
DEFAULT_BLOCK = 8  # solves per block (measured at 50,000 dof: 6 ms per column at 8, 16 ms alone;
# larger blocks need a larger basis: 200 modes took 1,128 vectors at 24, 1,008 at 8)
ONE_PASS_MAX = GROWTH_MAX  # a group measured this close to orthonormal against the basis and
# itself is orthogonalised once (one pass of a nearly orthonormal [V, X] leaves V^T X at eps)
CHECK_GROWTH = 1.03  # check the Ritz pairs each time the basis has grown by 3 % (cheap: see
# block_krylov_slowest; at 15 % with full checks the basis overshot and two full checks of
# 300 pairs at 64,618 dof cost as much as the Gram-Schmidt)
PRECHECK = 16  # the slowest-converging wanted pairs (the highest) tested first


def block_krylov_slowest(
    H,
    solve,
    k: int,
    F,
    *,
    res_tol: float,
    block: int = DEFAULT_BLOCK,
    steps: int = DEFAULT_STEPS,
    solve_norm: float | None = None,
    seed: int = 1,
    max_dim: int | None = None,
    progress: bool = False,
    with_hx: bool = False,
    one_pass: float | None = None,
):
    """The k smallest eigenpairs of H on the complement of the floppy space F, from the block
    Krylov space of the shift-inverted operator ``solve`` = (H - sigma)^-1, by Rayleigh-Ritz
    with H itself. Returns (theta (k,), X (n, k), residual norms (k,), basis size).

    No restarts: the basis grows by blocks of ``block`` solves (one multi-column triangular
    solve each, 2.5x cheaper per column than one at a time), kept orthonormal by block
    Gram-Schmidt twice (matrix products, not ARPACK's vector-by-vector restarts, which took 80 %
    of its 140 s for 200 modes at 50,000 dof), and T = V^T H V is grown with it.

    s-step grouping (``steps`` = s): s blocks are made in a row, each from the one before by a
    solve and a local orthogonalisation against the two blocks before it only (the three-term
    recurrence of block Lanczos, exact for a symmetric operator), and the group of s x block
    columns is then orthogonalised against the whole basis at once, twice. The space is the
    same block Krylov space as with s = 1 (every solve still acts on the newest ``block``
    directions), and the Gram-Schmidt and T are matrix products with s x block columns instead
    of block (BLAS at 8 columns: 9 Gflop/s, at 32: 19, measured at 62,862 dof). A larger
    ``block`` instead would build a different, slower-converging space (block 24: 816 vectors
    for 300 modes against 648). Without the Gram-Schmidt, a component along the basis (round-off
    at first; the floppy and converged directions, which the solves amplify most) can grow by
    ||solve|| / s_min(R) per solve, R the new directions' triangle of the local QR; the group
    ends before eps times the product of these factors could exceed ``GROWTH_MAX``.
    ``solve_norm`` is an upper bound of ||solve|| (1 / -sigma for H >= 0); without it, one block
    per group. ``steps`` caps the blocks per group.

    ``one_pass`` (None: the reference, two passes for every group): a group whose coefficients
    C = V^T X against the basis and whose Gram matrix's distance from I are all at most
    ``one_pass`` is orthogonalised once, X - V C, then Cholesky QR. With [V, X] that close to
    orthonormal one classical pass leaves V^T X at (I - V^T V) C + O(eps) = O(eps), what the
    second pass would leave; the measurement is the first pass's own product, so the group costs
    two products with the basis instead of four. On the L = 256 fibre member (4^6, 37,428 dof)
    the groups end with components of 1e-8 to 1e-6 along the basis (one of 18 groups: 3e-2),
    17 of 18 take the one pass, and the basis, the residuals and the eigenvalues (to 7e-11
    relative) are the reference's (tests/test_partial_one_pass.py).

    From 2k vectors on, each time the basis has grown by 3 %, the lowest k Ritz pairs are
    checked: done when every residual ||H x - theta x|| is at most ``res_tol``. A check first
    forms the highest ``PRECHECK`` wanted pairs only (they converge last) and all k only when
    these pass; residuals use the sparse H (H x, not (H V) y: n m k flops saved). Memory: the
    basis, 2N x max_dim (max_dim = 6k by default; pages are touched as it grows). ``with_hx``: also H X
    (n, k), the product the last check made, as a fifth item.
    """
    n = H.shape[0]
    n_free = n - F.shape[1]
    max_dim = min(n_free, max(6 * k, k + 20 * block)) if max_dim is None else min(max_dim, n_free)
    s_max = max(int(steps), 1) if solve_norm is not None else 1
    group = block * s_max
    cap = max_dim + group  # allocated once: growing by copies cost 10 % of the run
    # H V is not kept: T's new columns need only H times the new block (a fresh (n, cap) array
    # costs its first touch, 0.6 s for 200 MB here with numpy's huge-page advice)
    V = np.empty((n, cap), order="F")
    T = np.empty((cap, cap))
    m = 0

    def deflate(X):
        return X - F @ (F.T @ X) if F.shape[1] else X

    def add(X, measured=False):
        """Append X's new directions, orthogonalised against V and F; returns them. Twice
        (block classical Gram-Schmidt), or once for a ``measured`` group (locally orthonormal
        blocks, ``one_pass``) whose coefficients against V and whose Gram matrix's distance
        from I are at most ``one_pass``: one pass of a nearly orthonormal [V, X] leaves
        V^T X at round-off (eps (1 + ||C||)), as the second pass would."""
        nonlocal m
        norm0 = max(float(np.linalg.norm(X, axis=0).max()), np.finfo(float).tiny)
        X = deflate(X)  # in each pass: round-off must not bring floppy directions back
        C = V[:, :m].T @ X if m else np.zeros((0, X.shape[1]))
        if measured and one_pass is not None:
            W = X.T @ X
            W[np.diag_indices_from(W)] -= 1.0
            if max(float(np.abs(C).max(initial=0.0)), float(np.abs(W).max(initial=0.0))) <= one_pass:
                X -= V[:, :m] @ C
                return store(_cholesky_qr(X))
        for again in (False, True):
            if again:
                X = deflate(X)
                C = V[:, :m].T @ X
            if m:
                X -= V[:, :m] @ C
            # the first pass may leave nearly dependent columns: a rank-revealing Householder
            # QR drops them; after it the block is orthonormal but for the round-off the
            # second pass removes, and a Cholesky QR suffices (4x cheaper at 32 columns)
            X = _cholesky_qr(X) if again else _qr_keep(X, 1e-10 * norm0)
        return store(X)

    def store(X):
        """X appended to V (as far as max_dim allows), T grown by V^T H X; returns X."""
        nonlocal m
        b = min(X.shape[1], max_dim - m)
        X = X[:, :b]
        V[:, m : m + b] = X
        T[: m + b, m : m + b] = V[:, : m + b].T @ (H @ X)
        T[m : m + b, :m] = T[:m, m : m + b].T
        m += b
        return X

    def local(Y, blocks):
        """Y orthogonalised against the given orthonormal blocks (twice) and itself, and the
        factor by which this step can have grown a component along the basis: ||solve|| over
        the smallest singular value of the new directions' R."""
        W = np.column_stack(blocks)
        norm0 = max(float(np.linalg.norm(Y, axis=0).max()), np.finfo(float).tiny)
        for _ in range(2):
            Y -= W @ (W.T @ Y)
        Q, R = _qr_keep(Y, 1e-10 * norm0, with_r=True)
        s_min = np.linalg.svd(R, compute_uv=False).min() if R.size else 0.0
        return Q, (solve_norm / s_min if s_min > 0 else np.inf)

    X = add(np.random.default_rng(seed).standard_normal((n, min(block, n_free))))
    prev = X[:, :0]
    next_check = min(max(2 * k, k + 2 * block), max_dim)
    # the basis typically ends near 2.2k vectors: the bar's total is a guess, its count is exact
    bar = tqdm(total=min(5 * k, max_dim), desc=f"{k} slowest modes: Krylov basis", unit="vec", disable=not progress)
    while True:
        made, Q, P, growth, factor = [], X, prev, np.finfo(float).eps, np.inf
        for _ in range(s_max if m + group <= max_dim else 1):
            Y = solve(np.asfortranarray(Q))
            if s_max > 1:  # the next solve needs orthonormal directions: three-term, locally
                Y, factor = local(deflate(Y), [Q, P])
                growth *= factor
            if Y.shape[1]:
                made.append(Y)
            # without a Gram-Schmidt against the basis, a component along it (round-off at
            # first, the converged and floppy directions the solves amplify most) grows by
            # ``factor`` per solve: stop the group before it could exceed GROWTH_MAX
            if Y.shape[1] == 0 or solve_norm is None or growth * factor > GROWTH_MAX:
                break
            P, Q = Q, Y
        X = add(np.column_stack(made), measured=s_max > 1) if made else X[:, :0]
        bar.update(X.shape[1])
        # the next solves act on the newest directions: the last block of the group
        prev = X[:, max(X.shape[1] - 2 * block, 0) : max(X.shape[1] - block, 0)]
        X = X[:, max(X.shape[1] - block, 0) :]
        if m >= next_check or X.shape[1] == 0 or m >= max_dim:
            theta, Y = np.linalg.eigh(0.5 * (T[:m, :m] + T[:m, :m].T))
            last = X.shape[1] == 0 or m >= max_dim
            # the highest wanted pairs converge last (smallest 1/(lambda - sigma)): test them
            # first, with a few columns, and form all k pairs only once they pass
            q = min(k, PRECHECK)
            Xq = V[:, :m] @ Y[:, k - q : k]
            res_q = np.linalg.norm(H @ Xq - Xq * theta[None, k - q : k], axis=0)
            if res_q.max() <= res_tol or last:
                Xk = V[:, :m] @ Y[:, :k]
                HXk = H @ Xk
                res = residual_norms(HXk, Xk, theta[:k])  # sparse H: cheap
                if res.max() <= res_tol or last:
                    bar.close()
                    if res.max() > res_tol and X.shape[1] != 0 and m < n_free:
                        raise SolverError(
                            f"slowest modes: not converged with {m} vectors (largest "
                            f"residual {res.max():.1e}, wanted {res_tol:.1e})"
                        )
                    return (theta[:k], Xk, res, m) + ((HXk,) if with_hx else ())
            next_check = min(max(int(CHECK_GROWTH * m), m + block), max_dim)


def residual_norms(HX, X, theta, *, chunk: int = 32) -> np.ndarray:
    """||H x - theta x|| of each column, ``chunk`` columns at a time (no (n, k) temporaries)."""
    out = np.empty(X.shape[1])
    for j in range(0, X.shape[1], chunk):
        s = slice(j, j + chunk)
        out[s] = np.linalg.norm(HX[:, s] - X[:, s] * theta[None, s], axis=0)
    return out
