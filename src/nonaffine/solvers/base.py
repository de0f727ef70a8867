"""Shared result type of the solvers, and their common check of the requested tolerance."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field


@dataclass(frozen=True)
class SolveInfo:
    """What a solver did and how well.

    Attributes
    ----------
    solver : str
        The route taken ("modal", "direct", ...).
    error_estimate : float
        The route's achieved error: for the exact routes (modal, direct) the largest relative
        residual ||(H + i w zeta) U - f|| / ||f|| over the frequencies, for krylov its estimate
        of the largest relative error of G' or G'' (see its module).
    n_factorizations : int
        Sparse factorisations performed (0 for the modal route).
    n_floppy : int
        Modes treated as floppy (modal route; -1 where unknown).
    floppy_tol : float
        Relative eigenvalue threshold below which a mode is floppy.
    floppy_force_fraction : float
        ||P_floppy f|| / ||f||: the share of the drive on floppy modes. Not negligible means
        the network flows: G' -> 0 as w -> 0.
    seconds : float
        Wall time of the solve.
    """

    solver: str
    error_estimate: float = float("nan")
    n_factorizations: int = 0
    n_floppy: int = -1
    floppy_tol: float = float("nan")
    floppy_force_fraction: float = float("nan")
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def check_rtol(info: SolveInfo, rtol: float | None) -> SolveInfo:
    """Warn when a route's achieved error estimate is above the requested ``rtol`` (the exact
    routes cannot do better than their round-off; krylov raises instead of returning)."""
    if rtol is not None and info.error_estimate > rtol:
        warnings.warn(
            f"{info.solver}: achieved error estimate {info.error_estimate:.1e} is above the requested rtol {rtol:g}",
            RuntimeWarning,
            stacklevel=3,
        )
    return info


@dataclass(frozen=True, eq=False)
class Response:
    """What every solver returns: ``solve(problem, omega_w, *, rtol, progress, basis) -> Response``.

    Attributes
    ----------
    U_wd : (n_omega, n) complex
        Displacement amplitudes; in-phase Re U, out-of-phase -Im U (length / force x force).
    info : SolveInfo
        The route taken and how well it did.
    basis : object or None
        What the route can reuse for another sweep of the same problem (``ModalBasis`` for modal,
        ``PencilBasis`` for pencil, None for the sparse routes).
    """

    U_wd: object
    info: SolveInfo
    basis: object = None


def scalar_drag(problem, route: str) -> float:
    """zeta of ``problem``'s friction, or SolverError: ``route`` has only a scalar-friction kernel."""
    from ..errors import SolverError

    if not problem.friction.is_scalar:
        raise SolverError(
            f"route {route} supports only scalar friction, this problem has "
            f'{problem.friction.describe()}: use solver = "auto", "pencil" or "hydro-krylov"'
        )
    return float(problem.friction.zeta)
