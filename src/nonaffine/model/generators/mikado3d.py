"""A 3D Mikado network: straight rods placed at random, crosslinked where they come close.

Construction (every choice here is part of the model):

1. ``n_rods = round(rho LX LY LZ)`` rods of length ``L``: centres uniform in the box, directions
   uniform on the sphere. x and z are periodic (box lengths LX, LZ); y is free: a rod that
   leaves the slab 0 <= y <= LY is cut at the plane, and its end on the plane becomes a top or
   bottom boundary node. ``rho`` is a number density (rods per unit volume), so ``rho L^3`` is
   the dimensionless density that sets the connectivity.
2. **Capture distance** ``delta`` (default ``L / 20``; ``capture``): two rods are crosslinked
   wherever their segments (inside the slab, minimum image in x and z) come closer than
   ``delta``: every such close approach is a crosslink, none is dropped (``meta``
   ``n_contacts == n_crosslinks``, ``dropped_contacts == 0``; tests/test_3d.py counts the pairs
   by brute force). Rods of zero thickness never touch in 3D; delta plays the part of a rod
   diameter plus crosslinker size. Expected crosslinks per rod: rho times the volume in which a
   second rod's centre gives a contact, 2 L^2 delta <|sin angle|> = (pi / 2) L^2 delta for
   isotropic rods, so (pi / 2) rho L^2 delta, plus end caps (order delta / L), less for rods cut
   by the planes (measured 1.03 of it at box 8^3, L = 3, delta = 0.15, rho = 1).
3. **Projection, so that every rod stays straight.** A crosslink node shared by two rods that
   pass each other at a distance would kink both, and a kinked rod is not at rest under
   ``E_t = c (1 + cos theta)`` (no rest angle; a rest angle of one triplet would not do either:
   a triplet with theta0 < pi has no linear stiffness against bending out of its plane, so
   every slightly kinked rod would lose half its bending rigidity). So the rods are moved, as
   straight lines, the least they need to intersect at the contacts whose closest points lie
   inside both rods (``|sin angle| > 0.1``): Gauss-Newton with minimum-norm steps on the rods'
   centres and directions (the direction weighted by L / 2, so the norm is that of a rod-end
   displacement) for the signed distances of the contacting line pairs, to below 1e-12 L;
   rods move by up to about 2 to 5 delta (``meta`` ``projection_max_move``: 0.20, 0.37, 0.71
   at delta = 0.15, rho = 1, 2, 3, box 8^3, L = 3, seed 3). Three rods that contact each other
   pairwise cannot all stay straight and intersect pairwise unless coplanar or concurrent (the
   projection is singular there), so while the contact graph has a triangle its contact of
   largest distance is left out of the projection (``meta`` ``triangle_contacts``: 41 of 557
   at rho = 1, 399 of 2469 at rho = 2) and crosslinked by a bond (4).
4. **Crosslinks.** A projected contact is **one node shared by the two rods, on both rods'
   axes** (to round-off): freely hinged (no bending term couples different rods) and
   isotropic (three constraints) (``n_node_crosslinks``). Every other contact (closing a
   triangle, at a rod end or a plane, near-parallel, or moved off a rod by the projection;
   ``n_bond_crosslinks``) is a **crosslink bond** between the closest points of the two moved
   rod segments, each a node on its rod's axis, with rest length their distance (below about
   delta plus the projection's move) and stiffness ``mu / delta`` (a rod piece of length
   delta): freely hinged too, but one constraint, not three (the rods may slide past each other
   at linear order). Where the projection made such a pair meet (distance < 1e-9 L, as three
   concurrent rods) the two nodes are one (``n_met_crosslinks``). Along a rod, a node closer
   than ``MERGE delta`` (0.1 delta) to the previous one is not on the rod's chain (short bonds
   would make the bending stiff, kappa / l^3, and its round-off large) but joined to it by a
   crosslink bond (``n_close_bonds``); a crosslink-bond node that close to another node of its
   rod is that node (the bond then starts there; nothing kinks). Along each rod, consecutive
   nodes are joined by bonds
   (k = mu / l, rest length l = the distance) and consecutive bond pairs carry a bending
   triplet (c = kappa / lbar, lbar the mean length of the two bonds). Every bond is at its rest
   length and every triplet straight, so the generated network is at mechanical equilibrium
   (largest force 1e-11 to 5e-9 at kappa = 1, the round-off of kappa / l^3 on the shortest
   segments; tests/test_3d.py) for any kappa, and its Hessian needs no relaxation. Dangling
   rod ends beyond the last crosslink are dropped, except ends cut by the top or bottom
   plane, which are the boundary nodes. A guard checks that every rod is straight
   (1 + cos theta < 1e-10) and raises NetworkError otherwise, as it does when two nodes joined
   by a bond coincide (1e-9 L); another seed then works.
5. ``periodic``: y is periodic too (box LX x LY x LZ, tilt 0, the bulk protocol's network,
   docs/conventions.md "Bulk protocol"): no rod is cut, so there are no boundary nodes and
   every dangling end is dropped; every minimum image is that of the fully periodic cell.
6. ``prune`` keeps the largest connected component (by bonds). Rigidity: with kappa = 0 the
   rods are chains of freely jointed straight bonds, and every node of a straight chain
   moves perpendicular to it at no linear cost, so these networks are floppy at any density
   (about half of the dof). With kappa > 0 rods are stiff and the ~10/3 crosslinks per rod of
   freely hinged rigid rods is the counting threshold (5 rigid-body motions per rod, 3
   constraints per node crosslink, 1 per bond crosslink); dangling rods and pieces held by
   one crosslink stay floppy, which :func:`nonaffine.physics.rigidity.rigid_part` removes.

Statistics (tested in tests/test_3d.py): the number of rods, contacts, crosslinks of each kind,
mean crosslinks per rod and the largest rod displacement of the projection are stored in
``meta`` (``dropped_triangle_contacts`` stays, always 0, for older readers).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...errors import InputError, NetworkError
from ..network import Network, minimum_image

MERGE = 0.1
"""Along a rod, a node closer than MERGE * delta to the previous one joins it by a bond instead."""

SIN_MIN = 0.1
"""Pairs with |sin angle| below this are not crosslinked (closest points ill-conditioned)."""


def _in_slab(c, u, L, slab):
    """The parameter range [tau_lo, tau_hi] of rods c + tau u, |tau| <= L / 2, inside
    0 <= y <= ``slab`` (None: y periodic, the whole rod)."""
    h = 0.5 * L
    if slab is None:
        return np.full(len(c), -h), np.full(len(c), h)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (0.0 - c[:, 1]) / u[:, 1], (slab - c[:, 1]) / u[:, 1]
    lo = np.nan_to_num(np.minimum(t0, t1), nan=-np.inf)
    hi = np.nan_to_num(np.maximum(t0, t1), nan=np.inf)
    return np.maximum(-h, lo), np.minimum(h, hi)


def _rods(rng, n, box, L, periodic=False):
    """Random rods: centres c (n, 3), unit directions u (n, 3), and the parameter range
    [tau_lo, tau_hi] (distance from the centre along u) inside 0 <= y <= LY (``periodic``: the
    whole rod), with flags for the ends cut by a plane; rods that miss the slab are dropped."""
    slab = None if periodic else float(box[1])
    c = rng.random((n, 3)) * np.asarray(box, float)
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    h = 0.5 * L
    tau_lo, tau_hi = _in_slab(c, u, L, slab)
    keep = tau_hi - tau_lo > 1e-9 * L
    return c[keep], u[keep], tau_lo[keep] > -h, tau_hi[keep] < h, tau_lo[keep], tau_hi[keep]


def _line_closest(ca, ua, cb, ub):
    """Closest points of lines c + tau u (vectorised, unit u not needed): tau_a, tau_b,
    the points and the signed distance along w = u_a x u_b."""
    d = cb - ca
    a = np.einsum("pc,pc->p", ua, ua)
    e = np.einsum("pc,pc->p", ub, ub)
    b = np.einsum("pc,pc->p", ua, ub)
    p = np.einsum("pc,pc->p", ua, d)
    q = np.einsum("pc,pc->p", ub, d)
    den = a * e - b * b
    ta = (p * e - b * q) / den
    tb = (b * p - a * q) / den
    w = np.cross(ua, ub)
    g = np.einsum("pc,pc->p", d, w) / np.linalg.norm(w, axis=1)
    return ta, tb, ca + ta[:, None] * ua, cb + tb[:, None] * ub, g


def _segment_closest(p1, d1, p2, d2):
    """Closest points of segments p1 + s d1 and p2 + t d2, s, t in [0, 1] (vectorised over pairs;
    Ericson, Real-Time Collision Detection, 5.1.9): s, t and the distance."""
    r = p1 - p2
    a = np.einsum("pc,pc->p", d1, d1)
    e = np.einsum("pc,pc->p", d2, d2)
    f = np.einsum("pc,pc->p", d2, r)
    c = np.einsum("pc,pc->p", d1, r)
    b = np.einsum("pc,pc->p", d1, d2)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-14 * a * e, np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        lo, hi = t < 0, t > 1
        t = np.clip(t, 0.0, 1.0)
        s = np.where(lo, np.clip(-c / a, 0.0, 1.0), np.where(hi, np.clip((b - c) / a, 0.0, 1.0), s))
    dist = np.linalg.norm(p1 + s[:, None] * d1 - p2 - t[:, None] * d2, axis=1)
    return s, t, dist


def _without_triangles(ia, ib, dist, m):
    """Mask of the contacts kept when, while any three rods contact each other pairwise, the
    contact of that triangle with the largest distance is dropped."""
    keep = np.ones(ia.size, bool)
    while True:
        A = sp.coo_matrix((np.ones(keep.sum()), (ia[keep], ib[keep])), shape=(m, m)).tocsr()
        A = A + A.T
        T = (A @ A).multiply(A).tocsr()  # T[a, b] > 0: the contact a-b closes a triangle
        in_tri = np.flatnonzero(keep & (np.asarray(T[ia, ib]).ravel() > 0))
        if in_tri.size == 0:
            return keep
        keep[in_tri[np.argmax(dist[in_tri])]] = False


def _project(c, u, ia, ib, shift, L, *, tol=1e-12, max_iter=50):
    """Move the rods (straight) the least so that every contact pair (ia, ib) intersects.

    Unknowns per rod: centre c and q = (L / 2) u (u not normalised during; the signed line
    distance g = (c_b + s - c_a) . w / |w|, w = u_a x u_b, does not depend on |u|).
    Returns the moved c, unit u, and the largest |g| reached.
    """
    m, n_x = len(c), len(ia)
    c, u = c.copy(), u.copy()
    rows = np.repeat(np.arange(n_x), 12)
    cols = np.concatenate([6 * ia[:, None] + np.arange(6), 6 * ib[:, None] + np.arange(6)], axis=1).reshape(-1)
    for _ in range(max_iter):
        ua, ub = u[ia], u[ib]
        d = c[ib] + shift - c[ia]
        w = np.cross(ua, ub)
        nw = np.linalg.norm(w, axis=1)
        g = np.einsum("pc,pc->p", d, w) / nw
        if np.max(np.abs(g), initial=0.0) < tol * L:
            break
        n_hat = w / nw[:, None]
        dga = np.cross(ub, d) / nw[:, None] - g[:, None] * np.cross(ub, w) / nw[:, None] ** 2
        dgb = np.cross(d, ua) / nw[:, None] - g[:, None] * np.cross(w, ua) / nw[:, None] ** 2
        vals = np.concatenate([-n_hat, dga * (2.0 / L), n_hat, dgb * (2.0 / L)], axis=1).reshape(-1)
        J = sp.csr_matrix((vals, (rows, cols.reshape(-1))), shape=(n_x, 6 * m))
        y = sp.linalg.spsolve((J @ J.T).tocsc(), g)
        step = -(J.T @ y).reshape(m, 6)
        c += step[:, :3]
        u += step[:, 3:] * (2.0 / L)  # q = (L / 2) u
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    else:
        raise NetworkError(
            f"mikado3d: projecting the rods onto their contacts did not converge "
            f"(max line distance {np.max(np.abs(g)):.1e})"
        )
    return c, u, float(np.max(np.abs(g), initial=0.0))


def mikado3d(
    box,
    length: float,
    density: float,
    *,
    mu: float = 1.0,
    kappa: float = 0.0,
    seed: int = 0,
    capture: float | None = None,
    prune: bool = False,
    periodic: bool = False,
) -> Network:
    """A 3D Mikado network (see the module docstring), at mechanical equilibrium for any kappa.

    Parameters
    ----------
    box : (3,) float
        LX, LY, LZ (x and z periodic, y free), length units.
    length : float
        Rod length L; must be below half of LX and of LZ (one minimum image per pair).
    density : float
        Rods per unit volume.
    mu, kappa : float
        Stretching modulus (k = mu / l) and bending rigidity (c = kappa / lbar) of the rods.
    seed : int
        Seed of numpy's default_rng.
    capture : float, optional
        Capture distance delta of a crosslink (default L / 20), 0 < delta < L.
    prune : bool
        Keep only the largest connected component.
    periodic : bool
        Periodic in y too (``box_y = LY``, tilt 0): no rod is cut, no boundary sets, and L
        must be below half of LY as well.

    Returns
    -------
    Network
        Positions (N, 3), wrapped into [0, LX) x [0, LY] x [0, LZ).
    """
    lx, ly, lz = (float(v) for v in box)
    L = float(length)
    if not all(np.isfinite(v) and v > 0 for v in (lx, ly, lz, L, density)):
        raise InputError("mikado3d needs a positive box, length and density")
    if not L < 0.5 * min(lx, lz, ly if periodic else lx):
        raise InputError(f"rod length {L:g} must be below half the periodic box lengths ({lx:g}, {ly:g}, {lz:g})")
    slab = None if periodic else ly  # y free: the rods are cut at 0 and LY
    box_y = ly if periodic else None

    def mi(d):
        return minimum_image(d, lx, lz, box_y)

    if not (mu > 0 and kappa >= 0 and np.isfinite(kappa)):
        raise InputError(f"need mu > 0 and kappa >= 0, got mu={mu}, kappa={kappa}")
    delta = L / 20.0 if capture is None else float(capture)
    if not 0 < delta < L:
        raise InputError(f"capture distance must be in (0, L), got {delta:g}")
    rng = np.random.default_rng(seed)
    n_rods = int(round(density * lx * ly * lz))
    c, u, cut_lo, cut_hi, tau_lo, tau_hi = _rods(rng, n_rods, (lx, ly, lz), L, periodic)
    m = len(c)
    from scipy.spatial import cKDTree

    cw = c.copy()
    cw[:, 0] %= lx
    cw[:, 2] %= lz
    tree = cKDTree(cw, boxsize=[lx, ly if periodic else ly + 4 * L, lz])
    pairs = tree.query_pairs(L + delta, output_type="ndarray").reshape(-1, 2)
    ia, ib = pairs[:, 0], pairs[:, 1]
    shift = mi(c[ib] - c[ia]) - (c[ib] - c[ia])  # image of b near a
    # every close approach: the distance of the two rod segments (inside the slab) below delta
    sa, sb, dist = _segment_closest(
        c[ia] + tau_lo[ia, None] * u[ia],
        (tau_hi - tau_lo)[ia, None] * u[ia],
        c[ib] + shift + tau_lo[ib, None] * u[ib],
        (tau_hi - tau_lo)[ib, None] * u[ib],
    )
    hit = dist < delta
    ia, ib, shift = ia[hit], ib[hit], shift[hit]
    sin = np.linalg.norm(np.cross(u[ia], u[ib]), axis=1)
    ta, tb, _, _, g = _line_closest(c[ia], u[ia], c[ib] + shift, u[ib])
    # projected to a shared node: the closest points of the lines inside both rods, not near-parallel
    line = (sin > SIN_MIN) & (ta > tau_lo[ia]) & (ta < tau_hi[ia]) & (tb > tau_lo[ib]) & (tb < tau_hi[ib])
    n_contacts = int(ia.size)
    n_ends = int((~line).sum())  # end caps and near-parallel pairs: crosslink bonds
    keep = line.copy()
    keep[line] = _without_triangles(ia[line], ib[line], np.abs(g[line]), m)
    n_triangle = int(line.sum() - keep.sum())
    ia_d, ib_d, shift_d = ia[~keep], ib[~keep], shift[~keep]  # become crosslink bonds (step 4)
    ia, ib, shift = ia[keep], ib[keep], shift[keep]
    if ia.size == 0:
        raise NetworkError("mikado3d: no rod is crosslinked; raise the density or the capture distance")
    c1, u1, g_max = _project(c, u, ia, ib, shift, L)
    moved = float(np.max(np.linalg.norm(c1 - c, axis=1)[:, None] + 0.5 * L * np.linalg.norm(u1 - u, axis=1)[:, None]))
    lo1, hi1 = _in_slab(c1, u1, L, slab)  # the moved rods in the slab
    pad = 1e-6 * L
    ta, tb, pa, pb, _ = _line_closest(c1[ia], u1[ia], c1[ib] + shift, u1[ib])
    inside = (ta > lo1[ia] + pad) & (ta < hi1[ia] - pad) & (tb > lo1[ib] + pad) & (tb < hi1[ib] - pad)
    n_x = int(inside.sum())
    x_c = 0.5 * (pa + pb)[inside]
    # the other contacts (triangle-closing, or moved off the rods by the projection): a node on each
    # rod's axis at its closest point (kept on the rod), joined by a crosslink bond
    ia_d = np.concatenate([ia_d, ia[~inside]])
    ib_d = np.concatenate([ib_d, ib[~inside]])
    shift_d = np.concatenate([shift_d, shift[~inside]])
    ia, ib, ta, tb = ia[inside], ib[inside], ta[inside], tb[inside]
    lo_a, w_a, lo_b, w_b = (
        lo1[ia_d] + pad,
        hi1[ia_d] - lo1[ia_d] - 2 * pad,
        lo1[ib_d] + pad,
        hi1[ib_d] - lo1[ib_d] - 2 * pad,
    )
    sa, sb, _ = _segment_closest(
        c1[ia_d] + lo_a[:, None] * u1[ia_d],
        w_a[:, None] * u1[ia_d],
        c1[ib_d] + shift_d + lo_b[:, None] * u1[ib_d],
        w_b[:, None] * u1[ib_d],
    )
    ta_d, tb_d = lo_a + sa * w_a, lo_b + sb * w_b
    pa_d = c1[ia_d] + ta_d[:, None] * u1[ia_d]
    pb_d = c1[ib_d] + shift_d + tb_d[:, None] * u1[ib_d]
    n_bx = ia_d.size
    x_c = np.concatenate([x_c, pa_d, pb_d])
    # the plane-cut ends, on the moved rods: y = 0 or LY along c1 + tau u1
    end_rod, end_tau = [], []
    for flags, sign in ((cut_lo, -1.0), (cut_hi, 1.0)):
        r = np.flatnonzero(flags)
        plane = np.where(sign * u1[r, 1] > 0, ly, 0.0)  # the end at -u or +u: the plane it meets
        end_rod.append(r)
        end_tau.append((plane - c1[r, 1]) / u1[r, 1])
    end_rod, end_tau = np.concatenate(end_rod), np.concatenate(end_tau)
    reach = np.abs(end_tau) <= 0.5 * L  # a moved rod nearly parallel to a plane may not reach it
    end_rod, end_tau = end_rod[reach], end_tau[reach]
    r_ends = c1[end_rod] + end_tau[:, None] * u1[end_rod]
    r_ends[:, 1] = np.where(r_ends[:, 1] > 0.5 * ly, ly, 0.0)  # exactly on the plane
    r_nc = np.concatenate([x_c, r_ends])
    n_xn = len(x_c)
    i_x = list(n_x + np.arange(n_bx))  # crosslink bonds
    j_x = list(n_x + n_bx + np.arange(n_bx))
    rod_of = np.concatenate([ia, ib, ia_d, ib_d, end_rod]).astype(np.int64)
    s_of = np.concatenate([ta, tb, ta_d, tb_d, end_tau])
    node_of = np.concatenate(
        [np.arange(n_x), np.arange(n_x), n_x + np.arange(2 * n_bx), n_xn + np.arange(end_rod.size)]
    ).astype(np.int64)
    order = np.lexsort((s_of, rod_of))
    rod_of, node_of, s_of = rod_of[order], node_of[order], s_of[order]
    # along each rod, a node closer than MERGE delta to the previous one is left off this rod's
    # chain (short bonds would make the bending stiff and ill-conditioned) and joined to it by a
    # crosslink bond instead
    keep = np.ones(rod_of.size, bool)
    remap = np.arange(len(r_nc))
    bond_node = lambda q: n_x <= q < n_x + 2 * n_bx  # noqa: E731  (on one rod only)
    n_close = 0
    for e in range(1, rod_of.size):
        prev = e - 1
        while prev >= 0 and not keep[prev]:
            prev -= 1
        if prev >= 0 and rod_of[prev] == rod_of[e] and s_of[e] - s_of[prev] < MERGE * delta:
            if bond_node(node_of[e]):  # its crosslink bond starts from the previous node instead
                keep[e] = False
                remap[node_of[e]] = node_of[prev]
            elif bond_node(node_of[prev]):
                keep[prev] = False
                remap[node_of[prev]] = node_of[e]
            else:
                keep[e] = False
                n_close += 1
                i_x.append(node_of[prev])
                j_x.append(node_of[e])
    for _ in range(rod_of.size):  # follow the remapping to its end
        nxt = remap[remap]
        if np.array_equal(nxt, remap):
            break
        remap = nxt
    i_x, j_x = remap[np.asarray(i_x, np.int64)], remap[np.asarray(j_x, np.int64)]
    rod_of, node_of = rod_of[keep], node_of[keep]
    same = rod_of[1:] == rod_of[:-1]
    i_b, j_b = node_of[:-1][same], node_of[1:][same]
    n_rod_bonds = i_b.size
    i_b, j_b = np.concatenate([i_b, i_x]), np.concatenate([j_b, j_x])
    three = same[1:] & same[:-1]
    i_t, j_t, k_t = node_of[:-2][three], node_of[1:-1][three], node_of[2:][three]
    r_nc[:, 0] %= lx
    r_nc[:, 2] %= lz
    if periodic:
        r_nc[:, 1] %= ly
    # crosslink bonds between points that coincide (rods the projection made meet there, as
    # three concurrent rods): one node
    l_b = np.linalg.norm(mi(r_nc[j_b] - r_nc[i_b]), axis=1)
    zero = np.flatnonzero((np.arange(i_b.size) >= n_rod_bonds) & (l_b < 1e-9 * L))
    n_met = int(zero.size)
    if n_met:
        from scipy.sparse.csgraph import connected_components

        nn = len(r_nc)
        A = sp.coo_matrix((np.ones(n_met), (i_b[zero], j_b[zero])), shape=(nn, nn))
        lab = connected_components(A, directed=False)[1]
        rep = np.full(nn, nn)
        np.minimum.at(rep, lab, np.arange(nn))
        rep = rep[lab]
        i_b, j_b, i_t, j_t, k_t = rep[i_b], rep[j_b], rep[i_t], rep[j_t], rep[k_t]
    loop = i_b == j_b
    n_rod_bonds -= int(loop[:n_rod_bonds].sum())
    i_b, j_b = i_b[~loop], j_b[~loop]
    lo_b, hi_b = np.minimum(i_b, j_b), np.maximum(i_b, j_b)
    _, first = np.unique(lo_b * len(r_nc) + hi_b, return_index=True)  # one bond per node pair
    first.sort()
    n_rod_bonds = int(np.sum(first < n_rod_bonds))
    i_b, j_b = i_b[first], j_b[first]
    l_b = np.linalg.norm(mi(r_nc[j_b] - r_nc[i_b]), axis=1)
    k_b = mu / l_b
    k_b[n_rod_bonds:] = mu / delta  # a crosslink bond: the stiffness of a rod piece of length delta
    if l_b.min() < 1e-9 * L:
        raise NetworkError("mikado3d: two crosslinks coincide; use another seed")
    la = np.linalg.norm(mi(r_nc[i_t] - r_nc[j_t]), axis=1)
    lb = np.linalg.norm(mi(r_nc[k_t] - r_nc[j_t]), axis=1)
    if i_t.size:  # every rod straight: the guard of the equilibrium (module docstring, 3-4)
        cos = np.einsum("pc,pc->p", mi(r_nc[i_t] - r_nc[j_t]), mi(r_nc[k_t] - r_nc[j_t])) / (la * lb)
        if np.max(1 + cos) > 1e-10:
            raise NetworkError(
                f"mikado3d: a rod is kinked after the projection (1 + cos theta = "
                f"{np.max(1 + cos):.1e}); use another seed"
            )
    y = r_nc[:, 1]
    net = Network(
        r_nc=r_nc,
        box_x=lx,
        box_z=lz,
        i_b=i_b,
        j_b=j_b,
        k_b=k_b,
        l0_b=l_b,
        i_t=i_t,
        j_t=j_t,
        k_t=k_t,
        c_t=kappa / (0.5 * (la + lb)),
        top_n=np.zeros(0, int) if periodic else np.flatnonzero(y >= ly - 1e-9 * ly),
        bottom_n=np.zeros(0, int) if periodic else np.flatnonzero(y <= 1e-9 * ly),
        box_y=box_y,
        box_lo=np.zeros(3),
        box_hi=np.array([lx, ly, lz]),
        meta=dict(
            generator="mikado3d",
            box=[lx, ly, lz],
            length=L,
            density=float(density),
            mu=mu,
            kappa=kappa,
            seed=seed,
            capture=delta,
            prune=prune,
            **(dict(periodic=True) if periodic else {}),
            n_rods=m,
            n_contacts=n_contacts,
            n_crosslinks=int(n_x + n_bx),
            crosslinks_per_rod=2.0 * (n_x + n_bx) / max(m, 1),
            n_node_crosslinks=n_x,
            n_bond_crosslinks=n_bx - n_met,
            n_met_crosslinks=n_met,
            n_close_bonds=n_close,
            triangle_contacts=n_triangle,
            end_contacts=n_ends,
            dropped_contacts=n_contacts - int(n_x + n_bx),
            projection_max_move=moved,
            projection_residual=g_max,
            dropped_triangle_contacts=0,
        ),
    )
    used = np.zeros(net.n_nodes, bool)
    used[net.i_b] = used[net.j_b] = True
    net = net.subnetwork(used)  # ends cut by a plane that no crosslink reaches
    if prune:
        net = net.largest_component()
    return net
