"""Ensembles: one scene over independent seeds (and a grid of xi and t), on dask.distributed.

``nonaffine ensemble SCENE.toml -o DIR [--scheduler ADDRESS] [--workers N] [--serial]``

- Members: every (xi, mcs, seed) of the scene's ``[ensemble]`` table (``seeds`` a count or a
  list; ``xi`` and ``mcs`` grids for peptide networks; each empty entry means the scene's own
  ``network`` value). A member is the scene with those three values put into ``[network]``.
  The scene is resolved once (:func:`nonaffine.pipeline.resolve.resolve_ensemble`) into an
  :class:`~nonaffine.pipeline.plan.EnsemblePlan`: each member's network recipe and fingerprint,
  the one analysis request they share; the workers receive those values, not the scene.
- Each member computes its network (the peptide mapping of ``network.mapping``, then
  ``network.rigid`` honoured), the spectra G', G'', Gamma at the scene's frequencies, the fit
  numbers (G0, Gamma0, w* two ways, delta, tau_m), the floppy counts, and, on common log
  bins of tau (``ensemble.tau_min``, ``tau_max``, ``bins``), the relaxation-time histogram, the
  mean IPR and participation per bin, and with ``ensemble.kappa0`` the histogram with bending off.
  Histograms count modes per decade divided by the number of all modes 2N (floppy ones included),
  so that the kappa = 0 histogram is on the same scale as the full one. The route is the
  policy's (:func:`nonaffine.pipeline.analysis.analyse`, ``Needs(modes="auto")``): members above
  ``solvers.policy.ENSEMBLE_DENSE_MAX_DOF`` take the sparse one: the spectra by the scene's
  solver, the histogram by KPM with the slowest ``ENSEMBLE_SLOW_MODES`` modes exact (their IPR
  only); the kappa = 0 histogram
  there is KPM with its floppy modes counted exactly (Sylvester inertia, the floppy rule of
  docs/conventions.md) and their delta at lambda = 0 removed from the moments
  (:mod:`nonaffine.solvers.spectral_density`), so it holds only the non-floppy modes, as the
  dense route's does, and ``n_floppy_kappa0`` is counted on every member.
- Output folder: ``DIR`` is locked for the whole run and its aggregates (with ``scene.toml``)
  are an output set committed whole at the end (:mod:`nonaffine.outputs.outputset`,
  docs/output_folders.md); the member store below is not part of the set.
- Resumable: a finished member is written at once to ``DIR/members/<key>.npz`` (temporary file,
  then rename), with the fingerprint of everything that determines it. A rerun, also after
  kill -9, loads the finished ones and computes only the others. A member file whose fingerprint
  differs from the scene's is an error (use a fresh DIR). A member that fails with a
  :class:`~nonaffine.errors.NonaffineError` (e.g. no spanning cluster at a small size) is stored
  as failed, reported, and left out of the aggregate; so is a member whose error estimate is
  above rtol (:class:`~nonaffine.errors.AccuracyError`), unless the scene's ``[solver]
  accept_inaccurate`` (or ``ensemble --accept-inaccurate``, which enters the fingerprint) keeps it.
- Parallel: a ``LocalCluster`` with one worker process per core and one thread each (dask's
  nanny sets OMP/MKL/OpenBLAS threads to 1), or an existing scheduler (``--scheduler``); the
  results travel back to this process, which writes them, so workers need no shared file system.
  ``--serial`` computes in this process without dask.
- Aggregate (:mod:`nonaffine.pipeline.aggregate`): mean and standard deviation over the seeds of each
  (xi, mcs), CSV tables and figures in ``DIR``.

Letters: w frequency, e bin edge, b bin, m member.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, NonaffineError, SceneError
from ..model.generators.peptide_lattice import DEFAULT_KERNEL
from ..util.atomic import atomic_write_text
from ..util.npz_record import read_record, write_record
from .analysis import analyse_request
from .build import make_network
from .ensemble_dask import check_scheduler_address, need_dask, run_dask
from .plan import AGGREGATE_FILES, FORMAT_VERSION, AnalysisRequest, EnsemblePlan, Member, MemberPlan  # noqa: F401
from .resolve import (  # noqa: F401  (re-exported: fingerprint, member_scene, members_of, tau_edges)
    fingerprint,
    member_plan,
    member_request,
    member_scene,
    members_of,
    resolve_ensemble,
    resolve_prestrain_ensemble,
    tau_edges,
)
from .scene_specs import Scene


# ----------------------------------------------------------------------------- member result
@dataclass(frozen=True)
class MemberResult:
    """One member's numbers (simulation units). ``ok`` False: ``message`` says why it failed.

    Arrays: ``omega_w``, ``G_storage_w``, ``G_loss_w``, ``nonaffinity_w`` (n_omega,);
    ``tau_edges_e`` (bins+1,); ``relaxation_b``, ``relaxation_kappa0_b``, ``ipr_b``,
    ``participation_b`` (bins,): modes per decade / 2N, and bin means (NaN for empty bins).
    ``omega_star_rise``: the frequency where G' = 1.5 G0 (:func:`nonaffine.observables.verdicts.omega_at_rise`),
    beside ``omega_star`` (the fit crossing). ``n_floppy``, ``n_floppy_kappa0``: floppy modes
    (the two translations included) with bending and with bending off, NaN where not counted
    (kappa0 off). ``mapping``: the peptide mapping and its
    parameters (:meth:`nonaffine.pipeline.scene.NetworkSpec.mapping_summary`), "" for other sources.
    """

    key: str
    fingerprint: str
    xi: float
    mcs: int
    seed: int
    ok: bool
    message: str = ""
    n_nodes: int = 0
    n_bonds: int = 0
    n_top: int = 0
    n_bottom: int = 0
    G_aff: float = float("nan")
    G0: float = float("nan")
    Gamma0: float = float("nan")
    omega_star: float = float("nan")
    omega_star_rise: float = float("nan")
    delta: float = float("nan")
    plateau_variation: float = float("nan")
    tau_m: float = float("nan")
    floppy_force_fraction: float = float("nan")
    error_estimate: float = float("nan")
    solver: str = ""
    rigid_summary: str = ""
    mapping: str = ""
    n_dof: int = 0
    n_floppy: float = float("nan")
    n_floppy_kappa0: float = float("nan")
    seconds: float = 0.0
    computed_at: float = 0.0
    pid: int = 0
    omega_w: np.ndarray | None = None
    G_storage_w: np.ndarray | None = None
    G_loss_w: np.ndarray | None = None
    nonaffinity_w: np.ndarray | None = None
    tau_edges_e: np.ndarray | None = None
    relaxation_b: np.ndarray | None = None
    relaxation_kappa0_b: np.ndarray | None = None
    ipr_b: np.ndarray | None = None
    participation_b: np.ndarray | None = None

    def to_npz(self, path) -> None:
        """Write atomically (temporary file beside ``path``, then rename)."""
        write_record(self, path)

    @classmethod
    def from_npz(cls, path) -> MemberResult:
        # a member of an older format may lack the _ADDED_FIELDS: its fingerprint will not match
        kw = read_record(cls, path, arrays=MEMBER_ARRAYS, flags=("ok",), optional=_ADDED_FIELDS)
        return cls(**kw)


MEMBER_ARRAYS = (
    "omega_w",
    "G_storage_w",
    "G_loss_w",
    "nonaffinity_w",
    "tau_edges_e",
    "relaxation_b",
    "relaxation_kappa0_b",
    "ipr_b",
    "participation_b",
)
_ADDED_FIELDS = ("omega_star_rise", "mapping", "n_dof", "n_floppy", "n_floppy_kappa0")  # format 3


def _nan_if_none(x) -> float:
    return float("nan") if x is None else float(x)


def compute_member(scene: Scene, m: Member) -> MemberResult:
    """Compute one member of ``scene`` (:func:`compute_planned` of its resolved plan)."""
    return compute_planned(member_request(scene), member_plan(scene, m))


def compute_planned(request: AnalysisRequest, mp: MemberPlan) -> MemberResult:
    """Compute one member (runs on a dask worker). NonaffineError -> a failed result."""
    t0 = time.perf_counter()
    m = mp.member
    base: dict[str, Any] = dict(  # the fields of MemberResult that do not depend on the outcome
        key=m.key, fingerprint=mp.fingerprint, xi=m.xi, mcs=m.mcs, seed=m.seed, computed_at=time.time(), pid=os.getpid()
    )
    try:
        return _compute(request, mp, base, t0)
    except NonaffineError as exc:
        return MemberResult(ok=False, message=f"{type(exc).__name__}: {exc}", seconds=time.perf_counter() - t0, **base)


def _compute(request: AnalysisRequest, mp: MemberPlan, base: dict, t0: float) -> MemberResult:
    from ..observables import moduli as obs
    from ..observables.verdicts import omega_at_rise

    net, rigid = make_network(mp.network)
    edges = np.array(request.tau_edges, float)
    kappa0 = request.needs.kappa0
    # all modes dense up to policy.ENSEMBLE_DENSE_MAX_DOF, else the slowest + KPM (the policy's rule:
    # the request's Needs(modes="auto"), resolve.member_request)
    a = analyse_request(request, net, floppy_space=rigid.floppy_space if rigid is not None else None)
    spectra, modes = a.spectra, a.modes
    # the member's needs (resolve.member_request): the spectra and the modes with their vectors
    assert spectra is not None and modes is not None
    assert modes.ipr_a is not None and modes.participation_a is not None
    tau_a, ipr_a, pr_a = modes.tau_a, modes.ipr_a, modes.participation_a
    relax = a.per_decade(edges)
    assert relax is not None  # from the complete modes or the KPM density on these bins (tau_edges)
    relax0 = a.per_decade(edges, kappa0=True) if kappa0 else None
    fit = spectra.fit()
    hist = obs.Histogram(edges, np.sqrt(edges[1:] * edges[:-1]), relax, "")
    n_floppy = modes.n_floppy if (a.modes_complete or (~modes.floppy_a).any()) else float("nan")
    n_floppy0: float  # a count, or NaN where not counted (MemberResult.n_floppy_kappa0)
    if a.kappa0_tau_a is not None:  # dense: tau = inf for the floppy modes
        n_floppy0 = int(np.count_nonzero(~np.isfinite(a.kappa0_tau_a)))
    elif a.kappa0_density is not None:  # sparse: counted by inertia (spectral_density.count_floppy)
        n_floppy0 = a.kappa0_density.n_floppy
    else:
        n_floppy0 = float("nan")
    return MemberResult(
        ok=True,
        n_nodes=net.n_nodes,
        n_bonds=net.n_bonds,
        n_top=int(net.top_n.size),
        n_bottom=int(net.bottom_n.size),
        G_aff=spectra.G_aff,
        G0=fit.G0,
        Gamma0=fit.Gamma0,
        omega_star=fit.omega_star,
        omega_star_rise=omega_at_rise(spectra.omega_w, spectra.G_storage_w),
        delta=fit.delta,
        plateau_variation=fit.plateau_variation,
        tau_m=_nan_if_none(obs.main_peak(hist)) if relax.any() else float("nan"),
        floppy_force_fraction=spectra.info.floppy_force_fraction,
        error_estimate=spectra.info.error_estimate,
        solver=spectra.info.solver,
        rigid_summary=rigid.summary() if rigid is not None else "",
        mapping=mp.network.mapping_summary,
        n_dof=net.n_dof,
        n_floppy=n_floppy,
        n_floppy_kappa0=n_floppy0,
        omega_w=spectra.omega_w,
        G_storage_w=spectra.G_storage_w,
        G_loss_w=spectra.G_loss_w,
        nonaffinity_w=spectra.nonaffinity_w,
        tau_edges_e=edges,
        relaxation_b=relax,
        relaxation_kappa0_b=relax0,
        ipr_b=obs.binned_mean(tau_a, ipr_a, edges).values,
        participation_b=obs.binned_mean(tau_a, pr_a, edges).values,
        seconds=time.perf_counter() - t0,
        **base,
    )


# ------------------------------------------------------------------------------------ storage
def member_path(out_dir, m: Member) -> Path:
    return Path(out_dir) / "members" / f"{m.key}.npz"


def load_finished(scene: Scene, out_dir) -> dict[str, MemberResult]:
    """The members of ``scene`` already stored in ``out_dir`` (:func:`finished_members`)."""
    return finished_members(resolve_ensemble(scene), out_dir)


def finished_members(plan: EnsemblePlan, out_dir) -> dict[str, MemberResult]:
    """The members already stored in ``out_dir`` (InputError on a fingerprint mismatch)."""
    done = {}
    for mp in plan.members:
        m = mp.member
        p = member_path(out_dir, m)
        if not p.exists():
            continue
        try:
            r = MemberResult.from_npz(p)
        except Exception as exc:  # a foreign or damaged file: name it
            raise InputError(f"{p}: not a readable ensemble member file ({exc})") from None
        if r.fingerprint != mp.fingerprint:
            want = mp.network.mapping_summary
            if r.mapping != want and (r.mapping or want):
                raise InputError(
                    f"{p}: computed with {r.mapping or 'another member format'}, the scene "
                    f"asks for {want or 'no peptide mapping'}; use a fresh output folder"
                )
            # the other Monte Carlo kernel, if ``r`` is this member grown with it
            other = next((k for k, fp in mp.other_kernels if r.fingerprint == fp), None)
            if other is not None:  # e.g. a store grown before the default kernel changed
                raise InputError(
                    f"{p}: grown with kernel = {other!r}, the scene asks for kernel = "
                    f"{plan.kernel!r} (the default is {DEFAULT_KERNEL!r}); name "
                    f"kernel = {other!r} in [network] to resume, or use a fresh output folder"
                )
            raise InputError(
                f"{p}: computed for a different scene (network, physics, drive, "
                "frequencies, solver (accept_inaccurate included) or bins changed, or an older member format); "
                "use a fresh output folder"
            )
        done[m.key] = r
    return done


# --------------------------------------------------------------------------------------- run
@dataclass(frozen=True)
class EnsembleRun:
    results: list  # MemberResult per member, grid order
    computed: list  # keys computed by this call
    reused: list  # keys loaded from DIR
    files: list  # aggregate files written
    seconds: float


def _progress_bar(total, enabled):
    from tqdm import tqdm

    return tqdm(
        total=total, desc="ensemble members", unit="member", disable=not enabled, file=sys.stderr, dynamic_ncols=True
    )


def run_ensemble(
    scene: Scene,
    out_dir,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    report=None,
    progress: bool = False,
) -> EnsembleRun:
    """Compute the unfinished members of ``scene`` into ``out_dir``, then aggregate.

    ``out_dir`` is locked for the whole run; members go to ``out_dir/members/`` as they finish
    (the resumable store), ``scene.toml`` and the aggregates are an output set, committed whole
    at the end (:class:`nonaffine.outputs.outputset.OutputSet`). A scene with ``[prestrain]``
    runs that sweep per member instead (:mod:`.prestrain_scene`).
    """
    sweeps = resolve_prestrain_ensemble(scene)
    if sweeps is not None:
        from .prestrain_scene import run_sweep_ensemble

        return run_sweep_ensemble(sweeps, out_dir, scheduler=scheduler, workers=workers, serial=serial, report=report)
    return run_ensemble_plan(
        resolve_ensemble(scene),
        out_dir,
        scheduler=scheduler,
        workers=workers,
        serial=serial,
        report=report,
        progress=progress,
    )


def run_ensemble_plan(
    plan: EnsemblePlan,
    out_dir,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    report=None,
    progress: bool = False,
) -> EnsembleRun:
    """:func:`run_ensemble` of a resolved scene (:func:`~nonaffine.pipeline.resolve.resolve_ensemble`)."""
    from ..outputs.outputset import OutputSet
    from ..util.version import __version__

    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if plan.protocol != "boundary":  # its tables are the boundary drive's
        raise SceneError(
            plan.source,
            "drive.protocol",
            "ensembles support only the boundary protocol so far; "
            "run the affine-solvent scene per seed with nonaffine run",
        )
    out_dir = Path(out_dir)
    prov = {
        "nonaffine": __version__,
        "scene_source": plan.source,
        "command": " ".join(sys.argv),
        "scene_sha256": plan.scene_sha256,
    }
    with OutputSet(
        out_dir,
        "ensemble",
        prov,
        planned=("scene.toml", *AGGREGATE_FILES),
        inputs=list(plan.inputs),
        adopt=lambda d: _legacy_set(d, plan.text),
    ) as oset:
        return _run_ensemble(plan, oset, scheduler, workers, serial, report, progress)


def _legacy_set(out_dir: Path, text: str) -> list[str]:
    """An ensemble folder of a nonaffine version before manifests, of this very scene (its
    ``scene.toml`` is the scene's ``text`` and it has a member store): its aggregate files."""
    try:
        same = (out_dir / "scene.toml").read_text() == (text or "# default scene\n")
    except (OSError, UnicodeDecodeError):
        return []
    if not (same and (out_dir / "members").is_dir()):
        return []
    return ["scene.toml", *AGGREGATE_FILES]


def _member_store(out_dir: Path) -> Path:
    """``out_dir/members``, created if missing, without stale temporary files (under the lock)."""
    from ..util.atomic import stale_temporaries

    store = out_dir / "members"
    if os.path.lexists(store) and not store.is_dir():
        raise InputError(f"{store}: is a file, not the ensemble's member folder")
    store.mkdir(exist_ok=True)
    for p in stale_temporaries(store):
        p.unlink(missing_ok=True)
    return store


def _run_ensemble(plan: EnsemblePlan, oset, scheduler, workers, serial, report, progress) -> EnsembleRun:
    from .aggregate import write_aggregate_plan

    t0 = time.perf_counter()
    out_dir = oset.dir
    members = [mp.member for mp in plan.members]
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if not serial:
        if scheduler:
            check_scheduler_address(scheduler)
        need_dask()
    _member_store(out_dir)
    done = finished_members(plan, out_dir)
    todo = [mp for mp in plan.members if mp.member.key not in done]
    say = report or (lambda msg: None)
    say(f"ensemble: {len(members)} members, {len(done)} already finished in {out_dir}, {len(todo)} to compute")
    computed = []
    bar = _progress_bar(len(members), progress)
    bar.update(len(done))

    def store(r: MemberResult):
        r.to_npz(member_path(out_dir, Member(r.xi, r.mcs, r.seed)))
        done[r.key] = r
        computed.append(r.key)
        bar.update(1)
        if not r.ok:
            say(f"member {r.key} failed: {r.message}")

    try:
        if todo and serial:
            for mp in todo:
                store(compute_planned(plan.analysis, mp))
        elif todo:
            run_dask(compute_planned, plan.analysis, todo, store, scheduler, workers, say)
    finally:
        bar.close()
    results = [done[m.key] for m in members]
    atomic_write_text(oset.path("scene.toml"), plan.text or "# default scene\n")
    staged = write_aggregate_plan(plan.aggregate, results, oset.staging)
    files = oset.commit(["scene.toml", *(f.name for f in staged)])
    n_failed = sum(not r.ok for r in results)
    say(
        f"ensemble: {len(computed)} computed, {len(members) - len(todo)} reused, {n_failed} failed; "
        f"wrote {len(files)} files in {time.perf_counter() - t0:.1f} s"
    )
    return EnsembleRun(results, computed, [k for k in done if k not in computed], files[1:], time.perf_counter() - t0)
