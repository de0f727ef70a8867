"""The frozen specs of a scene: one dataclass per TOML table, and :class:`Scene` holding them.

The schema, the parsing and the validation are :mod:`nonaffine.pipeline.scene`'s; what a scene
asks for, as plain values, is :func:`nonaffine.pipeline.resolve.resolve`'s. Defaults here are the
schema's defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.generators.peptide_lattice import DEFAULT_KERNEL
from ..outputs.common import UnitSpec

FIGURES = ("moduli", "nonaffinity", "relaxation", "ipr", "network")


@dataclass(frozen=True)
class NetworkSpec:
    source: str = "triangular"
    path: str = ""
    coeffs: str = ""
    boundary_tol: float = -1.0  # negative: the default rule
    prune: bool = False
    nx: int = 24
    ny: int = 24
    p: float = 0.75
    mu: float = 1.0
    kappa: float = 1e-3
    seed: int = 1
    cut_fibres: bool = False
    intact_boundary: bool = True
    top: tuple[int, ...] = ()
    bottom: tuple[int, ...] = ()
    size: int = 48
    coverage: float = 0.525
    xi: float = 10.0
    mcs: int = 4096
    psi_h: float = 1.0
    fibre_modulus: float = 1.0
    lateral_ratio: float = 1.0
    kernel: str = DEFAULT_KERNEL  # generators.peptide_lattice: "rejection-free"
    rigid: bool = False
    dimension: int = 0  # 0: from the data (file rule; 2 for triangular/peptide, 3 for fcc)
    nz: int = 4
    mapping: str = "contact"  # peptide: generators.peptide.map_snapshot
    crosslink: str = "hinged"
    crosslink_bending: float | None = None  # required for crosslink = "elastic", else absent
    bundle: str = "coupled"
    dangling: str = "keep"
    brace_scale: float = 1.0  # fibre mapping, welded / elastic: multiplier of the braces' k

    def mapping_parameters(self) -> dict:
        """The peptide mapping and the parameters it uses (keyword arguments of
        :func:`nonaffine.model.generators.peptide.map_snapshot`); {} for other sources."""
        if self.source != "peptide":
            return {}
        if self.mapping == "contact":
            return {"mapping": "contact", "E_f": self.fibre_modulus, "lateral_ratio": self.lateral_ratio}
        out = {
            "mapping": "fibre",
            "E_f": self.fibre_modulus,
            "crosslink": self.crosslink,
            "bundle": self.bundle,
            "dangling": self.dangling,
        }
        if self.crosslink == "elastic":
            out["crosslink_bending"] = self.crosslink_bending
        if self.brace_scale != 1.0:  # named only when not the mapping's own (stores of before resume)
            out["brace_scale"] = self.brace_scale
        return out

    def mapping_summary(self) -> str:
        """One line naming the mapping and its parameters ("" for non-peptide sources)."""
        p = self.mapping_parameters()
        if not p:
            return ""
        rest = ", ".join(
            f"{k} = {v!r}" if isinstance(v, str) else f"{k} = {v:g}" for k, v in p.items() if k != "mapping"
        )
        return f"peptide mapping = {p['mapping']!r}: {rest}"


@dataclass(frozen=True)
class PhysicsSpec:
    drag: float = 1.0
    bending_scale: float = 1.0
    hydrodynamics: str = "none"  # friction operator: nonaffine.physics.mobility.friction_for
    bead_radius: float = 0.5  # mobility.DEFAULT_BEAD_RADIUS (eta = drag / (6 pi a))
    solvent_viscosity: float = 0.0  # eta_s of the affine-solvent protocol (0: off)


@dataclass(frozen=True)
class DriveSpec:
    f0: float = 1.0
    balance: bool = False
    protocol: str = "boundary"  # or "affine-solvent" (problem.PROTOCOLS)


@dataclass(frozen=True)
class FrequencySpec:
    omega: tuple[float, ...] = ()
    min: float = 1e-6
    max: float = 1e2
    n: int = 81

    def values(self) -> np.ndarray:
        if self.omega:
            return np.array(self.omega, float)
        return np.logspace(np.log10(self.min), np.log10(self.max), self.n)


@dataclass(frozen=True)
class SolverSpec:
    name: str = "auto"
    floppy_tol: float | None = None  # None: chosen from the spectrum (solvers.floppy)
    rtol: float = 1e-6
    slowest_modes: int = 0
    # keep a result whose error estimate is above rtol, marked (pipeline/contract.py); out of the
    # repr so that the ensemble fingerprints of existing stores stay (resolve.fingerprint adds it)
    accept_inaccurate: bool = field(default=False, repr=False)


@dataclass(frozen=True)
class OutputSpec:
    spectra: bool = True
    modes: bool = True
    results: bool = True
    figures: tuple[str, ...] = FIGURES
    network_omega: float = -1.0  # negative: the lowest swept frequency
    per_node: bool = False
    relaxation_bins: int = 40


@dataclass(frozen=True)
class EnsembleSpec:
    seeds: tuple[int, ...] = ()  # empty: the scene's own network.seed
    xi: tuple[float, ...] = ()  # empty: the scene's own network.xi
    mcs: tuple[int, ...] = ()  # empty: the scene's own network.mcs
    kappa0: bool = False
    tau_min: float = 1e-2
    tau_max: float = 1e8
    bins: int = 50


@dataclass(frozen=True)
class PrestrainSpec:
    """``[prestrain]``: a quasi-static shear sweep instead of one response (docs/prestrain.md).
    ``strains`` empty: no sweep (the table was not given); the keys are
    :class:`nonaffine.pipeline.prestrain.PrestrainPlan`'s."""

    strains: tuple[float, ...] = ()
    prestresses: tuple[float, ...] = ()  # the strip under prestress: not run by scenes yet
    minimiser: str = "newton"
    gtol: float = 1e-10
    max_iter: int = 200
    predictor: str = "tangent"
    perturbation: float = 1e-6
    seed: int = 0
    jump_rtol: float = 1e-2
    min_step: float = 1e-5
    spectra: bool = True  # the response about each state at [frequencies] (false: static only)


