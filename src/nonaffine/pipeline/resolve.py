"""A scene resolved once, at the top, into values: the only module that reads a Scene's fields.

:func:`resolve` gives the :class:`~nonaffine.pipeline.plan.RunPlan` of ``nonaffine run``,
:func:`resolve_ensemble` the :class:`~nonaffine.pipeline.plan.EnsemblePlan` of ``nonaffine
ensemble``. What they put in is what the scene's tables say, and nothing else: ``run`` and
``ensemble`` execute the plans, ``build``, ``analysis`` and ``aggregate`` take their values, and
nothing below the pipeline receives a scene. The small functions below (``needs_of_scene``,
``members_of``, ``fingerprint``, ...) are the pieces, public because the tests and the
workflows use them.
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from ..model.generators.peptide_lattice import KERNELS
from ..outputs.common import ExperimentalUnits
from ..outputs.provenance import units_text
from ..solvers.policy import Needs
from .plan import (
    FIGURE_FILES,
    FORMAT_VERSION,
    AggregatePlan,
    AnalysisRequest,
    EnsemblePlan,
    Member,
    MemberPlan,
    NetworkRecipe,
    OutputPlan,
    RunPlan,
    SweepEnsemblePlan,
    SweepPlan,
)
from .scene_specs import Scene


def resolve(scene: Scene) -> RunPlan:
    """The run of ``scene``: its network recipe, its analysis request, its output plan."""
    o = scene.outputs
    omega = scene.frequencies.values()
    w_net = o.network_omega if o.network_omega > 0 else float(omega.min())
    request = analysis_request(scene, omega_w=omega, picture_omega=w_net if "network" in o.figures else None)
    outputs = replace(output_plan(scene, w_net), provenance=scene_provenance(scene, request))
    return RunPlan(network=network_recipe(scene), analysis=request, outputs=outputs)


def scene_provenance(scene: Scene, request: AnalysisRequest):
    """The provenance of a scene's outputs (:mod:`nonaffine.outputs.provenance`): the request's
    options, the scene's name and digest, the experimental units."""
    u = scene.units
    return request.provenance(
        source=scene.source,
        scene_sha256=scene_sha256(scene),
        experimental_units=units_text(units_of(scene) if u.experimental else None),
    )


# ---------------------------------------------------------------------------------- prestrain
def sweep_parameters(scene: Scene, *, spectra: bool | None = None) -> tuple:
    """The ``[prestrain]`` table with ``[physics]``, ``[solver]`` and ``[frequencies]`` as the
    keyword arguments of :class:`~nonaffine.pipeline.prestrain.PrestrainPlan` but the network
    (``omega`` None when the table's ``spectra`` is false, or ``spectra`` says so)."""
    ps, ph, so = scene.prestrain, scene.physics, scene.solver
    with_spectra = ps.spectra if spectra is None else spectra
    omega = tuple(float(w) for w in scene.frequencies.values()) if with_spectra else None
    return (
        ("strains", tuple(float(g) for g in ps.strains)),
        ("protocol", scene.drive.protocol),
        ("minimiser", ps.minimiser),
        ("gtol", ps.gtol),
        ("max_iter", ps.max_iter),
        ("jump_rtol", ps.jump_rtol),
        ("min_step", ps.min_step),
        ("predictor", ps.predictor),
        ("perturbation", ps.perturbation),
        ("seed", ps.seed),
        ("omega", omega),
        ("drag", ph.drag),
        ("solvent_viscosity", ph.solvent_viscosity),
        ("solver", so.name),
        ("rtol", so.rtol),
    )


def resolve_prestrain(scene: Scene) -> SweepPlan | None:
    """The ``[prestrain]`` sweep of ``scene`` (``nonaffine run``), or None without that table."""
    if not scene.prestrain.strains:
        return None
    return SweepPlan(
        network=network_recipe(scene),
        sweep=sweep_parameters(scene),
        figures=bool(scene.outputs.figures),
        source=scene.source,
        inputs=tuple(scene_inputs(scene)),
    )


