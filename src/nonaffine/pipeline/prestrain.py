"""The prestrain sweep as a plan value, executed: follow the strain path, then the dynamic
response about each state that is a minimum; written as one output set (docs/prestrain.md).

    plan = PrestrainPlan(net, strains=(0.05, 0.1), omega=tuple(np.logspace(-6, 2, 33)))
    result = execute(plan)                       # a PrestrainResult (observables.results)
    write_prestrain(result, "out", source="net.data")

The physics is :func:`nonaffine.physics.prestrain.follow_strain_path`; the response about a
state is :func:`nonaffine.pipeline.analysis.analyse` with ``protocol="affine-solvent"`` on the
state's network, the same call as ``nonaffine spectra --protocol affine-solvent`` makes on a
data file, so a state file written here reproduces its spectra.

The minimiser is chosen by name (:data:`MINIMISERS`), here and nowhere else: "newton" is the
in-process Newton of :mod:`nonaffine.physics.minimise` (the path
:func:`nonaffine.physics.prestrain.follow_strain_path`), "lammps" the in-process LAMMPS session
(:func:`nonaffine.interop.lammps.prestrain.follow_strain_path_lammps`: the same path, the same
response and flags, only the minimisation differs).

The boundary protocol (the strip under prestress, :mod:`nonaffine.physics.prestress`) takes a
prestress list instead of strains; its followers are :data:`BOUNDARY_MINIMISERS` (same names),
and the response about a state is ``analyse(..., protocol="boundary", balance=True)`` on the
state's network, which carries the reference read-out heights (``nonaffine spectra
state_NNN.data --balance`` on its data file is the same call).
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..model.network import Network
from ..observables.results import BulkSpectra, PrestrainResult, Spectra
from ..physics import prestrain as physics
from ..physics import prestress
from ..physics.bulk import check_spans
from ..physics.minimise import GTOL, MAX_ITER
from ..solvers.policy import Needs
from ..util.checks import check_frequencies, check_positive
from .analysis import analyse

#: minimiser name -> "module:function" of its strain-path follower (imported when chosen)
MINIMISERS: dict[str, str] = {
    "newton": "nonaffine.physics.prestrain:follow_strain_path",
    "lammps": "nonaffine.interop.lammps.prestrain:follow_strain_path_lammps",
}
#: the same names for the strip under prestress (the boundary protocol)
BOUNDARY_MINIMISERS: dict[str, str] = {
    "newton": "nonaffine.physics.prestress:follow_prestress_path",
    "lammps": "nonaffine.interop.lammps.prestrain:follow_prestress_path_lammps",
}
#: strain-controlled periodic cell; stress-controlled strip
PROTOCOLS = ("affine-solvent", "boundary")
RESPONSE_FLAG = "response-error"
DEFAULT_PERTURBATION = 1e-6  # rms of the random start of every state, in median rest lengths


@dataclass(frozen=True, eq=False)
class PrestrainPlan:
    """One prestrain sweep, as values (module docstring).

    Attributes
    ----------
    network : Network         fully periodic (affine-solvent), a strip with boundary rows (boundary)
    strains : tuple of float  non-negative, strictly increasing (0 prepended if absent);
                              the affine-solvent protocol only
    protocol : str            "affine-solvent" or "boundary"
    minimiser : str           a key of :data:`MINIMISERS`
    gtol, max_iter            the convergence rule max |grad| <= gtol k l0, and the step limit
    jump_rtol, min_step       the jump rule and the smallest refined step (physics.prestrain)
    predictor : str           "tangent" (affine plus d gamma u*) or "affine" start of each state
    perturbation, seed        rms random displacement of each start (median rest lengths)
    omega : tuple or None     frequencies of the response about each state (None: none)
    drag, solvent_viscosity   zeta and eta_s
    solver, rtol              the response route ("auto": the policy) and its accuracy
    """

    network: Network
    strains: tuple[float, ...] = ()
    protocol: str = "affine-solvent"
    minimiser: str = "newton"
    gtol: float = GTOL
    max_iter: int = MAX_ITER
    jump_rtol: float = physics.JUMP_RTOL
    min_step: float = physics.MIN_STEP
    predictor: str = "tangent"
    perturbation: float = DEFAULT_PERTURBATION
    seed: int = 0
    omega: tuple[float, ...] | None = None
    drag: float = 1.0
    solvent_viscosity: float = 0.0
    solver: str = "auto"
    rtol: float = physics.RTOL
    prestresses: tuple[float, ...] = ()

    @property
    def values(self) -> tuple[float, ...]:
        """The states' controls: strains (affine-solvent) or prestresses (boundary)."""
        return self.prestresses if self.protocol == "boundary" else self.strains

    def __post_init__(self):
        check(self)


