"""The fast rigid-part route (constraint-graph step + shift-invert floppy space) keeps exactly the
nodes of the dense reference, and the floppy counts of the sparse route equal dense eigh's.

Each network below has floppy parts the graph step can see (pendants hanging from one node)
and parts it cannot (a square loop closed on the bulk, internal mechanisms of a diluted
lattice), and parts the graph step must leave alone although they hang from one node (a
fibre wound around the periodic box, a part held by tension)."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.rigidity import constraint_graph, largest_block, pendant_parts, rigid_part
from nonaffine.solvers import modal, partial


def _extend(net, r_new, bonds, triplets=(), l0_scale=1.0, kappa=1e-3):
    """``net`` plus nodes at ``r_new`` (k, 2) (indices n, n+1, ...), bonds (i, j) at rest
    length (times ``l0_scale``) and bending triplets (i, centre, k) of stiffness ``kappa``."""
    r = np.vstack([net.r_nc, np.asarray(r_new, float).reshape(-1, 2)])
    i, j = np.array(bonds, int).reshape(-1, 2).T
    d = net.minimum_image(r[j] - r[i])
    l0 = l0_scale * np.linalg.norm(d, axis=1)
    t = np.array(triplets, int).reshape(-1, 3).T
    return replace(
        net,
        r_nc=r,
        i_b=np.append(net.i_b, i),
        j_b=np.append(net.j_b, j),
        k_b=np.append(net.k_b, np.ones(i.size)),
        l0_b=np.append(net.l0_b, l0),
        i_t=np.append(net.i_t, t[0]),
        j_t=np.append(net.j_t, t[1]),
        k_t=np.append(net.k_t, t[2]),
        c_t=np.append(net.c_t, np.full(t.shape[1], kappa)),
        atom_id_n=np.arange(1, r.shape[0] + 1),
        mass_n=None,
        box_lo=None,
        box_hi=None,
    )


def _bulk():
    return diluted_triangular(10, 10, 1.0, kappa=1e-3, seed=1)


def _node_near(net, x, y):
    return int(np.argmin(np.linalg.norm(net.r_nc - [x, y], axis=1)))


def _decorated():
    """A rigid lattice with: a dangling chain of 3 nodes (pendant), a rigid triangle hanging
    from one node by two bonds (a rigid pendant: it still rotates), a square loop closed on a
    bulk bond (in the bulk's block, invisible to the graph, floppy: 4 bars on 4 nodes), and a
    triangle braced by two bulk nodes (rigid, kept)."""
    net = _bulk()
    n = net.n_nodes
    a, b = _node_near(net, 5, 4.33), _node_near(net, 6, 4.33)  # a bulk bond, interior
    c = _node_near(net, 2, 2.6)
    e, f = _node_near(net, 7, 6.06), _node_near(net, 8, 6.06)
    ra, rb, rc = net.r_nc[a], net.r_nc[b], net.r_nc[c]
    new = [
        rc + [0.31, 0.52],
        rc + [0.62, 1.04],
        rc + [0.93, 1.56],  # chain n, n+1, n+2 from c
        ra + [0.2, -0.45],
        ra + [-0.3, -0.5],  # triangle n+3, n+4 on a
        ra + [0.0, 0.47],
        rb + [0.0, 0.47],  # square n+5, n+6 on a-b
        (net.r_nc[e] + net.r_nc[f]) / 2 + [0.0, -0.4],
    ]  # braced node n+7 on e, f
    bonds = [
        (c, n),
        (n, n + 1),
        (n + 1, n + 2),
        (a, n + 3),
        (a, n + 4),
        (n + 3, n + 4),
        (a, n + 5),
        (n + 5, n + 6),
        (n + 6, b),
        (e, n + 7),
        (f, n + 7),
    ]
    return _extend(net, new, bonds), dict(
        chain=[n, n + 1, n + 2], triangle=[n + 3, n + 4], square=[n + 5, n + 6], braced=[n + 7]
    )


def _same(a, b):
    return np.array_equal(a.atom_id_n, b.atom_id_n)


def test_decorated_lattice_fast_route_keeps_the_dense_nodes():
    net, parts = _decorated()
    dense, rd = rigid_part(net, method="dense")
    fast, rf = rigid_part(net, method="shift-invert")
    plain, rp = rigid_part(net, method="shift-invert", graph=False)
    assert _same(dense, fast) and _same(dense, plain)
    kept = set(dense.atom_id_n - 1)
    for name in ("chain", "triangle", "square"):
        assert not kept & set(parts[name]), name
    assert set(parts["braced"]) <= kept and dense.n_nodes == 101
    assert rd.n_floppy_final == rf.n_floppy_final == rp.n_floppy_final == 2
    # the graph saw the chain and the triangle, not the square: the spectral step found it
    assert rf.removed_by_graph_per_iteration[0] == 5 and rf.floppy_per_iteration[0] > 2
    mask, largest = pendant_parts(net)
    assert set(np.flatnonzero(mask)) == set(parts["chain"] + parts["triangle"]) and largest == 3


@pytest.mark.parametrize("maker", ["flowing", "internal", "peptide"])
def test_fast_route_keeps_the_dense_nodes(maker, flowing_network):
    """Diluted lattices near the threshold (internal mechanisms in the bulk block, found by the
    spectral step alone) and a raw peptide network (pendant peptides and fibres)."""
    if maker == "flowing":
        net = flowing_network
    elif maker == "internal":
        net = diluted_triangular(14, 14, 0.7, kappa=0.0, seed=5, prune=True)
    else:
        from nonaffine.model.generators.peptide import run_peptide_mc, snapshot_to_network

        net = snapshot_to_network(run_peptide_mc(24, 0.525, 10.0, [1024], 2)[-1]).largest_component()
    dense, rd = rigid_part(net, method="dense")
    fast, rf = rigid_part(net, method="shift-invert")
    assert _same(dense, fast) and rd.n_floppy_final == rf.n_floppy_final
    assert rd.changed


def test_wound_fibre_hanging_from_one_node_is_rigid_and_kept():
    """A straight fibre with bending around the periodic box, tied to one bulk node by two
    bonds: it cannot rotate (it winds around x) nor translate (the node holds it), so it is
    rigid, although the graph sees a part hanging from one node. The graph step must not
    remove it."""
    net = _bulk()
    n, L = net.n_nodes, net.box_x
    a = _node_near(net, 5, 4.33)
    y = net.r_nc[a, 1] + 0.43
    m = 10
    x = net.r_nc[a, 0] + 0.5 + L / m * np.arange(m)
    new = np.c_[x % L, np.full(m, y)]
    bonds = [(n + q, n + (q + 1) % m) for q in range(m)] + [(a, n), (a, n + m - 1)]
    triplets = [(n + (q - 1) % m, n + q, n + (q + 1) % m) for q in range(m)]
    wound = _extend(net, new, bonds, triplets)
    mask, _ = pendant_parts(wound)
    assert not mask.any()
    dense, _ = rigid_part(wound, method="dense")
    fast, _ = rigid_part(wound, method="shift-invert")
    assert dense.n_nodes == wound.n_nodes and _same(dense, fast)


def test_part_under_tension_is_not_taken_for_floppy():
    """A node hanging by one stretched bond: the tension makes it stiff sideways (no floppy
    mode), so the rigidity of its rotation is not exact; the equilibrium check keeps it."""
    net = _bulk()
    a = _node_near(net, 5, 4.33)
    taut = _extend(net, [net.r_nc[a] + [0.3, 0.4]], [(a, net.n_nodes)], l0_scale=0.5)
    assert not pendant_parts(taut)[0].any()
    dense, rd = rigid_part(taut, method="dense")
    fast, rf = rigid_part(taut, method="shift-invert")
    assert dense.n_nodes == taut.n_nodes and _same(dense, fast) and rf.removed_by_graph_per_iteration == (0,)
    slack = _extend(net, [net.r_nc[a] + [0.3, 0.4]], [(a, net.n_nodes)])
    assert pendant_parts(slack)[0].sum() == 1


def test_largest_block_of_two_triangles_joined_at_a_node():
    """Bow-tie: two triangles sharing node 2, plus a tail 4-5-6 on node 4: blocks {0,1,2},
    {2,3,4}... the largest (4 nodes) is the square with a diagonal."""
    import scipy.sparse as sp

    edges = [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4), (4, 5), (5, 2), (3, 5), (5, 6), (6, 7)]
    i, j = np.array(edges).T
    A = sp.csr_matrix((np.ones(2 * i.size), (np.r_[i, j], np.r_[j, i])), shape=(8, 8))
    assert np.flatnonzero(largest_block(A)).tolist() == [2, 3, 4, 5]


def test_constraint_graph_joins_triplet_ends():
    net = _bulk()
    A = constraint_graph(net)
    assert A[net.i_t[0], net.k_t[0]] == 1 and (A != A.T).nnz == 0 and A.diagonal().sum() == 0


@pytest.mark.parametrize("case", ["decorated", "flowing", "many", "soft"])
def test_sparse_floppy_counts_equal_dense_eigh(case, flowing_network):
    """partial.floppy_modes (block sized by the inertia count, Cholesky QR) finds as many
    floppy modes as dense eigh, and its basis spans eigh's floppy space."""
    if case == "decorated":
        net = _decorated()[0]
    elif case == "flowing":
        net = flowing_network
    elif case == "many":  # 39 floppy: more than the first block of 32 holds
        net = diluted_triangular(20, 20, 0.64, kappa=0.0, seed=5, prune=True)
    else:  # bending 1e-10: 7 floppy, 32 real soft modes below 1e-9 lambda_max beside them
        net = diluted_triangular(20, 20, 0.64, kappa=1e-10, seed=5, prune=True)
    H = assemble_hessian(net)
    dense = modal.decompose(H, vectors=True)
    F, tol = partial.floppy_modes(H, max_floppy=H.shape[0] // 2)
    assert F.shape[1] == dense.n_floppy > 2
    E = dense.h_da[:, dense.floppy_a]
    assert np.linalg.svd(E.T @ F, compute_uv=False).min() > 1 - 1e-8  # the same subspace
    np.testing.assert_allclose(F.T @ F, np.eye(F.shape[1]), atol=1e-12)
    below = int((dense.lambda_raw_a < partial.CLUSTER_REL * dense.lambda_a[-1]).sum())
    assert partial.count_below(H, partial.CLUSTER_REL * dense.lambda_a[-1]) == below


@pytest.mark.parametrize("cond", [1.0, 1e7, 1e12])
def test_cholesky_qr_is_orthonormal_and_spans_the_columns(cond):
    rng = np.random.default_rng(3)
    U = sla.qr(rng.standard_normal((3000, 40)), mode="economic")[0]
    X = (U * np.logspace(0, -np.log10(cond), 40)) @ sla.qr(rng.standard_normal((40, 40)))[0]
    Q = partial._orth(X.copy())
    np.testing.assert_allclose(Q.T @ Q, np.eye(40), atol=1e-13)
    assert np.abs(X - Q @ (Q.T @ X)).max() < 1e-13 * np.abs(X).max()