def resolve_prestrain_ensemble(scene: Scene) -> SweepEnsemblePlan | None:
    """The ``[prestrain]`` sweep per member of ``scene``'s ensemble (static quantities only:
    the members' sweeps compute no spectra), or None without that table."""
    if not scene.prestrain.strains:
        return None
    sweep = sweep_parameters(scene, spectra=False)
    members = []
    for m in members_of(scene):
        ms = member_scene(scene, m)
        what = repr((ms.network, sweep, "prestrain-member", FORMAT_VERSION))
        fp = hashlib.sha256(what.encode()).hexdigest()
        members.append(MemberPlan(member=m, network=network_recipe(ms), fingerprint=fp))
    return SweepEnsemblePlan(
        source=scene.source,
        text=scene.text,
        members=tuple(members),
        sweep=sweep,
        inputs=tuple(scene_inputs(scene)),
        scene_sha256=scene_sha256(scene),
    )


# ------------------------------------------------------------------------------------ network
def network_recipe(scene: Scene) -> NetworkRecipe:
    """The ``[network]`` table (with the drive's periodicity and the solver's floppy rule)."""
    n = scene.network
    gen: dict[str, object]  # the generator's parameters (NetworkRecipe.generator): numbers, flags, paths
    if n.source == "triangular":
        gen = dict(
            nx=n.nx,
            ny=n.ny,
            p=n.p,
            mu=n.mu,
            kappa=n.kappa,
            seed=n.seed,
            cut_fibres=n.cut_fibres,
            intact_boundary=n.intact_boundary,
        )
    elif n.source == "fcc":
        gen = dict(
            nx=n.nx, ny=n.ny, nz=n.nz, p=n.p, mu=n.mu, kappa=n.kappa, seed=n.seed, intact_boundary=n.intact_boundary
        )
    elif n.source == "peptide":
        gen = dict(size=n.size, coverage=n.coverage, xi=n.xi, mcs=n.mcs, seed=n.seed, psi_h=n.psi_h, kernel=n.kernel)
    else:  # "file" (scene.py validated the source)
        gen = dict(
            path=scene.resolve(n.path),
            coeffs=scene.resolve(n.coeffs) if n.coeffs else None,
            dimension=n.dimension or None,
        )
    return NetworkRecipe(
        origin=scene.source,
        source=n.source,
        generator=tuple(gen.items()),
        mapping=tuple(n.mapping_parameters().items()),
        mapping_summary=n.mapping_summary(),
        boundary_tol=n.boundary_tol if n.boundary_tol >= 0 else None,
        prune=n.prune,
        periodic=scene.drive.protocol == "affine-solvent",  # fully periodic (scene.PERIODIC_SOURCES)
        top=n.top,
        bottom=n.bottom,
        rigid=n.rigid,
        floppy_tol=scene.solver.floppy_tol,
    )


# ----------------------------------------------------------------------------------- analysis
def needs_of_scene(scene: Scene) -> tuple[Needs, bool]:
    """(Needs, distribution) of a scene's outputs for ``run``: modes only for a mode output
    (modes.csv, the relaxation or IPR figure); ``results = true`` alone takes the modes only
    where the route's dense decomposition makes them anyway ("free")."""
    o = scene.outputs
    mode_outputs = o.modes or "relaxation" in o.figures or "ipr" in o.figures
    vectors = o.modes or "ipr" in o.figures
    k = scene.solver.slowest_modes
    if mode_outputs:
        needs = Needs(spectra=True, modes="slowest" if k else "all", vectors=vectors, slowest=k)
    else:
        needs = Needs(spectra=True, modes="free" if o.results else "none", vectors=vectors)
    return needs, mode_outputs or o.results


