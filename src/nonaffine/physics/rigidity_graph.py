"""The constraint graph of a network, and the floppy parts it proves: step 0 of
:func:`nonaffine.physics.rigidity.rigid_part` (the sparse route).

Two nodes are joined when some energy term involves both (:func:`constraint_graph`). A part
outside the graph's largest biconnected block (:func:`largest_block`) that hangs from it at a
single node, does not wind around a periodic box and is in mechanical equilibrium turns about
that node as an exact floppy mode, and removing it changes nothing else
(:func:`pendant_parts`; the proof is in :mod:`nonaffine.physics.rigidity`, step 0).

Letters: n node.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from ..model.network import Network
from .hessian import gradient
from .terms import TERMS

EQUILIBRIUM_TOL = 1e-9  # a pendant part is in equilibrium if its forces are below this x k l


def constraint_graph(net: Network) -> sp.csr_matrix:
    """Symmetric (N, N) 0/1 adjacency: nodes i != j joined when some energy term (a bond, a
    bending triplet: every term of :data:`nonaffine.physics.terms.TERMS`) involves both. A term with
    zero stiffness still joins its nodes (that only makes the graph step remove less)."""
    n = net.n_nodes
    rows, cols = [], []
    for term in TERMS:
        idx = np.asarray(term.nodes(net))
        if idx.size == 0:
            continue
        for p in range(idx.shape[1]):
            for q in range(p + 1, idx.shape[1]):
                rows += [idx[:, p], idx[:, q]]
                cols += [idx[:, q], idx[:, p]]
    if not rows:
        return sp.csr_matrix((n, n))
    r, c = np.concatenate(rows), np.concatenate(cols)
    A = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(n, n))
    A.setdiag(0)
    A.eliminate_zeros()
    A.data[:] = 1.0
    return A


def largest_block(A: sp.csr_matrix) -> np.ndarray:
    """Bool mask (N,) of the largest biconnected block (most nodes) of the undirected graph A:
    iterative Tarjan-Hopcroft with an edge stack, O(N + E)."""
    n = A.shape[0]
    indptr, indices = A.indptr.tolist(), A.indices.tolist()
    disc, low = [-1] * n, [0] * n
    best: set = set()
    t = 0
    for root in range(n):
        if disc[root] >= 0:
            continue
        disc[root] = low[root] = t
        t += 1
        stack, edges = [(root, -1, indptr[root])], []
        while stack:
            v, parent, k = stack[-1]
            if k < indptr[v + 1]:
                stack[-1] = (v, parent, k + 1)
                w = indices[k]
                if disc[w] < 0:
                    disc[w] = low[w] = t
                    t += 1
                    edges.append((v, w))
                    stack.append((w, v, indptr[w]))
                elif w != parent and disc[w] < disc[v]:
                    edges.append((v, w))
                    low[v] = min(low[v], disc[w])
                continue
            stack.pop()
            if not stack:
                continue
            u = stack[-1][0]
            low[u] = min(low[u], low[v])
            if low[v] >= disc[u]:  # u separates the block grown below v: pop it
                block = set()
                while True:
                    a, b = edges.pop()
                    block.update((a, b))
                    if (a, b) == (u, v):
                        break
                if len(block) > len(best):
                    best = block
    mask = np.zeros(n, bool)
    mask[list(best)] = True
    return mask


def pendant_parts(
    net: Network, A: sp.csr_matrix | None = None, *, equilibrium_tol: float = EQUILIBRIUM_TOL
) -> tuple[np.ndarray, int]:
    """The nodes the constraint graph proves floppy, and the size of the largest such part.

    Returns ``(mask (N,) bool, largest)``: every node outside the largest biconnected block of
    :func:`constraint_graph`, in a part hanging from the block at a single node a, except
    parts that wind around a periodic box (their unwrapped bond vectors differ from the
    minimum images), parts with a node out of equilibrium (force above ``equilibrium_tol``
    k l) and parts with a node at a's position: for these the rigid rotation about a is not
    an exact floppy mode (:mod:`nonaffine.physics.rigidity`, step 0). ``largest``: nodes of the largest part
    removed.
    """
    n = net.n_nodes
    A = constraint_graph(net) if A is None else A
    out = ~largest_block(A)
    none = np.zeros(n, bool), 0
    if not out.any() or out.all():
        return none
    C = A.tocoo()
    touch = out[C.row] | out[C.col]
    i, j = C.row[touch], C.col[touch]
    B = sp.csr_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    _, label = connected_components(B, directed=False)
    attach = ~out & (np.diff(B.indptr) > 0)  # block nodes something hangs from
    n_attach = np.bincount(label[attach], minlength=label.max() + 1)
    # unwrap every part from its attachment node: BFS from a virtual root joined to them
    a_n = np.flatnonzero(attach)
    root = n
    Bx = sp.csr_matrix(
        (
            np.ones(i.size + 2 * a_n.size),
            (np.r_[i, a_n, np.full(a_n.size, root)], np.r_[j, np.full(a_n.size, root), a_n]),
        ),
        shape=(n + 1, n + 1),
    )
    order, pred = breadth_first_order(Bx, root, directed=False, return_predecessors=True)
    r = np.asarray(net.r_nc, float)
    pos = r.copy()
    anchor = np.arange(n)
    for v in order[1:]:
        p = pred[v]
        if p != root:
            pos[v] = pos[p] + net.minimum_image(r[v] - r[p])
            anchor[v] = anchor[p]
    good = n_attach == 1
    reached = np.zeros(n, bool)
    reached[order[order < n]] = True
    good[np.unique(label[out & ~reached])] = False
    scale = float(np.median(net.bond_lengths())) if net.n_bonds else 1.0
    wound = np.abs(pos[j] - pos[i] - net.minimum_image(r[j] - r[i])).max(axis=1) > 1e-8 * scale
    good[np.unique(label[i[wound]])] = False
    at_anchor = np.linalg.norm(pos - pos[anchor], axis=1) <= 1e-9 * scale
    good[np.unique(label[out & at_anchor])] = False
    force = float(np.max(np.abs(net.k_b) * net.l0_b)) if net.n_bonds else 1.0
    g = np.linalg.norm(gradient(net), axis=1)
    good[np.unique(label[out & (g > equilibrium_tol * max(force, np.finfo(float).tiny))])] = False
    mask = out & good[label]
    largest = int(np.bincount(label[mask]).max()) if mask.any() else 0
    return mask, largest
