"""Hessian assembly, as ratios against baselines measured in the same run.

    python benchmarks/bench_assembly.py [--size 187] [--p 0.8] [--kappa 1e-3] [--repeat 5] [--prestrain 0.02]

A diluted triangular lattice (default 187 x 187, p = 0.8, bending 1e-3: ~70k dof). Times, best
of ``--repeat`` (the machine is shared):

- ``assemble_hessian`` on a new network (the sparsity pattern built, then the values scattered
  into it) and again on the same network (the pattern kept: the values only);
- the implementation before this one, kept below as :func:`reference_assembly` (the blocks of
  each term, bending's by the einsum of its chain rule, summed by COO -> CSR);
- the baseline: one ``scipy.sparse.coo_matrix(...).tocsr()`` of the same entries, the least a
  COO assembly of these blocks does.

and the agreement of the two assemblies, max |H_new - H_ref| / max |H_ref|, at the network's own
positions and at a strained state (``--prestrain``: a random displacement of that size times
the mean bond length, so that the tension terms are on). docs/solvers.md, "Hessian assembly".
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics import hessian
from nonaffine.physics.terms import TERMS, bend

# d(a, b) / d(r_i, r_j, r_k): a = r_i - r_j, b = r_k - r_j (the reference bending chain rule)
_J = np.array([[1.0, -1.0, 0.0], [0.0, -1.0, 1.0]])


def reference_bend_blocks(net, r_nc) -> np.ndarray:
    """Bending blocks as computed before: d^2 cos / d(a, b)^2, mapped by one einsum."""
    ah, bh, la, lb, cos = bend._geometry(net, r_nc)
    g_a, g_b = bend._first(ah, bh, la, lb, cos)
    d = ah.shape[1]
    eye = np.eye(d)
    P_a = eye - ah[:, :, None] * ah[:, None, :]
    P_b = eye - bh[:, :, None] * bh[:, None, :]
    outer = lambda u, v: u[:, :, None] * v[:, None, :]  # noqa: E731
    c3 = cos[:, None, None]
    la3, lb3 = la[:, None, None], lb[:, None, None]
    d_aa = -(outer(ah, g_a) + outer(g_a, ah)) / la3 - c3 * P_a / la3**2
    d_bb = -(outer(bh, g_b) + outer(g_b, bh)) / lb3 - c3 * P_b / lb3**2
    d_ab = (P_b / lb3 - outer(ah, g_b)) / la3
    n_t = net.n_triplets
    H_ab = np.empty((n_t, 2, d, 2, d))
    H_ab[:, 0, :, 0, :] = d_aa
    H_ab[:, 1, :, 1, :] = d_bb
    H_ab[:, 0, :, 1, :] = d_ab
    H_ab[:, 1, :, 0, :] = np.swapaxes(d_ab, 1, 2)
    H = np.einsum("pi,tpaqb,qj->tiajb", _J, H_ab, _J) * net.c_t[:, None, None, None, None]
    return H.reshape(n_t, 3 * d, 3 * d)


def _coo_entries(net, r, blocks):
    d = r.shape[1]
    rows, cols, vals = [], [], []
    for term in TERMS:
        idx_gm = term.nodes(net)
        if idx_gm.size == 0:
            continue
        H_gkk = blocks(term, net, r)
        m = idx_gm.shape[1]
        dof_gk = (d * idx_gm[:, :, None] + np.arange(d)).reshape(-1, d * m).astype(np.int32)
        shape = (dof_gk.shape[0], d * m, d * m)
        rows.append(np.broadcast_to(dof_gk[:, :, None], shape).reshape(-1))
        cols.append(np.broadcast_to(dof_gk[:, None, :], shape).reshape(-1))
        vals.append(H_gkk.reshape(-1))
    return np.concatenate(vals), np.concatenate(rows), np.concatenate(cols)


def _reference_blocks(term, net, r):
    return reference_bend_blocks(net, r) if term is bend else term.hessian_blocks(net, r)


def reference_assembly(net, r_nc=None) -> sp.csr_matrix:
    """``assemble_hessian`` before the kept pattern: the blocks summed by COO -> CSR."""
    r = net.r_nc if r_nc is None else r_nc
    n = net.n_dof
    vals, rows, cols = _coo_entries(net, r, _reference_blocks)
    H = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    H.sum_duplicates()
    return H


def best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _rel(A, B) -> float:
    return abs(A - B).max() / abs(B).max()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=187, help="an L x L triangular lattice (default 187)")
    ap.add_argument("--p", type=float, default=0.8, help="bond occupation (default 0.8)")
    ap.add_argument("--kappa", type=float, default=1e-3, help="bending rigidity (default 1e-3)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--prestrain", type=float, default=0.02, help="random displacement / mean bond length")
    args = ap.parse_args(argv)
    net = diluted_triangular(args.size, args.size, args.p, kappa=args.kappa, seed=1)
    vals, rows, cols = _coo_entries(net, net.r_nc, _reference_blocks)
    n = net.n_dof

    def first_call():  # a new network each time: nothing kept
        hessian._PATTERNS.get(id(net), {}).clear()
        return hessian.assemble_hessian(net)

    t_base, _ = best_of(lambda: sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr(), args.repeat)
    t_ref, H_ref = best_of(lambda: reference_assembly(net), args.repeat)
    t_first, H_new = best_of(first_call, args.repeat)
    t_again, _ = best_of(lambda: hessian.assemble_hessian(net), args.repeat)
    t_blocks, _ = best_of(lambda: [term.hessian_blocks(net, net.r_nc) for term in TERMS], args.repeat)
    t_rblocks, _ = best_of(lambda: [_reference_blocks(term, net, net.r_nc) for term in TERMS], args.repeat)
    same = (H_new.indptr == H_ref.indptr).all() and (H_new.indices == H_ref.indices).all()
    rng = np.random.default_rng(2)
    l_mean = float(np.mean(net.l0_b))
    r_s = net.r_nc + args.prestrain * l_mean * rng.standard_normal(net.r_nc.shape)
    dev_s = _rel(hessian.assemble_hessian(net, r_s), reference_assembly(net, r_s))
    print(f"{n} dof, {net.n_bonds} bonds, {net.n_triplets} triplets, {vals.size} block entries, nnz {H_new.nnz}")
    print(f"baseline: one coo -> csr of the block entries  {t_base:.3f} s")
    print(f"reference assembly (before)                    {t_ref:.3f} s  (ratio {t_ref / t_base:.2f})")
    print(f"  of which the terms' blocks                   {t_rblocks:.3f} s")
    print(f"assemble_hessian, new network (pattern built)  {t_first:.3f} s  (ratio {t_first / t_base:.2f})")
    print(f"assemble_hessian, same network (pattern kept)  {t_again:.3f} s  (ratio {t_again / t_base:.2f})")
    print(f"  of which the terms' blocks                   {t_blocks:.3f} s")
    print(f"before / after: {t_ref / t_first:.1f}x (new network), {t_ref / t_again:.1f}x (same network)")
    print(f"same pattern as before: {bool(same)}; exactly symmetric: {abs(H_new - H_new.T).max() == 0}")
    print(f"max|dH| / max|H|: {_rel(H_new, H_ref):.1e} at rest, {dev_s:.1e} strained ({args.prestrain} l0)")


if __name__ == "__main__":
    main()
