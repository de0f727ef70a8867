"""BLAS threads per stage: one thread against the machine's default, alternating in the same run.

    python benchmarks/bench_threads.py [--repeat 5] [--threads 1,2]

Each stage is timed under ``threadpoolctl.threadpool_limits(n, user_api="blas")`` for every n
of ``--threads``, the settings alternating within each repeat so that a change of machine load
hits all of them alike. Stages: the README's Python example (36 x 36 lattice, modal route,
about 2,000 dof, end to end), a dense ``eigh`` of a 3,000-dof Hessian (the largest the modal
route takes), the krylov sweep of a 10,000-node network, and one direct (complex sparse LU)
sweep of 10 frequencies at 10,000 nodes. The table (median and best seconds, and the ratio to
the one-thread median) is what ``nonaffine.util.threads.STAGE_THREADS`` is chosen from
(docs/solvers.md, "BLAS threads").
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "src"))

from nonaffine.api import compute_spectra  # noqa: E402
from nonaffine.model.generators import diluted_triangular  # noqa: E402
from nonaffine.physics.hessian import assemble_hessian  # noqa: E402


def stages():
    small = diluted_triangular(36, 36, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    dense = diluted_triangular(40, 40, 0.8, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    Hd = assemble_hessian(dense).toarray()
    big = diluted_triangular(100, 100, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    Hb = assemble_hessian(big)
    w = np.logspace(-6, 2, 81)

    def readme_example():
        compute_spectra(small, w, solver="modal")

    def eigh_dense():
        np.linalg.eigh(Hd)

    def krylov_sweep():
        compute_spectra(big, np.logspace(-7, 3, 100), solver="krylov", hessian=Hb, nonaffinity=False)

    def direct_sweep():
        compute_spectra(big, np.logspace(-4, 1, 10), solver="direct", hessian=Hb, nonaffinity=False)

    return [
        (f"README example ({small.n_dof} dof, modal)", readme_example),
        (f"dense eigh ({Hd.shape[0]} dof)", eigh_dense),
        (f"krylov sweep ({big.n_dof} dof, 100 w)", krylov_sweep),
        (f"direct sweep ({big.n_dof} dof, 10 w)", direct_sweep),
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", default="1,2")
    args = ap.parse_args(argv)
    counts = [int(x) for x in args.threads.split(",")]
    info = [(d["internal_api"], d["num_threads"]) for d in threadpool_info() if d["user_api"] == "blas"]
    print(f"BLAS libraries (default threads): {info}; cores: {os.cpu_count()}")
    print(
        "| stage | "
        + " | ".join(f"{n} thread(s): median, best [s]" for n in counts)
        + " | "
        + " | ".join(f"{n}/1" for n in counts[1:])
        + " |"
    )
    print("|---" * (1 + 2 * len(counts) - 1) + "|")
    for name, fn in stages():
        with threadpool_limits(1, user_api="blas"):
            fn()  # warm-up (imports, caches)
        times = {n: [] for n in counts}
        for _ in range(args.repeat):
            for n in counts:
                with threadpool_limits(n, user_api="blas"):
                    t = time.perf_counter()
                    fn()
                    times[n].append(time.perf_counter() - t)
        med = {n: statistics.median(times[n]) for n in counts}
        cells = [f"{med[n]:.3f}, {min(times[n]):.3f}" for n in counts]
        ratios = [f"{med[n] / med[counts[0]]:.2f}" for n in counts[1:]]
        print(f"| {name} | " + " | ".join(cells) + " | " + " | ".join(ratios) + " |", flush=True)


if __name__ == "__main__":
    main()
