"""Peptide snapshot -> elastic network: lattice contacts, bending triplets, the spanning cluster.

The model and the mapping are documented in docs/peptide_model.md; array suffixes as in
:mod:`nonaffine.model.generators.peptide`.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError, NetworkError
from ..network import Network
from .peptide_lattice import OFFSETS_K2, SQRT3_2, _check_int, _check_real


def lattice_contacts(orient_yx: np.ndarray, *, cut_y: bool = False):
    """All occupied nearest-neighbour pairs of a lattice state (plain numpy reference).

    Parameters
    ----------
    orient_yx : (L, L) int
        ``-1`` for an empty site, else the peptide orientation 0, 1 or 2.
    cut_y : bool
        Leave out pairs across the periodic boundary in y (between rows L - 1 and 0).

    Returns
    -------
    a_q, b_q : (Q,) int
        Site indices of the pairs, ``b = a + e_d``.
    d_q : (Q,) int
        Direction of each pair.
    hb_q : (Q,) bool
        Whether the pair is a hydrogen bond (both peptides oriented along ``d``).
    """
    o = np.asarray(orient_yx)
    ly, lx = o.shape
    iy, ix = np.divmod(np.arange(lx * ly), lx)
    flat = o.reshape(-1)
    out = []
    for d in range(3):
        dx, dy = OFFSETS_K2[d]
        b = ((iy + dy) % ly) * lx + (ix + dx) % lx
        ok = (flat >= 0) & (flat[b] >= 0)
        if cut_y and dy:
            ok &= iy != ly - 1
        a = np.flatnonzero(ok)
        hb = (flat[a] == d) & (flat[b[a]] == d)
        out.append((a, b[a], np.full(a.size, d), hb))
    return tuple(np.concatenate(x) for x in zip(*out))


def _components(n: int, a, b) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def largest_block(n: int, a, b) -> np.ndarray:
    """Node mask (n,) of the largest biconnected block of the undirected graph with edges (a, b).

    Iterative Tarjan (edge stack), so deep graphs do not hit Python's recursion limit.
    """
    from scipy.sparse import coo_matrix

    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)).tocsr()
    g = (g + g.T).tocsr()
    indptr, indices = g.indptr.tolist(), g.indices.tolist()
    disc = [-1] * n
    low = [0] * n
    best, best_size = None, 0
    clock = 0
    for root in range(n):
        if disc[root] != -1 or indptr[root] == indptr[root + 1]:
            continue
        disc[root] = low[root] = clock
        clock += 1
        stack = [[root, -1, indptr[root]]]
        edges = []
        while stack:
            top = stack[-1]
            v, parent, ptr = top
            if ptr < indptr[v + 1]:
                top[2] = ptr + 1
                w = indices[ptr]
                if w == parent:
                    continue
                if disc[w] == -1:
                    edges.append((v, w))
                    disc[w] = low[w] = clock
                    clock += 1
                    stack.append([w, v, indptr[w]])
                elif disc[w] < disc[v]:
                    edges.append((v, w))
                    if disc[w] < low[v]:
                        low[v] = disc[w]
            else:
                stack.pop()
                if not stack:
                    continue
                u = stack[-1][0]
                if low[v] < low[u]:
                    low[u] = low[v]
                if low[v] >= disc[u]:
                    block = set()
                    while True:
                        e = edges.pop()
                        block.update(e)
                        if e == (u, v):
                            break
                    if len(block) > best_size:
                        best, best_size = block, len(block)
    mask = np.zeros(n, bool)
    if best:
        mask[list(best)] = True
    return mask


def _triplet_sites(orient_yx: np.ndarray, cut_y: bool):
    """Bending triplets on the lattice: (minus, centre, plus) sites of every peptide that is
    hydrogen-bonded on both sides along its orientation (not across the cut if ``cut_y``)."""
    L = orient_yx.shape[0]
    flat = orient_yx.reshape(-1)
    j = np.flatnonzero(flat >= 0)
    iy, ix = np.divmod(j, L)
    o = flat[j].astype(np.int64)
    dx, dy = OFFSETS_K2[o, 0], OFFSETS_K2[o, 1]
    plus = ((iy + dy) % L) * L + (ix + dx) % L
    minus = ((iy - dy) % L) * L + (ix - dx) % L
    ok = (flat[plus] == o) & (flat[minus] == o)
    if cut_y:
        ok &= ~((dy == 1) & ((iy == L - 1) | (iy == 0)))
    return minus[ok], j[ok], plus[ok]


def _prune_to_block(orient_yx, site_n, a_q, b_q, cut_y: bool = True) -> np.ndarray:
    """Sites of the largest biconnected block of a cluster (bonds plus bending braces)."""
    n = orient_yx.size
    inside = np.zeros(n, bool)
    inside[site_n] = True
    keep = inside[a_q] & inside[b_q]
    m, _, p = _triplet_sites(orient_yx, cut_y=cut_y)
    kt = inside[m] & inside[p]
    mask = largest_block(n, np.r_[a_q[keep], m[kt]], np.r_[b_q[keep], p[kt]])
    return np.flatnonzero(mask)


def windings(L: int, site_n: np.ndarray, a_q, b_q) -> tuple[bool, bool]:
    """Whether the cluster of lattice sites ``site_n`` (connected by the contacts ``a_q - b_q``,
    periodic in x and y) winds around the periodic lattice in x and in y.

    Exact: the sites are unwrapped along a spanning tree (breadth first), and a contact whose
    unwrapped ends differ from its lattice step by a multiple of L closes a cycle around the
    torus (the windings of all cycles are generated by those of the non-tree contacts).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = L * L
    inside = np.zeros(n, bool)
    inside[site_n] = True
    keep = inside[a_q] & inside[b_q]
    a, b = a_q[keep], b_q[keep]
    if a.size == 0:
        return False, False
    iy, ix = np.divmod(np.arange(n), L)

    def step(p, q):  # lattice step p -> q (L >= 3: each component is -1, 0 or 1)
        return (np.mod(ix[q] - ix[p] + 1, L) - 1, np.mod(iy[q] - iy[p] + 1, L) - 1)

    g = coo_matrix((np.ones(a.size), (a, b)), shape=(n, n)).tocsr()
    ux, uy = ix.astype(np.int64), iy.astype(np.int64)
    order, pred = breadth_first_order(g, int(site_n[0]), directed=False, return_predecessors=True)
    child = order[1:]
    sx, sy = step(pred[child], child)
    for c, p_, dx, dy in zip(child.tolist(), pred[child].tolist(), sx.tolist(), sy.tolist()):
        ux[c] = ux[p_] + dx
        uy[c] = uy[p_] + dy
    ex, ey = step(a, b)
    return bool(np.any(ux[b] - ux[a] != ex)), bool(np.any(uy[b] - uy[a] != ey))


