"""Benchmark the Hessian routes: time, peak memory and error against ``analytic``, by size.

Networks: diluted triangular lattices (p = 0.8, bending kappa = 0.01), prestressed (positions
jittered by 0.02, rest lengths off by 2 %), from about 100 to about 34,000 nodes. Routes whose
cost grows as N^2 run up to a size limit and say so above it.

    python benchmarks/bench_hessian_routes.py                 # the table of docs/interop.md
    python benchmarks/bench_hessian_routes.py --sizes 10,20 --routes analytic,lammps-colored
    python benchmarks/bench_hessian_routes.py --mpi           # also lammps-colored on 2 ranks

Peak memory is the growth of this process's resident set during the route (VmHWM, reset
before each route, after returning freed heap to the system); for the 2-rank run, the sum of
the peak resident sets of its whole process tree (a launcher Python, mpiexec and two Python
ranks with LAMMPS, MPICH shared memory included), sampled every 20 ms.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from nonaffine.interop.routes import (
    ROUTES,
    _warm_up_lammps,
    hessian_from_route,
    relative_error,
    symmetry_error,
)
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian

DEFAULT_SIZES = (10, 20, 30, 40, 60, 100, 184)
#: Largest network (nodes) each route is run on here: dense routes cost N^2 time and memory.
LIMITS = {
    "analytic": None,
    "lammps": 3600,
    "lammps-colored": None,
    "ase": 400,
    "phonopy": 900,
    "lammps-colored-np2": None,
}


def network(nx: int, seed: int = 1):
    net = diluted_triangular(nx, nx, 0.8, kappa=0.01, seed=seed)
    rng = np.random.default_rng(seed)
    return replace(
        net,
        r_nc=net.r_nc + 0.02 * rng.standard_normal(net.r_nc.shape),
        l0_b=net.l0_b * (1 + 0.02 * rng.standard_normal(net.n_bonds)),
    )


def _fmt_mem(b):
    if b is None:
        return "-"
    return f"{b / 1e6:.0f} MB" if b >= 1e6 else f"{b / 1e3:.0f} kB"


def run_np2(net):
    """``nonaffine hessian --source lammps-colored --np 2`` end to end (a subprocess); the summed
    peak resident sets of its process tree (launcher, mpiexec, both ranks)."""
    import scipy.sparse as sp

    from nonaffine.interop.io.lammps_data import write_lammps_data
    from nonaffine.interop.lammps.deck import wait_watching_memory
    from nonaffine.interop.lammps.session import box_holding_nodes

    with tempfile.TemporaryDirectory() as tmp:
        data, out = Path(tmp) / "net.data", Path(tmp) / "H.npz"
        write_lammps_data(box_holding_nodes(net), data)
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "nonaffine.cli",
                "hessian",
                str(data),
                "--source",
                "lammps-colored",
                "--np",
                "2",
                "--out",
                str(out),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        peak = wait_watching_memory(proc)
        seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr.read().decode().strip())
        H = sp.load_npz(out)
    return H, seconds, peak


def _why_not(route, n):
    dense = f"{72 * n**2 / 1e9:.1f} GB"
    return {
        "lammps": f"dense 3N x 3N file of {dense}",
        "phonopy": f"{4 * n} force sets, dense force constants of {dense}",
        "ase": f"{6 * n} force calls, dense 3N x 3N Hessian",
    }[route]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--sizes", default=",".join(map(str, DEFAULT_SIZES)), help="lattice sizes nx (= ny), comma-separated"
    )
    p.add_argument("--routes", default=",".join(ROUTES))
    p.add_argument("--mpi", action="store_true", help="also lammps-colored on 2 MPI ranks")
    args = p.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    routes = [r for r in args.routes.split(",") if r]
    if args.mpi:
        routes.append("lammps-colored-np2")
    if any(r != "analytic" for r in routes):
        _warm_up_lammps()  # load the library first: its ~30 MB are no route's cost
    print(
        f"# {platform.node()}: {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"command: python benchmarks/bench_hessian_routes.py {' '.join(argv or sys.argv[1:])}"
    )
    print("| N nodes | route | time [s] | peak memory | force calls | max rel. error | sym. error |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for nx in sizes:
        net = network(nx)
        H_ref = assemble_hessian(net)
        scale = abs(H_ref).max()
        for route in routes:
            lim = LIMITS.get(route)
            if lim is not None and net.n_nodes > lim:
                print(
                    f"| {net.n_nodes} | {route} | not run: N > {lim} ({_why_not(route, net.n_nodes)}) | | | | |",
                    flush=True,
                )
                continue
            try:
                if route == "lammps-colored-np2":
                    H, seconds, peak = run_np2(net)
                    calls = "-"
                else:
                    H, info = hessian_from_route(net, route, max_nodes=0)
                    seconds, peak = info.seconds, info.peak_bytes
                    calls = "-" if info.n_force_calls is None else str(info.n_force_calls)
            except Exception as exc:  # report and go on: a benchmark, not a test
                print(f"| {net.n_nodes} | {route} | failed: {exc} | | | | |", flush=True)
                continue
            print(
                f"| {net.n_nodes} | {route} | {seconds:.2f} | {_fmt_mem(peak)} | {calls} | "
                f"{relative_error(H, H_ref):.1e} | {symmetry_error(H, scale):.1e} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
