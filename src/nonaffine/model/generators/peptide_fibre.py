"""Fibre-level mapping of a peptide snapshot: bundles become beams, crosslinks shared nodes.

The contact mapping (:func:`nonaffine.model.generators.peptide.snapshot_to_network`) makes every
peptide a node and every contact an equal central spring, so a bundle is a solid strip whose
bending is carried by stretching springs, and turning bending off cannot remove it. This module
maps the same snapshot one level up, in the spirit of the lattice model the peptide model
generalises (Broedersz et al., Nat. Phys. 2011): every fibre (bundle) is an elastic beam,
discretised as a chain of nodes along its axis, and fibres meet at crosslinks. What each step
assumes and why is in docs/peptide_model.md, section "Fibre mapping".

- **Fibres** are those of :func:`nonaffine.model.generators.peptide.structure_stats` (peptides with a
  hydrogen bond, joined by hydrogen bonds and same-orientation lateral contacts), found with the
  y periodicity cut. Free peptides (no hydrogen bond) carry no fibre and are dropped.
- **Axis**: the lattice line of the fibre's median layer (its "backbone"), with one node per
  lattice spacing over the fibre's axial extent, at lattice sites (so positions are exact and
  the network is stress free).
- **Beam constants** for a bundle of n layers (cross-section n x 1 lattice spacings, slab
  thickness 1): stretching ``k = n E_f`` per spacing, bending ``c = n^3 E_f / 12``
  (``bundle="coupled"``: the layers do not slide, as in a solid strip) or ``n E_f / 12``
  (``bundle="decoupled"``: layers slide freely).
- **Crosslinks**: every pair of fibres in contact (one crosslink per pair, however many
  contacts) is joined at the lattice site where their two backbone lines cross (two lattice
  lines of different directions cross at exactly one site, and two touching fibres always have
  different orientations); that site is one node shared by both chains.
- **Angular constraint** of a crosslink (``crosslink``): ``"hinged"`` (free rotation of one fibre
  against the other), ``"welded"`` (every pair of arms of different fibres adjacent in angle at
  the node braced by a central spring of the thinner fibre's stiffness ``min(k_A, k_B)``: a
  triangle of fibre material), ``"elastic"`` (the same braces with ``k = c_x / cos^2(phi / 2)``,
  so that the angle ``phi`` between the two arms costs ``(c_x / 2) dphi^2``:
  ``crosslink_bending = c_x``). Braces are stretch terms: kappa = 0 (``bending_scale = 0``)
  switches off fibre bending only, as the paper's kappa = 0 does.

Letters: f fibre, n node, b bond, t triplet, s lattice site, m chain step along a backbone.

Size (about 500 lines, a third of them this documentation): :func:`fibre_network` and the named
steps it calls, in the order it calls them, are one recipe read top to bottom; the braces and
the parallel-spring merge, which stand alone, are in :mod:`.peptide_fibre_braces`, with the
parameter checks and the later changes of the braces (``with_brace_scale``,
``central_force_control``).
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError, NetworkError
from ..network import Network
from .peptide_fibre_braces import (  # noqa: F401  (CROSSLINKS, BUNDLE_LAWS, DANGLING: re-exported)
    BUNDLE_LAWS,
    CROSSLINKS,
    DANGLING,
    checked_parameters,
    crosslink_braces,
    merge_parallel,
    positive,
    scaled_k,
)
from .peptide_lattice import AXIAL_D2, OFFSETS_K2, SQRT3_2
from .peptide_mapping import lattice_contacts
from .peptide_snapshot import LatticeSnapshot


def _transverse(o, ux, uy):
    """Index of the lattice line along direction o through (ux, uy) (constant along e_o)."""
    return np.where(o == 0, uy, np.where(o == 1, ux, ux + uy))


def fibres_of(orient_yx: np.ndarray):
    """Fibres of a lattice state with the y periodicity cut (rows L - 1 and 0 not joined).

    Returns
    -------
    fib_s : (L^2,) int      fibre of each site, -1 where there is none
    ux_s, uy_s : (L^2,) int  lattice coordinates unwrapped within each fibre (y is never wrapped)
    contacts : tuple         ``lattice_contacts(orient_yx, cut_y=True)``
    closed_f : (F,) bool     fibres that close on themselves around the periodic x direction
                             (their unwrapped x is a spanning tree's, not consistent)
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    L = orient_yx.shape[0]
    n = L * L
    flat = orient_yx.reshape(-1).astype(np.int64)
    a, b, d, hb = lattice_contacts(orient_yx, cut_y=True)
    in_chain = np.zeros(n, bool)
    in_chain[a[hb]] = in_chain[b[hb]] = True
    same = (flat[a] == flat[b]) & in_chain[a] & in_chain[b]
    sa, sb, sd = a[same], b[same], d[same]
    g = coo_matrix((np.r_[sd + 1, -(sd + 1)], (np.r_[sa, sb], np.r_[sb, sa])), shape=(n, n)).tocsr()
    _, label = connected_components(g, directed=False)
    sites = np.flatnonzero(in_chain)
    uniq, fib_sites = np.unique(label[sites], return_inverse=True)
    fib = -np.ones(n, np.int64)
    fib[sites] = fib_sites
    iy, ix = np.divmod(np.arange(n), L)
    ux, uy = ix.copy(), iy.copy()
    # one breadth-first search for all fibres: a virtual node n joined to each fibre's lowest
    # site (the roots; the same trees as one search per fibre, since a search keeps each
    # component's own order, and one call instead of one per fibre: 0.05 against 5.7 CPU s at
    # L = 256, 4^6 MCS)
    roots = np.full(uniq.size, n, np.int64)
    np.minimum.at(roots, fib_sites, sites)
    gc, virtual, one = g.tocoo(), np.full(roots.size, n), np.ones(roots.size, np.int64)
    g_all = coo_matrix(
        (np.r_[gc.data, one, one], (np.r_[gc.row, virtual, roots], np.r_[gc.col, roots, virtual])), shape=(n + 1, n + 1)
    ).tocsr()
    order, pred = breadth_first_order(g_all, n, directed=False, return_predecessors=True)
    child = order[1:][pred[order[1:]] != n]  # every site but the roots, parents first
    code = np.asarray(g[pred[child], child]).reshape(-1).astype(np.int64)  # +-(d + 1)
    step = OFFSETS_K2[np.abs(code) - 1] * np.sign(code)[:, None]
    for t, p, (dx, dy) in zip(child.tolist(), pred[child].tolist(), step.tolist()):
        ux[t] = ux[p] + dx
        uy[t] = uy[p] + dy
    # a fibre that closes on itself around the periodic x direction has an edge whose
    # unwrapped ends disagree with its lattice offset
    bad = (ux[sb] - ux[sa] != OFFSETS_K2[sd, 0]) | (uy[sb] - uy[sa] != OFFSETS_K2[sd, 1])
    closed = np.zeros(uniq.size, bool)
    closed[fib[sa[bad]]] = True
    return fib, ux, uy, (a, b, d, hb), closed


def _solve_crossing(PA, eA, PB, eB):
    """Integers (m, q) with PA + m eA = PB + q eB (lattice directions: det = +-1)."""
    M = np.array([[eA[0], -eB[0]], [eA[1], -eB[1]]], dtype=float)
    m, q = np.rint(np.linalg.solve(M, np.asarray(PB, float) - np.asarray(PA, float))).astype(int)
    if not (np.array_equal(PA + m * eA, PB + q * eB)):
        raise NetworkError("internal error: backbone lines do not cross at a lattice site")
    return int(m), int(q)


def fibre_network(
    snap: LatticeSnapshot,
    *,
    E_f: float = 1.0,
    crosslink: str = "hinged",
    crosslink_bending: float | None = None,
    bundle: str = "coupled",
    dangling: str = "keep",
    cut_row: int = 0,
    periodic: bool = False,
    brace_scale: float = 1.0,
) -> Network:
    """Elastic network of a snapshot at the fibre level (module docstring; docs/peptide_model.md).

    Parameters
    ----------
    snap : LatticeSnapshot
    E_f : float
        Fibre Young's modulus in simulation units (energy / length^3, lattice spacing 1, slab
        thickness 1): one layer has ``k = E_f`` per spacing, as a hydrogen bond of the contact
        mapping.
    crosslink : {"hinged", "welded", "elastic"}
        Angular constraint between the fibres at a crosslink node.
    crosslink_bending : float
        ``c_x`` (energy) of an ``"elastic"`` crosslink: an angle change ``dphi`` between two
        adjacent arms of different fibres costs ``(c_x / 2) dphi^2``. Required for
        ``"elastic"``, not allowed otherwise.
    bundle : {"coupled", "decoupled"}
        Bending rigidity of a bundle of n layers: ``n^3 E_f / 12`` or ``n E_f / 12``.
    dangling : {"keep", "trim"}
        Keep the fibre ends beyond a fibre's outermost crosslink (or boundary node), or trim them.
    cut_row : int
        Lattice row that becomes the bottom row (as in the contact mapping).
    periodic : bool
        Refused (InputError): the fibre mapping has no periodic variant. Its fibres, their
        backbones and crosslinks are built with the y periodicity cut (a fibre crossing the cut
        would be a chain wrapping the tilted cell); the periodic gel is the contact mapping's,
        ``snapshot_to_network(snap, periodic=True)``.
    brace_scale : float
        Multiplier (> 0) of every crosslink brace's stiffness at assembly (welded or elastic;
        1: the mapping's own, bit for bit). ``meta`` keeps each bond's segment and unscaled
        brace part (``k_fibre_b``, ``k_brace_b``, by ``bond_atoms_b``), so
        :func:`.peptide_fibre_braces.with_brace_scale` rescales any part of the network exactly
        and :func:`.peptide_fibre_braces.central_force_control` removes the braces.

    Returns
    -------
    Network
        The largest connected part that has nodes on both the bottom and the top lattice row;
        positions at lattice sites (spacing 1, ``box_x = L``), every bond at rest.
        ``meta``: ``mapping="fibre"``, the parameters, ``fibre_thickness_f``, ``k_f``, ``c_f``,
        per node ``site_n`` and ``crosslink_n`` (number of fibres sharing the node), per bond
        ``kind_b`` (0 fibre segment, 1 crosslink brace, 2 both in parallel) and ``fibre_b``
        (-1 for a brace), per triplet ``fibre_t``, ``chain_nodes_f``, counts of fibres and
        crosslinks (``n_nodes_all``: nodes before the spanning part was taken).

    Raises
    ------
    InputError
        Bad parameters. NetworkError: no part spans the box, or a fibre wraps around it.
    """
    E_f, c_x = checked_parameters(periodic, E_f, crosslink, crosslink_bending, bundle, dangling)
    brace_scale = positive("brace_scale", brace_scale)
    if brace_scale != 1.0 and crosslink == "hinged":
        raise InputError("brace_scale applies to crosslinks with braces (welded, elastic), not 'hinged'")
    L = snap.size
    cut_row = int(cut_row) % L
    orient = np.roll(snap.orient_yx, -cut_row, axis=0)
    fib, ux, uy, (a, b, d, _), closed_f = fibres_of(orient)
    nf = int(fib.max()) + 1
    if nf == 0:
        raise NetworkError(f"the snapshot has no fibres (L={L}, t={snap.mcs} MCS)")
    n_f, P_f, e_f, m_lo, m_hi = _backbones(orient, fib, ux, uy, nf)
    xl, n_dropped = _crosslinks(fib, ux, uy, a, b, d, P_f, e_f, nf, L)
    ext_lo, ext_hi, ring_f = _chain_extents(m_lo, m_hi, xl, P_f, e_f, closed_f, dangling, L)
    size_f, offset_f, fibre_of, site_x, site_y = _chain_sites(ext_lo, ext_hi, P_f, e_f, L)
    node_of, sx, sy = _merge_crosslink_nodes(xl, ext_lo, ext_hi, ring_f, offset_f, site_x, site_y, L)
    N = sx.size
    r_nc = np.stack([np.mod(sx + 0.5 * sy, L), SQRT3_2 * sy], axis=1).astype(float)
    shared_n = np.bincount(node_of, minlength=N)

    # fibre segments and bending triplets along each chain, then the crosslink braces
    k_f = n_f * E_f
    c_f = n_f.astype(float) ** BUNDLE_LAWS[bundle] * E_f / 12.0
    (i_b, j_b, k_b, fibre_b), (i_t, j_t, k_t, c_t, fibre_t) = _chain_terms(
        k_f, c_f, fibre_of, node_of, ring_f, size_f, offset_f
    )
    l0_b = np.ones(i_b.size)
    kind_b = np.zeros(i_b.size, np.int64)
    if crosslink != "hinged":
        bi, bj, bk, bl = crosslink_braces(i_b, j_b, fibre_b, shared_n, r_nc, L, k_f, crosslink, c_x)
        i_b, j_b = np.r_[i_b, bi], np.r_[j_b, bj]
        k_b, l0_b = np.r_[k_b, bk], np.r_[l0_b, bl]
        kind_b = np.r_[kind_b, np.ones(bi.size, np.int64)]
        fibre_b = np.r_[fibre_b, -np.ones(bi.size, np.int64)]
    merged = merge_parallel(i_b, j_b, k_b, l0_b, kind_b, fibre_b, r_nc.shape[0])
    i_b, j_b, k_b, l0_b, kind_b, fibre_b, k_fibre_b, k_brace_b = merged
    if brace_scale != 1.0:  # at 1 the merged sum itself, as before
        k_b = scaled_k(k_fibre_b, k_brace_b, brace_scale)
    top_n, bottom_n = np.flatnonzero(sy == L - 1), np.flatnonzero(sy == 0)
    meta = dict(
        generator="peptide",
        mapping="fibre",
        lattice_size=L,
        cut_row=cut_row,
        mcs=snap.mcs,
        xi=snap.xi,
        psi_h=snap.psi_h,
        seed=snap.seed,
        coverage=snap.coverage,
        E_f=E_f,
        crosslink=crosslink,
        crosslink_bending=crosslink_bending,
        bundle=bundle,
        dangling=dangling,
        brace_scale=brace_scale,
        n_fibres=nf,
        n_crosslinks=int(xl.shape[0]),
        n_crosslinks_dropped_at_cut=n_dropped,
        fibre_thickness_f=n_f,
        k_f=k_f,
        c_f=c_f,
    )
    net = Network(
        r_nc=r_nc,
        box_x=float(L),
        i_b=i_b,
        j_b=j_b,
        k_b=k_b,
        l0_b=l0_b,
        i_t=i_t,
        j_t=j_t,
        k_t=k_t,
        c_t=c_t,
        top_n=top_n,
        bottom_n=bottom_n,
        box_lo=np.array([0.0, 0.0]),
        box_hi=np.array([float(L), SQRT3_2 * (L - 1)]),
        meta=meta,
    )
    keep = _spanning_part(net)
    if keep is None:
        raise NetworkError(
            f"no fibre cluster spans the box from bottom to top (fibre mapping, "
            f"L={L}, t={snap.mcs} MCS, xi={snap.xi:g})"
        )
    sub = net.subnetwork(keep)
    kb = keep[net.i_b] & keep[net.j_b]
    kt = keep[net.i_t] & keep[net.j_t] & keep[net.k_t]
    site_n = (np.mod(sx, L) + L * sy).astype(np.int64)
    sub_meta = {
        **meta,
        "site_n": site_n[keep],
        "crosslink_n": shared_n[keep],
        "kind_b": kind_b[kb],
        "fibre_b": fibre_b[kb],
        "k_fibre_b": k_fibre_b[kb],
        "k_brace_b": k_brace_b[kb],
        "bond_atoms_b": np.stack([sub.atom_id_n[sub.i_b], sub.atom_id_n[sub.j_b]], axis=1),
        "fibre_t": fibre_t[kt],
        "chain_nodes_f": size_f,
        "n_nodes_all": N,
    }
    from dataclasses import replace

    return replace(sub, meta=sub_meta)


def _backbones(orient, fib, ux, uy, nf):
    """Thickness, backbone and axial extent of every fibre (of :func:`fibres_of`).

    Returns
    -------
    n_f : (F,) int          thickness: the number of distinct lattice lines (layers) of the fibre
    P_f : (F, 2) int        base point (unwrapped lattice coordinates) on the backbone, the lower
                            median line
    e_f : (F, 2) int        lattice direction of the fibre's orientation
    m_lo, m_hi : (F,) int   the fibre's axial extent in chain steps ``m`` from ``P_f`` along ``e_f``
    """
    flat = orient.reshape(-1).astype(np.int64)
    sites = np.flatnonzero(fib >= 0)
    f_s = fib[sites]
    o_f = np.zeros(nf, np.int64)
    o_f[f_s] = flat[sites]
    o_s = flat[sites]
    t_s = _transverse(o_s, ux[sites], uy[sites])
    zeta_s = ux[sites] * AXIAL_D2[o_s, 0] + uy[sites] * AXIAL_D2[o_s, 1]
    # thickness: distinct lines; backbone: lower median line; base point on it
    lines = np.unique(np.stack([f_s, t_s]), axis=1)
    n_f = np.bincount(lines[0], minlength=nf)
    order = np.lexsort((t_s, f_s))
    start = np.searchsorted(f_s[order], np.arange(nf))
    count = np.bincount(f_s, minlength=nf)
    median_idx = order[start + (count - 1) // 2]
    P_f = np.stack([ux[sites][median_idx], uy[sites][median_idx]], axis=1)  # base point (f, 2)
    zeta_P = zeta_s[median_idx]
    zmin = np.full(nf, np.inf)
    zmax = np.full(nf, -np.inf)
    np.minimum.at(zmin, f_s, zeta_s)
    np.maximum.at(zmax, f_s, zeta_s)
    m_lo = np.ceil(zmin - zeta_P - 0.5).astype(np.int64)
    m_hi = np.floor(zmax - zeta_P + 0.5).astype(np.int64)
    return n_f, P_f, OFFSETS_K2[o_f], m_lo, m_hi


def _crosslinks(fib, ux, uy, a, b, d, P_f, e_f, nf, L):
    """One crosslink per pair of touching fibres, at the crossing of their backbones.

    Returns ``xl`` (X, 4) int, rows ``(fibre A, m_A, fibre B, m_B)`` (the crossing is chain step
    m_A of A and m_B of B), and the number of crosslinks dropped because the crossing lies
    beyond the cut in y. ``a, b, d``: the contacts of :func:`fibres_of` (sites, slot).
    """
    inter = (fib[a] >= 0) & (fib[b] >= 0) & (fib[a] != fib[b])
    fa, fb = fib[a[inter]], fib[b[inter]]
    pair = np.minimum(fa, fb) * nf + np.maximum(fa, fb)
    _, first = np.unique(pair, return_index=True)
    xl = []  # (fibre A, m_A, fibre B, m_B)
    n_dropped = 0
    a_x, b_x, d_x = a[inter], b[inter], d[inter]
    for q in first:
        sa, sb, dq = a_x[q], b_x[q], d_x[q]
        A, B = fib[sa], fib[sb]
        # put B's frame next to A's: u_B(sb) = u_A(sa) + e_d
        shift = np.array([ux[sa], uy[sa]]) + OFFSETS_K2[dq] - np.array([ux[sb], uy[sb]])
        mA, mB = _solve_crossing(P_f[A], e_f[A], P_f[B] + shift, e_f[B])
        y = P_f[A][1] + mA * e_f[A][1]
        if not 0 <= y <= L - 1:  # the crossing lies beyond the cut in y
            n_dropped += 1
            continue
        xl.append((A, mA, B, mB))
    return np.array(xl, np.int64).reshape(-1, 4), n_dropped


def _chain_extents(m_lo, m_hi, xl, P_f, e_f, closed_f, dangling, L):
    """Chain extents ``ext_lo, ext_hi`` (F,) int in chain steps: the fibre, extended to its
    crosslinks, clipped to the rows 0..L-1, and with ``dangling="trim"`` cut back to the
    outermost crosslinks (or boundary rows); ``ring_f`` (F,) bool: fibres along x that cover
    the whole periodic row."""
    ext_lo, ext_hi = m_lo.copy(), m_hi.copy()
    for col_f, col_m in ((0, 1), (2, 3)):
        np.minimum.at(ext_lo, xl[:, col_f], xl[:, col_m])
        np.maximum.at(ext_hi, xl[:, col_f], xl[:, col_m])
    dy = e_f[:, 1]
    y0 = P_f[:, 1]
    ext_lo = np.where(dy > 0, np.maximum(ext_lo, -y0), ext_lo)
    ext_hi = np.where(dy > 0, np.minimum(ext_hi, L - 1 - y0), ext_hi)
    if dangling == "trim":
        anchor_lo = np.full(ext_lo.size, np.iinfo(np.int64).max)
        anchor_hi = np.full(ext_lo.size, np.iinfo(np.int64).min)
        for col_f, col_m in ((0, 1), (2, 3)):
            np.minimum.at(anchor_lo, xl[:, col_f], xl[:, col_m])
            np.maximum.at(anchor_hi, xl[:, col_f], xl[:, col_m])
        # boundary rows: a chain reaching row 0 or L - 1 keeps its end there
        on_edge_lo = np.where(dy > 0, ext_lo == -y0, False)
        on_edge_hi = np.where(dy > 0, ext_hi == L - 1 - y0, False)
        flat_row = (dy == 0) & ((y0 == 0) | (y0 == L - 1))
        keep_lo = np.where(on_edge_lo | flat_row, ext_lo, anchor_lo)
        keep_hi = np.where(on_edge_hi | flat_row, ext_hi, anchor_hi)
        ext_lo, ext_hi = np.maximum(ext_lo, keep_lo), np.minimum(ext_hi, keep_hi)
    # a fibre along x that is at least as long as the box, or closes on itself, is a ring:
    # its backbone covers the whole periodic row (L nodes, the last bonded to the first)
    ring_f = (dy == 0) & (closed_f | (ext_hi - ext_lo + 1 >= L))
    ext_lo = np.where(ring_f, 0, ext_lo)
    ext_hi = np.where(ring_f, L - 1, ext_hi)
    return ext_lo, ext_hi, ring_f


def _chain_sites(ext_lo, ext_hi, P_f, e_f, L):
    """The raw chain nodes, fibre after fibre (a crosslink is still two of them).

    Returns ``size_f`` (F,) nodes per chain, ``offset_f`` (F + 1,) first raw node of each,
    ``fibre_of`` (n_raw,) and the unwrapped lattice sites ``site_x, site_y`` (n_raw,) int.
    """
    # an empty extent (a trimmed fibre with no crosslink and no boundary row: ext_lo is then
    # int64's max and ext_hi its min, whose difference would wrap around) has no node
    size_f = np.where(ext_hi >= ext_lo, ext_hi - ext_lo + 1, 0)
    if np.any(size_f > L):  # cannot happen: chains not along x are clipped to L rows
        raise NetworkError("internal error: a fibre chain is longer than the box")
    offset_f = np.r_[0, np.cumsum(size_f)]
    n_raw = int(offset_f[-1])
    fibre_of = np.repeat(np.arange(size_f.size), size_f)
    m_of = np.arange(n_raw) - offset_f[fibre_of] + ext_lo[fibre_of]
    site_x = P_f[fibre_of, 0] + m_of * e_f[fibre_of, 0]
    site_y = P_f[fibre_of, 1] + m_of * e_f[fibre_of, 1]
    return size_f, offset_f, fibre_of, site_x, site_y


def _merge_crosslink_nodes(xl, ext_lo, ext_hi, ring_f, offset_f, site_x, site_y, L):
    """Merge the two chain nodes of every crosslink (union-find over the raw nodes).

    Returns ``node_of`` (n_raw,) the node of each raw node, and the lattice sites ``sx, sy``
    (N,) int of the N nodes.
    """
    n_raw = site_x.size
    parent = np.arange(n_raw)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def raw(f, m):
        if ring_f[f]:
            m = int(np.mod(m, L))
        if not ext_lo[f] <= m <= ext_hi[f]:
            return -1
        return int(offset_f[f] + m - ext_lo[f])

    for A, mA, B, mB in xl:
        i, j = raw(A, mA), raw(B, mB)
        if i >= 0 and j >= 0:
            ri, rj = root(i), root(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([root(i) for i in range(n_raw)], np.int64)
    uniq_root, node_of = np.unique(roots, return_inverse=True)
    sx, sy = site_x[uniq_root], site_y[uniq_root]
    if not (np.array_equal(np.mod(site_x - sx[node_of], L), np.zeros(n_raw)) and np.array_equal(site_y, sy[node_of])):
        raise NetworkError("internal error: merged crosslink nodes are not at one lattice site")
    return node_of, sx, sy


def _chain_terms(k_f, c_f, fibre_of, node_of, ring_f, size_f, offset_f):
    """Fibre segments and bending triplets along every chain, a ring's closing ones included.

    Returns ``(i_b, j_b, k_b, fibre_b)`` of the segments (stiffness ``k_f`` of their fibre) and
    ``(i_t, j_t, k_t, c_t, fibre_t)`` of the triplets (bending ``c_f``).
    """
    n_raw = fibre_of.size
    nxt = np.arange(n_raw - 1)
    seg = fibre_of[nxt] == fibre_of[nxt + 1]
    i_b, j_b = node_of[nxt[seg]], node_of[nxt[seg] + 1]
    k_b = k_f[fibre_of[nxt[seg]]]
    mid = np.arange(1, n_raw - 1)
    tri = (fibre_of[mid - 1] == fibre_of[mid]) & (fibre_of[mid + 1] == fibre_of[mid])
    i_t, j_t, k_t = node_of[mid[tri] - 1], node_of[mid[tri]], node_of[mid[tri] + 1]
    c_t = c_f[fibre_of[mid[tri]]]
    rings = np.flatnonzero(ring_f & (size_f >= 3))
    first_r, last_r = offset_f[rings], offset_f[rings] + size_f[rings] - 1
    close_i, close_j = node_of[last_r], node_of[first_r]  # the bond that closes each ring
    i_b, j_b, k_b = np.r_[i_b, close_i], np.r_[j_b, close_j], np.r_[k_b, k_f[rings]]
    i_t = np.r_[i_t, node_of[last_r - 1], node_of[last_r]]
    j_t = np.r_[j_t, node_of[last_r], node_of[first_r]]
    k_t = np.r_[k_t, node_of[first_r], node_of[first_r + 1]]
    c_t = np.r_[c_t, c_f[rings], c_f[rings]]
    seg_fibre = np.r_[fibre_of[nxt[seg]], rings]
    tri_fibre = np.r_[fibre_of[mid[tri]], rings, rings]
    return (i_b, j_b, k_b, seg_fibre), (i_t, j_t, k_t, c_t, tri_fibre)


def _spanning_part(net: Network):
    """Node mask of the largest connected component with top and bottom nodes, or None."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = net.n_nodes
    g = coo_matrix((np.ones(net.n_bonds), (net.i_b, net.j_b)), shape=(n, n))
    _, label = connected_components(g, directed=False)
    both = np.intersect1d(label[net.top_n], label[net.bottom_n])
    if both.size == 0:
        return None
    sizes = np.bincount(label)
    best = both[np.argmax(sizes[both])]
    return label == best
