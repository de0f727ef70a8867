"""The public pipeline: network -> Hessian -> response -> observables.

The command line and the workflows call these functions; nothing here parses files or options.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .drive import Drive, affine_modulus, shear_drive
from .errors import InputError
from .hessian import assemble_hessian
from .network import Network
from . import observables as obs
from . import solvers
from .solvers import direct, krylov, modal, partial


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

    ``ipr_a`` and ``participation_a`` are None when eigenvectors were not computed.
    """

    lambda_a: np.ndarray
    tau_a: np.ndarray
    ipr_a: np.ndarray | None
    participation_a: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float
    drag: float
    n_nodes: int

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
                  basis: modal.ModalBasis | None = None) -> Modes:
    """All modes of the network by dense eigen-decomposition (eigenvalues only if not ``vectors``)."""
    drag = check_positive("drag", drag)
    if basis is None:
        H = assemble_hessian(net) if hessian is None else hessian
        basis = modal.decompose(H, floppy_tol=floppy_tol, vectors=vectors)
    ipr = pr = None
    if vectors and basis.h_da is not None:
        ipr = obs.inverse_participation(basis.h_da, net.dimension)
        pr = obs.participation_ratio(ipr, net.n_nodes)
    return Modes(lambda_a=basis.lambda_a, tau_a=obs.relaxation_times(basis.lambda_a, drag),
                 ipr_a=ipr, participation_a=pr, floppy_a=basis.floppy_a,
                 floppy_tol=basis.floppy_tol, drag=drag, n_nodes=net.n_nodes)


def compute_slow_modes(net: Network, k: int, *, drag: float = 1.0, floppy_tol: float | None = None,
                       hessian=None, progress: bool = False) -> tuple[Modes, partial.PartialModes]:
    """The k slowest non-floppy modes (and all floppy ones) by shift-invert block Krylov: relaxation
    times and IPR at sizes where the dense decomposition does not fit. ``Modes.distribution``
    is then the distribution of these modes only; the full one is
    :func:`solvers.spectral_density.relaxation_time_density`."""
    drag = check_positive("drag", drag)
    H = assemble_hessian(net) if hessian is None else hessian
    pm = partial.slowest_modes(H, int(k), floppy_tol=floppy_tol, vectors=True, progress=progress)
    ipr = obs.inverse_participation(pm.h_da, net.dimension)
    modes = Modes(lambda_a=pm.lambda_a, tau_a=obs.relaxation_times(pm.lambda_a, drag), ipr_a=ipr,
                  participation_a=obs.participation_ratio(ipr, net.n_nodes), floppy_a=pm.floppy_a,
                  floppy_tol=pm.floppy_tol, drag=drag, n_nodes=net.n_nodes)
    return modes, pm


def compute_spectra(net: Network, omega_w, *, drag: float = 1.0, f0: float = 1.0,
                    balance: bool = False, solver: str = "auto", floppy_tol: float | None = None,
                    hessian=None, nonaffinity: bool = True, per_node: bool = False,
                    keep_displacements: bool = False, basis: modal.ModalBasis | None = None,
                    progress: bool = False, rtol: float = 1e-6) -> tuple[Spectra, modal.ModalBasis | None]:
    """G'(w), G''(w), Gamma(w) of ``net`` driven by the boundary shear force.

    ``rtol`` is the requested relative accuracy of G' and G'' (each, at every frequency);
    ``floppy_tol`` the relative floppy threshold (None, the default: chosen from the spectrum by
    :func:`solvers.floppy.floppy_threshold`; ``spectra.info.floppy_tol`` reports the one used);
    ``solver="auto"`` picks the cheapest route that meets it (:func:`solvers.choose_solver`),
    and ``spectra.info`` reports the route taken and its achieved error estimate.

    Returns the spectra and, for the modal route, the eigen-decomposition (so that a caller
    that also wants modes does not decompose twice).
    """
    drag = check_positive("drag", drag)
    omega_w = check_frequencies(omega_w)
    drive = shear_drive(net, f0, balance=balance)
    timings = {}
    t = time.perf_counter()
    H = assemble_hessian(net) if hessian is None else hessian
    if H.shape != (net.n_dof, net.n_dof):
        raise InputError(f"Hessian has shape {H.shape}, the network needs {(net.n_dof, net.n_dof)}")
    timings["hessian"] = time.perf_counter() - t
    if not (np.isfinite(rtol) and rtol > 0):
        raise InputError(f"rtol must be positive and finite, got {rtol}")
    name = solvers.choose_solver(solver, net.n_dof, rtol=rtol) if basis is None else "modal"
    t = time.perf_counter()
    if name == "modal":
        U_wd, info, basis = modal.solve(H, drive.f_d, omega_w, drag=drag, rtol=rtol, floppy_tol=floppy_tol,
                                         basis=basis, read_d=drive.r_d)
    elif name == "krylov":
        U_wd, info = krylov.solve(H, drive.f_d, omega_w, drag=drag, rtol=rtol, read_d=drive.r_d,
                                  floppy_tol=floppy_tol, progress=progress)
    else:
        U_wd, info = direct.solve(H, drive.f_d, omega_w, drag=drag, rtol=rtol, progress=progress)
    timings["solve"] = time.perf_counter() - t
    gamma_w = obs.complex_strain(drive, U_wd)
    G1, G2 = obs.moduli(drive, gamma_w)
    na = obs.nonaffinity(U_wd, net.dimension) if nonaffinity else None
    pn = obs.per_node_moduli(net, drive, U_wd) if per_node else (None, None)
    spectra = Spectra(
        omega_w=omega_w, G_storage_w=G1, G_loss_w=G2, G_aff=affine_modulus(net, drive),
        gamma_w=gamma_w,
        nonaffinity_w=na.mean_w if na else None,
        nonaffinity_weighted_w=na.weighted_w if na else None,
        n_excluded_w=na.n_excluded_w if na else None,
        G_storage_per_node_w=pn[0], G_loss_per_node_w=pn[1],
        drive=drive, drag=drag, info=info, U_wd=U_wd if keep_displacements else None,
        timings=timings)
    return spectra, basis if name == "modal" else None
