"""Partial modes: the slowest K eigenpairs of H by a shift-invert block Krylov method.

H - sigma I is factorised once, with a slightly negative shift sigma = -shift_rel lambda_max, so
that it is positive definite even with floppy modes (exact zero eigenvalues), and the Krylov
space is built with (H - sigma)^-1, whose largest eigenvalues are H's smallest; Rayleigh-Ritz
with H gives the pairs (:func:`block_krylov_slowest`). Floppy modes (|lambda| <= floppy_tol
lambda_max, as in the modal route; by default floppy_tol is chosen from the Ritz values of the
inverse-iteration block, which holds the floppy modes and the softest real ones above them, by
:func:`.floppy.floppy_threshold`) are found first, all at once, by block inverse iteration
with the same factors (or taken from a :class:`.floppy.FloppySpace` found before for the same
H: the rigid part's); they are counted, returned with lambda = 0, and projected out of the
Krylov space. The Krylov blocks are made a few at a time between Gram-Schmidt passes against
the whole basis (s-step groups, :func:`block_krylov_slowest`), as many as a bound on the growth
of round-off along the basis allows. Memory is the factor (PARDISO where available, else
SuperLU: :func:`.factorization.factorize_spd`) plus the (2N, ~2.2K) basis and H times it, never
(2N)^2.

Letters: d degree of freedom (2N), a mode.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from tqdm.auto import tqdm

from ..errors import SolverError
from ..util.threads import in_stage
from . import factorization as fz
from .floppy import FloppySpace, hessian_digest
from .floppy import resolve as resolve_floppy_tol
from .krylov import factorize_spd
from .orthogonal import cholesky_qr as _cholesky_qr
from .orthogonal import orth as _orth
from .orthogonal import qr_keep as _qr_keep

DEFAULT_FLOPPY_TOL = None  # None: chosen from the spectrum (.floppy.floppy_threshold)
DEFAULT_SHIFT_REL = 1e-7
FLOPPY_SHIFT_REL = 1e-9  # floppy_modes alone: H + 1e-9 lambda_max I is still safely definite
DEFAULT_RES_TOL = 1e-11  # residual of every pair, relative to lambda_max
DEFAULT_STEPS = 8  # at most this many blocks made per Gram-Schmidt against the basis, while
GROWTH_MAX = 1e-5  # the bound on a basis component they can have grown stays below this
# (block_krylov_slowest; on the L = 256 member 3-6 blocks per group, mostly 3: 8 blocks in every
# group, without the bound, did not converge in 1,800 vectors)
DEFAULT_BLOCK = 8  # solves per block (measured at 50,000 dof: 6 ms per column at 8, 16 ms alone;
# larger blocks need a larger basis: 200 modes took 1,128 vectors at 24, 1,008 at 8)
CLUSTER_REL = 1e-9  # modes below this (x lambda_max, 1/100 of the shift) converge with the floppy ones
CHECK_GROWTH = 1.03  # check the Ritz pairs each time the basis has grown by 3 % (cheap: see
# block_krylov_slowest; at 15 % with full checks the basis overshot and two full checks of
# 300 pairs at 64,618 dof cost as much as the Gram-Schmidt)
PRECHECK = 16  # the slowest-converging wanted pairs (the highest) tested first


@dataclass(frozen=True)
class PartialModes:
    """The slowest modes of H.

    Attributes
    ----------
    lambda_a : (M,) float     eigenvalues, ascending, floppy ones set to exactly 0 (M = n_floppy + K)
    lambda_raw_a : (M,) float eigenvalues as computed
    h_da : (2N, M) float or None   normalised eigenvectors
    floppy_a : (M,) bool      floppy modes
    floppy_tol : float        relative threshold (to lambda_max), given or chosen
    lambda_max : float        the largest eigenvalue of H (Lanczos estimate, 1e-8 relative)
    shift : float             sigma used (negative)
    residual : float          largest ||H h - lambda h|| / lambda_max over the returned pairs
    seconds : float
    basis_dim : int           size of the Krylov basis built
    floppy_reused : bool      the floppy space (and lambda_max) came from a FloppySpace of this H
    """

    lambda_a: np.ndarray
    lambda_raw_a: np.ndarray
    h_da: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float
    lambda_max: float
    shift: float
    residual: float
    seconds: float
    basis_dim: int = 0
    floppy_reused: bool = False

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())

    @property
    def n_modes(self) -> int:
        """Non-floppy modes returned (the K asked for, unless H has fewer)."""
        return int((~self.floppy_a).sum())


def largest_eigenvalue(H, *, tol: float = 1e-8) -> float:
    """lambda_max of the symmetric H by Lanczos (a few dozen matrix-vector products)."""
    n = H.shape[0]
    if n <= 2:
        return float(np.linalg.eigvalsh(H.toarray() if sp.issparse(H) else H).max())
    v0 = np.random.default_rng(0).standard_normal(n)
    return float(spla.eigsh(H, k=1, which="LA", tol=tol, v0=v0, return_eigenvectors=False)[0])


def count_below(H, s: float) -> int | None:
    """The number of eigenvalues of the symmetric H below ``s`` (Sylvester's law of inertia):
    the negative pivots of the symmetric LDL^T factorisation of H - s I (SuperLU with a
    symmetric ordering and diagonal pivots, :func:`.krylov.factorize_spd`, so U = D L^T).
    Without pivoting an indefinite LDL^T may be inaccurate, so this is an estimate (it sizes a
    block; the block iteration checks itself); None if the factorisation fails."""
    n = H.shape[0]
    try:
        lu = factorize_spd(sp.csc_matrix(H) - s * sp.identity(n, format="csc"))
    except RuntimeError:  # an exactly singular pivot
        return None
    d = lu.U.diagonal()
    return int(np.count_nonzero(d < 0)) if np.all(np.isfinite(d)) else None


def floppy_block(H, lam_max: float, *, minimum: int = 32, margin: int = 16) -> int:
    """The starting width of :func:`floppy_space`'s block: the count of eigenvalues below
    CLUSTER_REL lambda_max (every mode the block has to hold, floppy or nearly so) by
    :func:`count_below`, plus ``margin`` (the block keeps 8 beyond them), at least ``minimum``.
    Measured on the L = 256 peptide gel (68,026 dof): 366 by the count, 366 floppy found; the
    block then grows 32 -> 382 at once instead of doubling to 512 with 4 solves and QRs at
    each width.
    """
    count = count_below(H, CLUSTER_REL * lam_max)
    if count is None:
        return min(minimum, H.shape[0])
    return min(max(minimum, count + margin), H.shape[0])


@in_stage("sparse")
def floppy_modes(
    H,
    *,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    shift_rel: float = FLOPPY_SHIFT_REL,
    max_floppy: int | None = None,
    return_space: bool = False,
):
    """The floppy space of H alone: (orthonormal basis (n, n_floppy), relative threshold used),
    or with ``return_space`` a :class:`.floppy.FloppySpace` (the same, with lambda_max and H's
    digest: :func:`slowest_modes` of the same H takes it instead of finding it again).

    :func:`floppy_space` as in :func:`slowest_modes` (the same subspace and threshold: both are
    fixed by the spectrum, not by the iteration), without the Krylov space of slow modes, with
    a shift closer to 0 (``FLOPPY_SHIFT_REL``) and a convergence check at every step: the
    floppy directions then gain a factor (lambda_b + |sigma|) / |sigma| per step on the first
    eigenvalue outside the block instead of 100x less (measured on the L = 256 peptide gel's
    largest block, 64,618 dof, 55 floppy: 4 solves of the block of 71 instead of 6 at the
    slow-mode shift; the check at every step saves one solve of the first block of 32).
    """
    digest = hessian_digest(H) if return_space else None  # of H as given, as slowest_modes checks it
    H = sp.csc_matrix(H, dtype=float)
    n = H.shape[0]
    lam_max = largest_eigenvalue(H)
    # PARDISO where available (from 10,000 dof): its solves of wide blocks are 3x cheaper
    lu = fz.factorize_spd(H + shift_rel * lam_max * sp.identity(n, format="csc"))
    F, tol = floppy_space(
        H, lu.solve, lam_max, floppy_tol=floppy_tol, max_floppy=max_floppy, check_every=1, return_tol=True
    )
    if return_space:
        return FloppySpace(basis_da=F, floppy_tol=tol, requested_tol=floppy_tol, lambda_max=lam_max, digest=digest)
    return F, tol


def floppy_space(
    H,
    solve,
    lam_max: float,
    *,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    block: int | None = None,
    check_every: int = 2,
    max_iter: int = 60,
    max_floppy: int | None = None,
    seed: int = 2,
    return_tol: bool = False,
):
    """An orthonormal basis (n, n_floppy) of the floppy space, ||H z|| <= floppy_tol lambda_max
    (and the relative threshold used, with ``return_tol``).

    ``floppy_tol`` None (default): at every check the threshold is chosen from the block's Ritz
    values (:func:`.floppy.floppy_threshold`); the block always keeps at least 8 directions
    beyond the floppy ones, so the softest real modes are in it and a gap above the round-off
    floppy values is seen.

    Block inverse (subspace) iteration with ``solve`` = (H - sigma)^-1, sigma < 0 slightly: the
    floppy directions grow by (lambda_min - sigma) / (-sigma) per step against the rest. A
    single-vector Lanczos (ARPACK) sees a cluster of equal eigenvalues one direction at a time,
    which made the floppy modes of a pruned network (90 at 50,000 dof) cost minutes; a block
    takes them all at once. The block grows while it is nearly all floppy: the first time to
    the width an inertia count gives (:func:`floppy_block`, one more factorisation, only when
    the first block is too narrow), then by doubling. ``block`` None: 32 to start with.
    ``check_every``: the Ritz pairs are checked after every this many solves.
    """
    n = H.shape[0]
    max_floppy = n // 4 if max_floppy is None else max_floppy
    block = 32 if block is None else block
    counted = False
    rng = np.random.default_rng(seed)
    X = _orth(rng.standard_normal((n, min(block, n))))
    previous = -1
    thresh = tol = np.nan
    for it in range(max_iter):
        X = _orth(solve(np.asfortranarray(X)))
        if it % check_every != check_every - 1:
            continue
        HX = H @ X
        theta, Y = np.linalg.eigh(X.T @ HX)
        Z, HZ = X @ Y, HX @ Y
        res = np.linalg.norm(HZ - Z * theta[None, :], axis=0)
        tol = resolve_floppy_tol(floppy_tol, theta, lam_max, n)
        thresh = tol * lam_max
        floppy = theta <= thresh
        n_f = int(floppy.sum())
        if n_f > max_floppy:
            raise SolverError(f"more than {max_floppy} floppy modes: use the modal route")
        # the block must hold every mode the shift-invert cannot tell from a floppy one (soft
        # bending modes at bending 1e-10: 222 below 1e-9 lambda_max beside 17 floppy at 12,784
        # dof, which a block of 32 that counted only the floppy ones never converged on)
        n_cluster = max(n_f, int((theta <= CLUSTER_REL * lam_max).sum()))
        if n_cluster > X.shape[1] - 8 and X.shape[1] < n:  # the block may not hold them all: widen it
            extra = X.shape[1]
            if not counted:  # jump to the width the inertia count asks for
                extra = max(extra, floppy_block(H, lam_max) - X.shape[1])
                counted = True
            extra = min(extra, n - X.shape[1])
            X = _orth(np.column_stack([Z, rng.standard_normal((n, extra))]))
            previous = -1
            continue
        # converged: the floppy pairs to the threshold, the count settled, and the pairs just
        # above the threshold resolved well enough to be sure they are not floppy
        near = ~floppy & (theta <= 1e4 * thresh)
        if n_f == previous and np.all(res[floppy] <= thresh) and np.all(res[near] <= 1e-2 * theta[near]):
            # two more steps on the floppy block alone: the rest shrinks by
            # -sigma / (lambda_1 - sigma) per step, so that the slow modes found on the
            # complement are not limited by the threshold's 1e-10 leak
            Zf = Z[:, floppy]
            for _ in range(2 if n_f else 0):
                Zf = _orth(solve(np.asfortranarray(Zf)))
            return (Zf, tol) if return_tol else Zf
        previous = n_f
        X = Z
    raise SolverError(f"floppy space not converged in {max_iter} block iterations")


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

    From 2k vectors on, each time the basis has grown by 3 %, the lowest k Ritz pairs are
    checked: done when every residual ||H x - theta x|| is at most ``res_tol``. A check first
    forms the highest ``PRECHECK`` wanted pairs only (they converge last) and all k only when
    these pass; residuals use the sparse H (H x, not (H V) y: n m k flops saved). Memory: the
    basis and H times it, 2 x 2N x max_dim (max_dim = 6k by default). ``with_hx``: also H X
    (n, k), the product the last check made, as a fifth item.
    """
    n = H.shape[0]
    n_free = n - F.shape[1]
    max_dim = min(n_free, max(6 * k, k + 20 * block)) if max_dim is None else min(max_dim, n_free)
    s_max = max(int(steps), 1) if solve_norm is not None else 1
    group = block * s_max
    cap = max_dim + group  # allocated once: growing by copies cost 10 % of the run
    V = np.empty((n, cap), order="F")
    HV = np.empty((n, cap), order="F")
    T = np.empty((cap, cap))
    m = 0

    def deflate(X):
        return X - F @ (F.T @ X) if F.shape[1] else X

    def add(X):
        """Append X's new directions (twice orthogonalised against V and F); returns them."""
        nonlocal m
        norm0 = max(float(np.linalg.norm(X, axis=0).max()), np.finfo(float).tiny)
        for again in (False, True):
            X = deflate(X)  # in each pass: round-off must not bring floppy directions back
            if m:
                X -= V[:, :m] @ (V[:, :m].T @ X)
            # the first pass may leave nearly dependent columns: a rank-revealing Householder
            # QR drops them; after it the block is orthonormal but for the round-off the
            # second pass removes, and a Cholesky QR suffices (4x cheaper at 32 columns)
            X = _cholesky_qr(X) if again else _qr_keep(X, 1e-10 * norm0)
        b = min(X.shape[1], max_dim - m)
        X = X[:, :b]
        V[:, m : m + b] = X
        HV[:, m : m + b] = H @ X
        T[: m + b, m : m + b] = V[:, : m + b].T @ HV[:, m : m + b]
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
        X = add(np.column_stack(made)) if made else X[:, :0]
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
                res = np.linalg.norm(HXk - Xk * theta[None, :k], axis=0)  # sparse H: cheap
                if res.max() <= res_tol or last:
                    bar.close()
                    if res.max() > res_tol and X.shape[1] != 0 and m < n_free:
                        raise SolverError(
                            f"slowest modes: not converged with {m} vectors (largest "
                            f"residual {res.max():.1e}, wanted {res_tol:.1e})"
                        )
                    return (theta[:k], Xk, res, m) + ((HXk,) if with_hx else ())
            next_check = min(max(int(CHECK_GROWTH * m), m + block), max_dim)


@in_stage("sparse")
def slowest_modes(
    H,
    k: int,
    *,
    floppy_tol: float | None = DEFAULT_FLOPPY_TOL,
    shift_rel: float = DEFAULT_SHIFT_REL,
    vectors: bool = True,
    tol: float = DEFAULT_RES_TOL,
    max_floppy: int | None = None,
    block: int = DEFAULT_BLOCK,
    progress: bool = False,
    floppy: FloppySpace | None = None,
) -> PartialModes:
    """The k slowest non-floppy eigenpairs of H, and every floppy mode.

    The floppy space comes first, by block inverse iteration (:func:`floppy_space`); the block
    Krylov space of the shift-inverted operator (:func:`block_krylov_slowest`) is then built on
    its complement, where no cluster of equal eigenvalues is left.

    Parameters
    ----------
    H : (2N, 2N) sparse symmetric positive semi-definite
    k : int, non-floppy modes wanted
    floppy_tol : float or None, |lambda| <= floppy_tol lambda_max is floppy (None: chosen from
        the spectrum, :func:`floppy_space`; reported in ``PartialModes.floppy_tol``)
    shift_rel : float, sigma = -shift_rel lambda_max
    vectors : bool, also return eigenvectors
    tol : float, wanted residual ||H h - lambda h|| / lambda_max of every pair. The eigenvalues
        are Rayleigh quotients, in error by about residual^2 / gap.
    max_floppy : int or None, give up (SolverError) beyond this many floppy modes (default 2N/4)
    block : int, solves per block
    progress : bool, a progress bar of the Krylov basis (stderr)
    floppy : FloppySpace or None, the floppy space found before (the rigid part's: :func:`floppy_modes`
        with ``return_space``); used, with its lambda_max, only if it :meth:`~.floppy.FloppySpace.serves`
        this H and ``floppy_tol`` (the same matrix to the last bit: not the kappa = 0 control's
        H, not another bending_scale), else the floppy space is found here
        (``PartialModes.floppy_reused`` says which)
    """
    t0 = time.perf_counter()
    reuse = floppy is not None and floppy.serves(H, floppy_tol)
    H = sp.csc_matrix(H, dtype=float)
    n = H.shape[0]
    lam_max = floppy.lambda_max if reuse else largest_eigenvalue(H)  # the same Lanczos, same H
    sigma = -shift_rel * lam_max
    # PARDISO where available (auto: from 10,000 dof), else SuperLU: at 62,862 dof its solves
    # of 8 columns cost 4.5 ms a column against SuperLU's 7.7 (factorisation 1.0 s against 0.45)
    lu = fz.factorize_spd(H - sigma * sp.identity(n, format="csc"))
    if reuse:
        F, floppy_tol = floppy.basis_da, floppy.floppy_tol
        if F.shape[1] > (n // 4 if max_floppy is None else max_floppy):  # as floppy_space refuses
            raise SolverError(
                f"more than {n // 4 if max_floppy is None else max_floppy} floppy modes: use the modal route"
            )
    else:
        F, floppy_tol = floppy_space(
            H, lu.solve, lam_max, floppy_tol=floppy_tol, max_floppy=max_floppy, return_tol=True
        )
    n_floppy = F.shape[1]
    if not 0 < k < n - n_floppy - 2:
        raise SolverError(f"need 0 < k < {n - n_floppy - 2} modes ({n_floppy} floppy), got k={k}: use the modal route")
    Hr = H.tocsr()
    _, h, _, dim, Hh = block_krylov_slowest(
        Hr, lu.solve, k, F, res_tol=tol * lam_max, block=block, solve_norm=-1.0 / sigma, progress=progress, with_hx=True
    )
    h = np.column_stack([F, h])
    floppy = np.arange(h.shape[1]) < n_floppy
    # H h: the slow columns' product from the last check (the CSR kernel makes every column on
    # its own, so it is H @ h's to the bit), the floppy ones' here
    Hh = np.column_stack([Hr @ F, Hh])
    lam = np.einsum("da,da->a", h, Hh)  # Rayleigh quotients (h normalised)
    order = np.argsort(lam)
    lam, h, Hh, floppy = lam[order], h[:, order], Hh[:, order], floppy[order]
    if (lam < -floppy_tol * lam_max).any():
        warnings.warn(
            f"negative eigenvalues below -{floppy_tol:g} lambda_max (most negative "
            f"{lam.min():.3e}): the configuration is not a stable minimum",
            RuntimeWarning,
            stacklevel=2,
        )
    res = float(np.max(np.linalg.norm(Hh - h * lam[None, :], axis=0)) / lam_max)
    return PartialModes(
        lambda_a=np.where(floppy, 0.0, lam),
        lambda_raw_a=lam,
        h_da=h if vectors else None,
        floppy_a=floppy,
        floppy_tol=floppy_tol,
        lambda_max=lam_max,
        shift=sigma,
        residual=res,
        seconds=time.perf_counter() - t0,
        basis_dim=dim,
        floppy_reused=reuse,
    )
