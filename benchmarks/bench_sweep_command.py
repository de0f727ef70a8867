"""Issue 5's acceptance: the whole `nonaffine spectra` command against one sparse factorisation.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sweep_command.py [--nx 158,187] [--repeat 5] \
        [--n-ref 10] [--modes 200] [--json out.json]

Per size (a diluted triangular lattice, p = 0.7, kappa = 1e-3 mu, pruned, intact boundary rows,
written as a LAMMPS data file by `nonaffine generate triangular`):

- unit: one complex sparse factorisation of H + i w zeta (w zeta = 1e-2), the cheapest found:
  SuperLU in symmetric mode with minimum degree on A^T + A (what the direct route does; COLAMD
  is shown too, about 2.5 times slower);
- command: `nonaffine spectra DATA --omega-range 1e-7 1e3 100 --out CSV` in a fresh process
  (interpreter start, imports, reading the data file, the Hessian, auto -> krylov at the default
  rtol 1e-6, G', G'', Gamma, writing the CSV);
- unit and command alternate, ``--repeat`` times each, so that the machine's drifts hit both;
  the ratio is given for the medians and for the best runs;
- error: G' and G'' of the CSV against the direct route (one complex solve per frequency) at
  ``--n-ref`` of the frequencies, max relative error;
- with ``--modes K``: the K slowest modes (shift-invert block Krylov) and the KPM relaxation-time
  distribution, timed once.

Set OPENBLAS_NUM_THREADS=1 on a shared two-core machine (docs/solvers.md says why).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

OMEGA = (1e-7, 1e3, 100)


def unit_factorisation(H, permc_spec: str) -> float:
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    A = (H.astype(complex) + 1e-2j * sp.identity(H.shape[0], format="csc")).tocsc()
    kw = dict(diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)) if permc_spec != "COLAMD" else {}
    t = time.perf_counter()
    spla.splu(A, permc_spec=permc_spec, **kw)
    return time.perf_counter() - t


def command(data: str, out: str) -> tuple[float, str]:
    t = time.perf_counter()
    r = subprocess.run(
        ["nonaffine", "spectra", data, "--omega-range", *map(str, OMEGA), "--out", out],
        check=True,
        capture_output=True,
        text=True,
    )
    return time.perf_counter() - t, r.stderr.strip().splitlines()[-1]


def read_csv(path):
    with open(path) as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head, body = rows[0], np.array(rows[1:], float)
    col = {h: i for i, h in enumerate(head)}
    return body[:, col["omega"]], body[:, col["G_storage"]], body[:, col["G_loss"]]


def one_size(nx: int, repeat: int, n_ref: int, modes: int, tmp: str) -> dict:
    from nonaffine.api import compute_slow_modes, compute_spectra
    from nonaffine.interop.io.lammps_data import read_lammps_data
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.solvers import spectral_density

    data = os.path.join(tmp, f"net{nx}.data")
    subprocess.run(
        [
            "nonaffine",
            "generate",
            "triangular",
            "--nx",
            str(nx),
            "--ny",
            str(nx),
            "--p",
            "0.7",
            "--kappa",
            "1e-3",
            "--seed",
            "1",
            "--prune",
            "--intact-boundary",
            "--out",
            data,
        ],
        check=True,
        capture_output=True,
    )
    net = read_lammps_data(data)
    H = assemble_hessian(net).tocsc()
    out = os.path.join(tmp, f"s{nx}.csv")
    units, runs, colamd = [], [], []
    for i in range(repeat):
        units.append(unit_factorisation(H, "MMD_AT_PLUS_A"))
        runs.append(command(data, out)[0])
        if i < 2:
            colamd.append(unit_factorisation(H, "COLAMD"))
    _, said = command(data, out)
    omega, G1, G2 = read_csv(out)
    sel = np.unique(np.linspace(0, omega.size - 1, n_ref).round().astype(int))
    t = time.perf_counter()
    d, _ = compute_spectra(net, omega[sel], solver="direct", hessian=H)
    t_direct = (time.perf_counter() - t) / sel.size
    err = float(max(np.max(np.abs(G1[sel] / d.G_storage_w - 1)), np.max(np.abs(G2[sel] / d.G_loss_w - 1))))
    row = dict(
        nx=nx,
        nodes=net.n_nodes,
        dof=net.n_dof,
        unit_s=units,
        command_s=runs,
        colamd_s=colamd,
        ratio_median=statistics.median(runs) / statistics.median(units),
        ratio_best=min(runs) / min(units),
        direct_per_w_s=t_direct,
        err_vs_direct=err,
        said=said,
    )
    if modes:
        t = time.perf_counter()
        m, pm = compute_slow_modes(net, modes, hessian=H)
        row["modes_s"], row["modes_k"], row["modes_floppy"] = time.perf_counter() - t, pm.n_modes, pm.n_floppy
        row["modes_residual"] = pm.residual
        t = time.perf_counter()
        spectral_density.relaxation_time_density(H, 1.0, slow=pm)
        row["density_s"] = time.perf_counter() - t
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", default="158,187", help="lattice sizes (158: ~25,000 nodes; 187: ~35,000)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--n-ref", type=int, default=10)
    ap.add_argument("--modes", type=int, default=0, help="also the K slowest modes and the density")
    ap.add_argument("--json", default="")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for nx in (int(x) for x in args.nx.split(",")):
            rows.append(one_size(nx, args.repeat, args.n_ref, args.modes, tmp))
            print(f"# {json.dumps(rows[-1])}", file=sys.stderr, flush=True)
    print(
        "| nodes | dof | unit: complex LU [s] (median, best) | COLAMD LU [s] | `nonaffine spectra` [s] "
        "(median, best) | command / unit (median, best) | direct per w [s] | max err vs direct "
        + ("| slowest K modes [s] (K, floppy) | KPM density [s] " if args.modes else "")
        + "|"
    )
    print("|" + "---|" * (10 if args.modes else 8))
    for r in rows:
        line = (
            f"| {r['nodes']} | {r['dof']} | {statistics.median(r['unit_s']):.2f}, {min(r['unit_s']):.2f} "
            f"| {min(r['colamd_s']):.2f} | {statistics.median(r['command_s']):.2f}, {min(r['command_s']):.2f} "
            f"| **{r['ratio_median']:.2f}**, {r['ratio_best']:.2f} | {r['direct_per_w_s']:.2f} "
            f"| {r['err_vs_direct']:.1e} |"
        )
        if args.modes:
            line += f" {r['modes_s']:.0f} ({r['modes_k']}, {r['modes_floppy']}) | {r['density_s']:.1f} |"
        print(line)
    for r in rows:
        print(f"\nnx={r['nx']}: {r['said']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
