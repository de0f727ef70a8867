"""The bulk protocol's static solve u* = H^+ Xi on periodic 3D cells: SuperLU against PARDISO.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_bulk_static.py [--cells 8,12,16,20]

Per cell, ``bulk.static_modulus(net, solver="krylov")`` (one factorisation of the barely
definite H + n eps ||H|| I by ``factorization.factorize_symmetric``, refinement, the null-space
clean-up) with the factorisation backend forced to SuperLU and then left to ``auto`` (PARDISO
mtype -2 in 3D from PARDISO_MIN_DOF[3] rows when pypardiso is installed): CPU seconds of this
process (the best of 2), the backend that served, and G(0) of both with their difference
against the estimated error. The cells: n^3 nodes of a simple cubic lattice with face diagonals,
periodic in x, y and z (tilt 0.3), jittered by 0.1, k = 1, bends c = 0.1 along the x lines
(the cell of tests/test_bulk.py). docs/solvers.md ("Factorisations") quotes the table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from nonaffine.model.network import Network
from nonaffine.physics import bulk
from nonaffine.solvers import factorization as fz


def periodic_cubic(n: int, *, amp: float = 0.1, seed: int = 0) -> Network:
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)

    def idx(v):
        return ((v[:, 0] % n) * n + (v[:, 1] % n)) * n + (v[:, 2] % n)

    steps = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1)]
    i_b = np.concatenate([idx(g) for _ in steps])
    j_b = np.concatenate([idx(g + np.array(s)) for s in steps])
    l0 = np.concatenate([np.full(len(g), np.linalg.norm(s)) for s in steps])
    return Network(
        r_nc=g + amp * rng.standard_normal(g.shape),
        box_x=n,
        box_y=n,
        box_z=n,
        tilt_xy=0.3,
        i_b=i_b,
        j_b=j_b,
        k_b=np.ones(i_b.size),
        l0_b=l0,
        i_t=idx(g - [1, 0, 0]),
        j_t=idx(g),
        k_t=idx(g + [1, 0, 0]),
        c_t=np.full(len(g), 0.1),
        top_n=[],
        bottom_n=[],
    )


def timed(net, backend):
    fz.DEFAULT_BACKEND = backend
    best, st = np.inf, None
    for _ in range(2):
        t = time.process_time()
        st = bulk.static_modulus(net, solver="krylov")
        best = min(best, time.process_time() - t)
    return best, st


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", default="8,12,16,20")
    a = ap.parse_args(argv)
    if fz.pardiso_available():  # MKL's one-off library load is not timed
        fz.factorize_symmetric(fz.sp.identity(4, format="csc") * 2.0, backend="pardiso").solve(np.ones(4))
    print(
        "| cell | dof | SuperLU [CPU s] | auto [CPU s] | auto's backend | ratio | G(0) | difference | estimated error |"
    )
    print("|" + "---|" * 9)
    for n in (int(v) for v in a.cells.split(",") if v):
        net = periodic_cubic(n)
        t_s, s = timed(net, "superlu")
        t_a, x = timed(net, "auto")
        print(
            f"| {n}^3 | {net.n_dof} | {t_s:.2f} | {t_a:.2f} | {x.backend} | {t_s / t_a:.1f} | "
            f"{x.G_static:.12f} | {abs(x.G_static - s.G_static):.1e} | {x.error_abs + s.error_abs:.1e} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
