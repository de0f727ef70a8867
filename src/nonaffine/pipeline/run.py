"""Run a scene: resolve it once into a plan, build the network, compute what the outputs need,
write files and figures.

``run_scene(scene, out_dir)`` is ``run_plan(resolve(scene), out_dir)``: the scene is read by
:func:`nonaffine.pipeline.resolve.resolve` only, the rest takes the plan's values
(:mod:`nonaffine.pipeline.plan`). A run computes only what its outputs ask for
(:func:`nonaffine.pipeline.resolve.needs_of_scene`): eigenvectors only for modes.csv, the IPR
figure or the modal solver; eigenvalues only for the relaxation-time distribution; ``results =
true`` alone never forces a decomposition (results.h5 then has no modes group, and its ``modes``
attribute says why). Which route computes them is :func:`nonaffine.pipeline.analysis.analyse`'s
(and the policy's) decision, not this module's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.network import Network
from ..observables import moduli as obs
from ..observables.results import BulkSpectra, Modes, Spectra
from ..outputs.hdf5 import provenance, write_results_h5
from ..outputs.tables import write_modes_csv, write_spectra_csv
from .analysis import analyse_request
from .build import make_network, source_network
from .plan import FIGURE_FILES, OutputPlan, RunPlan
from .resolve import network_recipe, planned_files, resolve, resolve_prestrain, scene_inputs  # noqa: F401  (re-exported)
from .scene_specs import Scene


def _say(report, msg):
    if report is not None:
        report(msg)


@dataclass(frozen=True)
class RunResult:
    network: Network
    spectra: Spectra | BulkSpectra
    modes: Modes | None
    fit: obs.SpectrumFit
    files: list[Path]
    timings: dict = field(default_factory=dict)


def run_scene(scene: Scene, out_dir, *, report=None, progress: bool = False):
    """Run ``scene`` and write its outputs into ``out_dir``, whole or not at all (:func:`run_plan`
    of :func:`~nonaffine.pipeline.resolve.resolve`; a RunResult). A scene with ``[prestrain]``
    runs that sweep instead (:func:`~nonaffine.pipeline.prestrain_scene.run_sweep_plan` of
    :func:`~nonaffine.pipeline.resolve.resolve_prestrain`; a PrestrainResult)."""
    sweep = resolve_prestrain(scene)
    if sweep is not None:
        from .prestrain_scene import run_sweep_plan

        return run_sweep_plan(sweep, out_dir, report=report)
    return run_plan(resolve(scene), out_dir, report=report, progress=progress)


def run_plan(plan: RunPlan, out_dir, *, report=None, progress: bool = False) -> RunResult:
    """Execute ``plan`` and write its outputs into ``out_dir``, whole or not at all.

    ``report`` receives progress lines. The folder is checked and locked before any work, the
    files are staged and committed with a manifest (:class:`nonaffine.outputs.outputset.OutputSet`).
    """
    import sys

    from ..outputs.outputset import OutputSet
    from ..util.version import __version__

    o = plan.outputs
    prov = {
        "nonaffine": __version__,
        "scene_source": o.source,
        "command": " ".join(sys.argv),
        "scene_sha256": o.scene_sha256,
    }
    with OutputSet(Path(out_dir), "run", prov, planned=list(o.files), inputs=list(o.inputs)) as oset:
        return _run_plan(plan, oset, report, progress)


def build_network_with_report(scene: Scene):
    """(network, RigidityReport or None) of a scene: :func:`nonaffine.pipeline.build.make_network`
    of its recipe (:func:`~nonaffine.pipeline.resolve.network_recipe`)."""
    return make_network(network_recipe(scene))


def _source_network(scene: Scene) -> Network:
    """The scene's network before the named boundary and the rigid part (tests, bench_member)."""
    return source_network(network_recipe(scene))


def _run_plan(plan: RunPlan, oset, report, progress) -> RunResult:
    out_dir = oset.dir
    t_all = time.perf_counter()
    timings = {}
    t = time.perf_counter()
    net, rigidity = make_network(plan.network)
    timings["network"] = time.perf_counter() - t
    if rigidity is not None:
        _say(report, rigidity.summary())
    if plan.analysis.protocol == "affine-solvent":
        _say(
            report,
            f"network: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} bending triplets, "
            f"fully periodic cell {net.box_x:g} x {net.box_y:g} (tilt xy {net.tilt_xy:g}); "
            f"protocol affine-solvent",
        )
    else:
        _say(
            report,
            f"network: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} bending triplets, "
            f"{net.top_n.size} top / {net.bottom_n.size} bottom boundary nodes",
        )
    a = analyse_request(
        plan.analysis,
        net,
        report=report,
        progress=progress,
        floppy_space=rigidity.floppy_space if rigidity is not None else None,
    )
    timings.update(a.timings)
    spectra, modes, dist, solver = a.spectra, a.modes, a.distribution, a.route.solver
    U_picture = a.U_picture_d
    assert spectra is not None  # a run's needs always ask for the spectra (resolve.needs_of_scene)
    fit = spectra.fit()
    if spectra.drive is not None and spectra.info.floppy_force_fraction > 1e-6:
        _say(
            report,
            f"warning: {spectra.info.floppy_force_fraction:.2e} of the drive acts on floppy modes: "
            "the network flows (G' -> 0 as omega -> 0)",
        )
    if spectra.drive is not None and spectra.drive.net_force != 0 and not spectra.drive.balanced:
        _say(
            report,
            f"warning: n_top = {spectra.drive.n_top} != n_bottom = {spectra.drive.n_bottom}: "
            "the drive has a net force and the network drifts (set drive.balance = true)",
        )
    staged = _write_outputs(
        plan.outputs,
        oset.staging,
        net,
        spectra,
        modes,
        fit,
        U_picture,
        timings,
        solver,
        rigidity,
        dist,
        complete=a.modes_complete,
    )
    files = oset.commit([f.name for f in staged])
    timings["total"] = time.perf_counter() - t_all
    _say(report, f"wrote {len(files)} files to {out_dir} in {timings['total']:.1f} s")
    return RunResult(net, spectra, modes, fit, files, timings)