def check(plan: PrestrainPlan) -> None:
    """InputError (or NetworkError) for what the plan cannot mean, before any work."""
    boundary = plan.protocol == "boundary"
    if boundary and len(plan.strains):
        raise InputError(
            "a strain list needs the affine-solvent protocol; the boundary protocol (the strip) "
            "is stress-controlled: give a prestress list"
        )
    if plan.protocol == "affine-solvent" and len(plan.prestresses):
        raise InputError(
            "a prestress list belongs to the boundary protocol (the stress-controlled strip); "
            "the affine-solvent protocol is strain-controlled: give a strain list"
        )
    if plan.protocol not in PROTOCOLS:
        raise InputError(f"unknown prestrain protocol {plan.protocol!r}; choose from {', '.join(PROTOCOLS)}")
    if plan.minimiser not in MINIMISERS:
        raise InputError(f"unknown minimiser {plan.minimiser!r}; choose from {', '.join(MINIMISERS)}")
    if plan.predictor not in physics.PREDICTORS:
        raise InputError(f"unknown predictor {plan.predictor!r}; choose from {', '.join(physics.PREDICTORS)}")
    if boundary:
        prestress.prestress_list(plan.prestresses)
        if plan.solvent_viscosity != 0:
            raise InputError(
                "a solvent viscosity belongs to the affine-solvent protocol (the strip's solvent is at rest)"
            )
    else:
        physics.strain_list(plan.strains)
    for name in ("gtol", "min_step", "jump_rtol", "drag", "rtol"):
        check_positive(name, getattr(plan, name))
    if not (np.isfinite(plan.perturbation) and plan.perturbation >= 0):
        raise InputError(f"perturbation must be >= 0 and finite, got {plan.perturbation}")
    if not (np.isfinite(plan.solvent_viscosity) and plan.solvent_viscosity >= 0):
        raise InputError(f"solvent viscosity must be >= 0 and finite, got {plan.solvent_viscosity}")
    if int(plan.max_iter) != plan.max_iter or plan.max_iter < 1:
        raise InputError(f"max_iter must be a positive integer, got {plan.max_iter}")
    if plan.omega is not None:
        check_frequencies(np.asarray(plan.omega, float))
    if boundary:
        if plan.network.box_y is not None:
            raise InputError("the boundary protocol needs a strip (free in y, with boundary rows), not a periodic cell")
        plan.network.check_boundary()
    else:
        check_spans(plan.network)  # a network that is not fully periodic: NetworkError


def minimiser_named(name: str, protocol: str = "affine-solvent"):
    """The path follower of :data:`MINIMISERS` (:data:`BOUNDARY_MINIMISERS`) ``name``."""
    table = BOUNDARY_MINIMISERS if protocol == "boundary" else MINIMISERS
    if name not in table:
        raise InputError(f"unknown minimiser {name!r}; choose from {', '.join(table)}")
    module, attr = table[name].split(":")
    return getattr(importlib.import_module(module), attr)


def _boundary_response(plan: PrestrainPlan, net: Network) -> Spectra:
    """The balanced boundary drive's spectra about one state of the strip (the same call as
    ``nonaffine spectra STATE --balance``; the state carries the reference read-out heights)."""
    with warnings.catch_warnings():  # an estimate above rtol is flagged in the row's status
        warnings.filterwarnings("ignore", message=r".*achieved error estimate", category=RuntimeWarning)
        a = analyse(
            net,
            np.asarray(plan.omega, float),
            needs=Needs(spectra=True),
            protocol="boundary",
            balance=True,
            drag=plan.drag,
            solver=plan.solver,
            rtol=plan.rtol,
            accept_inaccurate=True,  # flagged "response-error" in the state's status, never refused
        )
    assert isinstance(a.spectra, Spectra)
    return a.spectra


