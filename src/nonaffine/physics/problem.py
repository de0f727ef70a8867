"""The linear response problem as one value.

Everything that defines the overdamped steady state

.. math:: (H + i \\omega Z) U = f, \\qquad \\gamma^*(\\omega) = r \\cdot U

lives in one frozen :class:`ResponseProblem`: the Hessian H (sparse, n x n, n = d N), the
friction Z (:class:`ScalarFriction` zeta I today; an operator such as the inverse of a mobility
matrix later), the drive f, the read-out r, the floppy policy, the dimension d and the protocol.
Every solver takes it with one signature (``solvers.solve(problem, omega_w, *, rtol, progress,
basis)``) and knows nothing else about fibres; :func:`boundary_problem` builds it for a network
under the paper's boundary drive. Letters: d degree of freedom, n node, w frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

#: "boundary": the paper's boundary drive (f on the top and bottom rows, r the strain read-out);
#: "affine-solvent": the bulk protocol (docs/conventions.md "Bulk protocol"; f = Xi, r = H^+ Xi).
PROTOCOLS = ("boundary", "affine-solvent")


@dataclass(frozen=True)
class ScalarFriction:
    """Free-draining friction Z = zeta I (zeta = 6 pi a nu, force / velocity)."""

    zeta: float

    kind = "free-draining"

    def __post_init__(self):
        if not (np.isfinite(self.zeta) and self.zeta > 0):
            raise InputError(f"drag zeta must be positive and finite, got {self.zeta}")

    @property
    def is_scalar(self) -> bool:
        return True

    def matrix(self, n: int) -> sp.csc_matrix:
        """Z as a sparse (n, n) matrix."""
        return self.zeta * sp.identity(n, format="csc")

    def apply(self, X):
        """Z X for X of shape (n,) or (n, k)."""
        return self.zeta * np.asarray(X)

    def describe(self) -> str:
        return f"free-draining, zeta = {self.zeta:g}"


@dataclass(frozen=True, eq=False)
class ResponseProblem:
    """One linear response problem: (H + i w Z) U = f, read out as r . U.

    Parameters
    ----------
    H : (n, n) sparse matrix
        Hessian (energy / length^2), symmetric, with prestress terms.
    f_d : (n,) float
        Drive (force amplitude).
    r_d : (n,) float or None
        Read-out: the complex strain is r . U. ``None``: the solvers judge accuracy on f . U.
    friction : ScalarFriction or a friction operator
        The friction operator Z (ScalarFriction, or PerNodeFriction / RPYFriction of
        :mod:`nonaffine.physics.mobility`: same interface, ``is_scalar`` False).
    dimension : int
        2 or 3; n = dimension * N.
    floppy_tol : float or None
        Eigenvalues at or below ``floppy_tol * lambda_max`` are floppy; ``None`` (the default)
        lets the solver choose the threshold from the spectrum (docs/conventions.md "Modes").
    protocol : str
        "boundary" (the paper's boundary drive) or "affine-solvent" (a fully periodic network in
        an affinely flowing solvent: f = Xi, the non-affine force field, and r = u* = H^+ Xi;
        :func:`bulk_problem`).
    """

    H: sp.spmatrix
    f_d: np.ndarray
    r_d: np.ndarray | None
    friction: ScalarFriction  # or any operator with its interface (nonaffine.physics.mobility)
    dimension: int = 2
    floppy_tol: float | None = None
    protocol: str = "boundary"

    def __post_init__(self):
        n = self.H.shape[0]
        if self.H.shape != (n, n):
            raise InputError(f"the Hessian must be square, got shape {self.H.shape}")
        if self.dimension not in (2, 3):
            raise InputError(f"dimension must be 2 or 3, got {self.dimension}")
        if n % self.dimension:
            raise InputError(f"a {n} x {n} Hessian cannot be {self.dimension}D (n must be a multiple of d)")
        for name in ("f_d", "r_d"):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, float)
            if v.shape != (n,):
                raise InputError(f"{name} has shape {v.shape}, the Hessian needs ({n},)")
            if not np.isfinite(v).all():
                raise InputError(f"{name} has non-finite entries")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        if self.floppy_tol is not None and not (0 <= self.floppy_tol < 1):
            raise InputError(f"floppy tolerance must be in [0, 1), got {self.floppy_tol}")
        if self.protocol not in PROTOCOLS:
            raise InputError(f"unknown protocol {self.protocol!r}; choose from {', '.join(PROTOCOLS)}")
        if self.protocol == "affine-solvent" and not self.friction.is_scalar:
            raise InputError(
                f"the affine-solvent protocol supports only a scalar friction, got {self.friction.describe()}"
            )

    @property
    def n_dof(self) -> int:
        return self.H.shape[0]

    @property
    def n_nodes(self) -> int:
        return self.n_dof // self.dimension

    @property
    def drag(self) -> float:
        """zeta of a scalar friction (the solvers' fast path)."""
        if not self.friction.is_scalar:
            raise InputError(f"this route needs a scalar friction, got {self.friction.describe()}")
        return self.friction.zeta

    @property
    def read_d(self) -> np.ndarray:
        """The read-out, or the drive where none is given."""
        return self.f_d if self.r_d is None else self.r_d


def boundary_problem(
    net, drive, *, H=None, drag: float = 1.0, floppy_tol: float | None = None, bending_scale: float = 1.0, friction=None
) -> ResponseProblem:
    """The paper's problem for ``net`` under ``drive`` (:func:`drive.shear_drive`).

    ``friction``: a friction operator (:mod:`nonaffine.physics.mobility`); default ScalarFriction(drag)."""
    if H is None:
        from .hessian import assemble_hessian

        H = assemble_hessian(net, bending_scale=bending_scale)
    if H.shape != (net.n_dof, net.n_dof):
        raise InputError(f"Hessian has shape {H.shape}, the network needs {(net.n_dof, net.n_dof)}")
    d = net.n_dof // net.n_nodes if net.n_nodes else 2
    friction = ScalarFriction(float(drag)) if friction is None else friction
    return ResponseProblem(H=H, f_d=drive.f_d, r_d=drive.r_d, friction=friction, dimension=d, floppy_tol=floppy_tol)


def bulk_problem(
    H, xi_d, *, drag: float = 1.0, u_d=None, dimension: int = 2, floppy_tol: float | None = None
) -> ResponseProblem:
    """The affine-solvent problem (docs/conventions.md "Bulk protocol"): drive Xi (force per unit
    strain, (n,)), read-out u* = H^+ Xi (``u_d``, (n,); None before the static solve), scalar
    friction zeta = ``drag``. G*(w) - G(0) = i w zeta u* . U(w) / V (:mod:`nonaffine.physics.bulk`)."""
    return ResponseProblem(
        H=H,
        f_d=xi_d,
        r_d=u_d,
        friction=ScalarFriction(float(drag)),
        dimension=dimension,
        floppy_tol=floppy_tol,
        protocol="affine-solvent",
    )
