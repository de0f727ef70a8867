"""The result values of a response computation: small frozen records, in simulation units.

:class:`Spectra` (the boundary drive), :class:`BulkSpectra` (the affine-solvent protocol) and
:class:`Modes`. Built by :func:`nonaffine.pipeline.analysis.analyse`; read by the writers of
:mod:`nonaffine.outputs` and by users (``to_pandas``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import solvers
from ..physics.bulk import PROTOCOL, AffineResponse
from ..physics.drive import Drive
from . import moduli as obs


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


@dataclass(frozen=True)
class BulkSpectra:
    """The bulk (affine-solvent) frequency response of one network, simulation units.

    Arrays have shape (n_omega,). The fields of :class:`nonaffine.api.Spectra` that mean
    nothing here (strain read-out, boundary per-node moduli, the boundary non-affinity) are None;
    ``G_aff`` is G_A, the Born term (the modulus of an affine deformation, with prestress).
    ``G_static`` is G(0), the static non-affine modulus, and ``G_static_naive`` the same as
    G_A - Xi . u* / V in plain arithmetic (for comparison only: it cancels).
    ``error_w`` is the estimated error of G' and of G'' relative to |G*| (the larger), per
    frequency: the static part's, plus the solver's estimate on u* . U and u*'s last correction
    on the part that varies with w.
    """

    omega_w: np.ndarray
    G_storage_w: np.ndarray
    G_loss_w: np.ndarray
    G_aff: float
    G_static: float
    G_static_naive: float
    nonaffinity_bulk_w: np.ndarray
    error_w: np.ndarray
    drag: float
    solvent_viscosity: float
    info: solvers.SolveInfo
    affine: AffineResponse
    protocol: str = PROTOCOL
    dimension: int = 2
    gamma_w: None = None
    nonaffinity_w: None = None
    nonaffinity_weighted_w: None = None
    n_excluded_w: None = None
    G_storage_per_node_w: None = None
    G_loss_per_node_w: None = None
    drive: None = None
    U_wd: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    @property
    def G_A(self) -> float:
        return self.G_aff

    def fit(self, window=(0.2, 0.8)) -> obs.SpectrumFit:
        return obs.fit_spectrum(self.omega_w, self.G_storage_w, self.nonaffinity_bulk_w, window=window)
