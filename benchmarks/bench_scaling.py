"""Solvers by size: time, peak memory and error, in units of one sparse factorisation.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scaling.py [--nx 32,56,100,158,187] \
        [--n-omega 100] [--n-ref 10] [--modes 200] [--cli 158] [--plot docs/figures/solver_scaling.png] \
        [--save rows.json] [--load other.json]
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scaling.py --nx "" --fcc 6x24x6,8x32x8,10x40x10 --n-ref 5

``--fcc NXxNYxNZ,...`` adds 3D rows: the diluted FCC network (p = 0.65, kappa = 1e-3 mu, pruned,
intact boundary layers) of NX x NZ cubic cells and NY layers, with every stage as below. The 3D
table (``--table3d``) of docs/solvers.md:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bench_scaling.py --nx "" \
        --fcc 4x16x4,6x24x6,8x32x8,10x40x10,12x48x12 --n-ref 3 --modes 0 --no-colamd \
        --superlu-max-dof 13000 --table3d --save rows3d.json

The unit there is one complex factorisation of H + i w zeta by the best backend measured in the
same process (``unit_backend``: SuperLU symmetric mode, or PARDISO mtype 6 through
``solvers.factorization`` where pypardiso is installed); krylov and direct run with the routes'
``auto`` backends (PARDISO in 3D from 1,000 dof), which the row records. ``--modes 0`` skips
the modal, partial and density stages, ``--superlu-max-dof`` SuperLU's unit above that size; sweeps
above 30,000 dof are timed once.

Each size runs in its own process (so that peak memories do not mix). The network is a diluted
triangular lattice, p = 0.7, kappa = 1e-3 mu, pruned to its largest component with intact
boundary rows; the sweep is n_omega frequencies from 1e-7 to 1e3 (simulation units). Per size:

- t_LU: one complex sparse LU (best of two, as the krylov sweep) of H + i w zeta with COLAMD, and
  t_LU*: the cheapest complex one found (SuperLU symmetric mode, MMD on A^T + A, as the direct
  route does it, or PARDISO where installed); the unit of cost is t_LU*, the stricter;
- krylov: ``compute_spectra(solver="krylov", rtol=1e-6)``, the whole API call (Hessian given),
  with its real factorisations counted;
- direct: the same call on n_ref of the frequencies (every n_omega / n_ref-th); the full sweep's
  time is that times n_omega / n_ref (marked "~"); krylov's error is measured against it;
- modal (up to 7,000 dof): the dense reference, all frequencies; krylov's error against it too;
- partial: the slowest ``--modes`` modes by shift-invert block Krylov;
- density: the KPM relaxation-time distribution with those modes exact, and (up to 6,000 dof)
  its total-variation distance from the exact histogram (dense eigh, up to 7,000 dof).

Peak memory: the rise of the process's resident-set high-water mark over the stage (Linux
VmHWM, reset through /proc/self/clear_refs before each stage), so C allocations (SuperLU,
LAPACK) count. Errors: max over frequencies of |G/G_ref - 1| for G' and G'' each.

Set OPENBLAS_NUM_THREADS=1 on a shared machine: with two threads on a loaded two-core machine a
small dense product took 200 times longer (thread spinning) and the complex factorisations 5-10.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

OMEGA_RANGE = (1e-7, 1e3)
REPEAT = 2  # the unit factorisations and the krylov sweep: best of this many runs
MODAL_MAX_DOF = 7000


def _hwm_reset():
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def _status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    return 0


class Stage:
    """Times a block and the rise of peak resident memory over it."""

    def __enter__(self):
        _hwm_reset()
        self.rss0 = _status("VmRSS")
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0
        self.peak = max(_status("VmHWM") - self.rss0, 0)


def _run(stage, fn, *args, **kw):
    with stage:
        fn(*args, **kw)
    return stage.seconds


def one_size(
    nx, n_omega: int, n_ref: int, n_modes: int, seed: int = 1, superlu_max_dof: int = 10**9, colamd: bool = True
) -> dict:
    """One row; ``nx`` an int (triangular nx x nx) or "NXxNYxNZ" (3D FCC). The SuperLU units
    only up to ``superlu_max_dof`` (COLAMD's if ``colamd``); PARDISO's whenever it is installed."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from nonaffine.api import compute_slow_modes, compute_spectra
    from nonaffine.model.generators import diluted_triangular
    from nonaffine.observables import moduli as obs
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.solvers import spectral_density

    if isinstance(nx, str) and "x" in nx:
        from nonaffine.model.generators.fcc import diluted_fcc

        cx, cy, cz = (int(v) for v in nx.split("x"))
        net = diluted_fcc(cx, cy, cz, 0.65, kappa=1e-3, seed=seed, prune=True, intact_boundary=True)
    else:
        nx = int(nx)
        net = diluted_triangular(nx, nx, 0.7, kappa=1e-3, seed=seed, prune=True, intact_boundary=True)
    H = assemble_hessian(net).tocsc()
    n = H.shape[0]
    out = dict(nx=nx, nodes=net.n_nodes, dof=n, nnz=int(H.nnz), dimension=net.dimension)
    omega = np.geomspace(*OMEGA_RANGE, n_omega)
    A = (H.astype(complex) + 1e-2j * sp.identity(n, format="csc")).tocsc()
    # timings on a shared machine jump by 30 %: each is the best of REPEAT runs
    if n <= superlu_max_dof:
        if colamd:
            best = min((Stage() for _ in range(REPEAT)), key=lambda st: _run(st, spla.splu, A, permc_spec="COLAMD"))
            out["t_lu_colamd"], out["mem_lu_colamd"] = best.seconds, best.peak
        best = min(
            (Stage() for _ in range(REPEAT)),
            key=lambda st: _run(
                st, spla.splu, A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
            ),
        )
        out["t_lu_superlu"], out["mem_lu_superlu"] = best.seconds, best.peak
    from nonaffine.solvers import factorization as fz

    if fz.pardiso_available():  # PARDISO mtype 6, as the direct route calls it (library load not timed)
        fz.factorize_spd(sp.identity(4, format="csc") * 2.0, backend="pardiso")
        best, own = None, 0
        for _ in range(REPEAT):
            st = Stage()
            with st:
                f = fz.factorize_complex(A, backend="pardiso")
            own = max(own, f.memory)  # PARDISO's own report (MKL keeps its memory pool)
            del f
            best = st if best is None or st.seconds < best.seconds else best
        out["t_lu_pardiso"], out["mem_lu_pardiso"] = best.seconds, max(best.peak, own)
    # the unit: one complex factorisation by the best backend measured (which: "unit_backend")
    units = {k: out[f"t_lu_{k}"] for k in ("superlu", "pardiso") if f"t_lu_{k}" in out}
    out["unit_backend"] = min(units, key=units.get)
    out["t_lu"], out["mem_lu"] = out[f"t_lu_{out['unit_backend']}"], out[f"mem_lu_{out['unit_backend']}"]
    A = None  # free the matrix before the next stage (the lambdas above close over the name)

    runs = []
    for _ in range(REPEAT if n <= 30000 else 1):  # the large 3D rows: one sweep
        with Stage() as s:
            k, _ = compute_spectra(net, omega, solver="krylov", rtol=1e-6, hessian=H)
        runs.append(s)
    s = min(runs, key=lambda st: st.seconds)
    out["krylov"] = dict(
        seconds=s.seconds,
        peak=s.peak,
        estimate=k.info.error_estimate,
        real_factorizations=k.info.n_factorizations,
        dim=k.info.extra["dim"],
        residual=k.info.extra["residual"],
        solve_seconds=k.info.seconds,
        backends=k.info.extra.get("backends"),
    )
    sel = np.unique(np.linspace(0, n_omega - 1, n_ref).round().astype(int))
    with Stage() as s:
        d, _ = compute_spectra(net, omega[sel], solver="direct", hessian=H)
    out["direct"] = dict(
        seconds=s.seconds * n_omega / sel.size,
        peak=s.peak,
        extrapolated=sel.size < n_omega,
        estimate=d.info.error_estimate,
        backend=d.info.extra.get("factorization"),
        n_solved=int(sel.size),
    )

    def err(a, b):
        return float(
            max(np.max(np.abs(a.G_storage_w / b.G_storage_w - 1)), np.max(np.abs(a.G_loss_w / b.G_loss_w - 1)))
        )

    class _Sub:  # krylov at the reference frequencies
        G_storage_w = k.G_storage_w[sel]
        G_loss_w = k.G_loss_w[sel]

    out["krylov"]["err_direct"] = err(_Sub, d)
    exact_lam = None
    if n <= MODAL_MAX_DOF and n_modes > 0:
        with Stage() as s:
            m, basis = compute_spectra(net, omega, solver="modal", hessian=H)
        out["modal"] = dict(
            seconds=s.seconds,
            peak=s.peak,
            err_direct=err(type("M", (), dict(G_storage_w=m.G_storage_w[sel], G_loss_w=m.G_loss_w[sel])), d),
        )
        out["krylov"]["err_modal"] = err(k, m)
        exact_lam = basis.lambda_a
    if n_modes <= 0:  # --modes 0: no partial or density stage (the large 3D rows)
        return out
    n_modes = min(n_modes, n // 4)
    with Stage() as s:
        modes, pm = compute_slow_modes(net, n_modes, hessian=H)
    out["partial"] = dict(
        seconds=s.seconds,
        peak=s.peak,
        k=n_modes,
        n_floppy=pm.n_floppy,
        residual=pm.residual,
        tau_max=float(modes.tau_a[np.isfinite(modes.tau_a)].max()),
    )
    with Stage() as s:
        dens = spectral_density.relaxation_time_density(H, 1.0, slow=pm)
    out["density"] = dict(seconds=s.seconds, peak=s.peak, tau_m=obs.main_peak(dens.histogram))
    if exact_lam is not None:
        ex = obs.relaxation_time_distribution(obs.relaxation_times(exact_lam, 1.0), edges=dens.histogram.edges)
        w = np.diff(np.log10(ex.edges))
        out["density"]["tv_exact"] = float(0.5 * np.sum(np.abs(ex.values - dens.histogram.values) * w))
    return out


def cli_run(nx: int, n_omega: int) -> dict:
    """The whole ``nonaffine spectra`` command (auto solver) on a generated data file."""
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "net.data")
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
        t = time.perf_counter()
        r = subprocess.run(
            [
                "nonaffine",
                "spectra",
                data,
                "--omega-range",
                str(OMEGA_RANGE[0]),
                str(OMEGA_RANGE[1]),
                str(n_omega),
                "--out",
                os.path.join(tmp, "s.csv"),
            ],
            check=True,
            capture_output=True,
            text=True,
        )
        return dict(seconds=time.perf_counter() - t, stderr=r.stderr.strip())


def _mem(b):
    return f"{b / 2**20:.0f} MB"


def print_table(rows):
    print(
        "| d | nodes | dof | t_LU (COLAMD) [s] | unit t_LU* [s] | krylov [s] | krylov / t_LU* | real LUs "
        "| krylov mem | direct [s] | direct / t_LU* | direct mem | modal [s] | err krylov vs direct "
        "| vs modal | krylov estimate | partial [s] (K) | density [s] | density TV vs exact |"
    )
    print("|" + "---|" * 19)
    for r in rows:
        kr, di, pa, de = r["krylov"], r["direct"], r["partial"], r["density"]
        mo = f"{r['modal']['seconds']:.1f}" if "modal" in r else "-"
        tilde = "~" if di["extrapolated"] else ""
        print(
            f"| {r.get('dimension', 2)} | {r['nodes']} | {r['dof']} | {r.get('t_lu_colamd', float('nan')):.2f} | {r['t_lu']:.2f} | {kr['seconds']:.2f} | "
            f"{kr['seconds'] / r['t_lu']:.1f} | {kr['real_factorizations']} | {_mem(kr['peak'])} | "
            f"{tilde}{di['seconds']:.1f} | {tilde}{di['seconds'] / r['t_lu']:.0f} | {_mem(di['peak'])} | {mo} | "
            f"{kr['err_direct']:.1e} | {kr.get('err_modal', float('nan')):.1e} | {kr['estimate']:.1e} | "
            f"{pa['seconds']:.1f} ({pa['k']}) | {de['seconds']:.1f} | {de.get('tv_exact', float('nan')):.3f} |"
        )


def print_table3d(rows):
    """The 3D table: units by backend, costs in units of the best one (``unit_backend``)."""

    def f(r, key, fmt="{:.2f}"):
        return fmt.format(r[key]) if key in r else "-"

    print(
        "| nodes | dof | complex LU SuperLU [s] / mem | PARDISO [s] / mem | unit | krylov [s] | krylov / unit "
        "| real LUs (backend) | krylov mem | direct [s] (solved) | direct / unit | direct mem "
        "| err krylov vs direct | krylov estimate |"
    )
    print("|" + "---|" * 14)
    for r in rows:
        kr, di = r["krylov"], r["direct"]
        tilde = "~" if di["extrapolated"] else ""
        su = f"{r['t_lu_superlu']:.2f} / {_mem(r['mem_lu_superlu'])}" if "t_lu_superlu" in r else "-"
        pa = f"{r['t_lu_pardiso']:.2f} / {_mem(r['mem_lu_pardiso'])}" if "t_lu_pardiso" in r else "-"
        be = ",".join(sorted(set(kr.get("backends") or ["superlu"])))
        print(
            f"| {r['nodes']} | {r['dof']} | {su} | {pa} | {r['t_lu']:.2f} s ({r.get('unit_backend', 'superlu')}) | "
            f"{kr['seconds']:.1f} | {kr['seconds'] / r['t_lu']:.1f} | {kr['real_factorizations']} ({be}) | "
            f"{_mem(kr['peak'])} | {tilde}{di['seconds']:.0f} ({di.get('n_solved', '?')}, {di.get('backend', '-')}) | "
            f"{tilde}{di['seconds'] / r['t_lu']:.0f} | {_mem(di['peak'])} | {kr['err_direct']:.1e} | "
            f"{kr['estimate']:.1e} |"
        )


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    N = np.array([r["dof"] for r in rows], float)
    series = {
        "one complex LU (unit)": [r["t_lu"] for r in rows],
        "krylov, 100 w": [r["krylov"]["seconds"] for r in rows],
        "direct, 100 w (extrapolated)": [r["direct"]["seconds"] for r in rows],
        "partial, slowest K modes": [r["partial"]["seconds"] for r in rows],
        "KPM density": [r["density"]["seconds"] for r in rows],
    }
    modal = [(r["dof"], r["modal"]["seconds"]) for r in rows if "modal" in r]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    fits = {}
    for label, t in series.items():
        t = np.array(t)
        a = np.polyfit(np.log(N), np.log(t), 1)[0] if N.size > 1 else float("nan")
        fits[label] = a
        ax.loglog(N, t, "o-", label=f"{label}: N^{a:.2f}")
    if modal:
        x, y = np.array(modal).T
        a = np.polyfit(np.log(x), np.log(y), 1)[0] if x.size > 1 else float("nan")
        fits["modal"] = a
        ax.loglog(x, y, "s--", label=f"modal (dense): N^{a:.2f}")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # no overlapping minor labels
    ax.set_xlabel("degrees of freedom N")
    ax.set_ylabel("wall time [s]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fits


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--nx", default="32,56,100,158,187")
    ap.add_argument("--fcc", default="", help="3D rows: FCC sizes NXxNYxNZ, comma-separated")
    ap.add_argument("--n-omega", type=int, default=100)
    ap.add_argument("--n-ref", type=int, default=10, help="direct solves per size (reference)")
    ap.add_argument("--modes", type=int, default=200)
    ap.add_argument("--cli", type=int, default=0, help="also time `nonaffine spectra` at this nx")
    ap.add_argument("--plot", default="")
    ap.add_argument("--save", default="", help="write the rows as JSON")
    ap.add_argument("--load", default="", help="add rows from these JSON files (comma-separated)")
    ap.add_argument(
        "--superlu-max-dof", type=int, default=10**9, help="time SuperLU's unit factorisations only up to this size"
    )
    ap.add_argument("--no-colamd", action="store_true", help="skip the COLAMD unit")
    ap.add_argument("--table3d", action="store_true", help="print the 3D table (units by backend)")
    ap.add_argument(
        "--bulk",
        default="",
        help="bulk rows: periodic lattice sizes L, comma-separated: the "
        "affine-solvent sweep against the boundary sweep of the same lattice cut across y, in "
        "complex-factorisation units (benchmarks/bench_bulk.py)",
    )
    ap.add_argument("--child", default="", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.bulk:
        sys.path.insert(0, str(Path(__file__).parent))
        import bench_bulk

        bulk_rows = [bench_bulk.one_size(int(L), min(args.n_ref, 5)) for L in args.bulk.split(",") if L]
        bench_bulk.print_table(bulk_rows)
        if args.nx == ap.get_default("nx") and not args.fcc:
            return
    if args.child:
        print(
            json.dumps(
                one_size(
                    args.child,
                    args.n_omega,
                    args.n_ref,
                    args.modes,
                    superlu_max_dof=args.superlu_max_dof,
                    colamd=not args.no_colamd,
                )
            )
        )
        return
    rows = []
    for path in filter(None, args.load.split(",")):
        with open(path) as fh:
            rows += json.load(fh)
    sizes = [*filter(None, args.nx.split(",")), *filter(None, args.fcc.split(","))]
    for nx in sizes:
        r = subprocess.run(
            [
                sys.executable,
                __file__,
                "--child",
                str(nx),
                "--n-omega",
                str(args.n_omega),
                "--n-ref",
                str(args.n_ref),
                "--modes",
                str(args.modes),
                "--superlu-max-dof",
                str(args.superlu_max_dof),
            ]
            + (["--no-colamd"] if args.no_colamd else []),
            check=True,
            capture_output=True,
            text=True,
        )
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
        print(f"# nx={nx}: {json.dumps(rows[-1])}", file=sys.stderr, flush=True)
    rows.sort(key=lambda r: r["dof"])
    if args.save:
        with open(args.save, "w") as fh:
            json.dump(rows, fh)
    (print_table3d if args.table3d else print_table)(rows)
    if args.plot:
        fits = plot(rows, args.plot)
        print("\nfitted exponents (time ~ N^a): " + ", ".join(f"{k} {v:.2f}" for k, v in fits.items()))
    if args.cli:
        c = cli_run(args.cli, args.n_omega)
        print(
            f"\n`nonaffine spectra` at nx={args.cli}, {args.n_omega} frequencies: {c['seconds']:.1f} s "
            f"(stderr: {c['stderr']})"
        )


if __name__ == "__main__":
    main()
