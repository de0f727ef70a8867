"""The RPY pair tensor and its periodic image sum: the kernels behind :mod:`nonaffine.physics.mobility`.

The steady state solves (H + i w Z) U = f with a friction operator Z (docs/conventions.md,
"Friction beyond a scalar drag"). With hydrodynamic interactions Z = M^-1, M the mobility
(velocity / force, n x n, n = d N). Every class here has the interface of
:class:`nonaffine.physics.problem.ScalarFriction` (``kind``, ``is_scalar``, ``matrix(n)``, ``apply(X)``,
``describe()``) plus ``mobility(n)``, the dense M the pencil route (:mod:`.solvers.pencil`) uses.

RPY tensor (generalised to unequal radii, Zuk, Wajnryb, Mizerski and Szymczak, J. Fluid Mech.
741, R5, 2014), with r = |r_ij|, rh = r_ij / r, M_ij = alpha I + beta rh rh^T:

- i = j:                   alpha = 1 / (6 pi eta a_i), beta = 0
- r > a_i + a_j:           alpha = (1 + (a_i^2 + a_j^2) / (3 r^2)) / (8 pi eta r),
                           beta  = (1 - (a_i^2 + a_j^2) / r^2) / (8 pi eta r)
- |a_i - a_j| < r <= a_i + a_j (overlapping beads):
                           alpha = (16 r^3 (a_i + a_j) - ((a_i - a_j)^2 + 3 r^2)^2) / (32 r^3) / (6 pi eta a_i a_j),
                           beta  = 3 ((a_i - a_j)^2 - r^2)^2 / (32 r^3) / (6 pi eta a_i a_j)
- r <= |a_i - a_j| (one bead inside the other): alpha = 1 / (6 pi eta max(a_i, a_j)), beta = 0.

With a_i = a_j = a these are exactly the monodisperse formulas of docs/conventions.md (for
r < 2a: M_ij = (1 / zeta) [(1 - 9r / (32a)) I + (3r / (32a)) rh rh^T]). The tensor is positive
definite for every configuration, overlapping beads included (it is the mobility of the flow
averaged over the bead surfaces). A 2D network lies in the plane z = 0 of a 3D fluid: its M is
the in-plane (x, y) block of the 3D tensor, which is the same formula with 2D vectors (a
principal block of a positive definite matrix, so positive definite too). The viscosity follows
from the drag: eta = zeta / (6 pi a) with a the reference bead radius, so that free-draining and
RPY runs compare at the same zeta.

Periodic images in x (box L). The Oseen tensor decays as 1/r, so the sum over the images
r + n L e_x diverges logarithmically: the image of any pair at large |n| contributes the same
constant C_n = (I + e_x e_x^T) / (8 pi eta |n| L) whatever i and j are. A force distribution
with zero net force (in every component) does not see those constants, and only on such
distributions is M defined. The treatment used here is the *regularised symmetric image sum*

    M_ij = sum_{|n| <= K} [M^RPY(r_ij + n L e_x) - C_n (n != 0)] + tail_K(r_ij),

with r_ij the minimum image in x. Pairing n with -n cancels the odd orders of the far-field
expansion; the first even order left is, per unit 1 / (8 pi eta),

    g2(r) = (3 x^2 - r^2) / 2 I + (15 x^2 - 3 r^2) / 2 e_x e_x^T - 3 x (e_x r^T + r e_x^T) + r r^T
            + (a_i^2 + a_j^2) / 3 (I - 3 e_x e_x^T)            (r = (x, y, z), r^2 = |r|^2)

times 1 / |n L|^3. The tail beyond K is added in closed form for that order,
2 zeta_H(3, K + 1) g2(r) / (8 pi eta L^3) (Hurwitz zeta), and for the next one, 1 / |n L|^5, with
its coefficient read off the last shell computed: the pair's images +-K less 2 C_K, minus its
g2 part, times K^5 zeta_H(5, K + 1). The error left falls as K^-6 (about |r|^6 / (K L)^6 times
1 / (8 pi eta K L)); :func:`default_image_cutoff` chooses K from the network's extent, and
:attr:`RPYFriction.image_change` reports the change from K / 2 to K (an upper bound of the error
left). ``benchmarks/bench_mobility.py`` and tests/test_hydro.py show the convergence with
K. The subtracted constants change M only by 1 1^T (x) C, which is zero on zero-net-force vectors:
on that subspace M is the unique limit of the image sum, and M F is a well-defined velocity
(mean drift included) for every F with zero net force. The matrix returned by
:meth:`RPYFriction.mobility` is that regularised M on all of R^n; only its action on
zero-net-force vectors is physical, and the solvers use it only there (with a balanced drive).
"""

