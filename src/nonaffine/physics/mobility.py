"""Friction operators beyond a scalar drag: per-node drag and Rotne-Prager-Yamakawa hydrodynamics.

The steady state solves (H + i w Z) U = f with a friction operator Z (docs/conventions.md,
"Friction beyond a scalar drag"). With hydrodynamic interactions Z = M^-1, M the mobility
(velocity / force, n x n, n = d N). Every class here has the interface of
:class:`nonaffine.physics.problem.ScalarFriction` (``kind``, ``is_scalar``, ``matrix(n)``, ``apply(X)``,
``describe()``) plus ``mobility(n)``, the dense M the pencil route (:mod:`.solvers.pencil`) uses,
and ``apply_mobility(F)``, the product M F (dense, or matrix-free by FFT for beads on a lattice,
:mod:`nonaffine.physics.mobility_fft`, which the scalable route :mod:`.solvers.hydro_krylov` uses).

The tensor (polydisperse RPY, 2D networks in a 3D fluid) and the periodic image treatment (the
regularised symmetric image sum) are in :mod:`nonaffine.physics.mobility_kernels`, re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..errors import InputError, SolverError
from .mobility_kernels import (  # noqa: F401
    DEFAULT_BEAD_RADIUS,
    HYDRODYNAMICS,
    IMAGE_REACH,
    MIN_IMAGE_CUTOFF,
    _fill_mobility,
    _image_tail,
    _numba_kernel,
    _numpy_mobility,
    _pair_block,
    _rpy_mobility,
    default_image_cutoff,
    grpy_coefficients,
    pair_blocks,
    rpy_mobility,
    translation_basis,
    zero_force_spectrum,
)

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

    def mobility_operator(self, n: int):
        """F -> M F = Z^-1 F (diagonal)."""
        m = 1.0 / self._diag(n)
        return lambda F: (m * F.T).T

    def describe(self) -> str:
        return (
            f"per-node drag, zeta_i in [{self.zeta_n.min():g}, {self.zeta_n.max():g}] (reference zeta = {self.drag:g})"
        )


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
            raise SolverError(
                "with periodic images the RPY friction exists only on zero-net-force "
                "distributions: use the pencil route, which never forms Z"
            )
        return np.linalg.inv(self._M)

    def apply(self, X):
        """Z X = M^-1 X for X of shape (n,) or (n, k) (free space only, like :meth:`matrix`)."""
        X = np.asarray(X)
        self._check_n(X.shape[0])
        if self.needs_balanced_drive:
            raise SolverError(
                "with periodic images the RPY friction exists only on zero-net-force "
                "distributions: use the pencil route, which never forms Z"
            )
        return np.linalg.solve(self._M, X)

    def apply_mobility(self, F):
        """M F for forces F of shape (n,) or (n, k) (periodic: F must have zero net force)."""
        F = np.asarray(F)
        self._check_n(F.shape[0])
        return self._M @ F

    @property
    def matrix_free(self) -> bool:
        """True when M F has an FFT product (periodic, 2D, one radius, beads on a lattice)."""
        return self._fft is not None

    @cached_property
    def _fft(self):
        from .mobility_fft import LatticeMobility, lattice_indices

        a = self.radius_n
        if (
            self.box_x is None
            or self.dimension != 2
            or not np.all(a == a[0])
            or lattice_indices(self.r_nc, self.box_x) is None
        ):
            return None
        return LatticeMobility(self.r_nc, float(a[0]), self.eta, self.box_x, self.images)

    def mobility_operator(self, n: int):
        """A callable F -> M F for (n,) or (n, k) forces: matrix-free by FFT where possible
        (:mod:`nonaffine.physics.mobility_fft`, never forming M), else the dense product."""
        self._check_n(n)
        if self._fft is not None:
            return self._fft
        return self.apply_mobility

    def describe(self) -> str:
        a = self.radius_n
        radii = f"a = {a[0]:g}" if np.all(a == a[0]) else f"a in [{a.min():g}, {a.max():g}]"
        images = f", periodic in x (L = {self.box_x:g}, {self.images} images per side)" if self.box_x else ""
        return f"RPY hydrodynamics, {radii}, zeta = {self.drag:g}, eta = {self.eta:g}{images}"


def friction_for(
    r_nc,
    *,
    drag: float,
    hydrodynamics: str = "none",
    bead_radius: float = DEFAULT_BEAD_RADIUS,
    radius_n=None,
    box_x: float | None = None,
    image_cutoff: int | None = None,
):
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
        return RPYFriction(
            r_nc=r_nc,
            radius_n=np.broadcast_to(np.asarray(a_n, float), (len(r_nc),)),
            drag=float(drag),
            bead_radius=float(bead_radius),
            box_x=box_x,
            image_cutoff=image_cutoff,
        )
    if radius_n is None:
        return ScalarFriction(float(drag))
    a_n = np.broadcast_to(np.asarray(radius_n, float), (len(r_nc),))
    return PerNodeFriction(zeta_n=float(drag) * a_n / bead_radius, drag=float(drag))
