"""Cost of the bulk (affine-solvent) sweep against the boundary sweep on the same network, in
units of one complex sparse factorisation.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_bulk.py [L ...]          # default 64
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_bulk.py 64 128 --n-ref 5 --save rows.json

Per size L: the fully periodic diluted triangular lattice L x L (p = 0.8, bending 1e-3, seed 1,
pruned) and the same network cut across y (every bond and triplet through the seam removed,
top and bottom rows driven, balanced), so the two sweeps solve the same H up to the seam.
41 frequencies 1e-8..1e2. Stages, each timed in this process (load cancels to first order in
the ratios; best of two where marked):

- unit: one complex sparse LU of H + 1e-2 i (symmetric mode, MMD on A^T + A: the cheapest found,
  as benchmarks/bench_scaling.py's t_LU*), best of two, of the strip's and of the cell's H;
- krylov, boundary: ``api.compute_spectra(strip, solver="krylov", balance=True)``, and bulk:
  ``compute_bulk_spectra(cell, solver="krylov")`` (its static part, Xi, G_A and u* = H^+ Xi
  with one real factorisation, timed separately), each with its real factorisations counted;
- direct: the same two calls on ``--n-ref`` of the frequencies (every 41 / n_ref-th), scaled to
  the 41 (one complex factorisation per frequency: the direct route's cost is n_omega units).

Prints a markdown table: seconds and the same in units, and bulk / boundary per route.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from dataclasses import replace

import numpy as np

W = np.logspace(-8, 2, 41)


def cut_across_y(net):
    """The periodic ``net`` without the bonds and triplets through the seam in y: a strip with
    top and bottom rows as boundary (same nodes, positions and constants otherwise)."""
    r = net.r_nc

    def through(i, j):
        raw = r[j] - r[i]
        return np.abs(raw[:, 1] - net.minimum_image(raw)[:, 1]) > 1e-9

    kb = ~through(net.i_b, net.j_b)
    kt = ~(through(net.j_t, net.i_t) | through(net.j_t, net.k_t))
    strip = replace(
        net,
        i_b=net.i_b[kb],
        j_b=net.j_b[kb],
        k_b=net.k_b[kb],
        l0_b=net.l0_b[kb],
        i_t=net.i_t[kt],
        j_t=net.j_t[kt],
        k_t=net.k_t[kt],
        c_t=net.c_t[kt],
        box_y=None,
        tilt_xy=0.0,
        box_lo=None,
        box_hi=None,
        meta={**net.meta, "cut_across_y": True},
    )
    return strip.with_boundary(tol=0.1).largest_component()


def unit_lu(H) -> float:
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    A = (H.astype(complex) + 1e-2j * sp.identity(H.shape[0], format="csc")).tocsc()
    best = np.inf
    for _ in range(2):
        t = time.perf_counter()
        spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
        best = min(best, time.perf_counter() - t)
    return best


def one_size(L: int, n_ref: int) -> dict:
    from nonaffine.api import compute_bulk_spectra, compute_spectra
    from nonaffine.model.generators.triangular import diluted_triangular
    from nonaffine.physics.hessian import assemble_hessian

    warnings.simplefilter("ignore", RuntimeWarning)
    cell = diluted_triangular(L, L, 0.8, kappa=1e-3, seed=1, prune=True, periodic=True)
    strip = cut_across_y(cell)
    Hs, Hc = assemble_hessian(strip).tocsc(), assemble_hessian(cell).tocsc()
    row = dict(
        L=L,
        dof_strip=strip.n_dof,
        dof_cell=cell.n_dof,
        nnz_strip=int(Hs.nnz),
        nnz_cell=int(Hc.nnz),
        unit_strip=unit_lu(Hs),
        unit_cell=unit_lu(Hc),
    )
    best_a = best_b = None
    for _ in range(2):
        t = time.perf_counter()
        a, _ = compute_spectra(strip, W, solver="krylov", balance=True, hessian=Hs)
        ta = time.perf_counter() - t
        t = time.perf_counter()
        b, _ = compute_bulk_spectra(cell, W, solver="krylov", hessian=Hc)
        tb = time.perf_counter() - t
        best_a = min(best_a or (np.inf, None), (ta, a), key=lambda x: x[0])
        best_b = min(best_b or (np.inf, None), (tb, b), key=lambda x: x[0])
    (ta, a), (tb, b) = best_a, best_b
    row.update(
        krylov_boundary=ta,
        krylov_boundary_factorizations=a.info.n_factorizations,
        krylov_bulk=tb,
        krylov_bulk_factorizations=b.info.n_factorizations + 1,
        bulk_static=b.timings["static"],
        krylov_bulk_error=float(b.error_w.max()),
        krylov_boundary_error=float(a.info.error_estimate),
    )
    sel = np.unique(np.linspace(0, W.size - 1, n_ref).round().astype(int))
    t = time.perf_counter()
    compute_spectra(strip, W[sel], solver="direct", balance=True, hessian=Hs)
    row["direct_boundary"] = (time.perf_counter() - t) * W.size / sel.size
    t = time.perf_counter()
    d, _ = compute_bulk_spectra(cell, W[sel], solver="direct", hessian=Hc)
    row["direct_bulk"] = (time.perf_counter() - t - d.timings["static"]) * W.size / sel.size + d.timings["static"]
    row["n_ref"] = int(sel.size)
    return row


def print_table(rows) -> None:
    print(
        "| L | dof (strip / cell) | unit LU s (strip / cell) | krylov boundary s (units, real LU) | "
        "krylov bulk s (units, real LU; static part s) | bulk / boundary | direct boundary ~s (units) | "
        "direct bulk ~s (units) | bulk / boundary |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        us, uc = r["unit_strip"], r["unit_cell"]
        print(
            f"| {r['L']} | {r['dof_strip']} / {r['dof_cell']} | {us:.3f} / {uc:.3f} | "
            f"{r['krylov_boundary']:.2f} ({r['krylov_boundary'] / us:.1f}, {r['krylov_boundary_factorizations']}) | "
            f"{r['krylov_bulk']:.2f} ({r['krylov_bulk'] / uc:.1f}, {r['krylov_bulk_factorizations']}; "
            f"{r['bulk_static']:.2f}) | {(r['krylov_bulk'] / uc) / (r['krylov_boundary'] / us):.2f} | "
            f"{r['direct_boundary']:.1f} ({r['direct_boundary'] / us:.0f}) | "
            f"{r['direct_bulk']:.1f} ({r['direct_bulk'] / uc:.0f}) | "
            f"{(r['direct_bulk'] / uc) / (r['direct_boundary'] / us):.2f} |"
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sizes", nargs="*", type=int, default=[64], help="lattice sizes L (L x L)")
    ap.add_argument("--n-ref", type=int, default=5, help="frequencies of the direct route's sample")
    ap.add_argument("--save", default="", help="write the rows as JSON")
    args = ap.parse_args(argv)
    rows = [one_size(L, args.n_ref) for L in args.sizes]
    print_table(rows)
    if args.save:
        with open(args.save, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
