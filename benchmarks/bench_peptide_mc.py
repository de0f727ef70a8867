"""Speed of the peptide lattice Monte Carlo: attempted moves per second on one core.

    python benchmarks/bench_peptide_mc.py [--quick] [--repeat N]
    python benchmarks/bench_peptide_mc.py --kernels [--long] [--long-runs] [--quick]

Prints one table row per case. ``run`` rows time the public :func:`run_peptide_mc` with
``kernel="metropolis"`` (named: the package default is the rejection-free kernel) from the
random initial state to ``t`` MCS (set-up and Python overhead included); ``kernel`` rows time the
compiled Metropolis sweep alone over ``t0 -> t`` MCS of an aggregated (aged) state. The best of
``--repeat`` runs is reported, because the machine is shared. Compilation is excluded (one
warm-up call).
The target of issue 4 is 5e7 attempted moves per second.

``--kernels`` compares the two kernels of :func:`run_peptide_mc` in the same run instead: the
rejection-free kernel's speed in attempted-move equivalents per second (the Metropolis attempts
it stands for: ``t N`` for a run of t MCS) and its ratio to Metropolis, at L = 256, xi = 10,
seed 1: runs 0 -> 4^6 MCS (median of ``--repeat``, the kernels interleaved), and a window of
1024 MCS after an aged state (aged by the rejection-free kernel itself to 4^6, and with
``--long`` to 4^9, where the window stands for the late part of a 4^9 run). ``--long-runs``
also times both full runs 0 -> 4^9 (``--long-repeat`` each; Metropolis alone takes 100-260 s
of CPU). Speeds are per second of CPU time of this process (single-threaded kernels on a shared
machine: wall time also counts other processes' slices; both columns are printed).
``--quick``: L = 128. Issue 13's goal: 4e8 (stretch 1e9) attempted-move equivalents per second.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from nonaffine.model.generators import peptide as pep
from nonaffine.model.generators import peptide_mc as mc

TARGET = 5e7
GOAL, STRETCH = 4e8, 1e9  # issue 13, rejection-free kernel, attempted-move equivalents per second


def time_run(size, coverage, xi, t, repeat):
    n_pep = pep.n_peptides_for(size, coverage)
    best = np.inf
    for r in range(repeat):
        t0 = time.perf_counter()
        pep.run_peptide_mc(size, coverage, xi, [t], seed=r + 1, kernel="metropolis")
        best = min(best, time.perf_counter() - t0)
    return t * n_pep, best


def time_kernel(size, coverage, xi, t0_mcs, t_mcs, repeat):
    """Age a state to t0 MCS, then time the sweep from t0 to t (restarting from the aged copy)."""
    n_pep = pep.n_peptides_for(size, coverage)
    nb = mc.neighbour_table(size, size)
    state = np.empty(size * size, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = mc.seed_rng(1)
    mc.init_state(state, pos, rng)
    env = mc.environment(state, nb)
    counts = np.array(mc.count_contacts(state, nb), np.int64)
    acc = mc.acceptance_table(xi, 1.0)
    mc.sweep(state, env, pos, nb, rng, acc, counts, t0_mcs * n_pep)
    moves = (t_mcs - t0_mcs) * n_pep
    best = np.inf
    for _ in range(repeat):
        s, e, p, g, c = state.copy(), env.copy(), pos.copy(), rng.copy(), counts.copy()
        t0 = time.perf_counter()
        mc.sweep(s, e, p, nb, g, acc, c, moves)
        best = min(best, time.perf_counter() - t0)
    return moves, best


def time_kernel_run(size, xi, t, kernel, seed=1):
    """One run 0 -> t MCS: (attempts, CPU s, wall s, accepted). CPU time of this process is the
    measure (the kernels are single-threaded and the machine is shared: wall time counts the
    other processes' slices too)."""
    n_pep = pep.n_peptides_for(size, 0.525)
    c0, w0 = time.process_time(), time.perf_counter()
    snap = pep.run_peptide_mc(size, 0.525, xi, [t], seed=seed, kernel=kernel)[-1]
    return t * n_pep, time.process_time() - c0, time.perf_counter() - w0, snap.n_accepted


def median_runs(size, xi, t, kernels, repeat):
    """Median over ``repeat`` runs of each kernel, the kernels interleaved (so a change of the
    machine's load hits both): {kernel: (attempts, CPU s, wall s, accepted)}."""
    res = {k: [] for k in kernels}
    for _ in range(repeat):
        for k in kernels:
            res[k].append(time_kernel_run(size, xi, t, k))
    out = {}
    for k, rows in res.items():
        rows = np.array(rows, float)
        out[k] = (int(rows[0, 0]), float(np.median(rows[:, 1])), float(np.median(rows[:, 2])), int(rows[0, 3]))
    return out


def time_kernel_window(size, xi, t_age, width, repeat):
    """Age with the rejection-free kernel to t_age, then time both kernels over ``width`` MCS."""
    from nonaffine.model.generators import peptide_kmc as kmc

    n_pep = pep.n_peptides_for(size, 0.525)
    nb = mc.neighbour_table(size, size)
    state = np.empty(size * size, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = mc.seed_rng(1)
    mc.init_state(state, pos, rng)
    env = mc.environment(state, nb)
    counts = np.array(mc.count_contacts(state, nb), np.int64)
    acc = mc.acceptance_table(xi, 1.0)
    kmc.rejection_free(state, env, pos, nb, rng, acc, counts)(t_age * n_pep)
    hop_x, rot_x, rate_c = kmc.rate_classes(acc)
    nb_run = kmc.compact_neighbours(nb)
    moves = width * n_pep
    out = {}
    for kernel in ("metropolis", "rejection-free"):
        cpu, wall, accepted = [], [], 0
        for _ in range(repeat):
            s, e, p, g, c = state.copy(), env.copy(), pos.copy(), rng.copy(), counts.copy()
            c0, w0 = time.process_time(), time.perf_counter()
            if kernel == "metropolis":
                accepted = mc.sweep(s, e, p, nb, g, acc, c, moves)
            else:
                kmc.relabel(p)
                cat = kmc.build_catalogue(e, p, nb, hop_x, rot_x, rate_c.size)
                accepted = kmc.run(
                    s, p, cat[0], nb_run, g, acc, hop_x, rot_x, rate_c, *cat[1:], c, *kmc.new_carry(), moves
                )
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
        out[kernel] = (moves, float(np.median(cpu)), float(np.median(wall)), accepted)
    return out


def kernels_table(args) -> int:
    # compile (the rejection-free kernel only switches after a few hundred MCS)
    pep.run_peptide_mc(12, 0.525, 10.0, [4096], seed=0, kernel="rejection-free")
    pep.run_peptide_mc(8, 0.5, 10.0, [200], seed=0, kernel="metropolis")
    size = 128 if args.quick else 256
    print(
        f"# peptide MC kernels: {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}, load {os.getloadavg()[0]:.1f}, L = {size}, "
        f"theta = 0.525, xi = 10, seed 1, median of {args.repeat}, CPU time of this process"
    )
    print(
        f"{'what':>7} {'MCS':>14} {'kernel':>15} {'attempts':>10} {'accepted':>9} {'cpu s':>8} "
        f"{'wall s':>8} {'attempts/s':>10} {'ratio':>6}"
    )

    def row(what, span, res):
        base = res["metropolis"][0] / res["metropolis"][1] if "metropolis" in res else np.nan
        for kernel, (moves, cpu, wall, accepted) in res.items():
            rate = moves / cpu
            print(
                f"{what:>7} {span:>14} {kernel:>15} {moves:10.3e} {accepted / moves:9.2e} "
                f"{cpu:8.2f} {wall:8.2f} {rate:10.3e} {rate / base:6.2f}",
                flush=True,
            )

    kernels = tuple(args.which.split(","))
    row("run", f"0-{4**6}", median_runs(size, 10.0, 4**6, kernels, args.repeat))
    if args.long_runs:
        row("run", f"0-{4**9}", median_runs(size, 10.0, 4**9, kernels, args.long_repeat))
    from nonaffine.model.generators import peptide_kmc as kmc

    if not hasattr(kmc, "new_carry") or len(kernels) < 2:
        print("# window rows skipped (both kernels and this tree's kernel API needed)")
        return 0
    for t_age in [4**6] + ([4**9] if args.long else []):
        row("window", f"{t_age}+1024", time_kernel_window(size, 10.0, t_age, 1024, args.repeat))
    print(f"# issue 13: >= {GOAL:.0e} attempted-move equivalents per second (stretch {STRETCH:.0e}) over a whole run")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller cases (a few seconds)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kernels", action="store_true", help="compare the Metropolis and rejection-free kernels")
    ap.add_argument("--long", action="store_true", help="with --kernels: also the window after 4^9 MCS")
    ap.add_argument(
        "--long-runs", action="store_true", help="with --kernels: also the full runs 0 -> 4^9 (Metropolis 100-260 s)"
    )
    ap.add_argument(
        "--which",
        default="metropolis,rejection-free",
        help="with --kernels: the kernels of the run rows (e.g. only rejection-free, "
        "to time an older source tree through PYTHONPATH)",
    )
    ap.add_argument("--long-repeat", type=int, default=1, help="with --long-runs: runs per kernel of 0 -> 4^9 (median)")
    args = ap.parse_args(argv)
    if args.kernels:
        return kernels_table(args)

    pep.run_peptide_mc(8, 0.5, 2.0, [1], seed=0, kernel="metropolis")  # compile (or load the numba cache)
    big = 128 if args.quick else 256
    # the paper's regime (theta = 0.525, xi >= 5, runs of 4^6 MCS and more) decides the verdict;
    # the xi = 2 row (40 % of moves accepted, each accepted move updates 16 neighbour words) and
    # the first 256 MCS (the random state relaxes, ~10 % accepted) are shown for information
    cases = [
        ("run", 64, 0.525, 10.0, 0, 4096, True),
        ("run", big, 0.525, 10.0, 0, 1024 if args.quick else 4096, True),
        ("run", big, 0.525, 5.0, 0, 1024 if args.quick else 4096, True),
        ("kernel", big, 0.525, 10.0, 4096, 4352 if args.quick else 5120, True),
        ("run", big, 0.525, 10.0, 0, 256, False),
        ("run", big, 0.525, 2.0, 0, 256, False),
    ]
    print(
        f"# peptide MC benchmark: {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}, pid {os.getpid()}, best of {args.repeat}"
    )
    print(f"# target: {TARGET:.0e} attempted moves per second on one core")
    head = f"{'what':>6} {'L':>4} {'theta':>6} {'xi':>5} {'MCS':>11} {'moves':>10} {'s':>7} {'moves/s':>9} target"
    print(head)
    worst = np.inf
    for what, size, cov, xi, t0, t, counts in cases:
        if what == "run":
            moves, sec = time_run(size, cov, xi, t, args.repeat)
        else:
            moves, sec = time_kernel(size, cov, xi, t0, t, args.repeat)
        rate = moves / sec
        if counts:
            worst = min(worst, rate)
        verdict = ("met" if rate >= TARGET else "MISSED") if counts else "(info)"
        span = f"{t0}-{t}"
        print(f"{what:>6} {size:4d} {cov:6.3f} {xi:5.1f} {span:>11} {moves:10.3e} {sec:7.3f} {rate:9.3e} {verdict}")
    print(
        f"# slowest case of the paper's regime: {worst:.3e} moves/s "
        f"({'meets' if worst >= TARGET else 'misses'} the target)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
