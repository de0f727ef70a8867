"""A scene's ``[prestrain]`` sweep: through ``nonaffine run`` (one sweep, the output set of
``nonaffine prestrain``) and ``nonaffine ensemble`` (the sweep per member, then statistics).

The scene is resolved once (:func:`nonaffine.pipeline.resolve.resolve_prestrain`,
:func:`~nonaffine.pipeline.resolve.resolve_prestrain_ensemble`); this module takes the plan
values. An ensemble member is one seed's static sweep (no spectra): its states' strain, sigma,
K, excess viscosity, lowest eigenvalue, non-affinity and status, stored at once in
``DIR/members/<key>.npz`` with its fingerprint (resumable as the spectra ensembles are,
:mod:`.ensemble`), then aggregated per requested strain (:mod:`.prestrain_aggregate`).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, NonaffineError
from ..util.atomic import atomic_write_text
from ..util.npz_record import read_record, write_record
from .build import make_network
from .plan import MemberPlan, SweepEnsemblePlan, SweepPlan


def run_sweep_plan(plan: SweepPlan, out_dir, *, report=None):
    """Make the plan's network and run its sweep into ``out_dir`` (the output set of
    ``nonaffine prestrain``). Returns the PrestrainResult."""
    from .prestrain import PrestrainPlan, run_prestrain

    net, _ = make_network(plan.network)
    sweep = PrestrainPlan(network=net, **plan.kwargs())
    return run_prestrain(sweep, out_dir, source=plan.source, inputs=plan.inputs, report=report, figures=plan.figures)


# ----------------------------------------------------------------------------- ensemble member
#: the per-state arrays of a member (one entry per state of its path, inserted states included)
STATE_ARRAYS = (
    "strain_s",
    "shear_stress_s",
    "differential_modulus_s",
    "excess_viscosity_s",
    "lowest_eigenvalue_s",
    "nonaffinity_s",
    "n_floppy_s",
)


@dataclass(frozen=True)
class SweepMember:
    """One member's static sweep (simulation units; docs/prestrain.md for each quantity).
    ``status_s`` is the states' statuses joined by ``|``; ``ok`` False: ``message`` says why."""

    key: str
    fingerprint: str
    seed: int
    ok: bool
    message: str = ""
    n_nodes: int = 0
    n_bonds: int = 0
    complete: bool = False
    seconds: float = 0.0
    status_s: str = ""
    strain_s: np.ndarray | None = None
    shear_stress_s: np.ndarray | None = None
    differential_modulus_s: np.ndarray | None = None
    excess_viscosity_s: np.ndarray | None = None
    lowest_eigenvalue_s: np.ndarray | None = None
    nonaffinity_s: np.ndarray | None = None
    n_floppy_s: np.ndarray | None = None

    def to_npz(self, path) -> None:
        write_record(self, path)

    @classmethod
    def from_npz(cls, path) -> SweepMember:
        kw = read_record(cls, path, arrays=STATE_ARRAYS, flags=("ok", "complete"))
        return cls(**kw)


def compute_sweep_member(plan: SweepEnsemblePlan, mp: MemberPlan) -> SweepMember:
    """One member's sweep (runs on a dask worker): ``plan.sweep`` of the network of ``mp``.
    NonaffineError -> a failed member."""
    from .prestrain import PrestrainPlan, execute

    t0 = time.perf_counter()
    base: dict[str, Any] = dict(key=mp.member.key, fingerprint=mp.fingerprint, seed=mp.member.seed)
    try:
        net, _ = make_network(mp.network)
        sweep: dict[str, Any] = dict(plan.sweep)  # PrestrainPlan's keyword arguments (resolve.sweep_parameters)
        result = execute(PrestrainPlan(network=net, **sweep))
    except NonaffineError as exc:
        return SweepMember(ok=False, message=f"{type(exc).__name__}: {exc}", seconds=time.perf_counter() - t0, **base)
    st = result.states
    col = lambda name: np.array([getattr(s, name) for s in st], float)  # noqa: E731
    table = result.to_pandas()
    return SweepMember(
        ok=True,
        n_nodes=net.n_nodes,
        n_bonds=net.n_bonds,
        complete=result.complete,
        seconds=time.perf_counter() - t0,
        status_s="|".join(s.status for s in st),
        strain_s=col("strain"),
        shear_stress_s=col("shear_stress"),
        differential_modulus_s=col("differential_modulus"),
        excess_viscosity_s=table["excess_viscosity"].to_numpy(float),
        lowest_eigenvalue_s=col("lowest_eigenvalue"),
        nonaffinity_s=table["nonaffinity_differential"].to_numpy(float),
        n_floppy_s=col("n_floppy"),
        **base,
    )