def _response(plan: PrestrainPlan, net: Network) -> BulkSpectra:
    """The affine-solvent spectra about one state (the same call as ``nonaffine spectra``)."""
    with warnings.catch_warnings():  # an estimate above rtol is flagged in the row's status
        for msg in ("affine-solvent: estimated error", r".*achieved error estimate"):
            warnings.filterwarnings("ignore", message=msg, category=RuntimeWarning)
        a = analyse(
            net,
            np.asarray(plan.omega, float),
            needs=Needs(spectra=True),
            protocol="affine-solvent",
            drag=plan.drag,
            solvent_viscosity=plan.solvent_viscosity,
            solver=plan.solver,
            rtol=plan.rtol,
            accept_inaccurate=True,  # flagged "response-error" in the state's status, never refused
        )
    assert isinstance(a.spectra, BulkSpectra)
    return a.spectra


def spectra_error(sp) -> float:
    """The largest error estimate of a state's spectra, relative to |G*|."""
    return float(np.max(sp.error_w)) if isinstance(sp, BulkSpectra) else float(sp.info.error_estimate)


def _flag(state, flag: str):
    if flag in state.status.split(";"):
        return state
    return replace(state, status=f"{state.status};{flag}")


def execute(plan: PrestrainPlan, *, report=None) -> PrestrainResult:
    """Follow the plan's strain path and compute the response about each minimum.

    A state whose response error estimate (of K, or of the spectra at any frequency) is above
    ``rtol`` is flagged ``response-error`` in its status, not dropped; a failure (not converged,
    saddle) ends the path with that state as the last row and no response about it.
    ``report`` receives one line per state."""
    follow = minimiser_named(plan.minimiser, plan.protocol)
    respond = _boundary_response if plan.protocol == "boundary" else _response
    path_options = dict(
        rtol=plan.rtol,
        perturbation=plan.perturbation,
        seed=plan.seed,
        predictor=plan.predictor,
        jump_rtol=plan.jump_rtol,
        min_step=plan.min_step,
    )
    if plan.minimiser == "newton":  # its convergence rule (LAMMPS's: its module's defaults)
        path_options.update(gtol=plan.gtol, max_iter=int(plan.max_iter))
    path = follow(plan.network, plan.values, **path_options)
    states, spectra = [], []
    for k, (state, net) in enumerate(zip(path.states, path.networks)):
        sp = None
        if plan.omega is not None and not state.failed:
            sp = respond(plan, net)
            if not spectra_error(sp) <= plan.rtol:
                state = _flag(state, RESPONSE_FLAG)
        states.append(state)
        spectra.append(sp)
        if report is not None:
            control = f"prestress {state.prestress:.6g}, " if plan.protocol == "boundary" else ""
            report(
                f"state {k}: {control}strain {state.strain:.6g}, sigma {state.shear_stress:.6g}, "
                f"K {state.differential_modulus:.6g}, {state.iterations} iterations, {state.status}"
            )
    return PrestrainResult(
        reference=plan.network,
        states=tuple(states),
        networks=path.networks,
        spectra=tuple(spectra),
        complete=path.complete,
        protocol=plan.protocol,
        minimiser=plan.minimiser,
        drag=plan.drag,
        solvent_viscosity=plan.solvent_viscosity,
        rtol=plan.rtol,
    )


def run_prestrain(plan: PrestrainPlan, out_dir, *, source: str, inputs=(), report=None, figures: bool = True):
    """Execute ``plan`` and write its output set into ``out_dir`` (:mod:`.prestrain_write`):
    the folder is checked and locked before any work. ``source`` names the network in the
    headers, ``inputs`` are the files read (never replaced). Returns the PrestrainResult."""
    from .prestrain_write import output_sets, write_into

    with output_sets(Path(out_dir), plan, source=source, inputs=inputs) as sets:
        result = execute(plan, report=report)
        write_into(sets, result, plan, source=source, figures=figures, report=report)
    return result


__all__ = [
    "BOUNDARY_MINIMISERS",
    "MINIMISERS",
    "PROTOCOLS",
    "PrestrainPlan",
    "check",
    "execute",
    "minimiser_named",
    "run_prestrain",
]
