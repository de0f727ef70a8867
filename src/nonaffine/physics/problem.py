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

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from ..errors import InputError, RangeError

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

    def scaled(self) -> tuple[ResponseProblem, Scaling]:
        """This problem in its own units, and the :class:`Scaling` back (docs/conventions.md
        "Scaled units"): H by the power of two of its largest entry, f and r by theirs, a scalar
        zeta by its own (a friction operator is kept). Every factor is a power of two, so the
        scaled problem is this one exactly (no rounding) and a solver's answer scaled back is
        the answer it gives on the user's numbers wherever those do not over- or underflow."""
        e_H = _exponent(self.H.data if sp.issparse(self.H) else self.H) if _scalable(self.H) else 0
        e_f = _exponent(self.f_d)
        e_r = e_f if self.r_d is None else _exponent(self.r_d)
        e_Z = _exponent(self.friction.zeta) if self.friction.is_scalar else 0
        fr = ScalarFriction(float(np.ldexp(self.friction.zeta, -e_Z))) if self.friction.is_scalar else self.friction
        problem = replace(
            self,
            H=_times_power(self.H, -e_H),
            f_d=np.ldexp(self.f_d, -e_f),
            r_d=None if self.r_d is None else np.ldexp(self.r_d, -e_r),
            friction=fr,
        )
        return problem, Scaling(e_H=e_H, e_f=e_f, e_r=e_r, e_Z=e_Z)


def _scalable(H) -> bool:
    return sp.issparse(H) or isinstance(H, np.ndarray)


def _exponent(x) -> int:
    """e with the largest |x| in [2^(e-1), 2^e) (0 for no entries, zeros or non-finite ones)."""
    m = float(np.max(np.abs(x))) if np.size(x) else 0.0
    return int(np.frexp(m)[1]) if np.isfinite(m) and m > 0 else 0


def _times_power(H, e: int):
    """H 2^e, exactly (entry by entry: no intermediate 2^e that could overflow)."""
    if e == 0 or not _scalable(H):
        return H
    if sp.issparse(H):
        H = H.copy()
        H.data = np.ldexp(H.data, e)
        return H
    return np.ldexp(H, e)


def ldexp(x, e: int):
    """x 2^e for real or complex arrays (numpy's ldexp takes real ones only)."""
    x = np.asarray(x)
    if np.iscomplexobj(x):
        out = np.empty_like(x)
        out.real, out.imag = np.ldexp(x.real, e), np.ldexp(x.imag, e)
        return out
    return np.ldexp(x, e)


@dataclass(frozen=True)
class Scaling:
    """How a problem's own units (:meth:`ResponseProblem.scaled`) map back to the user's.

    H = 2^e_H H', f = 2^e_f f', r = 2^e_r r', zeta = 2^e_Z zeta'. Then (H + i w zeta) U = f is
    (H' + i w' zeta') U' = f' with w = 2^(e_H - e_Z) w' and U = 2^(e_f - e_H) U'; eigenvalues
    lambda = 2^e_H lambda', times tau = 2^(e_Z - e_H) tau', the read-out gamma = r . U =
    2^(e_r + e_f - e_H) gamma'. Everything is formed in the scaled units and only the reported
    numbers are scaled back (exactly: powers of two), so no intermediate over- or underflows
    where the answer itself is a finite double.
    """

    e_H: int = 0
    e_f: int = 0
    e_r: int = 0
    e_Z: int = 0

    def omega(self, omega_w) -> np.ndarray:
        """The scaled frequencies w' = w zeta / 2^e_H (in units of 2^e_H / zeta)."""
        return np.ldexp(np.asarray(omega_w, float), self.e_Z - self.e_H)

    def displacement(self, U):
        """U = 2^(e_f - e_H) U'."""
        return ldexp(U, self.e_f - self.e_H)

    def strain(self, gamma):
        """gamma = r . U = 2^(e_r + e_f - e_H) gamma'."""
        return ldexp(gamma, self.e_r + self.e_f - self.e_H)

    def eigenvalue(self, lam):
        """lambda = 2^e_H lambda'."""
        return ldexp(lam, self.e_H)

    def time(self, tau):
        """tau = 2^(e_Z - e_H) tau' (tau = zeta / lambda)."""
        return ldexp(tau, self.e_Z - self.e_H)

    def rate(self, rate):
        """1 / tau = 2^(e_H - e_Z) (1 / tau')."""
        return ldexp(rate, self.e_H - self.e_Z)

    def drive(self, drive):
        """The boundary drive (:class:`~nonaffine.physics.drive.Drive`) in the scaled units:
        f' and r' as the scaled problem's, sigma and f0 by 2^-e_f. Moduli formed with it are
        2^(e_r - e_H) G (:meth:`modulus`)."""
        return replace(
            drive,
            f_d=np.ldexp(drive.f_d, -self.e_f),
            r_d=np.ldexp(drive.r_d, -self.e_r),
            sigma=float(np.ldexp(drive.sigma, -self.e_f)),
            f0=float(np.ldexp(drive.f0, -self.e_f)),
        )

    def modulus(self, G, *, read_out: bool = True):
        """G = sigma / gamma = 2^(e_H - e_r) G' (``read_out``: through r; the per-node moduli
        read U directly, 2^e_H G')."""
        return ldexp(G, self.e_H - (self.e_r if read_out else 0))

    def basis(self, b, *, to_user: bool = True):
        """A decomposition (ModalBasis, PencilBasis) of H' in the user's units (``to_user``) or
        one of H in the scaled units: its eigenvalues, rates and reference drag scaled; the
        vectors are the same."""
        if b is None:
            return None
        s = 1 if to_user else -1
        scale = {"lambda_a": self.e_H, "lambda_raw_a": self.e_H, "rate_a": self.e_H - self.e_Z}
        scale.update(rate_raw_a=self.e_H - self.e_Z, drag=self.e_Z)
        fields = {k: ldexp(getattr(b, k), s * e) for k, e in scale.items() if hasattr(b, k)}
        if "drag" in fields:
            fields["drag"] = float(fields["drag"])
        return replace(b, **fields)


#: the frequency group w zeta / lambda_max that double precision resolves: below eps the drag
#: is under the round-off of the stiffest modes; above W_ZETA_MAX the in-phase strain, of order
#: lambda / (w zeta)^2 of the drive, leaves the range of a double (its square underflows)
W_ZETA_MIN = float(np.finfo(float).eps)
W_ZETA_MAX = 1e150


def check_frequency_group(problem: ResponseProblem, omega_w) -> None:
    """RangeError when w zeta / lambda_max (lambda_max by Gershgorin) of the scaled ``problem``
    at its scaled frequencies ``omega_w`` is outside [W_ZETA_MIN, W_ZETA_MAX]."""
    if not (problem.friction.is_scalar and sp.issparse(problem.H)) or problem.H.nnz == 0:
        return
    top = float(abs(problem.H).sum(axis=1).max())
    g = np.asarray(omega_w, float) * problem.friction.zeta / top
    for bad, side, limit in ((g < W_ZETA_MIN, "below", W_ZETA_MIN), (g > W_ZETA_MAX, "above", W_ZETA_MAX)):
        if bad.any():
            raise RangeError(
                f"w zeta / lambda_max = {g[bad][0]:.3g} is {side} {limit:.3g}, beyond what double precision "
                "resolves (the drag against the stiffest modes): choose w and zeta within that range"
            )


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
