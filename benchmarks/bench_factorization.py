"""One sparse factorisation: SuperLU (the routes' own) against MKL PARDISO and CHOLMOD, 2D and 3D.

    OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 python benchmarks/bench_factorization.py \
        [--fcc 4x16x4,6x24x6,8x32x8] [--tri 56,100,158] [--save rows.json]

Per network (each in its own process, so peak memories do not mix), time and peak memory (rise
of VmHWM, C allocations included) of one factorisation of

MKL's one-off set-up of a PARDISO handle (about 2 s here, once per process) is done before
the timings, as a selector module would keep one handle per process.

- the real SPD shift H + s I (s = 1e-3 mean diag H, a pole of the krylov route): SuperLU as
  ``solvers.krylov.factorize_spd`` does it (symmetric mode, MMD on A^T + A); PARDISO mtype 2
  (real SPD, METIS nested dissection, upper triangle); CHOLMOD (scikit-sparse) when importable;
- the complex symmetric H + i w zeta I (w zeta = 1e-2): SuperLU as ``solvers.direct.factorize``;
  pypardiso supports float64 only, so PARDISO gets the equivalent real 2N system
  [[H, -w zeta I], [w zeta I, H]] (mtype 11, real nonsymmetric); CHOLMOD has no complex
  symmetric (only Hermitian) factorisation, so none.

Memory: the rise of the process's VmHWM over the factorisation; for PARDISO the larger of that
and its own report (iparm 15-17). Each factorisation is checked by the relative residual of one solve (reported). Networks:
diluted FCC (p = 0.65, kappa = 1e-3, pruned, intact boundary) of nx x ny x nz cells, and the
diluted triangular lattice of bench_scaling (p = 0.7, kappa = 1e-3, pruned, intact boundary).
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

REPEAT = 2


def _network(kind: str, size: str):
    if kind == "fcc":
        from nonaffine.generators.fcc import diluted_fcc

        nx, ny, nz = (int(v) for v in size.split("x"))
        return diluted_fcc(nx, ny, nz, 0.65, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    from nonaffine.generators import diluted_triangular

    nx = int(size)
    return diluted_triangular(nx, nx, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)


def _pardiso_peak(ps) -> int:
    """PARDISO's own peak memory report (bytes): max(iparm(15), iparm(16) + iparm(17)) KB
    (MKL keeps its memory pool, so the process's high-water mark may not rise again)."""
    return 1024 * int(max(ps.get_iparm(15), ps.get_iparm(16) + ps.get_iparm(17)))


def _timed(fn, *args):
    """Best of REPEAT: (seconds, peak bytes, result of the last run)."""
    best, res = None, None
    for _ in range(REPEAT):
        st = Stage()
        with st:
            res = fn(*args)
        if best is None or st.seconds < best.seconds:
            best = st
    return best.seconds, best.peak, res


def one(kind: str, size: str) -> dict:
    import scipy.sparse as sp

    from nonaffine.hessian import assemble_hessian
    from nonaffine.solvers.direct import factorize
    from nonaffine.solvers.krylov import factorize_spd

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

    t, m, lu = _timed(factorize_spd, A)
    out["superlu_spd"] = dict(seconds=t, peak=m, fill=int(lu.L.nnz + lu.U.nnz), residual=res(A, lu.solve(b), b))
    del lu
    t, m, lu = _timed(factorize, C)
    out["superlu_complex"] = dict(seconds=t, peak=m, fill=int(lu.L.nnz + lu.U.nnz),
                                  residual=res(C, lu.solve(b.astype(complex)), b))
    del lu
    try:
        import pypardiso
    except ImportError:
        pypardiso = None
    if pypardiso is not None:
        solvers = {}
        for mtype in (2, 11):  # MKL's one-off set-up (~2 s per handle here) is not timed
            solvers[mtype] = pypardiso.PyPardisoSolver(mtype=mtype)
            solvers[mtype].set_phase(12)  # analysis (METIS) + numerical factorisation
            solvers[mtype].factorize(sp.identity(4, format="csr"))

        def pardiso(M, mtype):
            ps = solvers[mtype]
            ps.free_memory()
            ps.factorize(M)
            return ps

        Au = sp.triu(A, format="csr")
        t, m, ps = _timed(pardiso, Au, 2)
        x = ps.solve(Au, b)
        out["pardiso_spd"] = dict(seconds=t, peak=max(m, _pardiso_peak(ps)), residual=res(A, x, b))
        ps.free_memory(everything=True)
        w = 1e-2 * eye
        R = sp.bmat([[H, -w], [w, H]], format="csr")
        t, m, ps = _timed(pardiso, R, 11)
        xr = ps.solve(R, np.concatenate([b, np.zeros(n)]))
        out["pardiso_complex_as_real"] = dict(seconds=t, peak=max(m, _pardiso_peak(ps)),
                                              residual=res(C, xr[:n] + 1j * xr[n:], b))
        ps.free_memory(everything=True)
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
    print("| network | dof | SPD: SuperLU [s] / MB | PARDISO [s] / MB | ratio | CHOLMOD [s] | "
          "complex: SuperLU [s] / MB | PARDISO (real 2N) [s] / MB | ratio | max residual |")
    print("|" + "---|" * 10)
    for r in rows:
        su, sc = r["superlu_spd"], r["superlu_complex"]
        ps, pc = r.get("pardiso_spd"), r.get("pardiso_complex_as_real")
        ch = r.get("cholmod_spd")
        resid = max(v["residual"] for k, v in r.items() if isinstance(v, dict))
        name = f"FCC {r['size']}" if r["kind"] == "fcc" else f"triangular {r['size']}^2"
        print(f"| {name} | {r['dof']} | {su['seconds']:.2f} / {_mb(su['peak'])} | "
              + (f"{ps['seconds']:.2f} / {_mb(ps['peak'])} | {su['seconds'] / ps['seconds']:.1f} | " if ps else "- | - | ")
              + (f"{ch['seconds']:.2f} | " if ch else "n/a | ")
              + f"{sc['seconds']:.2f} / {_mb(sc['peak'])} | "
              + (f"{pc['seconds']:.2f} / {_mb(pc['peak'])} | {sc['seconds'] / pc['seconds']:.1f} | " if pc else "- | - | ")
              + f"{resid:.0e} |")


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
            r = subprocess.run([sys.executable, __file__, "--child", kind, size], check=True,
                               capture_output=True, text=True)
            rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
            print(f"# {kind} {size}: {json.dumps(rows[-1])}", file=sys.stderr, flush=True)
    if args.save:
        with open(args.save, "w") as fh:
            json.dump(rows, fh)
    print_table(rows)


if __name__ == "__main__":
    main()