def snapshot_to_network(
    snap: LatticeSnapshot,  # noqa: F821 (a name only: peptide_snapshot imports this module)
    E_f: float = 1.0,
    *,
    lateral_ratio: float = 1.0,
    kappa: float | None = None,
    cut_row: int = 0,
    prune: bool = False,
    periodic: bool = False,
) -> Network:
    """The elastic network of the largest cluster spanning the snapshot from bottom to top.

    The y periodicity is cut below lattice row ``cut_row`` (that row becomes the bottom row,
    row ``cut_row - 1`` the top); x stays periodic with ``box_x = L``. Nodes are the peptides of
    the largest cluster (connected by any contact) that has peptides on both the bottom and the
    top row, at their triangular-lattice positions (spacing 1, stress free). Bonds:

    - hydrogen bonds (fibre backbone): ``k = E_f`` (a chain of square cross-section equal to the
      lattice spacing: ``k = E_f A / l0`` with ``A = l0^2 = 1``),
    - hydrophobic contacts (lateral bonds within bundles, and crosslinks):
      ``k = lateral_ratio E_f``,

    all with ``l0 = 1``. Bending triplets: every peptide hydrogen-bonded on both sides (along its
    orientation) is the centre of a triplet with ``c = kappa / l0``, by default
    ``kappa = E_f l0^4 / 12`` (the same square cross-section). Boundary: ``top_n`` and ``bottom_n``
    are the cluster's nodes on the top and bottom lattice rows.

    With ``periodic=True`` nothing is cut: the network is the gel itself, periodic in x and y
    (docs/bulk.md, the affine-solvent protocol). Its cell is the lattice's rhombus, cell vectors
    (L, 0) and (L/2, L sqrt(3)/2): ``box_y = L sqrt(3)/2`` and the reference tilt
    ``tilt_xy = L/2`` (geometry, not strain). Every contact and every triplet of the cluster is
    kept, across the former cut too; the cluster is the largest one that winds around the
    periodic lattice in y (``meta["winds_x"]`` says whether it also winds in x); there are no
    boundary sets, and ``cut_row`` must be 0 (a roll of a periodic lattice changes nothing).

    With ``prune=True`` only the largest biconnected block of the cluster is kept, in the graph
    of bonds plus one brace ``i - k`` per bending triplet: a part that hangs from the rest by a
    single node (a dangling peptide, a dangling fibre, a flap) can turn rigidly about it, so it
    only adds floppy modes. Pruning removes those, not every floppy mode (a ring of four
    hinged rigid pieces is biconnected and still floppy).

    Parameters
    ----------
    snap : LatticeSnapshot
    E_f : float
        Fibre Young's modulus in simulation units (energy / length^3, lattice spacing 1).
    lateral_ratio : float
        Stiffness of a hydrophobic contact relative to a hydrogen bond (default 1: a bundle of
        chains is a piece of uniform material).
    kappa : float, optional
        Bending rigidity of one chain (energy x length); default ``E_f / 12``.
    cut_row : int
        Lattice row that becomes the bottom row. ``meta["site_n"]`` gives each node's site in
        the lattice rolled by ``cut_row`` rows (so that the cut lies between rows L - 1 and 0).
    prune : bool
        Keep only the largest biconnected block (see above); it must still span (with
        ``periodic``: still wind around y).
    periodic : bool
        The fully periodic gel (see above) instead of the strip cut across y.

    Raises
    ------
    NetworkError
        If no cluster (or, with ``prune``, no block) spans the box from bottom to top (with
        ``periodic``: winds around the lattice in y).
    InputError
        ``periodic`` with ``cut_row`` other than 0.
    """
    E_f = _check_real("E_f", E_f, low=0.0, low_open=True)
    lateral_ratio = _check_real("lateral_ratio", lateral_ratio, low=0.0)
    kappa = E_f / 12.0 if kappa is None else _check_real("kappa", kappa, low=0.0)
    L = snap.size
    if periodic:
        if _check_int("cut_row", cut_row) != 0:
            raise InputError("cut_row means nothing for a periodic gel (nothing is cut); leave it 0")
        return _periodic_network(snap, E_f, lateral_ratio, kappa, prune)
    cut_row = _check_int("cut_row", cut_row) % L
    orient = np.roll(snap.orient_yx, -cut_row, axis=0)
    flat = orient.reshape(-1)
    a_q, b_q, d_q, hb_q = lattice_contacts(orient, cut_y=True)
    label = _components(L * L, a_q, b_q)
    occupied = flat >= 0
    row = np.arange(L * L) // L
    bottom = np.unique(label[occupied & (row == 0)])
    top = np.unique(label[occupied & (row == L - 1)])
    spanning = np.intersect1d(bottom, top)
    if spanning.size == 0:
        raise NetworkError(
            f"no peptide cluster spans the box from bottom to top (L={L}, t={snap.mcs} MCS, "
            f"xi={snap.xi:g}, {snap.n_peptides} peptides)"
        )
    sizes = np.bincount(label[occupied], minlength=label.max() + 1)
    best = spanning[np.argmax(sizes[spanning])]
    site_n = np.flatnonzero(occupied & (label == best))
    if prune:
        site_n = _prune_to_block(orient, site_n, a_q, b_q)
        rows = site_n // L
        if not (np.any(rows == 0) and np.any(rows == L - 1)):
            raise NetworkError(
                f"after pruning dangling parts no block spans the box from bottom to top "
                f"(L={L}, t={snap.mcs} MCS, xi={snap.xi:g})"
            )
    # triplets: centre j with hydrogen bonds to j - e_o and j + e_o (not across the cut)
    i_b, j_b, k_b, i_t, j_t, k_t = _bonds_and_triplets(orient, site_n, a_q, b_q, hb_q, True, E_f, lateral_ratio)

    head = dict(cut_row=cut_row, pruned=bool(prune))
    return _gel_network(
        snap, orient, site_n, (i_b, j_b, k_b, i_t, j_t, k_t), E_f, lateral_ratio, kappa, head, periodic=False
    )


