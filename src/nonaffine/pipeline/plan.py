"""What a scene asks for, as plain frozen values: the network recipe, the analysis request, the
output plan (a :class:`RunPlan`), and per member of an ensemble (an :class:`EnsemblePlan`).

:func:`nonaffine.pipeline.resolve.resolve` makes them from a :class:`~nonaffine.pipeline.scene.Scene`,
once, at the top; ``run`` and ``ensemble`` execute them, and nothing below them sees the scene.
Every value here is immutable and hashable (tuples, numbers, strings, paths, frozen dataclasses).

    plan = resolve(load_scene("inputs/example_scene.toml"))
    net, rigidity = make_network(plan.network)                      # pipeline.build
    a = analyse(net, **plan.analysis.kwargs(), report=print)        # pipeline.analysis
    plan.outputs.files, plan.outputs.units, plan.outputs.figures    # what run writes

Letters: w frequency, e bin edge.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..outputs.common import ExperimentalUnits
from ..outputs.provenance import Provenance, provenance_of
from ..solvers.policy import Needs

#: (name, value) pairs in call order: keyword arguments as a hashable value (``dict(params)``).
Params = tuple[tuple[str, object], ...]

FIGURE_FILES = {
    "moduli": "moduli.png",
    "nonaffinity": "nonaffinity.png",
    "relaxation": "relaxation_times.png",
    "ipr": "ipr_vs_tau.png",
    "network": "network.png",
}
AGGREGATE_FILES = (
    "ensemble_members.csv",
    "ensemble_fits.csv",
    "ensemble_spectra.csv",
    "ensemble_relaxation.csv",
    "ensemble_moduli.png",
    "ensemble_nonaffinity.png",
    "ensemble_relaxation.png",
    "ensemble_ipr.png",
)
FORMAT_VERSION = 4  # of the member store; 2: tau_m is the interior maximum (observables.main_peak), NaN where
# none; 3: tau_m the fast interior peak, the second w* (G' = 1.5 G0), floppy counts, the mapping;
# 4: sparse members' kappa = 0 control counts its floppy modes and leaves them out of the KPM histogram


@dataclass(frozen=True)
class NetworkRecipe:
    """How to make the network (:func:`nonaffine.pipeline.build.make_network`).

    Attributes
    ----------
    origin : str                 the scene's name, for the errors that name one of its keys
    source : str                 "triangular" | "fcc" | "peptide" | "file"
    generator : Params           the generator's parameters (triangular: nx, ny, p, mu, kappa, seed,
                                 cut_fibres, intact_boundary; fcc: nx, ny, nz, p, mu, kappa, seed,
                                 intact_boundary; peptide: size, coverage, xi, mcs, seed, psi_h,
                                 kernel; file: path, coeffs (Path or None), dimension (2, 3 or None))
    mapping : Params             peptide: keyword arguments of ``map_snapshot``; () otherwise
    mapping_summary : str        one line naming the peptide mapping ("" otherwise)
    boundary_tol : float or None boundary detection tolerance (length units); None: the default rule
    prune : bool                 keep the largest connected component
    periodic : bool              fully periodic (the affine-solvent protocol's networks)
    top, bottom : tuple of int   atom IDs of the boundaries; () the height rule
    rigid : bool                 keep only the rigid part (``physics.rigidity.rigid_part``)
    floppy_tol : float or None   its floppy rule (None: from the spectrum)
    """

    origin: str
    source: str
    generator: Params
    mapping: Params = ()
    mapping_summary: str = ""
    boundary_tol: float | None = None
    prune: bool = False
    periodic: bool = False
    top: tuple[int, ...] = ()
    bottom: tuple[int, ...] = ()
    rigid: bool = False
    floppy_tol: float | None = None

    @property
    def inputs(self) -> tuple[str, ...]:
        """The files the recipe reads (a data file and its potentials file)."""
        if self.source != "file":
            return ()
        g = dict(self.generator)
        return tuple(str(p) for p in (g["path"], g["coeffs"]) if p is not None)


@dataclass(frozen=True)
class AnalysisRequest:
    """The keyword arguments of :func:`nonaffine.pipeline.analysis.analyse`, as values.

    ``omega_w`` (W,) and ``tau_edges`` (bins + 1,) are tuples of floats (time^-1 and time), which
    :meth:`kwargs` gives back as arrays, bit for bit. The boundary drive (``f0``, ``balance``)
    is None / False under ``protocol = "affine-solvent"``, the solvent viscosity 0 under "boundary".
    """

    omega_w: tuple[float, ...] | None
    needs: Needs
    rtol: float
    solver: str
    drag: float
    hydrodynamics: str
    bead_radius: float
    f0: float | None
    balance: bool
    protocol: str
    solvent_viscosity: float
    bending_scale: float
    floppy_tol: float | None
    per_node: bool
    n_bins: int
    distribution: bool
    picture_omega: float | None = None
    tau_edges: tuple[float, ...] | None = None
    accept_inaccurate: bool = False

    def provenance(self, **more) -> Provenance:
        """Every option of this request that changes a number (:mod:`nonaffine.outputs.provenance`:
        the keys that apply to its protocol and friction), and ``more`` (source, scene_sha256, ...)."""
        boundary = self.protocol == "boundary"
        return provenance_of(
            protocol=self.protocol,
            hydrodynamics=self.hydrodynamics,
            drag=self.drag,
            bead_radius=self.bead_radius,
            solvent_viscosity=self.solvent_viscosity,
            f0=(1.0 if self.f0 is None else self.f0) if boundary else None,
            balance=self.balance if boundary else None,
            bending_scale=self.bending_scale,
            floppy_tol=self.floppy_tol,
            solver=self.solver,
            rtol=self.rtol,
            **more,
        )

    def kwargs(self) -> dict:
        """``analyse(net, **request.kwargs(), report=..., progress=..., floppy_space=...)``."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("omega_w", "tau_edges"):
            if out[name] is not None:
                out[name] = np.array(out[name], float)
        return out


@dataclass(frozen=True)
class OutputPlan:
    """What ``run`` writes and the words it writes with them.

    Attributes
    ----------
    spectra, modes, results : bool   spectra.csv, modes.csv, results.h5
    figures : tuple of str           figure names (:data:`FIGURE_FILES`)
    network_omega : float            frequency of the network picture (time^-1)
    units : ExperimentalUnits or None   experimental units of the tables, None: simulation only
    source : str                     the scene's name (in every header)
    text : str                       the scene's TOML text (results.h5 provenance)
    seed, rtol, protocol             results.h5 attributes; ``solvent_viscosity`` None under "boundary"
    mapping, mapping_summary         the peptide mapping's parameters and line (() and "" otherwise)
    files : tuple of str             every file the outputs may write (a superset of those written)
    inputs : tuple of str            the files the scene reads (its own file, data, potentials)
    scene_sha256 : str               sha256 of ``text`` (the output set's provenance)
    provenance : Provenance          every option that changes a number: each CSV header, results.h5
    """

    spectra: bool
    modes: bool
    results: bool
    figures: tuple[str, ...]
    network_omega: float
    units: ExperimentalUnits | None
    source: str
    text: str
    seed: int
    rtol: float
    protocol: str
    solvent_viscosity: float | None
    mapping: Params
    mapping_summary: str
    files: tuple[str, ...]
    inputs: tuple[str, ...]
    scene_sha256: str
    provenance: Provenance = Provenance()


@dataclass(frozen=True)
class RunPlan:
    """One run: make ``network``, ask ``analysis`` of it, write ``outputs``."""

    network: NetworkRecipe
    analysis: AnalysisRequest
    outputs: OutputPlan


# ------------------------------------------------------------------------------------ ensembles
@dataclass(frozen=True)
class Member:
    xi: float
    mcs: int
    seed: int

    @property
    def key(self) -> str:
        return f"xi{self.xi:g}_t{self.mcs}_s{self.seed}"


@dataclass(frozen=True)
class MemberPlan:
    """One member: its network, and the fingerprint of everything that determines its numbers
    (``other_kernels``: (kernel, fingerprint) of the same member grown with another peptide
    Monte Carlo kernel, to name it when a store was)."""

    member: Member
    network: NetworkRecipe
    fingerprint: str
    other_kernels: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class AggregatePlan:
    """What the ensemble's tables say besides the members' numbers (:mod:`nonaffine.pipeline.aggregate`)."""

    source: str
    units: ExperimentalUnits
    drag: float
    fibre_modulus: float
    balance: bool
    rigid: bool
    bending_scale: float
    mapping_summary: str
    provenance: Provenance = Provenance()


@dataclass(frozen=True)
class EnsemblePlan:
    """An ensemble: its members (grid order: xi, then mcs, then seed), the one analysis request
    they share (its ``tau_edges`` the common bins), and the aggregate's words."""

    source: str
    text: str
    protocol: str
    kernel: str
    members: tuple[MemberPlan, ...]
    analysis: AnalysisRequest
    aggregate: AggregatePlan
    inputs: tuple[str, ...]
    scene_sha256: str

    def member(self, m: Member) -> MemberPlan:
        for mp in self.members:
            if mp.member == m:
                return mp
        raise KeyError(m.key)


# ----------------------------------------------------------------------------- prestrain sweeps
@dataclass(frozen=True)
class SweepPlan:
    """A scene's ``[prestrain]`` sweep (``nonaffine run``): make ``network``, then
    :class:`nonaffine.pipeline.prestrain.PrestrainPlan` of it with ``sweep`` (its keyword
    arguments but the network, ``omega`` a tuple or None), written with ``figures``."""

    network: NetworkRecipe
    sweep: Params
    figures: bool
    source: str
    inputs: tuple[str, ...]

    def kwargs(self) -> dict:
        return dict(self.sweep)


@dataclass(frozen=True)
class SweepEnsemblePlan:
    """A scene's ``[prestrain]`` sweep per member of its ``[ensemble]`` (``nonaffine ensemble``):
    the members' network recipes and fingerprints, the one sweep they share (static: no spectra)."""

    source: str
    text: str
    members: tuple[MemberPlan, ...]
    sweep: Params
    inputs: tuple[str, ...]
    scene_sha256: str
