"""One sparse factorisation: SuperLU against MKL PARDISO (and CHOLMOD when importable), 2D and 3D.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_factorization.py \
        [--fcc 2x8x2,3x12x3,4x16x4,6x24x6,8x32x8] [--tri 24,32,40,56,100,158] [--save rows.json]

Per network (each in its own process, so peak memories do not mix), the time (best of REPEAT)
and peak memory of one factorisation, and of one solve with it, through
``solvers.factorization`` exactly as the routes call it, with each backend forced:

- the real SPD shift H + s I (s = 1e-3 mean diag H, a pole of the krylov route):
  ``factorize_spd`` (SuperLU symmetric mode, MMD on A^T + A; PARDISO mtype 2, METIS);
- the complex symmetric H + i w zeta I (w zeta = 1e-2, the direct route): ``factorize_complex``
  (SuperLU as above; PARDISO mtype 6, complex symmetric); CHOLMOD has no complex symmetric
  (only Hermitian) factorisation.

PARDISO runs with the package's "sparse" thread count (one unless NONAFFINE_BLAS_THREADS says
otherwise); MKL's one-off library load is done before the timings. Memory: the rise of the
process's VmHWM over the factorisation; for PARDISO the larger of that and its own report
(iparm 15-17). Each factorisation is checked by the relative residual of one solve (reported).
Networks: diluted FCC (p = 0.65, kappa = 1e-3, pruned, intact boundary) of nx x ny x nz cells,
and the diluted triangular lattice of bench_scaling (p = 0.7, kappa = 1e-3, pruned, intact
boundary). The crossover the ``auto`` backend uses (factorization.PARDISO_MIN_DOF*) is read
from this table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_scaling import Stage  # noqa: E402

REPEAT = 3


def _network(kind: str, size: str):
    if kind == "fcc":
        from nonaffine.model.generators.fcc import diluted_fcc

        nx, ny, nz = (int(v) for v in size.split("x"))
        return diluted_fcc(nx, ny, nz, 0.65, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    from nonaffine.model.generators import diluted_triangular

    nx = int(size)
    return diluted_triangular(nx, nx, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)


def _timed(fn, *args, **kw):
    """Best of REPEAT: (seconds, peak bytes, result of the last run)."""
    best, res = None, None
    for _ in range(REPEAT):
        res = None
        st = Stage()
        with st:
            res = fn(*args, **kw)
        if best is None or st.seconds < best.seconds:
            best = st
    return best.seconds, best.peak, res


def one(kind: str, size: str) -> dict:
    import scipy.sparse as sp

    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.solvers import factorization as fz

    net = _network(kind, size)
    H = assemble_hessian(net).tocsc()
    n = H.shape[0]
    s = 1e-3 * float(H.diagonal().mean())
    eye = sp.identity(n, format="csc")
    A = (H + s * eye).tocsc()
    C = (H.astype(complex) + 1e-2j * eye).tocsc()
    rng = np.random.default_rng(0)
    b = rng.standard_normal(n)
    out = dict(kind=kind, size=size, nodes=net.n_nodes, dof=n, nnz=int(H.nnz), dimension=net.dimension)

    def res(M, x, rhs):
        return float(np.linalg.norm(M @ x - rhs) / np.linalg.norm(rhs))

    backends = ["superlu"] + (["pardiso"] if fz.pardiso_available() else [])
    if fz.pardiso_available():  # MKL's one-off set-up (library load, first handle) is not timed
        fz.factorize_spd(sp.identity(4, format="csc") * 2.0, backend="pardiso").solve(np.ones(4))
    for be in backends:
        for what, fn, M, rhs in (("spd", fz.factorize_spd, A, b), ("complex", fz.factorize_complex, C, b + 0j)):
            t, m, f = _timed(fn, M, backend=be)
            ts = _timed(f.solve, rhs)[0]
            row = dict(seconds=t, peak=max(m, f.memory or 0), solve_seconds=ts, residual=res(M, f.solve(rhs), rhs))
            if be == "superlu":
                row["fill"] = int(f._lu.L.nnz + f._lu.U.nnz)
            else:
                row["fill"] = f.fill
            out[f"{be}_{what}"] = row
            del f
    try:
        from sksparse.cholmod import cholesky
    except ImportError:
        cholesky = None
    if cholesky is not None:
        t, m, f = _timed(cholesky, A)
        out["cholmod_spd"] = dict(seconds=t, peak=m, residual=res(A, f(b), b))
    return out


def _mb(b):
    return f"{b / 2**20:.0f}"


def print_table(rows):
    print(
        "| network | dof | SPD: SuperLU [s] / MB | PARDISO [s] / MB | ratio | CHOLMOD [s] | "
        "complex: SuperLU [s] / MB | PARDISO [s] / MB | ratio | solve ratio | max residual |"
    )
    print("|" + "---|" * 11)
    for r in rows:
        su, sc = r["superlu_spd"], r["superlu_complex"]
        ps, pc = r.get("pardiso_spd"), r.get("pardiso_complex")
        ch = r.get("cholmod_spd")
        resid = max(v["residual"] for k, v in r.items() if isinstance(v, dict))
        name = f"FCC {r['size']}" if r["kind"] == "fcc" else f"triangular {r['size']}^2"
        print(
            f"| {name} | {r['dof']} | {su['seconds']:.3f} / {_mb(su['peak'])} | "
            + (
                f"{ps['seconds']:.3f} / {_mb(ps['peak'])} | {su['seconds'] / ps['seconds']:.1f} | "
                if ps
                else "- | - | "
            )
            + (f"{ch['seconds']:.2f} | " if ch else "n/a | ")
            + f"{sc['seconds']:.3f} / {_mb(sc['peak'])} | "
            + (
                f"{pc['seconds']:.3f} / {_mb(pc['peak'])} | {sc['seconds'] / pc['seconds']:.1f} | "
                f"{sc['solve_seconds'] / pc['solve_seconds']:.1f} | "
                if pc
                else "- | - | - | "
            )
            + f"{resid:.0e} |"
        )


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--fcc", default="4x16x4,6x24x6,8x32x8")
    ap.add_argument("--tri", default="56,100,158")
    ap.add_argument("--save", default="")
    ap.add_argument("--child", nargs=2, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(one(*args.child)))
        return
    rows = []
    for kind, sizes in (("fcc", args.fcc), ("tri", args.tri)):
        for size in filter(None, sizes.split(",")):
            r = subprocess.run(
                [sys.executable, __file__, "--child", kind, size], check=True, capture_output=True, text=True
            )
            rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
            print(f"# {kind} {size}: {json.dumps(rows[-1])}", file=sys.stderr, flush=True)
    if args.save:
        with open(args.save, "w") as fh:
            json.dump(rows, fh)
    print_table(rows)


if __name__ == "__main__":
    main()