def _gel_network(snap, orient, site_n, terms, E_f, lateral_ratio, kappa, head: dict, *, periodic: bool) -> Network:
    """The Network of the gel's sites ``site_n`` of the (cut-rolled) lattice ``orient`` with its bonds and triplets ``terms``: the strip
    (boundary rows 0 and L - 1) or the periodic cell (tilted by L / 2, the lattice's own shear);
    ``head`` are the meta keys of the one mapping (cut row, pruning, windings), in their order."""
    L = snap.size
    i_b, j_b, k_b, i_t, j_t, k_t = terms
    iy, ix = np.divmod(site_n, L)
    r_nc = np.stack([np.mod(ix + 0.5 * iy, L), SQRT3_2 * iy], axis=1)
    meta = dict(
        generator="peptide",
        lattice_size=L,
        **head,
        site_n=site_n,
        orient_n=np.asarray(orient).reshape(-1)[site_n].astype(np.int64),
        mcs=snap.mcs,
        xi=snap.xi,
        psi_h=snap.psi_h,
        seed=snap.seed,
        coverage=snap.coverage,
        E_f=E_f,
        k_hbond=E_f,
        k_hydrophobic=lateral_ratio * E_f,
        kappa=kappa,
    )
    if periodic:
        none = np.zeros(0, np.int64)
        cell = dict(
            top_n=none, bottom_n=none, box_hi=np.array([float(L), SQRT3_2 * L]), box_y=SQRT3_2 * L, tilt_xy=0.5 * L
        )
    else:
        cell = dict(
            top_n=np.flatnonzero(iy == L - 1),
            bottom_n=np.flatnonzero(iy == 0),
            box_hi=np.array([float(L), SQRT3_2 * (L - 1)]),
        )
    return Network(
        r_nc=r_nc,
        box_x=float(L),
        i_b=i_b,
        j_b=j_b,
        k_b=k_b,
        l0_b=np.ones(i_b.size),
        i_t=i_t,
        j_t=j_t,
        k_t=k_t,
        c_t=np.full(j_t.size, kappa),
        box_lo=np.array([0.0, 0.0]),
        meta=meta,
        **cell,
    )


