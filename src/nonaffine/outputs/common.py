"""What the CSV tables (:mod:`.tables`) and results.h5 (:mod:`.hdf5`) share: the experimental
units of the outputs (docs/conventions.md "Units"), and the protocol of a spectra value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class UnitSpec:
    """The scene's ``[units]`` table: experimental units of the outputs (SI) and its defaults."""

    experimental: bool = False
    young_modulus: float = 1e9
    bead_radius: float = 1e-8
    viscosity: float = 1e-3


@dataclass(frozen=True)
class ExperimentalUnits:
    """Conversion to experimental units (docs/conventions.md "Units").

    The lattice spacing and the slab thickness are both taken equal to the bead diameter 2a, so
    k = E_f 2a and the time unit is zeta / k = 6 pi a nu / (E_f 2a) = 3 pi nu / E_f; a 2D
    modulus in units of k (force / length) spread over the slab thickness 2a is G k / (2a) = G E_f.

    With simulation units l0 = 1, k = 1, zeta = 1: omega [rad/s] = omega_sim E_f / (3 pi nu),
    tau [s] = tau_sim 3 pi nu / E_f, G [Pa] = G_sim E_f. The paper prints tau = tau_sim / E_f
    and omega = omega_sim E_f, which leaves the length 2a and the factor 3 pi nu implicit.
    """

    young_modulus: float = 1e9
    bead_radius: float = 1e-8
    viscosity: float = 1e-3

    @property
    def time_unit(self) -> float:
        """zeta / k in seconds."""
        return 3 * np.pi * self.viscosity / self.young_modulus

    @property
    def modulus_unit(self) -> float:
        """Pa per simulation modulus unit (k / l0 over a slab of thickness l0 = 2a)."""
        return self.young_modulus

    def describe(self) -> str:
        return (
            f"experimental units: E_f = {self.young_modulus:g} Pa, a = {self.bead_radius:g} m, "
            f"nu = {self.viscosity:g} Pa s; l0 = slab thickness = 2a, k = E_f 2a; "
            f"time unit zeta/k = 3 pi nu / E_f = {self.time_unit:.6g} s; modulus unit E_f"
        )


def protocol_of(spectra) -> str:
    """The protocol of a spectra value: "affine-solvent" (bulk.BulkSpectra) or "boundary"."""
    return getattr(spectra, "protocol", "boundary")
