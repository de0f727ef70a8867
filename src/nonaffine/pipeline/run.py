"""Run a scene: build the network, compute what the outputs need, write files and figures.

A run computes only what its outputs ask for (:func:`nonaffine.pipeline.analysis.needs_of_scene`):
eigenvectors only for modes.csv, the IPR figure or the modal solver; eigenvalues only for the
relaxation-time distribution; ``results = true`` alone never forces a decomposition (results.h5
then has no modes group, and its ``modes`` attribute says why). Which route computes them is
:func:`nonaffine.pipeline.analysis.analyse`'s (and the policy's) decision, not this module's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..observables import moduli as obs
from .analysis import analyse_scene
from ..observables.results import Modes, Spectra
from ..model.generators import diluted_triangular
from ..errors import InputError, NetworkError, SceneError
from ..model.network import Network
from ..outputs.tables import (
    ExperimentalUnits,
    provenance,
    write_modes_csv,
    write_results_h5,
    write_spectra_csv,
)
from .scene import Scene


def _say(report, msg):
    if report is not None:
        report(msg)


def build_network_with_report(scene: Scene):
    """(network, RigidityReport or None): the scene's network (its source, named boundary and,
    with ``network.rigid``, its rigid part) and what ``rigid`` removed."""
    net = _source_network(scene)
    n = scene.network
    if n.top:
        try:
            net = net.with_boundary_ids(n.top, n.bottom)
        except NetworkError as exc:
            raise SceneError(scene.source, "network.top/bottom", str(exc)) from None
    report = None
    if n.rigid:
        from ..physics.rigidity import rigid_part

        net, report = rigid_part(net, floppy_tol=scene.solver.floppy_tol)
    return net, report


def _source_network(scene: Scene) -> Network:
    n = scene.network
    periodic = scene.drive.protocol == "affine-solvent"  # fully periodic (scene.PERIODIC_SOURCES)
    if n.source == "triangular":
        try:
            net = diluted_triangular(n.nx, n.ny, n.p, mu=n.mu, kappa=n.kappa, seed=n.seed,
                                     cut_fibres=n.cut_fibres, prune=n.prune, intact_boundary=n.intact_boundary,
                                     **({"periodic": True} if periodic else {}))
        except InputError as exc:
            if not periodic:
                raise
            raise SceneError(scene.source, "network.ny", str(exc)) from None
        if periodic:
            return net
        if n.boundary_tol >= 0:
            net = net.with_boundary(tol=n.boundary_tol)
        return net
    if n.source == "fcc":
        from ..model.generators.fcc import diluted_fcc

        net = diluted_fcc(n.nx, n.ny, n.nz, n.p, mu=n.mu, kappa=n.kappa, seed=n.seed, prune=n.prune,
                          intact_boundary=n.intact_boundary)
        return net.with_boundary(tol=n.boundary_tol) if n.boundary_tol >= 0 else net
    if n.source == "peptide":
        from ..model.generators.peptide import map_snapshot, run_peptide_mc

        snap = run_peptide_mc(n.size, n.coverage, n.xi, [n.mcs], n.seed, psi_h=n.psi_h,
                              kernel=n.kernel)[-1]
        net = map_snapshot(snap, **n.mapping_parameters())  # contact or fibre (scene [network] mapping)
        return net.largest_component() if n.prune else net
    from ..interop.io.lammps_data import read_coefficients, read_lammps_data

    coeffs = read_coefficients(scene.resolve(n.coeffs)) if n.coeffs else None
    net = read_lammps_data(scene.resolve(n.path), coeffs=coeffs,
                           boundary_tol=n.boundary_tol if n.boundary_tol >= 0 else None,
                           dimension=n.dimension or None, **({"periodic": True} if periodic else {}))
    return net.largest_component() if n.prune else net


@dataclass(frozen=True)
class RunResult:
    network: Network
    spectra: Spectra | None
    modes: Modes | None
    fit: obs.SpectrumFit | None
    files: list[Path]
    timings: dict = field(default_factory=dict)


FIGURE_FILES = {"moduli": "moduli.png", "nonaffinity": "nonaffinity.png", "relaxation": "relaxation_times.png",
                "ipr": "ipr_vs_tau.png", "network": "network.png"}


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


def run_scene(scene: Scene, out_dir, *, report=None, progress: bool = False) -> RunResult:
    """Run ``scene`` and write its outputs into ``out_dir``, whole or not at all.

    ``report`` receives progress lines. The folder is checked and locked before any work, the
    files are staged and committed with a manifest (:class:`nonaffine.outputs.outputset.OutputSet`).
    """
    import hashlib
    import sys

    from ..util.version import __version__
    from ..outputs.outputset import OutputSet

    out_dir = Path(out_dir)
    prov = {"nonaffine": __version__, "scene_source": scene.source, "command": " ".join(sys.argv),
            "scene_sha256": hashlib.sha256((scene.text or "").encode()).hexdigest()}
    with OutputSet(out_dir, "run", prov, planned=planned_files(scene), inputs=scene_inputs(scene)) as oset:
        return _run_scene(scene, oset, report, progress)


def _run_scene(scene: Scene, oset, report, progress) -> RunResult:
    out_dir = oset.dir
    t_all = time.perf_counter()
    timings = {}
    t = time.perf_counter()
    net, rigidity = build_network_with_report(scene)
    timings["network"] = time.perf_counter() - t
    if rigidity is not None:
        _say(report, rigidity.summary())
    if scene.drive.protocol == "affine-solvent":
        _say(report, f"network: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} bending triplets, "
                     f"fully periodic cell {net.box_x:g} x {net.box_y:g} (tilt xy {net.tilt_xy:g}); "
                     f"protocol affine-solvent")
    else:
        _say(report, f"network: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} bending triplets, "
                     f"{net.top_n.size} top / {net.bottom_n.size} bottom boundary nodes")
    o = scene.outputs
    omega = scene.frequencies.values()
    w_net = o.network_omega if o.network_omega > 0 else float(omega.min())
    want_picture = "network" in o.figures
    a = analyse_scene(scene, net, omega_w=omega, picture_omega=w_net if want_picture else None,
                      report=report, progress=progress,
                      floppy_space=rigidity.floppy_space if rigidity is not None else None)
    timings.update(a.timings)
    spectra, modes, dist, solver = a.spectra, a.modes, a.distribution, a.route.solver
    U_picture = a.U_picture_d
    fit = spectra.fit()
    if spectra.drive is not None and spectra.info.floppy_force_fraction > 1e-6:
        _say(report, f"warning: {spectra.info.floppy_force_fraction:.2e} of the drive acts on floppy modes: "
                     "the network flows (G' -> 0 as omega -> 0)")
    if spectra.drive is not None and spectra.drive.net_force != 0 and not spectra.drive.balanced:
        _say(report, f"warning: n_top = {spectra.drive.n_top} != n_bottom = {spectra.drive.n_bottom}: "
                     "the drive has a net force and the network drifts (set drive.balance = true)")
    staged = _write_outputs(scene, oset.staging, net, spectra, modes, fit, U_picture, w_net, timings, solver,
                            rigidity, dist, complete=a.modes_complete)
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


def _write_outputs(scene, out_dir, net, spectra, modes, fit, U_picture, w_net, timings, solver,
                   rigidity=None, dist=None, complete=True):
    """``dist``: the relaxation-time distribution (of all modes: dense, or slowest + KPM);
    ``complete``: ``modes`` holds every mode (else the slowest K)."""
    from ..outputs import figures as plotting

    o, files = scene.outputs, []
    u = scene.units
    units = ExperimentalUnits(u.young_modulus, u.bead_radius, u.viscosity) if u.experimental else None
    source = scene.source
    ipr_binned = None
    if modes is not None and np.isfinite(modes.tau_a).any() and dist is not None:
        if modes.ipr_a is not None:
            ipr_binned = obs.binned_mean(modes.tau_a, modes.ipr_a, dist.edges)
    if o.spectra:
        files.append(out_dir / "spectra.csv")
        write_spectra_csv(files[-1], spectra, source, units, rtol=scene.solver.rtol,
                          extra=[x for x in (scene.network.mapping_summary(),
                                             rigidity.summary() if rigidity is not None else "") if x])
    if o.modes and modes is not None:
        files.append(out_dir / "modes.csv")
        write_modes_csv(files[-1], modes, source, protocol=scene.drive.protocol)
    figs = set(o.figures)
    if "moduli" in figs:
        files.append(out_dir / FIGURE_FILES["moduli"])
        plotting.plot_moduli(files[-1], spectra, fit, units=units)
    if "nonaffinity" in figs:
        files.append(out_dir / "nonaffinity.png")
        plotting.plot_nonaffinity(files[-1], spectra, units=units, n_nodes=net.n_nodes)
    if "relaxation" in figs and dist is not None:
        files.append(out_dir / "relaxation_times.png")
        plotting.plot_relaxation(files[-1], dist, obs.main_peak(dist), units=units,
                                 n_floppy=modes.n_floppy if modes is not None else None)
    if "ipr" in figs and ipr_binned is not None:
        files.append(out_dir / "ipr_vs_tau.png")
        plotting.plot_ipr(files[-1], modes, ipr_binned, units=units)
    if "network" in figs and U_picture is not None:
        files.append(out_dir / "network.png")
        plotting.plot_network(files[-1], net, U_picture, w_net)
    if o.results:
        files.append(out_dir / "results.h5")
        extra = {"solver": solver, "seed": scene.network.seed, "source": source,
                 "timings": timings, "tau_m": _tau_m(dist),
                 "rtol": scene.solver.rtol, "protocol": scene.drive.protocol,
                 "solvent_viscosity": scene.physics.solvent_viscosity
                 if scene.drive.protocol == "affine-solvent" else None,
                 "rigid_part": rigidity.summary() if rigidity is not None else "not asked for",
                 **({"network_mapping": scene.network.mapping_parameters()}
                    if scene.network.mapping_parameters() else {}),
                 "modes": ("all modes" if complete else f"the {modes.lambda_a.size} slowest modes")
                 if modes is not None else "not computed: no mode output asked for (outputs.modes, "
                 "figures relaxation / ipr) and the solver route makes none"}
        write_results_h5(files[-1], spectra=spectra, modes=modes, fit=fit, network=net,
                         prov=provenance(scene.text, extra), distribution=dist, ipr_binned=ipr_binned)
    return files