def _bonds_and_triplets(orient, site_n, a_q, b_q, hb_q, cut_y, E_f, lateral_ratio):
    """Node numbering of the sites ``site_n``, and the bonds and triplets among them."""
    L = orient.shape[0]
    node_of = -np.ones(L * L, np.int64)
    node_of[site_n] = np.arange(site_n.size)
    keep = (node_of[a_q] >= 0) & (node_of[b_q] >= 0)
    i_b, j_b, hb_b = node_of[a_q[keep]], node_of[b_q[keep]], hb_q[keep]
    k_b = np.where(hb_b, E_f, lateral_ratio * E_f)
    minus_t, centre_t, plus_t = _triplet_sites(orient, cut_y=cut_y)
    kt = (node_of[minus_t] >= 0) & (node_of[centre_t] >= 0) & (node_of[plus_t] >= 0)
    return i_b, j_b, k_b, node_of[minus_t[kt]], node_of[centre_t[kt]], node_of[plus_t[kt]]


def _periodic_network(snap, E_f, lateral_ratio, kappa, prune) -> Network:
    """The gel without the cut (``snapshot_to_network(..., periodic=True)``)."""
    L = snap.size
    orient = np.asarray(snap.orient_yx)
    flat = orient.reshape(-1)
    a_q, b_q, _, hb_q = lattice_contacts(orient, cut_y=False)
    label = _components(L * L, a_q, b_q)
    occupied = flat >= 0
    sizes = np.bincount(label[occupied], minlength=label.max() + 1)
    site_n, winds = None, (False, False)
    for c in np.argsort(-sizes, kind="stable"):  # the largest cluster that winds in y
        if sizes[c] < L:  # a cluster winding around y has at least L sites
            break
        sites = np.flatnonzero(occupied & (label == c))
        w = windings(L, sites, a_q, b_q)
        if w[1]:
            site_n, winds = sites, w
            break
    if site_n is None:
        raise NetworkError(
            f"no peptide cluster winds around the periodic lattice in y (L={L}, t={snap.mcs} MCS, "
            f"xi={snap.xi:g}, {snap.n_peptides} peptides)"
        )
    if prune:
        site_n = _prune_to_block(orient, site_n, a_q, b_q, cut_y=False)
        winds = windings(L, site_n, a_q, b_q)
        if not winds[1]:
            raise NetworkError(
                f"after pruning dangling parts no block winds around the periodic lattice in y "
                f"(L={L}, t={snap.mcs} MCS, xi={snap.xi:g})"
            )
    i_b, j_b, k_b, i_t, j_t, k_t = _bonds_and_triplets(orient, site_n, a_q, b_q, hb_q, False, E_f, lateral_ratio)
    head = dict(cut_row=0, pruned=bool(prune), periodic=True, winds_x=winds[0])
    return _gel_network(
        snap, orient, site_n, (i_b, j_b, k_b, i_t, j_t, k_t), E_f, lateral_ratio, kappa, head, periodic=True
    )


