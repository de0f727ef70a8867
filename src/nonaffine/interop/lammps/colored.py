"""The ``lammps-colored`` route: a sparse finite-difference Hessian from LAMMPS forces.

Nothing in LAMMPS writes a sparse Hessian, and ``dynamical_matrix`` displaces one atom at a
time (6N force evaluations, a dense 3N x 3N file). Here many atoms are displaced at once:

- the *interaction graph* G joins two nodes that share an energy term (a bond, or any two
  nodes of a bending triplet); H[i, j] can be non-zero only on G's edges and diagonal;
- a *distance-2 colouring* of G gives two nodes the same colour only when no node interacts
  with both (their distance in G exceeds 2);
- for each colour c and direction a, all nodes of colour c move by +-h along a, and the
  central difference of the forces gives, for every node i, the entries H[(i, b), (j, a)] of
  the one node j of colour c that i interacts with.

The number of colours depends on the local connectivity (about 30-40 for a triangular lattice
with bending), not on N, so the force evaluations (4 per colour) do not grow with N.

.. math:: H_{(i b),(j a)} = -\\frac{F_{ib}(r + h\\,e_{c a}) - F_{ib}(r - h\\,e_{c a})}{2 h}
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: Displacement relative to the median bond length: best with angle_style cosine (NOTES).
DEFAULT_STEP = 1e-5


def interaction_graph(net) -> sp.csr_matrix:
    """Symmetric (N, N) boolean adjacency of nodes sharing a bond or a bending triplet."""
    n = net.n_nodes
    pairs = [np.stack([net.i_b, net.j_b], 1)]
    if net.n_triplets:
        pairs += [np.stack([net.i_t, net.j_t], 1), np.stack([net.j_t, net.k_t], 1), np.stack([net.i_t, net.k_t], 1)]
    p = np.concatenate(pairs)
    p = p[p[:, 0] != p[:, 1]]
    g = sp.coo_matrix((np.ones(len(p), bool), (p[:, 0], p[:, 1])), shape=(n, n))
    g = (g + g.T).tocsr()
    g.sum_duplicates()
    g.data[:] = True
    return g


def distance2_coloring(graph: sp.csr_matrix) -> np.ndarray:
    """Greedy distance-2 colouring: colour_n (N,) int, no two nodes within 2 hops alike.

    Nodes are coloured in their given order (a lattice's row order colours it well); each takes
    the smallest colour not used within distance 2.
    """
    g = sp.csr_matrix(graph, dtype=np.int32)
    g2 = (g + g @ g).tocsr()  # pattern of distance <= 2 (diagonal included)
    indptr, indices = g2.indptr, g2.indices
    n = g.shape[0]
    colour = np.full(n, -1, np.int64)
    taken = np.full(max(n, 1), -1, np.int64)  # taken[c] == i: colour c is used near node i
    for i in range(n):
        nb = indices[indptr[i] : indptr[i + 1]]
        cn = colour[nb]
        taken[cn[cn >= 0]] = i
        c = 0
        while taken[c] == i:
            c += 1
        colour[i] = c
    return colour


def check_coloring(graph: sp.csr_matrix, colour_n: np.ndarray) -> bool:
    """True if no two nodes within distance 2 of ``graph`` share a colour."""
    g = sp.csr_matrix(graph, dtype=np.int32)
    g2 = (g + g @ g).tocoo()
    off = g2.row != g2.col
    return not np.any(colour_n[g2.row[off]] == colour_n[g2.col[off]])


@dataclass(frozen=True)
class ColoredInfo:
    """What the coloured finite-difference Hessian cost.

    Attributes: ``n_colours``; ``n_force_calls`` (4 per colour); ``step`` (length units);
    ``seconds`` spent in LAMMPS force evaluations; ``nprocs`` LAMMPS ranks; ``rank``.
    """

    n_colours: int
    n_force_calls: int
    step: float
    seconds: float
    nprocs: int
    rank: int


def colored_hessian(
    session, net, *, step: float | None = None, r_nc=None, colour_n: np.ndarray | None = None
) -> tuple[sp.csr_matrix, ColoredInfo]:
    """The Hessian (2N, 2N) by coloured central differences of ``session``'s forces.

    Parameters
    ----------
    session : LammpsSession
        LAMMPS holding ``net`` (same atoms, same order).
    net : Network
        Supplies the interaction graph (which entries can be non-zero) and the positions.
    step : float, optional
        Displacement h (length units); default 1e-5 times the median bond length.
    r_nc : (N, 2) float, optional
        Positions at which to evaluate (default ``net.r_nc``).
    colour_n : (N,) int, optional
        A distance-2 colouring of the interaction graph (default: :func:`distance2_coloring`).
    """
    n, d = net.n_nodes, net.dimension
    r0 = np.array(net.r_nc if r_nc is None else r_nc, dtype=float)
    if step is None:
        scale = float(np.median(net.bond_lengths(r0))) if net.n_bonds else 1.0
        step = DEFAULT_STEP * scale
    g = interaction_graph(net)
    if colour_n is None:
        colour_n = distance2_coloring(g)
    n_col = int(colour_n.max()) + 1
    t0 = time.perf_counter()
    calls0 = session.n_force_calls
    dF_cand = np.empty((n_col, d, n, d))  # dF/dh for colour c, direction a: (node i, b)
    for c in range(n_col):
        sel = colour_n == c
        for a in range(d):
            r = r0.copy()
            r[sel, a] += step
            fp = session.forces(r)
            r[sel, a] -= 2 * step
            fm = session.forces(r)
            dF_cand[c, a] = (fp - fm) / (2 * step)
    session.set_positions(r0)
    seconds = time.perf_counter() - t0
    # H[(i, b), (j, a)] = -dF[colour j, a][i, b] for every i in j's neighbourhood (and i = j)
    pat = (g + sp.identity(n, dtype=bool, format="csr")).tocoo()
    i, j = pat.row.astype(np.int64), pat.col.astype(np.int64)
    cj = colour_n[j]
    rows, cols, vals = [], [], []
    for a in range(d):
        for b in range(d):
            rows.append(d * i + b)
            cols.append(d * j + a)
            vals.append(-dF_cand[cj, a, i, b])
    H = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(d * n, d * n)
    ).tocsr()
    H.eliminate_zeros()
    info = ColoredInfo(
        n_colours=n_col,
        n_force_calls=session.n_force_calls - calls0,
        step=step,
        seconds=seconds,
        nprocs=session.nprocs,
        rank=session.rank,
    )
    return H, info
