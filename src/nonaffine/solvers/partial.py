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
the whole basis (s-step groups, :func:`.slow_krylov.block_krylov_slowest`), as many as a bound
on the growth of round-off along the basis allows; a group measured nearly orthonormal against
the basis is orthogonalised once, else twice (``kernel="one-pass"``, the default; ``"reference"``:
always twice, as before issue 24). Memory is the factor (PARDISO where available, else
SuperLU: :func:`.factorization.factorize_spd`) plus the (2N, ~2.2K) basis, never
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

from ..errors import SolverError
from ..util.threads import in_stage
from . import factorization as fz
from .floppy import FloppySpace, hessian_digest
from .floppy import resolve as resolve_floppy_tol
from .krylov import factorize_spd
from .orthogonal import orth as _orth
from .slow_krylov import (  # noqa: F401 (DEFAULT_STEPS, GROWTH_MAX: re-exported for the callers of before)
    DEFAULT_BLOCK,
    DEFAULT_STEPS,
    GROWTH_MAX,
    ONE_PASS_MAX,
    block_krylov_slowest,
    residual_norms,
)

DEFAULT_FLOPPY_TOL = None  # None: chosen from the spectrum (.floppy.floppy_threshold)
DEFAULT_SHIFT_REL = 1e-7
FLOPPY_SHIFT_REL = 1e-9  # floppy_modes alone: H + 1e-9 lambda_max I is still safely definite
DEFAULT_RES_TOL = 1e-11  # residual of every pair, relative to lambda_max
KERNELS = ("one-pass", "reference")  # slowest_modes: the s-step groups' Gram-Schmidt once where
# it suffices (.slow_krylov.ONE_PASS_MAX), or twice always (the reference, as before issue 24)
CLUSTER_REL = 1e-9  # modes below this (x lambda_max, 1/100 of the shift) converge with the floppy ones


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
    kernel: str = "one-pass",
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
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    _, h, _, dim, Hh = block_krylov_slowest(
        Hr,
        lu.solve,
        k,
        F,
        res_tol=tol * lam_max,
        block=block,
        solve_norm=-1.0 / sigma,
        progress=progress,
        with_hx=True,
        one_pass=ONE_PASS_MAX if kernel == "one-pass" else None,
    )
    # H h: the slow columns' product from the last check (the CSR kernel makes every column on
    # its own, so it is H @ h's to the bit), the floppy ones' here. Rayleigh quotients (h
    # normalised) and residuals column by column: no (2N, M) temporaries (each costs its first
    # touch, about 0.1 s here for 90 MB)
    HF = Hr @ F
    lam = np.concatenate([np.einsum("da,da->a", F, HF), np.einsum("da,da->a", h, Hh)])
    res_a = np.concatenate([residual_norms(HF, F, lam[:n_floppy]), residual_norms(Hh, h, lam[n_floppy:])])
    order = np.argsort(lam)
    lam, res_a = lam[order], res_a[order]
    floppy = order < n_floppy
    where = np.empty_like(order)
    where[order] = np.arange(order.size)  # the sorted position of each computed column
    h_all = np.empty((n, order.size))
    h_all[:, where[:n_floppy]] = F
    h_all[:, where[n_floppy:]] = h
    h = h_all
    if (lam < -floppy_tol * lam_max).any():
        warnings.warn(
            f"negative eigenvalues below -{floppy_tol:g} lambda_max (most negative "
            f"{lam.min():.3e}): the configuration is not a stable minimum",
            RuntimeWarning,
            stacklevel=2,
        )
    res = float(res_a.max() / lam_max)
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