def analysis_request(scene: Scene, *, omega_w=None, needs: Needs | None = None, **fields) -> AnalysisRequest:
    """The scene's ``[physics]``, ``[drive]``, ``[solver]``, ``[frequencies]`` and ``[outputs]`` as
    :func:`~nonaffine.pipeline.analysis.analyse`'s arguments; ``needs`` None: :func:`needs_of_scene`
    (and its distribution); ``omega_w`` None: the scene's frequencies; ``fields`` override."""
    ph, so, o, dr = scene.physics, scene.solver, scene.outputs, scene.drive
    distribution = False
    if needs is None:
        needs, distribution = needs_of_scene(scene)
    omega_w = scene.frequencies.values() if omega_w is None else omega_w
    f0: float | None
    if dr.protocol == "boundary":
        f0, balance, protocol, eta_s = dr.f0, dr.balance, "boundary", 0.0
    else:  # the scene refused the boundary keys already (scene.py)
        f0, balance, protocol, eta_s = None, False, dr.protocol, ph.solvent_viscosity
    request = AnalysisRequest(
        omega_w=tuple(float(w) for w in np.asarray(omega_w, float).ravel()),
        needs=needs,
        rtol=so.rtol,
        solver=so.name,
        drag=ph.drag,
        hydrodynamics=ph.hydrodynamics,
        bead_radius=ph.bead_radius,
        f0=f0,
        balance=balance,
        protocol=protocol,
        solvent_viscosity=eta_s,
        bending_scale=ph.bending_scale,
        floppy_tol=so.floppy_tol,
        per_node=o.per_node,
        n_bins=o.relaxation_bins,
        distribution=distribution,
        accept_inaccurate=so.accept_inaccurate,
    )
    return replace(request, **fields) if fields else request


# ------------------------------------------------------------------------------------ outputs
def output_plan(scene: Scene, network_omega: float) -> OutputPlan:
    """The ``[outputs]`` and ``[units]`` tables and the provenance words of a run."""
    o, u, n = scene.outputs, scene.units, scene.network
    protocol = scene.drive.protocol
    return OutputPlan(
        spectra=o.spectra,
        modes=o.modes,
        results=o.results,
        figures=o.figures,
        network_omega=network_omega,
        units=ExperimentalUnits(u.young_modulus, u.bead_radius, u.viscosity) if u.experimental else None,
        source=scene.source,
        text=scene.text,
        seed=n.seed,
        rtol=scene.solver.rtol,
        protocol=protocol,
        solvent_viscosity=scene.physics.solvent_viscosity if protocol == "affine-solvent" else None,
        mapping=tuple(n.mapping_parameters().items()),
        mapping_summary=n.mapping_summary(),
        files=tuple(planned_files(scene)),
        inputs=tuple(scene_inputs(scene)),
        scene_sha256=scene_sha256(scene),
    )


def planned_files(scene: Scene) -> list[str]:
    """The names of every file the scene's outputs may write (a superset of those written)."""
    o = scene.outputs
    names = ["spectra.csv"] if o.spectra else []
    names += ["modes.csv"] if o.modes else []
    names += [FIGURE_FILES[f] for f in o.figures if f in FIGURE_FILES]
    return names + (["results.h5"] if o.results else [])


def scene_inputs(scene: Scene) -> list[str]:
    """The files a scene reads: the scene file itself, and its network's data and coefficient files."""
    files = [scene.source] if Path(scene.source).is_file() else []
    n = scene.network
    if n.source == "file":
        files += [str(scene.resolve(x)) for x in (n.path, n.coeffs) if x]
    return files


def scene_sha256(scene: Scene) -> str:
    return hashlib.sha256((scene.text or "").encode()).hexdigest()


def units_of(scene: Scene) -> ExperimentalUnits:
    u = scene.units
    return ExperimentalUnits(u.young_modulus, u.bead_radius, u.viscosity)


# ---------------------------------------------------------------------------------- ensembles
def resolve_ensemble(scene: Scene) -> EnsemblePlan:
    """The ensemble of ``scene``: every member's network and fingerprint, the shared analysis
    request (``Needs(modes="auto")``, the common tau bins), the aggregate's words."""
    return EnsemblePlan(
        source=scene.source,
        text=scene.text,
        protocol=scene.drive.protocol,
        kernel=scene.network.kernel,
        members=tuple(member_plan(scene, m) for m in members_of(scene)),
        analysis=member_request(scene),
        aggregate=aggregate_plan(scene),
        inputs=tuple(scene_inputs(scene)),
        scene_sha256=scene_sha256(scene),
    )


