"""Solvers of the overdamped steady state (H + i w Z) U = f for many frequencies.

Every route takes the problem value (:class:`nonaffine.physics.problem.ResponseProblem`) with one signature
and knows nothing about fibres:

    SOLVERS[name](problem, omega_w, *, rtol, progress=False, basis=None) -> Response

``Response.U_wd`` has shape (n_omega, n), complex; the in-phase amplitude is Re U and the
out-of-phase amplitude is -Im U; ``Response.info`` is a :class:`SolveInfo`, ``Response.basis``
what the route can reuse (ModalBasis, PencilBasis or None). A non-scalar friction (hydrodynamics)
has the dense ``pencil`` and the matrix-free ``hydro-krylov``. The dense modal sum (:mod:`.modal`)
is the reference for every other route. Which route a request takes, and every size limit, is
decided in one place: :mod:`.policy` (:func:`choose_route`).
"""

from __future__ import annotations

from . import direct, hydro_krylov, krylov, modal, pencil, policy
from .base import Response, SolveInfo
from .deflation import deflating
from .policy import AUTO_MODAL_MAX_DOF, KRYLOV_MIN_RTOL, Needs, Route, choose_route


def _auto(problem, omega_w, *, rtol: float = 1e-6, progress: bool = False, basis=None) -> Response:
    """The route :func:`choose_route` picks for the response alone (modal when ``basis`` is given)."""
    name = "modal" if basis is not None and problem.friction.is_scalar else choose_route(problem, rtol, Needs()).solver
    return SOLVERS[name](problem, omega_w, rtol=rtol, progress=progress, basis=basis)


#: name -> solve(problem, omega_w, *, rtol, progress, basis) -> Response ("auto" asks the policy).
#: Every route solves on the complement of the rigid translations when the drive has no net force
#: (:mod:`.deflation`: exact, and it keeps round-off on them out of the read-out).
SOLVERS = {
    "auto": _auto,
    **{
        name: deflating(route)
        for name, route in (
            ("modal", modal.solve),
            ("direct", direct.solve),
            ("krylov", krylov.solve),
            ("pencil", pencil.solve),
            ("hydro-krylov", hydro_krylov.solve),
        )
    },
}


def choose_solver(name: str, n_dof: int, rtol: float = 1e-6) -> str:
    """The response route for a scalar friction of ``n_dof`` (:func:`.policy.choose_solver`)."""
    return policy.choose_solver(name, n_dof, rtol)


def solve(
    problem, omega_w, *, solver: str = "auto", rtol: float = 1e-6, progress: bool = False, basis=None
) -> Response:
    """``SOLVERS[solver](problem, omega_w, ...)``, with a clear error for an unknown name."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose from {', '.join(SOLVERS)}")
    return SOLVERS[solver](problem, omega_w, rtol=rtol, progress=progress, basis=basis)


__all__ = [
    "AUTO_MODAL_MAX_DOF",
    "KRYLOV_MIN_RTOL",
    "Needs",
    "Response",
    "Route",
    "SOLVERS",
    "SolveInfo",
    "choose_route",
    "choose_solver",
    "direct",
    "hydro_krylov",
    "krylov",
    "modal",
    "pencil",
    "policy",
    "solve",
]