from __future__ import annotations

import numpy as np
from scipy.special import zeta as hurwitz_zeta

from ..errors import InputError

HYDRODYNAMICS = ("none", "rpy")
DEFAULT_BEAD_RADIUS = 0.5  # the bead diameter equals the lattice spacing (units convention)
MIN_IMAGE_CUTOFF = 16
IMAGE_REACH = 16.0  # K L >= IMAGE_REACH * the network's extent
_ROW_BLOCK = 256  # rows of pairs evaluated at once (bounds the temporaries to ~N * 256 doubles)


# --------------------------------------------------------------------------------------------
# The pair tensor
# --------------------------------------------------------------------------------------------


def grpy_coefficients(r, a_i, a_j, eta: float):
    """alpha, beta of M_ij = alpha I + beta rh rh^T for pair distances ``r`` (> 0).

    Parameters
    ----------
    r, a_i, a_j : array_like, broadcastable
        Centre distance and the two radii (length).
    eta : float
        Solvent viscosity (force time / length^2).

    Returns
    -------
    alpha, beta : ndarray
        Mobility coefficients (velocity / force). ``r == 0`` is not a pair: use the self term.
    """
    r, a_i, a_j = np.broadcast_arrays(np.asarray(r, float), np.asarray(a_i, float), np.asarray(a_j, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = a_i * a_i + a_j * a_j
        far_a = (1.0 + s2 / (3.0 * r * r)) / (8.0 * np.pi * eta * r)
        far_b = (1.0 - s2 / (r * r)) / (8.0 * np.pi * eta * r)
        d2 = (a_i - a_j) ** 2
        r3 = 32.0 * r**3
        pre = 1.0 / (6.0 * np.pi * eta * a_i * a_j)
        close_a = pre * (16.0 * r**3 * (a_i + a_j) - (d2 + 3.0 * r * r) ** 2) / r3
        close_b = pre * 3.0 * (d2 - r * r) ** 2 / r3
        inside_a = 1.0 / (6.0 * np.pi * eta * np.maximum(a_i, a_j))
    far = r > a_i + a_j
    inside = r <= np.abs(a_i - a_j)
    alpha = np.where(far, far_a, np.where(inside, inside_a, close_a))
    beta = np.where(far, far_b, np.where(inside, 0.0, close_b))
    return alpha, beta


def _pair_block(d_pc, a_i, a_j, eta, out):
    """Add alpha I + beta rh rh^T of displacements ``d_pc`` (..., d) to ``out`` (..., d, d)."""
    r = np.sqrt(np.einsum("...c,...c->...", d_pc, d_pc))
    alpha, beta = grpy_coefficients(np.where(r > 0, r, 1.0), a_i, a_j, eta)
    self_pair = r == 0
    alpha = np.where(self_pair, 1.0 / (6.0 * np.pi * eta * np.maximum(a_i, a_j)), alpha)
    beta = np.where(self_pair, 0.0, beta)
    with np.errstate(divide="ignore", invalid="ignore"):
        rh = np.where(self_pair[..., None], 0.0, d_pc / np.where(r > 0, r, 1.0)[..., None])
    d = d_pc.shape[-1]
    out += alpha[..., None, None] * np.eye(d) + beta[..., None, None] * rh[..., :, None] * rh[..., None, :]


def _image_tail(d_pc, a_i, a_j, eta, box_x, K, shell, out):
    """The far-field tail of the images |n| > K (module docstring), added to ``out``; ``shell``
    is the pair's last image shell (the images +-K less 2 C_K), which fixes the 1 / n^5 order."""
    d = d_pc.shape[-1]
    x = d_pc[..., 0]
    r2 = np.einsum("...c,...c->...", d_pc, d_pc)
    ex = np.zeros(d)
    ex[0] = 1.0
    eye = np.eye(d)
    exx = np.outer(ex, ex)
    s2 = (a_i * a_i + a_j * a_j) / 3.0
    g2 = (
        (1.5 * x * x - 0.5 * r2 + s2)[..., None, None] * eye
        + (7.5 * x * x - 1.5 * r2 - 3.0 * s2)[..., None, None] * exx
        - 3.0 * x[..., None, None] * (ex[:, None] * d_pc[..., None, :] + d_pc[..., :, None] * ex[None, :])
        + d_pc[..., :, None] * d_pc[..., None, :]
    )
    g2 = g2 / (8.0 * np.pi * eta)
    sK = K * box_x
    out += (2.0 * hurwitz_zeta(3.0, K + 1) / box_x**3) * g2
    out += (K**5 * hurwitz_zeta(5.0, K + 1)) * (shell - 2.0 * g2 / sK**3)


def default_image_cutoff(r_nc, box_x: float) -> int:
    """Images per side K: K L at least 16 times the largest extent of the network (and K >= 16)."""
    r_nc = np.asarray(r_nc, float)
    span = float(np.max(np.ptp(r_nc[:, 1:], axis=0))) if r_nc.shape[1] > 1 and len(r_nc) else 0.0
    return int(max(MIN_IMAGE_CUTOFF, np.ceil(IMAGE_REACH * max(span, box_x) / box_x)))


def rpy_mobility(
    r_nc, radius_n, eta: float, *, box_x: float | None = None, image_cutoff: int | None = None, engine: str = "auto"
) -> np.ndarray:
    """The dense RPY mobility M (n x n, n = d N, dof order x0, y0, [z0,] x1, ...).

    Parameters
    ----------
    r_nc : (N, d) float
        Bead centres (length); d = 2 (in the plane z = 0 of a 3D fluid) or 3.
    radius_n : (N,) float or float
        Bead radii (length).
    eta : float
        Viscosity (force time / length^2).
    box_x : float or None
        Period in x; ``None``: free space (M defined on every force distribution).
    image_cutoff : int or None
        K, images per side (periodic only); ``None``: :func:`default_image_cutoff`.
    engine : {"auto", "numba", "numpy"}
        The compiled pair loop (numba, when installed) or the vectorised numpy reference.

    Returns
    -------
    (n, n) float ndarray, symmetric. Periodic: the regularised image sum of the module
    docstring, physical only on zero-net-force vectors.
    """
    return _rpy_mobility(r_nc, radius_n, eta, box_x, image_cutoff, engine)[0]


def _rpy_mobility(r_nc, radius_n, eta, box_x, image_cutoff, engine):
    """(M, image_change): image_change = max |M(K) - M(K // 2)| / max |M_ii| (0 in free space)."""
    r_nc = np.asarray(r_nc, float)
    N, d = r_nc.shape
    a_n = np.ascontiguousarray(np.broadcast_to(np.asarray(radius_n, float), (N,)))
    if not (np.isfinite(eta) and eta > 0):
        raise InputError(f"viscosity must be positive, got {eta}")
    if not (np.isfinite(a_n).all() and (a_n > 0).all()):
        raise InputError("bead radii must be positive and finite")
    periodic = box_x is not None
    K = 0
    if periodic:
        if not box_x > 0:
            raise InputError(f"box length must be positive, got {box_x}")
        K = default_image_cutoff(r_nc, box_x) if image_cutoff is None else int(image_cutoff)
        if K < 2:
            raise InputError(f"image cutoff must be at least 2, got {K}")
    kernel = _numba_kernel() if engine in ("auto", "numba") else None
    if engine == "numba" and kernel is None:
        raise InputError("engine 'numba' needs numba (install nonaffine[peptide])")
    if kernel is not None:
        M = np.zeros((N * d, N * d))
        L = float(box_x) if periodic else 0.0
        tails = np.zeros(4)
        if periodic:
            for k, KK in enumerate((K, K // 2)):
                tails[2 * k] = 2.0 * hurwitz_zeta(3.0, KK + 1) / L**3
                tails[2 * k + 1] = KK**5 * hurwitz_zeta(5.0, KK + 1)
        change = kernel(np.ascontiguousarray(r_nc), a_n, float(eta), L, K, K // 2, tails, M)
        return M, change / (1.0 / (6.0 * np.pi * eta * a_n.min()))
    M = _numpy_mobility(r_nc, a_n, eta, box_x, K)
    change = 0.0
    if periodic:
        change = float(np.abs(M - _numpy_mobility(r_nc, a_n, eta, box_x, K // 2)).max())
    return M, change / (1.0 / (6.0 * np.pi * eta * a_n.min()))


def pair_blocks(d_pc, a_i, a_j, eta: float, box_x: float | None, K: int) -> np.ndarray:
    """The blocks M_ij (..., d, d) of displacements ``d_pc`` = r_i - r_j (..., d), vectorised.

    Free space (``box_x`` None) or the regularised symmetric image sum with K images per side
    (module docstring); ``d_pc`` may be any displacement (the minimum image in x is taken).
    The same sum as the dense :func:`rpy_mobility`, so an FFT product built on these blocks
    (:mod:`nonaffine.physics.mobility_fft`) reproduces its M.
    """
    d_pc = np.array(d_pc, float, copy=True)
    d = d_pc.shape[-1]
    blk = np.zeros(d_pc.shape + (d,))
    if box_x is None:
        _pair_block(d_pc, a_i, a_j, eta, blk)
        return blk
    d_pc[..., 0] -= box_x * np.round(d_pc[..., 0] / box_x)
    _pair_block(d_pc, a_i, a_j, eta, blk)
    c = np.eye(d)
    c[0, 0] = 2.0
    shell = np.zeros_like(blk)
    for m in range(1, K + 1):
        shell = np.zeros_like(blk)
        for sgn in (1.0, -1.0):
            e_pc = d_pc.copy()
            e_pc[..., 0] += sgn * m * box_x
            _pair_block(e_pc, a_i, a_j, eta, shell)
        shell -= (2.0 / (8.0 * np.pi * eta * m * box_x)) * c
        blk += shell
    _image_tail(d_pc, a_i, a_j, eta, box_x, K, shell, blk)
    return blk


def _numpy_mobility(r_nc, a_n, eta, box_x, K):
    N, d = r_nc.shape
    M = np.zeros((N, d, N, d))
    for i0 in range(0, N, _ROW_BLOCK):
        i1 = min(N, i0 + _ROW_BLOCK)
        d_pc = r_nc[i0:i1, None, :] - r_nc[None, :, :]
        a_i, a_j = a_n[i0:i1, None], a_n[None, :]
        M[i0:i1] = pair_blocks(d_pc, a_i, a_j, eta, box_x, K).transpose(0, 2, 1, 3)
    M = M.reshape(N * d, N * d)
    return 0.5 * (M + M.T)


_KERNEL = None


def _numba_kernel():
    """The compiled pair loop, or None without numba (compiled on first use)."""
    global _KERNEL
    if _KERNEL is None:
        try:
            from numba import njit
        except ImportError:
            _KERNEL = False
            return None
        _KERNEL = njit(cache=True)(_fill_mobility)
    return _KERNEL or None


def _fill_mobility(r_nc, a_n, eta, L, K, K2, tails, M):  # pragma: no cover - compiled by numba
    """Fill M (n, n) pair by pair; periodic when L > 0. Returns max |M(K) - M(K2)|."""
    N, d = r_nc.shape
    c8 = 1.0 / (8.0 * np.pi * eta)
    blk = np.zeros((3, 3))
    blk2 = np.zeros((3, 3))
    shell = np.zeros((3, 3))
    shell2 = np.zeros((3, 3))
    D = np.zeros(3)
    R = np.zeros(3)
    change = 0.0
    for i in range(N):
        for j in range(i, N):
            ai = a_n[i]
            aj = a_n[j]
            D[:] = 0.0
            D[:d] = r_nc[i] - r_nc[j]
            if L > 0:
                D[0] -= L * np.round(D[0] / L)
            blk[:, :] = 0.0
            for m in range(0, K + 1):
                shell[:, :] = 0.0
                for sgn in (1.0, -1.0):
                    if m == 0 and sgn < 0:
                        continue
                    R[:] = D
                    R[0] += sgn * m * L
                    r = np.sqrt(R[0] * R[0] + R[1] * R[1] + R[2] * R[2])
                    beta = 0.0
                    if r == 0.0:
                        alpha = 1.0 / (6.0 * np.pi * eta * max(ai, aj))
                    elif r > ai + aj:
                        s2 = ai * ai + aj * aj
                        alpha = c8 / r * (1.0 + s2 / (3.0 * r * r))
                        beta = c8 / r * (1.0 - s2 / (r * r))
                    elif r <= abs(ai - aj):
                        alpha = 1.0 / (6.0 * np.pi * eta * max(ai, aj))
                    else:
                        d2 = (ai - aj) ** 2
                        pre = 1.0 / (6.0 * np.pi * eta * ai * aj) / (32.0 * r**3)
                        alpha = pre * (16.0 * r**3 * (ai + aj) - (d2 + 3.0 * r * r) ** 2)
                        beta = pre * 3.0 * (d2 - r * r) ** 2
                    br = beta / (r * r) if r > 0.0 else 0.0
                    for p in range(d):
                        shell[p, p] += alpha
                        for q in range(d):
                            shell[p, q] += br * R[p] * R[q]
                if m > 0:
                    c = 2.0 * c8 / (m * L)
                    shell[0, 0] -= 2.0 * c
                    for p in range(1, d):
                        shell[p, p] -= c
                blk += shell
                if m == K2:
                    blk2[:, :] = blk
                    shell2[:, :] = shell
            if L > 0:  # analytic tails beyond K and K2
                x = D[0]
                r2 = D[0] * D[0] + D[1] * D[1] + D[2] * D[2]
                s2 = (ai * ai + aj * aj) / 3.0
                for p in range(d):
                    for q in range(d):
                        g = D[p] * D[q]
                        if p == q:
                            g += 1.5 * x * x - 0.5 * r2 + s2
                        if p == 0 and q == 0:
                            g += 7.5 * x * x - 1.5 * r2 - 3.0 * s2
                        if p == 0:
                            g -= 3.0 * x * D[q]
                        if q == 0:
                            g -= 3.0 * x * D[p]
                        g *= c8
                        blk[p, q] += tails[0] * g + tails[1] * (shell[p, q] - 2.0 * g / (K * L) ** 3)
                        blk2[p, q] += tails[2] * g + tails[3] * (shell2[p, q] - 2.0 * g / (K2 * L) ** 3)
                        change = max(change, abs(blk[p, q] - blk2[p, q]))
            for p in range(d):
                for q in range(d):
                    M[i * d + p, j * d + q] = blk[p, q]
                    M[j * d + q, i * d + p] = blk[p, q]
    return change


def translation_basis(n_nodes: int, dimension: int) -> np.ndarray:
    """Orthonormal rigid translations T (n, d): column c moves every node by 1 / sqrt(N) along c."""
    T = np.zeros((n_nodes * dimension, dimension))
    for c in range(dimension):
        T[c::dimension, c] = 1.0 / np.sqrt(n_nodes)
    return T


def zero_force_spectrum(M: np.ndarray, dimension: int) -> np.ndarray:
    """Eigenvalues (ascending) of M restricted to zero-net-force vectors, P M P on range(P)."""
    T = translation_basis(M.shape[0] // dimension, dimension)
    P = np.eye(M.shape[0]) - T @ T.T
    lam = np.linalg.eigvalsh(P @ M @ P)
    # P M P has `dimension` exact zeros (the translations): drop the eigenvalues closest to 0
    order = np.argsort(np.abs(lam))
    return np.sort(np.delete(lam, order[:dimension]))
