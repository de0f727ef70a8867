"""Per-stage wall times of one ensemble member at the paper's size (issue 13, item 5).

    nice -n 10 env OPENBLAS_NUM_THREADS=1 python benchmarks/bench_member.py [--size 256] [--seed 1]
        [--mcs 4096] [--cache DIR] [--stop-after rigid] [--rigid-method auto] [--kept FILE]
        [--kernel metropolis] [--mapping fibre --crosslink welded --bundle decoupled]

The member is that of the Fig. 2 scene (workflows/fig2_spectra.py at full size: L = 256,
theta = 0.525, xi = 10, rigid part, balanced drive, 61 frequencies, rtol 1e-6, kappa = 0
control), computed stage by stage as :func:`nonaffine.pipeline.ensemble.compute_member` does
(``run._source_network``, :func:`nonaffine.physics.rigidity.rigid_part`,
:func:`nonaffine.pipeline.analysis.analyse_scene` with the ensemble's needs). Stages printed:

- ``monte carlo``: the peptide lattice Monte Carlo to t = ``--mcs`` MCS, its mapping to a
  network and the largest component;
- ``rigid part``: the pruning (with its rounds and the floppy counts), split into its own
  sub-stages as :class:`~nonaffine.physics.rigidity.RigidityReport` times them;
- ``spectra``, ``slow modes`` (the slowest 300 modes and the KPM density), ``kappa0`` (the
  KPM density with bending off): :attr:`nonaffine.pipeline.analysis.Analysis.timings`;
- ``total``.

``--cache DIR`` keeps the raw network of the Monte Carlo in ``DIR`` (a pickle keyed by size,
seed, mcs) so that the later stages can be re-timed without it; the Monte Carlo row then says
"cached". ``--kept FILE`` writes the atom IDs of the rigid part (one per line), to compare the
nodes two versions keep. Each row gives the wall time and this process's CPU time (single
threaded with OPENBLAS_NUM_THREADS=1, so the CPU time is what the stage costs on an idle core;
the wall time is inflated by the other jobs of a shared machine). Sub-rows (indented) are
wall times inside the row above.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "workflows"))

import _common as C  # noqa: E402  (the Fig. 2 scene of the workflows)

from nonaffine.physics.rigidity import rigid_part  # noqa: E402
from nonaffine.pipeline import run as run_mod  # noqa: E402
from nonaffine.pipeline.analysis import analyse_scene  # noqa: E402
from nonaffine.pipeline.ensemble import Member, member_scene, tau_edges  # noqa: E402
from nonaffine.pipeline.scene import parse_scene  # noqa: E402
from nonaffine.solvers.policy import Needs  # noqa: E402


def member_scene_of(size: int, seed: int, mcs: int, options=None):
    """The member's scene; ``options`` (argparse namespace) may carry the workflows' --kernel,
    --mapping, --crosslink, --bundle, --dangling (workflows/_common.py, ``scene_text``)."""
    text = C.peptide_scene(size, [10.0], [mcs], 1, kappa0=True, n_omega=61)
    text, name = C.scene_text(options, "member", text) if options is not None else (text, "member")
    scene = parse_scene(text)
    return member_scene(scene, Member(10.0, mcs, seed)), name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mcs", type=int, default=4096)
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--stop-after", choices=("mc", "rigid", "all"), default="all")
    ap.add_argument("--rigid-method", default="auto")
    ap.add_argument("--kept", type=Path, default=None)
    ap.add_argument(
        "--kernel",
        choices=C.KERNELS,
        default=C.DEFAULT_KERNEL,
        help="Monte Carlo kernel (as the workflows' --kernel; the tables of docs/solvers.md "
        f"Steps 1-2 name --kernel metropolis) [{C.DEFAULT_KERNEL}]",
    )
    ap.add_argument(
        "--mapping",
        choices=("contact", "fibre"),
        default="contact",
        help="peptide mapping; the paper-size runs of docs/comparison.md use "
        "--mapping fibre --crosslink welded --bundle decoupled [contact]",
    )
    ap.add_argument("--crosslink", choices=("hinged", "welded", "elastic"))
    ap.add_argument("--bundle", choices=("coupled", "decoupled"))
    a = ap.parse_args(argv)
    sc, name = member_scene_of(a.size, a.seed, a.mcs, a)
    print(
        f"# {name} L={a.size} xi=10 t={a.mcs} seed={a.seed}; {platform.node()}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
        f"nice {os.nice(0)}"
    )
    rows = []
    t_all, c_all = time.perf_counter(), time.process_time()
    cache = a.cache / f"{name}_L{a.size}_s{a.seed}_t{a.mcs}.pkl" if a.cache else None
    t, c = time.perf_counter(), time.process_time()
    if cache is not None and cache.exists():
        raw = pickle.loads(cache.read_bytes())
        rows.append(("monte carlo (cached)", time.perf_counter() - t, time.process_time() - c, ""))
    else:
        raw = run_mod._source_network(sc)
        rows.append(("monte carlo + mapping", time.perf_counter() - t, time.process_time() - c, f"{raw.n_nodes} nodes"))
        if cache is not None:
            cache.parent.mkdir(parents=True, exist_ok=True)
            cache.write_bytes(pickle.dumps(raw))
    if a.stop_after != "mc":
        t, c = time.perf_counter(), time.process_time()
        net, rep = rigid_part(raw, floppy_tol=sc.solver.floppy_tol, method=a.rigid_method)
        rows.append(("rigid part", time.perf_counter() - t, time.process_time() - c, rep.summary()))
        for name, sec in getattr(rep, "timings", {}).items():
            rows.append((f"  {name}", sec, None, ""))
        if a.kept is not None:
            np.savetxt(a.kept, np.asarray(net.atom_id_n), fmt="%d")
    if a.stop_after == "all":
        t, c = time.perf_counter(), time.process_time()
        an = analyse_scene(
            sc,
            net,
            needs=Needs(spectra=True, modes="auto", vectors=True, kappa0=sc.ensemble.kappa0),
            tau_edges=tau_edges(sc),
            per_node=False,
            floppy_space=getattr(rep, "floppy_space", None),
        )
        t_an, c_an = time.perf_counter() - t, time.process_time() - c
        fit = an.spectra.fit()
        rows.append(
            (
                "analysis (all)",
                t_an,
                c_an,
                f"G0/G_aff={fit.G0 / an.spectra.G_aff:.4g}, "
                f"w*={fit.omega_star:.4g}, delta={fit.delta:.4g}, floppy force fraction "
                f"{an.spectra.info.floppy_force_fraction:.2g}",
            )
        )
        for name in ("spectra", "slow_modes", "kappa0"):
            if name in an.timings:
                rows.append((f"  {name.replace('_', ' ')}", an.timings[name], None, ""))
        if an.slow is not None:
            reused = " (the rigid part's floppy space)" if an.slow.floppy_reused else ""
            rows.append(
                (
                    "    of which the slowest modes",
                    an.slow.seconds,
                    None,
                    f"{an.slow.n_modes} modes, {an.slow.n_floppy} floppy{reused}, basis {an.slow.basis_dim}",
                )
            )
    rows.append(("total", time.perf_counter() - t_all, time.process_time() - c_all, ""))
    w = max(len(r[0]) for r in rows)
    print(f"{'stage':<{w}}  {'wall':>8}    {'cpu':>8}")
    for name, sec, cpu, note in rows:
        cpu_s = f"{cpu:8.1f} s" if cpu is not None else " " * 10
        print(f"{name:<{w}}  {sec:8.1f} s  {cpu_s}  {note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
