"""The public pipeline: network -> Hessian -> response -> observables.

The result types (:class:`Spectra`, :class:`Modes`) and the classic entry points; each
``compute_*`` is a thin wrapper of :func:`nonaffine.pipeline.analysis.analyse`, which owns the route.
The command line and the workflows call these functions; nothing here parses files or options.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .physics.drive import Drive
from .errors import InputError
from .model.network import Network
from .observables import moduli as obs
from . import solvers
from .solvers import modal, partial
from .solvers.policy import Needs


@dataclass(frozen=True)
class Spectra:
    """The frequency response of one network, in simulation units.

    Arrays have shape (n_omega,), in the order the frequencies were given. ``U_wd`` (complex,
    (n_omega, 2N)) is kept only when asked for (``keep_displacements``).
    """

    omega_w: np.ndarray
    G_storage_w: np.ndarray
    G_loss_w: np.ndarray
    G_aff: float
    gamma_w: np.ndarray
    nonaffinity_w: np.ndarray | None
    nonaffinity_weighted_w: np.ndarray | None
    n_excluded_w: np.ndarray | None
    G_storage_per_node_w: np.ndarray | None
    G_loss_per_node_w: np.ndarray | None
    drive: Drive
    drag: float
    info: solvers.SolveInfo
    U_wd: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    def fit(self, window=(0.2, 0.8)) -> obs.SpectrumFit:
        return obs.fit_spectrum(self.omega_w, self.G_storage_w, self.nonaffinity_w, window=window)


@dataclass(frozen=True)
class Modes:
    """Normal modes of H: eigenvalues, relaxation times and (if computed) localisation.

    ``ipr_a`` and ``participation_a`` are None when eigenvectors were not computed. ``note``
    says what the eigenvalues are when they are not H's (the pencil (H, Z) of a non-scalar
    friction: eigenvalue = zeta / tau); empty for H's own.
    """

    lambda_a: np.ndarray
    tau_a: np.ndarray
    ipr_a: np.ndarray | None
    participation_a: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float
    drag: float
    n_nodes: int
    note: str = ""

    @property
    def n_floppy(self) -> int:
        return int(self.floppy_a.sum())

    def distribution(self, n_bins: int = 40) -> obs.Histogram:
        return obs.relaxation_time_distribution(self.tau_a, n_bins)

    def tau_m(self, n_bins: int = 40) -> float | None:
        """The interior maximum of the density in log tau (observables.main_peak); None if none."""
        return obs.main_peak(self.distribution(n_bins))


def check_positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"{name} must be positive and finite, got {value}")
    return float(value)


def check_frequencies(omega_w) -> np.ndarray:
    w = np.asarray(omega_w, float).reshape(-1)
    if w.size == 0:
        raise InputError("no frequencies given")
    bad = ~(np.isfinite(w) & (w > 0))
    if bad.any():
        raise InputError(f"frequencies must be positive and finite, got {w[bad][0]}")
    return w


def compute_modes(net: Network, *, drag: float = 1.0, vectors: bool = True,
                  floppy_tol: float | None = None, hessian=None,
                  basis: modal.ModalBasis | None = None, protocol: str = "boundary") -> Modes:
    """All modes of the network by dense eigen-decomposition (eigenvalues only if not ``vectors``).

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=False, modes="all")``)."""
    from .pipeline.analysis import analyse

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
    from .pipeline.analysis import analyse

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
    from .pipeline.analysis import analyse

    a = analyse(net, omega_w, needs=Needs(spectra=True), rtol=rtol, solver=solver, drag=drag, f0=f0,
                balance=balance, floppy_tol=floppy_tol, hessian=hessian, basis=basis,
                nonaffinity=nonaffinity, per_node=per_node, keep_displacements=keep_displacements,
                progress=progress)
    return a.spectra, a.basis if a.route.solver == "modal" else None