def members_of(scene: Scene) -> list[Member]:
    """Every member of the scene's ensemble, grid order: xi, then mcs, then seed."""
    n, e = scene.network, scene.ensemble
    xis = e.xi or (n.xi,)
    times = e.mcs or (n.mcs,)
    seeds = e.seeds or (n.seed,)
    return [Member(float(x), int(t), int(s)) for x, t, s in itertools.product(xis, times, seeds)]


def member_scene(scene: Scene, m: Member) -> Scene:
    return replace(scene, network=replace(scene.network, xi=m.xi, mcs=m.mcs, seed=m.seed))


def fingerprint(scene: Scene, m: Member) -> str:
    """sha256 of everything that determines a member's numbers (not the outputs, not the grid)."""
    s = member_scene(scene, m)
    e = s.ensemble
    what = repr(
        (
            _StableRepr(s.network),
            s.physics,
            s.drive,
            s.frequencies.values().tolist(),
            s.solver,
            e.kappa0,
            e.tau_min,
            e.tau_max,
            e.bins,
            FORMAT_VERSION,
        )
        # a member above rtol is failed unless accepted: the opt-in is part of what it holds
        + ((True,) if s.solver.accept_inaccurate else ())
    )
    return hashlib.sha256(what.encode()).hexdigest()


#: [network] keys added after the member store's format 4, and the value that leaves a member's
#: numbers as before: at that value they are left out of the fingerprint, so stores grown
#: before they existed still resume (tests/test_scene_plan.py pins the old recipe)
ADDED_NETWORK_KEYS = {"brace_scale": 1.0}


class _StableRepr:
    """The dataclass repr of a spec without the :data:`ADDED_NETWORK_KEYS` at their neutral value
    (the text the store's format-4 code hashed)."""

    def __init__(self, spec):
        self.spec = spec

    def __repr__(self) -> str:
        kept = [
            f"{f.name}={getattr(self.spec, f.name)!r}"
            for f in fields(self.spec)
            if not (f.name in ADDED_NETWORK_KEYS and getattr(self.spec, f.name) == ADDED_NETWORK_KEYS[f.name])
        ]
        return f"{type(self.spec).__name__}({', '.join(kept)})"


def tau_edges(scene: Scene) -> np.ndarray:
    e = scene.ensemble
    return np.logspace(np.log10(e.tau_min), np.log10(e.tau_max), e.bins + 1)


def member_plan(scene: Scene, m: Member) -> MemberPlan:
    n = scene.network
    others = (
        tuple((k, fingerprint(replace(scene, network=replace(n, kernel=k)), m)) for k in KERNELS if k != n.kernel)
        if n.source == "peptide"
        else ()
    )
    return MemberPlan(
        member=m,
        network=network_recipe(member_scene(scene, m)),
        fingerprint=fingerprint(scene, m),
        other_kernels=others,
    )


def member_request(scene: Scene) -> AnalysisRequest:
    """A member's analysis: all modes dense up to ``policy.ENSEMBLE_DENSE_MAX_DOF``, else the
    slowest + KPM (the policy's rule), on the common bins, without per-node moduli."""
    needs = Needs(spectra=True, modes="auto", vectors=True, kappa0=scene.ensemble.kappa0)
    return analysis_request(scene, needs=needs, tau_edges=tuple(float(t) for t in tau_edges(scene)), per_node=False)


def aggregate_plan(scene: Scene) -> AggregatePlan:
    n, ph = scene.network, scene.physics
    return AggregatePlan(
        source=scene.source,
        units=units_of(scene),
        drag=ph.drag,
        fibre_modulus=n.fibre_modulus,
        balance=scene.drive.balance,
        rigid=n.rigid,
        bending_scale=ph.bending_scale,
        mapping_summary=n.mapping_summary(),
        # the ensemble tables give the experimental columns always (units_of, not [units] experimental)
        provenance=scene_provenance(scene, member_request(scene)).merged(
            experimental_units=units_text(units_of(scene))
        ),
    )
