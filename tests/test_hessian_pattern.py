"""The Hessian assembled into a kept sparsity pattern (physics/hessian.py, ``_Pattern``).

The reference is the plain sum of the terms' blocks by COO -> CSR (what the assembly did
before): same pattern, values to round-off, exactly symmetric, and a pattern kept from one
call still right at other positions (a strained state), for another term set, a bending
scale, 3D and a term whose blocks come in the ordinary C layout.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.physics import hessian
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.terms import TERMS, bend, stretch


def coo_sum(net, r=None, terms=TERMS, bending_scale=1.0):
    r = net.r_nc if r is None else r
    d = r.shape[1]
    rows, cols, vals = [], [], []
    for term in terms:
        idx = term.nodes(net)
        if not idx.size:
            continue
        H = np.array(term.hessian_blocks(net, r)) * (bending_scale if term is bend else 1.0)
        dof = (d * idx[:, :, None] + np.arange(d)).reshape(len(idx), -1)
        rows.append(np.repeat(dof, dof.shape[1], axis=1).reshape(-1))
        cols.append(np.tile(dof, dof.shape[1]).reshape(-1))
        vals.append(H.reshape(-1))
    n = net.n_dof
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def check(H, ref):
    H.sort_indices()
    assert H.has_canonical_format
    ref.sum_duplicates()
    assert np.array_equal(H.indptr, ref.indptr) and np.array_equal(H.indices, ref.indices)
    assert np.abs(H.data - ref.data).max() <= 4 * np.finfo(float).eps * np.abs(ref.data).max()
    assert abs(H - H.T).max() == 0  # exactly symmetric


def strained(net, size=0.05, seed=3):
    return net.r_nc + size * np.random.default_rng(seed).standard_normal(net.r_nc.shape)


def test_pattern_kept_gives_the_coo_sum_at_every_state():
    net = diluted_triangular(14, 12, 0.8, kappa=1e-2, seed=4)
    check(assemble_hessian(net), coo_sum(net))
    assert hessian._PATTERNS[id(net)]  # kept
    r = strained(net)  # tension terms on, the kept pattern reused
    check(assemble_hessian(net, r), coo_sum(net, r))
    check(assemble_hessian(net, r, bending_scale=0.3), coo_sum(net, r, bending_scale=0.3))
    check(assemble_hessian(net, r, terms=(stretch,)), coo_sum(net, r, terms=(stretch,)))
    check(assemble_hessian(net, r, terms=(bend,)), coo_sum(net, r, terms=(bend,)))


def test_3d_and_periodic():
    net = diluted_fcc(4, 4, 3, 0.7, kappa=1e-2, seed=2)
    check(assemble_hessian(net, strained(net)), coo_sum(net, strained(net)))
    per = diluted_triangular(10, 10, 0.85, kappa=1e-2, seed=1, periodic=True)
    check(assemble_hessian(per), coo_sum(per))


class _COrderStretch:
    """The stretch term with its blocks copied to C order (another layout than the terms')."""

    NAME = "stretch-c"
    nodes = staticmethod(stretch.nodes)

    @staticmethod
    def hessian_blocks(net, r):
        return np.ascontiguousarray(stretch.hessian_blocks(net, r))


def test_blocks_in_another_memory_layout():
    net = diluted_triangular(9, 8, 0.9, kappa=1e-2, seed=2)
    r = strained(net)
    H = assemble_hessian(net, r, terms=(_COrderStretch, bend))
    check(H, coo_sum(net, r, terms=(stretch, bend)))


def test_no_groups_and_the_pattern_dropped_with_its_network():
    net = diluted_triangular(6, 6, 1.0, kappa=0.0, seed=1)
    assert assemble_hessian(net, terms=()).nnz == 0
    key = id(net)
    assemble_hessian(net)
    del net
    import gc

    gc.collect()
    assert key not in hessian._PATTERNS