def _tau_m(dist):
    """tau_m for results.h5: the interior maximum, or the words where there is none."""
    if dist is None:
        return "no relaxation-time distribution"
    tau_m = obs.main_peak(dist)
    return tau_m if tau_m is not None else "no interior peak"


def _write_outputs(
    o: OutputPlan,
    out_dir,
    net,
    spectra,
    modes,
    fit,
    U_picture,
    timings,
    solver,
    rigidity=None,
    dist=None,
    complete=True,
):
    """``dist``: the relaxation-time distribution (of all modes: dense, or slowest + KPM);
    ``complete``: ``modes`` holds every mode (else the slowest K)."""
    from ..outputs import figures as plotting

    files, units, source, w_net = [], o.units, o.source, o.network_omega
    ipr_binned = None
    prov = o.provenance.merged(
        route=solver,
        modes=("all" if complete else f"the {modes.lambda_a.size} slowest")
        + (f", of the {modes.note.split(',')[0]}" if modes.note else "")
        if modes is not None
        else "not computed",
    )
    if modes is not None and np.isfinite(modes.tau_a).any() and dist is not None:
        if modes.ipr_a is not None:
            ipr_binned = obs.binned_mean(modes.tau_a, modes.ipr_a, dist.edges)
    if o.spectra:
        files.append(out_dir / "spectra.csv")
        write_spectra_csv(
            files[-1],
            spectra,
            source,
            units,
            rtol=o.rtol,
            extra=[x for x in (o.mapping_summary, rigidity.summary() if rigidity is not None else "") if x],
            provenance=prov,
        )
    if o.modes and modes is not None:
        files.append(out_dir / "modes.csv")
        write_modes_csv(files[-1], modes, source, protocol=o.protocol, provenance=prov)
    figs = set(o.figures)
    if "moduli" in figs:
        files.append(out_dir / FIGURE_FILES["moduli"])
        plotting.plot_moduli(files[-1], spectra, fit, units=units)
    if "nonaffinity" in figs:
        files.append(out_dir / "nonaffinity.png")
        plotting.plot_nonaffinity(files[-1], spectra, units=units, n_nodes=net.n_nodes)
    if "relaxation" in figs and dist is not None:
        files.append(out_dir / "relaxation_times.png")
        plotting.plot_relaxation(
            files[-1], dist, obs.main_peak(dist), units=units, n_floppy=modes.n_floppy if modes is not None else None
        )
    if "ipr" in figs and ipr_binned is not None:
        files.append(out_dir / "ipr_vs_tau.png")
        plotting.plot_ipr(files[-1], modes, ipr_binned, units=units)
    if "network" in figs and U_picture is not None:
        files.append(out_dir / "network.png")
        plotting.plot_network(files[-1], net, U_picture, w_net)
    if o.results:
        files.append(out_dir / "results.h5")
        extra = {
            "solver": solver,
            "seed": o.seed,
            "source": source,
            "timings": timings,
            "tau_m": _tau_m(dist),
            "rtol": o.rtol,
            "protocol": o.protocol,
            "solvent_viscosity": o.solvent_viscosity,
            "rigid_part": rigidity.summary() if rigidity is not None else "not asked for",
            **({"network_mapping": dict(o.mapping)} if o.mapping else {}),
            "provenance": prov.attrs(),  # the CSV headers' provenance lines, key for key
            "modes": ("all modes" if complete else f"the {modes.lambda_a.size} slowest modes")
            if modes is not None
            else "not computed: no mode output asked for (outputs.modes, "
            "figures relaxation / ipr) and the solver route makes none",
        }
        write_results_h5(
            files[-1],
            spectra=spectra,
            modes=modes,
            fit=fit,
            network=net,
            prov=provenance(o.text, extra),
            distribution=dist,
            ipr_binned=ipr_binned,
        )
    return files