@dataclass(frozen=True)
class Scene:
    """A validated scene: the tables of a TOML scene file as frozen specs.

    Made by :func:`nonaffine.load_scene` (a file) or :func:`nonaffine.pipeline.scene.parse_scene`
    (text), never by hand in a run: every field has been checked against its table's keys,
    types and ranges (README.md, "Scenes"). :func:`nonaffine.run` and :func:`nonaffine.ensemble`
    resolve it once, at the top, into the values the lower layers take (the network recipe,
    the analysis request, the output plan); nothing below the pipeline receives a Scene.

    Attributes
    ----------
    network, physics, drive, frequencies, solver, outputs, units, ensemble, prestrain : specs
        The tables ``[network]``, ``[physics]``, ``[drive]``, ``[frequencies]``, ``[solver]``,
        ``[outputs]``, ``[units]``, ``[ensemble]`` and ``[prestrain]``, each with its defaults
        filled in (``prestrain.strains`` empty: no sweep).
    source : str
        Where the scene came from (a path, or ``"<default>"`` for the embedded default).
    text : str
        The scene's TOML text as read (written into results.h5 for provenance).
    base_dir : str
        The folder relative paths in the scene are taken from (the scene file's folder).
    """

    network: NetworkSpec = field(default_factory=NetworkSpec)
    physics: PhysicsSpec = field(default_factory=PhysicsSpec)
    drive: DriveSpec = field(default_factory=DriveSpec)
    frequencies: FrequencySpec = field(default_factory=FrequencySpec)
    solver: SolverSpec = field(default_factory=SolverSpec)
    outputs: OutputSpec = field(default_factory=OutputSpec)
    units: UnitSpec = field(default_factory=UnitSpec)
    ensemble: EnsembleSpec = field(default_factory=EnsembleSpec)
    prestrain: PrestrainSpec = field(default_factory=PrestrainSpec)
    source: str = "<default>"
    text: str = ""
    base_dir: str = "."

    def resolve(self, relative: str) -> Path:
        """The path ``relative`` as the scene means it: absolute paths as they are, others
        taken from :attr:`base_dir`."""
        p = Path(relative)
        return p if p.is_absolute() else Path(self.base_dir) / p