def winds_in_y(net: Network) -> bool:
    """Whether the bonds of a fully periodic ``net`` close a cycle around the cell in y.

    The nodes are unwrapped along a breadth-first spanning tree of the bonds (minimum-image
    bond vectors); a bond whose unwrapped ends differ from its minimum-image vector by a cell
    vector with a y component closes such a cycle.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = net.n_nodes
    if net.n_bonds == 0 or not net.fully_periodic:
        return False
    d_b = net.minimum_image(net.r_nc[net.j_b] - net.r_nc[net.i_b])
    g = coo_matrix((np.arange(1, net.n_bonds + 1), (net.i_b, net.j_b)), shape=(n, n)).tocsr()
    g = g + g.T
    order, pred = breadth_first_order(g, 0, directed=False, return_predecessors=True)
    u = np.full((n, net.dimension), np.nan)
    u[0] = net.r_nc[0]
    for c, p in zip(order[1:].tolist(), pred[order[1:]].tolist()):
        u[c] = u[p] + net.minimum_image(net.r_nc[c] - net.r_nc[p])
    gap = u[net.j_b] - u[net.i_b] - d_b
    ok = np.isfinite(gap[:, 1])
    return bool(np.any(np.abs(gap[ok, 1]) > 0.5 * net.box_y))
