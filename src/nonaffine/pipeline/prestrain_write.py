"""The output set of a prestrain sweep (docs/prestrain.md): DIR/strain_sweep.csv, spectra.csv,
results.h5, the figures, and DIR/states/state_NNN.data.

Both folders are :class:`~nonaffine.outputs.outputset.OutputSet`\\ s (its files are plain names,
so ``states/`` is a set of its own, with its own manifest and lock): both are entered (checked
and locked) before any work, every file of both is staged, then ``states/`` is committed and
DIR last. An error or a kill before the first commit leaves both folders as they were; one in
the short window between the two commits leaves the new states beside the previous top files
(the next run into DIR replaces both).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ..interop.io.lammps_data import write_lammps_data
from ..outputs import figures_prestrain as figs
from ..outputs.hdf5 import provenance
from ..outputs.outputset import OutputSet
from ..outputs.prestrain import write_long_spectra_csv, write_prestrain_h5, write_sweep_csv
from ..outputs.provenance import Provenance, provenance_of
from ..util.version import __version__

SWEEP_CSV = "strain_sweep.csv"
SPECTRA_CSV = "spectra.csv"
RESULTS_H5 = "results.h5"
STATES = "states"
FIGURES = {"stiffening": "stiffening.png", "moduli": "moduli.png", "nonaffinity": "nonaffinity.png"}


def state_file(k: int) -> str:
    """The name of state ``k``'s data file in ``states/``."""
    return f"state_{k:03d}.data"


def _provenance(plan, source: str) -> dict:
    return {
        "nonaffine": __version__,
        "command": " ".join(sys.argv),
        "source": str(source),
        "protocol": plan.protocol,
        "minimiser": plan.minimiser,
        "strains": [float(g) for g in plan.strains],
        **({"prestresses": [float(v) for v in plan.prestresses]} if plan.protocol == "boundary" else {}),
    }


_SWEEP_KEYS = (
    "protocol",
    "drag",
    "solvent_viscosity",
    "solver",
    "rtol",
    "minimiser",
    "gtol",
    "max_iter",
    "predictor",
    "perturbation",
    "seed",
    "jump_rtol",
    "min_step",
    "strains",
    "prestresses",
)


def sweep_provenance(plan, source: str, result=None) -> Provenance:
    """Every option of the sweep that changes a number (:mod:`nonaffine.outputs.provenance`), and
    the states it reached (``result``). ``plan``: a PrestrainPlan, or its keyword arguments (a
    scene's ``SweepPlan.sweep``)."""
    p = dict(plan) if isinstance(plan, (dict, tuple)) else {k: getattr(plan, k) for k in _SWEEP_KEYS}
    boundary = p.get("protocol", "affine-solvent") == "boundary"
    return provenance_of(
        source=str(source),
        protocol=p.get("protocol", "affine-solvent"),
        hydrodynamics="none",
        drag=p.get("drag"),
        solvent_viscosity=p.get("solvent_viscosity"),
        f0=1.0 if boundary else None,
        balance=True if boundary else None,  # the response about each state: the balanced drive
        floppy_tol=None,
        solver=p.get("solver"),
        rtol=p.get("rtol"),
        minimiser=p.get("minimiser"),
        gtol=p.get("gtol"),
        max_iter=p.get("max_iter"),
        predictor=p.get("predictor"),
        perturbation=p.get("perturbation"),
        seed=p.get("seed"),
        jump_rtol=p.get("jump_rtol"),
        min_step=p.get("min_step"),
        strains=None if boundary else tuple(p.get("strains", ())),
        prestresses=tuple(p.get("prestresses", ())) if boundary else None,
        states=None
        if result is None
        else f"{len(result.states)} reached; complete = {str(bool(result.complete)).lower()}",
    )


def settings_lines(plan) -> list[str]:
    """The plan's tolerances, for the CSV headers."""
    return [
        f"convergence: max |grad| <= {plan.gtol:g} k l0 (k, l0 the median bond stiffness and rest length), "
        f"at most {int(plan.max_iter)} iterations; predictor = {plan.predictor}; random start rms "
        f"{plan.perturbation:g} l0 (seed {plan.seed}); jump_rtol = {plan.jump_rtol:g}; min_step = {plan.min_step:g}; "
        f"response solver = {plan.solver}",
    ]


@contextlib.contextmanager
def output_sets(out_dir: Path, plan, *, source: str, inputs=()):
    """(top set, states set), both entered: checked and locked before any work; ``inputs`` the
    files the run read (never replaced)."""
    prov = _provenance(plan, source)
    planned = [SWEEP_CSV, SPECTRA_CSV, RESULTS_H5, *FIGURES.values()]
    n_guess = len(plan.values) + 1
    with OutputSet(out_dir, "prestrain", prov, planned=planned, inputs=list(inputs)) as top:
        states_dir = top.dir / STATES
        with OutputSet(
            states_dir, "prestrain-states", prov, planned=[state_file(k) for k in range(n_guess)], inputs=list(inputs)
        ) as states:
            yield top, states


def write_into(sets, result, plan, *, source: str, figures: bool = True, report=None) -> list[Path]:
    """Stage every file of ``result`` into the two entered sets and commit them (module
    docstring). Returns the committed paths."""
    top, states = sets
    names = [state_file(k) for k in range(len(result.networks))]
    for name, net in zip(names, result.networks):
        write_lammps_data(net, states.path(name))
    prov_ = sweep_provenance(plan, source, result)
    extra = [*settings_lines(plan), *prov_.lines()]
    write_sweep_csv(top.path(SWEEP_CSV), result, source, extra)
    out = [SWEEP_CSV]
    if any(sp is not None for sp in result.spectra):
        write_long_spectra_csv(top.path(SPECTRA_CSV), result, source, extra)
        out.append(SPECTRA_CSV)
    prov = provenance("", {**_provenance(plan, source), "settings": extra[0], "provenance": prov_.attrs()})
    write_prestrain_h5(top.path(RESULTS_H5), result, prov, [f"{STATES}/{n}" for n in names])
    out.append(RESULTS_H5)
    if figures:
        figs.plot_stiffening(top.path(FIGURES["stiffening"]), result)
        out.append(FIGURES["stiffening"])
        if SPECTRA_CSV in out:
            figs.plot_state_moduli(top.path(FIGURES["moduli"]), result)
            out.append(FIGURES["moduli"])
        if result.protocol != "boundary":  # NaN in the strip's protocol: no figure
            figs.plot_sweep_nonaffinity(top.path(FIGURES["nonaffinity"]), result)
            out.append(FIGURES["nonaffinity"])
    files = states.commit(names)
    files += top.commit(out)
    if report is not None:
        report(f"wrote {len(out)} files and {len(names)} state files to {top.dir}")
    return files


__all__ = ["FIGURES", "RESULTS_H5", "SPECTRA_CSV", "STATES", "SWEEP_CSV", "output_sets", "state_file", "write_into"]
