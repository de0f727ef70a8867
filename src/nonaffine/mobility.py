"""Friction operators beyond a scalar drag: per-node drag and Rotne-Prager-Yamakawa hydrodynamics.

The steady state solves (H + i w Z) U = f with a friction operator Z (docs/conventions.md,
"Friction beyond a scalar drag"). With hydrodynamic interactions Z = M^-1, M the mobility
(velocity / force, n x n, n = d N). Every class here has the interface of
:class:`nonaffine.problem.ScalarFriction` (``kind``, ``is_scalar``, ``matrix(n)``, ``apply(X)``,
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

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.special import zeta as hurwitz_zeta

from .errors import InputError, SolverError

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
        r3 = 32.0 * r ** 3
        pre = 1.0 / (6.0 * np.pi * eta * a_i * a_j)
        close_a = pre * (16.0 * r ** 3 * (a_i + a_j) - (d2 + 3.0 * r * r) ** 2) / r3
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
    g2 = ((1.5 * x * x - 0.5 * r2 + s2)[..., None, None] * eye
          + (7.5 * x * x - 1.5 * r2 - 3.0 * s2)[..., None, None] * exx
          - 3.0 * x[..., None, None] * (ex[:, None] * d_pc[..., None, :] + d_pc[..., :, None] * ex[None, :])
          + d_pc[..., :, None] * d_pc[..., None, :])
    g2 = g2 / (8.0 * np.pi * eta)
    sK = K * box_x
    out += (2.0 * hurwitz_zeta(3.0, K + 1) / box_x ** 3) * g2
    out += (K ** 5 * hurwitz_zeta(5.0, K + 1)) * (shell - 2.0 * g2 / sK ** 3)


def default_image_cutoff(r_nc, box_x: float) -> int:
    """Images per side K: K L at least 16 times the largest extent of the network (and K >= 16)."""
    r_nc = np.asarray(r_nc, float)
    span = float(np.max(np.ptp(r_nc[:, 1:], axis=0))) if r_nc.shape[1] > 1 and len(r_nc) else 0.0
    return int(max(MIN_IMAGE_CUTOFF, np.ceil(IMAGE_REACH * max(span, box_x) / box_x)))


def rpy_mobility(r_nc, radius_n, eta: float, *, box_x: float | None = None,
                 image_cutoff: int | None = None, engine: str = "auto") -> np.ndarray:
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
                tails[2 * k] = 2.0 * hurwitz_zeta(3.0, KK + 1) / L ** 3
                tails[2 * k + 1] = KK ** 5 * hurwitz_zeta(5.0, KK + 1)
        change = kernel(np.ascontiguousarray(r_nc), a_n, float(eta), L, K, K // 2, tails, M)
        return M, change / (1.0 / (6.0 * np.pi * eta * a_n.min()))
    M = _numpy_mobility(r_nc, a_n, eta, box_x, K)
    change = 0.0
    if periodic:
        change = float(np.abs(M - _numpy_mobility(r_nc, a_n, eta, box_x, K // 2)).max())
    return M, change / (1.0 / (6.0 * np.pi * eta * a_n.min()))


def _numpy_mobility(r_nc, a_n, eta, box_x, K):
    N, d = r_nc.shape
    M = np.zeros((N, d, N, d))
    for i0 in range(0, N, _ROW_BLOCK):
        i1 = min(N, i0 + _ROW_BLOCK)
        d_pc = r_nc[i0:i1, None, :] - r_nc[None, :, :]
        a_i, a_j = a_n[i0:i1, None], a_n[None, :]
        blk = np.zeros((i1 - i0, N, d, d))
        if box_x is None:
            _pair_block(d_pc, a_i, a_j, eta, blk)
        else:
            d_pc[..., 0] -= box_x * np.round(d_pc[..., 0] / box_x)
            _pair_block(d_pc, a_i, a_j, eta, blk)
            c = np.eye(d)
            c[0, 0] = 2.0
            for m in range(1, K + 1):
                shell = np.zeros_like(blk)
                for sgn in (1.0, -1.0):
                    e_pc = d_pc.copy()
                    e_pc[..., 0] += sgn * m * box_x
                    _pair_block(e_pc, a_i, a_j, eta, shell)
                shell -= (2.0 / (8.0 * np.pi * eta * m * box_x)) * c
                blk += shell
            _image_tail(d_pc, a_i, a_j, eta, box_x, K, shell, blk)
        M[i0:i1] = blk.transpose(0, 2, 1, 3)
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
                        pre = 1.0 / (6.0 * np.pi * eta * ai * aj) / (32.0 * r ** 3)
                        alpha = pre * (16.0 * r ** 3 * (ai + aj) - (d2 + 3.0 * r * r) ** 2)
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


# --------------------------------------------------------------------------------------------
# Friction operators (the ScalarFriction interface of problem.py)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class PerNodeFriction:
    """Free-draining friction with one drag per node, Z = diag(zeta_i) (x) I_d.

    Parameters
    ----------
    zeta_n : (N,) float
        Drag of each node (force / velocity), e.g. 6 pi eta a_i from per-node radii.
    drag : float
        Reference drag zeta (reported eigenvalues are zeta / tau).
    """

    zeta_n: np.ndarray
    drag: float

    kind = "per-node"
    needs_balanced_drive = False

    def __post_init__(self):
        z = np.array(self.zeta_n, float).reshape(-1)
        if not (np.isfinite(z).all() and (z > 0).all()):
            raise InputError("per-node drags must be positive and finite")
        if not (np.isfinite(self.drag) and self.drag > 0):
            raise InputError(f"drag zeta must be positive and finite, got {self.drag}")
        z.setflags(write=False)
        object.__setattr__(self, "zeta_n", z)

    @property
    def is_scalar(self) -> bool:
        return False

    def _diag(self, n: int) -> np.ndarray:
        N = self.zeta_n.size
        if n % N:
            raise InputError(f"{n} degrees of freedom do not fit {N} nodes")
        return np.repeat(self.zeta_n, n // N)

    def matrix(self, n: int) -> sp.csc_matrix:
        """Z as a sparse (n, n) diagonal matrix."""
        return sp.diags(self._diag(n), format="csc")

    def apply(self, X):
        """Z X for X of shape (n,) or (n, k)."""
        X = np.asarray(X)
        z = self._diag(X.shape[0])
        return z * X if X.ndim == 1 else z[:, None] * X

    def mobility(self, n: int) -> np.ndarray:
        """M = Z^-1, dense (n, n)."""
        return np.diag(1.0 / self._diag(n))

    def describe(self) -> str:
        return (f"per-node drag, zeta_i in [{self.zeta_n.min():g}, {self.zeta_n.max():g}] "
                f"(reference zeta = {self.drag:g})")


@dataclass(frozen=True, eq=False)
class RPYFriction:
    """Rotne-Prager-Yamakawa hydrodynamics, Z = M^-1 (module docstring).

    Parameters
    ----------
    r_nc : (N, d) float
        Bead centres (length), d = 2 or 3.
    radius_n : (N,) float
        Bead radii (length); unequal radii use the generalised (polydisperse) tensor.
    drag : float
        Reference drag zeta = 6 pi eta a (force / velocity); eta = drag / (6 pi a_ref).
    bead_radius : float
        Reference radius a_ref (length).
    box_x : float or None
        Period in x; then M is defined on zero-net-force distributions only.
    image_cutoff : int or None
        Images per side (periodic), ``None``: :func:`default_image_cutoff`.
    """

    r_nc: np.ndarray
    radius_n: np.ndarray
    drag: float
    bead_radius: float
    box_x: float | None = None
    image_cutoff: int | None = None

    kind = "rpy"

    def __post_init__(self):
        r = np.array(self.r_nc, float)
        if r.ndim != 2 or r.shape[1] not in (2, 3):
            raise InputError(f"bead centres must have shape (N, 2) or (N, 3), got {r.shape}")
        a = np.array(np.broadcast_to(np.asarray(self.radius_n, float), (r.shape[0],)))
        for name, v in (("drag", self.drag), ("bead radius", self.bead_radius)):
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{name} must be positive and finite, got {v}")
        if not (np.isfinite(a).all() and (a > 0).all()):
            raise InputError("bead radii must be positive and finite")
        if self.box_x is not None and not (np.isfinite(self.box_x) and self.box_x > 0):
            raise InputError(f"box length must be positive, got {self.box_x}")
        r.setflags(write=False)
        a.setflags(write=False)
        object.__setattr__(self, "r_nc", r)
        object.__setattr__(self, "radius_n", a)

    @property
    def is_scalar(self) -> bool:
        return False

    @property
    def eta(self) -> float:
        """Viscosity eta = zeta / (6 pi a_ref)."""
        return self.drag / (6.0 * np.pi * self.bead_radius)

    @property
    def dimension(self) -> int:
        return self.r_nc.shape[1]

    @property
    def needs_balanced_drive(self) -> bool:
        """Periodic: M is defined on zero-net-force distributions only."""
        return self.box_x is not None

    @property
    def images(self) -> int:
        """Images per side K actually used (0 in free space)."""
        if self.box_x is None:
            return 0
        return default_image_cutoff(self.r_nc, self.box_x) if self.image_cutoff is None else int(self.image_cutoff)

    @cached_property
    def _M(self) -> np.ndarray:
        M, change = _rpy_mobility(self.r_nc, self.radius_n, self.eta, self.box_x, self.images, "auto")
        M.setflags(write=False)
        object.__setattr__(self, "_image_change", change)
        return M

    @property
    def image_change(self) -> float:
        """max |M(K) - M(K / 2)| / max_i M_ii: the change halving the images makes (an upper
        bound of the truncation error of M(K), which falls as K^-4). 0 in free space."""
        self._M
        return self._image_change

    def _check_n(self, n: int) -> None:
        if n != self.r_nc.size:
            raise InputError(f"the mobility has {self.r_nc.size} degrees of freedom, asked for {n}")

    def mobility(self, n: int) -> np.ndarray:
        """The dense mobility M (n, n) (periodic: regularised, module docstring). Cached."""
        self._check_n(n)
        return self._M

    def matrix(self, n: int) -> np.ndarray:
        """Z = M^-1, dense (n, n). Free space only: a periodic M has no inverse on all of R^n."""
        self._check_n(n)
        if self.needs_balanced_drive:
            raise SolverError("with periodic images the RPY friction exists only on zero-net-force "
                              "distributions: use the pencil route, which never forms Z")
        return np.linalg.inv(self._M)

    def apply(self, X):
        """Z X = M^-1 X for X of shape (n,) or (n, k) (free space only, like :meth:`matrix`)."""
        X = np.asarray(X)
        self._check_n(X.shape[0])
        if self.needs_balanced_drive:
            raise SolverError("with periodic images the RPY friction exists only on zero-net-force "
                              "distributions: use the pencil route, which never forms Z")
        return np.linalg.solve(self._M, X)

    def apply_mobility(self, F):
        """M F for forces F of shape (n,) or (n, k) (periodic: F must have zero net force)."""
        F = np.asarray(F)
        self._check_n(F.shape[0])
        return self._M @ F

    def describe(self) -> str:
        a = self.radius_n
        radii = f"a = {a[0]:g}" if np.all(a == a[0]) else f"a in [{a.min():g}, {a.max():g}]"
        images = f", periodic in x (L = {self.box_x:g}, {self.images} images per side)" if self.box_x else ""
        return f"RPY hydrodynamics, {radii}, zeta = {self.drag:g}, eta = {self.eta:g}{images}"


def friction_for(r_nc, *, drag: float, hydrodynamics: str = "none", bead_radius: float = DEFAULT_BEAD_RADIUS,
                 radius_n=None, box_x: float | None = None, image_cutoff: int | None = None):
    """The friction operator of a scene's ``[physics]`` (``hydrodynamics``, ``drag``, ``bead_radius``).

    ``"none"`` with no per-node radii: ScalarFriction(drag) (today's numbers); ``"none"`` with
    per-node radii: PerNodeFriction, zeta_i = drag a_i / bead_radius; ``"rpy"``: RPYFriction.
    """
    from .problem import ScalarFriction

    if hydrodynamics not in HYDRODYNAMICS:
        raise InputError(f"unknown hydrodynamics {hydrodynamics!r}; choose from {', '.join(HYDRODYNAMICS)}")
    if not (np.isfinite(bead_radius) and bead_radius > 0):
        raise InputError(f"bead radius must be positive and finite, got {bead_radius}")
    r_nc = np.asarray(r_nc, float)
    if hydrodynamics == "rpy":
        a_n = bead_radius if radius_n is None else radius_n
        return RPYFriction(r_nc=r_nc, radius_n=np.broadcast_to(np.asarray(a_n, float), (len(r_nc),)),
                           drag=float(drag), bead_radius=float(bead_radius), box_x=box_x,
                           image_cutoff=image_cutoff)
    if radius_n is None:
        return ScalarFriction(float(drag))
    a_n = np.broadcast_to(np.asarray(radius_n, float), (len(r_nc),))
    return PerNodeFriction(zeta_n=float(drag) * a_n / bead_radius, drag=float(drag))
