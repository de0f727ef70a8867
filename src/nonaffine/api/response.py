"""The public pipeline: network -> Hessian -> response -> observables.

The result types (:class:`Spectra`, :class:`Modes`) and the classic entry points; each
``compute_*`` is a thin wrapper of :func:`nonaffine.pipeline.analysis.analyse`, which owns the route.
The command line and the workflows call these functions; nothing here parses files or options.
"""

from __future__ import annotations


from ..observables.results import BulkSpectra, Modes, Spectra  # noqa: F401  (public result types)
from ..util.checks import check_frequencies, check_positive  # noqa: F401
from ..model.network import Network
from ..solvers import modal, partial
from ..solvers.policy import Needs


def compute_modes(net: Network, *, drag: float = 1.0, vectors: bool = True,
                  floppy_tol: float | None = None, hessian=None,
                  basis: modal.ModalBasis | None = None, protocol: str = "boundary") -> Modes:
    """All modes of the network by dense eigen-decomposition (eigenvalues only if not ``vectors``).

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=False, modes="all")``)."""
    from ..pipeline.analysis import analyse

    a = analyse(net, needs=Needs(spectra=False, modes="all", vectors=vectors), drag=drag,
                floppy_tol=floppy_tol, hessian=hessian, basis=basis, protocol=protocol)
    return a.modes


def compute_slow_modes(net: Network, k: int, *, drag: float = 1.0, floppy_tol: float | None = None,
                       hessian=None, progress: bool = False,
                       protocol: str = "boundary") -> tuple[Modes, partial.PartialModes]:
    """The k slowest non-floppy modes (and all floppy ones) by shift-invert block Krylov: relaxation
    times and IPR at sizes where the dense decomposition does not fit. ``Modes.distribution``
    is then the distribution of these modes only; the full one is
    :func:`solvers.spectral_density.relaxation_time_density`. A thin wrapper of
    :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=False, modes="slowest", slowest=k)``)."""
    from ..pipeline.analysis import analyse

    a = analyse(net, needs=Needs(spectra=False, modes="slowest", vectors=True, slowest=int(k)), drag=drag,
                floppy_tol=floppy_tol, hessian=hessian, progress=progress, protocol=protocol)
    return a.modes, a.slow


def compute_spectra(net: Network, omega_w, *, drag: float = 1.0, f0: float = 1.0,
                    balance: bool = False, solver: str = "auto", floppy_tol: float | None = None,
                    hessian=None, nonaffinity: bool = True, per_node: bool = False,
                    keep_displacements: bool = False, basis: modal.ModalBasis | None = None,
                    progress: bool = False, rtol: float = 1e-6) -> tuple[Spectra, modal.ModalBasis | None]:
    """G'(w), G''(w), Gamma(w) of ``net`` driven by the boundary shear force.

    ``rtol`` is the requested relative accuracy of G' and G'' (each, at every frequency);
    ``floppy_tol`` the relative floppy threshold (None, the default: chosen from the spectrum by
    :func:`solvers.floppy.floppy_threshold`; ``spectra.info.floppy_tol`` reports the one used);
    ``solver="auto"`` picks the cheapest route that meets it (:func:`solvers.choose_route`),
    and ``spectra.info`` reports the route taken and its achieved error estimate.

    Returns the spectra and, for the modal route, the eigen-decomposition (so that a caller
    that also wants modes does not decompose twice). A thin wrapper of
    :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=True)``).
    """
    from ..pipeline.analysis import analyse

    a = analyse(net, omega_w, needs=Needs(spectra=True), rtol=rtol, solver=solver, drag=drag, f0=f0,
                balance=balance, floppy_tol=floppy_tol, hessian=hessian, basis=basis,
                nonaffinity=nonaffinity, per_node=per_node, keep_displacements=keep_displacements,
                progress=progress)
    return a.spectra, a.basis if a.route.solver == "modal" else None


def compute_bulk_spectra(net: Network, omega_w, *, drag: float = 1.0, solvent_viscosity: float = 0.0,
                         solver: str = "auto", rtol: float = 1e-6, floppy_tol: float | None = None,
                         bending_scale: float = 1.0, hessian=None,
                         basis: modal.ModalBasis | None = None, keep_displacements: bool = False,
                         progress: bool = False) -> tuple[BulkSpectra, modal.ModalBasis | None]:
    """G*(w) and Gamma_bulk(w) of a fully periodic ``net`` in an affinely flowing solvent.

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` with ``protocol="affine-solvent"``
    (which owns the route; the numerics are :func:`sweep`'s).

    Parameters
    ----------
    net : Network, periodic in every direction (``box_y``)
    omega_w : (n_omega,) float, angular frequencies (1 / time)
    drag : zeta (force / velocity)
    solvent_viscosity : eta_s (modulus x time); adds i w eta_s to G* (0, the default: off)
    solver : "auto", "modal", "direct" or "krylov" (:func:`solvers.choose_solver`)
    rtol : requested relative accuracy of G' and G'' (relative to G* itself)
    floppy_tol, bending_scale, hessian, basis : as in :func:`nonaffine.api.compute_spectra`
        (a given ``hessian`` serves the solves; Xi, G_A and G(0) always come from the analytic
        group blocks, so it must be the analytic Hessian's equal)

    Returns the spectra and, for the modal route, the eigen-decomposition.
    """
    from ..pipeline.analysis import analyse

    a = analyse(net, omega_w, needs=Needs(spectra=True), protocol="affine-solvent", solvent_viscosity=solvent_viscosity,
                drag=drag, solver=solver, rtol=rtol, floppy_tol=floppy_tol, bending_scale=bending_scale,
                hessian=hessian, basis=basis, keep_displacements=keep_displacements, progress=progress)
    return a.spectra, a.basis if a.route.solver == "modal" else None