# ------------------------------------------------------------------------------------ ensemble
@dataclass(frozen=True)
class SweepEnsembleRun:
    """What :func:`run_sweep_ensemble` did (the fields of :class:`.ensemble.EnsembleRun`)."""

    results: list  # SweepMember per member, grid order
    computed: list  # keys computed by this call
    reused: list  # keys loaded from DIR
    files: list  # aggregate files written
    seconds: float


def _finished(plan: SweepEnsemblePlan, store: Path) -> dict[str, SweepMember]:
    done = {}
    for mp in plan.members:
        p = store / f"{mp.member.key}.npz"
        if not p.exists():
            continue
        try:
            r = SweepMember.from_npz(p)
        except Exception as exc:  # a foreign or damaged file: name it
            raise InputError(f"{p}: not a readable prestrain ensemble member file ({exc})") from None
        if r.fingerprint != mp.fingerprint:
            raise InputError(f"{p}: computed for a different scene or sweep; use a fresh output folder")
        done[mp.member.key] = r
    return done


def run_sweep_ensemble(plan: SweepEnsemblePlan, out_dir, *, scheduler=None, workers=None, serial=False, report=None):
    """The sweep of every unfinished member of ``plan`` into ``out_dir/members``, then the
    aggregates (:func:`.prestrain_aggregate.write_sweep_aggregate`), an output set committed whole.
    Stale temporary files of the store are the writer's (atomic_path); a member file whose
    fingerprint differs is an InputError."""
    from ..outputs.outputset import OutputSet
    from ..util.version import __version__
    from .ensemble_dask import check_scheduler_address, need_dask, run_dask
    from .prestrain_aggregate import SWEEP_AGGREGATE_FILES, write_sweep_aggregate

    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if not serial:
        if scheduler:
            check_scheduler_address(scheduler)
        need_dask()
    say = report or (lambda msg: None)
    prov = {
        "nonaffine": __version__,
        "scene_source": plan.source,
        "command": " ".join(sys.argv),
        "scene_sha256": plan.scene_sha256,
    }
    t0 = time.perf_counter()
    planned = ("scene.toml", *SWEEP_AGGREGATE_FILES)
    with OutputSet(Path(out_dir), "ensemble", prov, planned=planned, inputs=list(plan.inputs)) as oset:
        store = oset.dir / "members"
        if os.path.lexists(store) and not store.is_dir():
            raise InputError(f"{store}: is a file, not the ensemble's member folder")
        store.mkdir(exist_ok=True)
        done = _finished(plan, store)
        todo = [mp for mp in plan.members if mp.member.key not in done]
        say(f"prestrain ensemble: {len(plan.members)} members, {len(done)} already finished, {len(todo)} to compute")

        computed: list[str] = []

        def keep(r: SweepMember):
            r.to_npz(store / f"{r.key}.npz")
            done[r.key] = r
            computed.append(r.key)
            say(f"member {r.key}: " + (f"{r.seconds:.1f} s" if r.ok else f"failed: {r.message}"))

        if todo and serial:
            for mp in todo:
                keep(compute_sweep_member(plan, mp))
        elif todo:
            run_dask(compute_sweep_member, plan, todo, keep, scheduler, workers, say)
        results = [done[mp.member.key] for mp in plan.members]
        atomic_write_text(oset.path("scene.toml"), plan.text or "# default scene\n")
        staged = write_sweep_aggregate(plan, results, oset.staging)
        files = oset.commit(["scene.toml", *(f.name for f in staged)])
    seconds = time.perf_counter() - t0
    say(f"prestrain ensemble: {len(computed)} computed, {len(results) - len(computed)} reused, in {seconds:.1f} s")
    return SweepEnsembleRun(results, computed, [k for k in done if k not in computed], files[1:], seconds)


__all__ = [
    "STATE_ARRAYS",
    "SweepEnsembleRun",
    "SweepMember",
    "compute_sweep_member",
    "run_sweep_ensemble",
    "run_sweep_plan",
]
