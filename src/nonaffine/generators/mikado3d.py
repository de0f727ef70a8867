"""A 3D Mikado network: straight rods placed at random, crosslinked where they come close.

Construction (every choice here is part of the model):

1. ``n_rods = round(rho LX LY LZ)`` rods of length ``L``: centres uniform in the box, directions
   uniform on the sphere. x and z are periodic (box lengths LX, LZ); y is free: a rod that
   leaves the slab 0 <= y <= LY is cut at the plane, and its end on the plane becomes a top or
   bottom boundary node. ``rho`` is a number density (rods per unit volume), so ``rho L^3`` is
   the dimensionless density that sets the connectivity.
2. **Capture distance** ``delta`` (default ``L / 20``): two rods are crosslinked where their
   distance of closest approach (minimum image in x and z) is below ``delta``. Rods of zero
   thickness never touch in 3D; delta plays the part of a rod diameter plus crosslinker size.
   Expected crosslinks per rod: rho times the volume in which a second rod's centre gives a
   contact, 2 L^2 delta <|sin angle|> = (pi / 2) L^2 delta for isotropic rods, so
   (pi / 2) rho L^2 delta (less for rods cut by the planes).
3. A crosslink is **one node shared by the two rods**, at the midpoint of the two closest points:
   freely hinged (no bending term couples different rods). Along each rod, consecutive nodes are
   joined by bonds (k = mu / l, rest length l = the distance) and consecutive bond pairs carry a
   bending triplet (c = kappa / lbar). Dangling rod ends beyond the last crosslink are dropped,
   except ends cut by the top or bottom plane, which are the boundary nodes.
4. Because a shared node sits up to delta / 2 off each rod's axis, rods are kinked at their
   crosslinks, and a kinked rod is not at rest under ``E_t = c (1 + cos theta)`` (no rest
   angle): with ``kappa > 0`` the generated state would not be in mechanical equilibrium, and a
   linear response about it would be a wrong number. So ``kappa > 0`` is refused (InputError)
   until a relaxation to equilibrium is in place (a damped Newton and L-BFGS both stalled on the
   ~100x stiffness contrast of short bonds between close crosslinks). The bending triplets are
   still listed (c_t = 0), so the fibre topology is in the data file.
5. ``prune`` keeps the largest connected component (by bonds).

Statistics (tested in tests/test_3d.py): the number of rods, crosslinks and mean crosslinks per
rod are stored in ``meta``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, NetworkError
from ..network import Network, minimum_image


def _segments(rng, n, box, L):
    """Random rods cut to 0 <= y <= LY: ends p0, p1 (M, 3) and flags for ends on the planes."""
    lx, ly, lz = box
    c = rng.random((n, 3)) * np.array([lx, ly, lz])
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    p0, p1 = c - 0.5 * L * u, c + 0.5 * L * u
    s0, s1 = np.zeros(n), np.ones(n)
    dy = p1[:, 1] - p0[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo, t_hi = (0.0 - p0[:, 1]) / dy, (ly - p0[:, 1]) / dy
    t_a, t_b = np.minimum(t_lo, t_hi), np.maximum(t_lo, t_hi)
    s0, s1 = np.maximum(s0, np.nan_to_num(t_a, nan=0.0)), np.minimum(s1, np.nan_to_num(t_b, nan=1.0))
    q0 = p0 + s0[:, None] * (p1 - p0)
    q1 = p0 + s1[:, None] * (p1 - p0)
    keep = (s1 - s0) * L > 1e-9 * L
    on0, on1 = s0 > 0, s1 < 1  # an end was cut by a plane
    return q0[keep], q1[keep], on0[keep], on1[keep]


def _closest(a0, a1, b0, b1):
    """Closest points of segments a and b (vectorised): parameters s, t in [0, 1] and distance."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a = np.einsum("pc,pc->p", d1, d1)
    e = np.einsum("pc,pc->p", d2, d2)
    f = np.einsum("pc,pc->p", d2, r)
    c = np.einsum("pc,pc->p", d1, r)
    b = np.einsum("pc,pc->p", d1, d2)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-14 * a * e, np.clip((b * f - c * e) / den, 0, 1), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
        t = np.clip(t, 0, 1)
    pa = a0 + s[:, None] * d1
    pb = b0 + t[:, None] * d2
    return s, t, pa, pb, np.linalg.norm(pa - pb, axis=1)


def mikado3d(box, length: float, density: float, *, mu: float = 1.0, kappa: float = 0.0,
             seed: int = 0, capture: float | None = None, prune: bool = False) -> Network:
    """A 3D Mikado network (see the module docstring).

    Parameters
    ----------
    box : (3,) float
        LX, LY, LZ (x and z periodic, y free).
    length : float
        Rod length L; must be below half of LX and of LZ (one minimum image per pair).
    density : float
        Rods per unit volume.
    mu, kappa : float
        Stretching modulus (k = mu / l) and bending rigidity (c = kappa / lbar) of the rods.
    capture : float, optional
        Capture distance delta of a crosslink (default L / 20).
    """
    lx, ly, lz = (float(v) for v in box)
    L = float(length)
    if not all(np.isfinite(v) and v > 0 for v in (lx, ly, lz, L, density)):
        raise InputError("mikado3d needs a positive box, length and density")
    if not L < 0.5 * min(lx, lz):
        raise InputError(f"rod length {L:g} must be below half the periodic box lengths "
                         f"(LX = {lx:g}, LZ = {lz:g})")
    if not (mu > 0 and kappa >= 0):
        raise InputError(f"need mu > 0 and kappa >= 0, got mu={mu}, kappa={kappa}")
    if kappa > 0:
        raise InputError("mikado3d: kappa > 0 is not supported yet: rods are kinked at their "
                         "crosslinks, so the generated state is not in equilibrium with bending")
    delta = L / 20.0 if capture is None else float(capture)
    if not 0 < delta < L:
        raise InputError(f"capture distance must be in (0, L), got {delta:g}")
    rng = np.random.default_rng(seed)
    n_rods = int(round(density * lx * ly * lz))
    p0, p1, on0, on1 = _segments(rng, n_rods, (lx, ly, lz), L)
    m = len(p0)
    from scipy.spatial import cKDTree

    mid = 0.5 * (p0 + p1)
    mid_w = mid.copy()
    mid_w[:, 0] %= lx
    mid_w[:, 2] %= lz
    tree = cKDTree(mid_w, boxsize=[lx, ly + 4 * L, lz])
    pairs = tree.query_pairs(L + delta, output_type="ndarray")
    ia, ib = pairs[:, 0], pairs[:, 1]
    shift = minimum_image(mid[ib] - mid[ia], lx, lz) - (mid[ib] - mid[ia])  # image of b near a
    s, t, pa, pb, dist = _closest(p0[ia], p1[ia], p0[ib] + shift, p1[ib] + shift)
    hit = dist < delta
    ia, ib, s, t, x_c = ia[hit], ib[hit], s[hit], t[hit], 0.5 * (pa[hit] + pb[hit])
    n_x = ia.size
    # nodes: crosslinks first, then the rod ends cut by the planes
    ends = [(r, 0.0, p0[r]) for r in np.flatnonzero(on0)] + [(r, 1.0, p1[r]) for r in np.flatnonzero(on1)]
    r_nc = np.concatenate([x_c, np.array([e[2] for e in ends]).reshape(-1, 3)])
    rod_of = np.concatenate([ia, ib, [e[0] for e in ends]]).astype(np.int64)
    s_of = np.concatenate([s, t, [e[1] for e in ends]])
    node_of = np.concatenate([np.arange(n_x), np.arange(n_x), n_x + np.arange(len(ends))]).astype(np.int64)
    order = np.lexsort((s_of, rod_of))
    rod_of, node_of = rod_of[order], node_of[order]
    same = rod_of[1:] == rod_of[:-1]
    i_b, j_b = node_of[:-1][same], node_of[1:][same]
    three = same[1:] & same[:-1]
    i_t, j_t, k_t = node_of[:-2][three], node_of[1:-1][three], node_of[2:][three]
    r_nc[:, 0] %= lx
    r_nc[:, 2] %= lz
    ok = i_b != j_b
    i_b, j_b = i_b[ok], j_b[ok]
    okt = (i_t != j_t) & (k_t != j_t)
    i_t, j_t, k_t = i_t[okt], j_t[okt], k_t[okt]
    if i_b.size == 0:
        raise NetworkError("mikado3d: no rod is crosslinked; raise the density or the capture distance")
    l_b = np.linalg.norm(minimum_image(r_nc[j_b] - r_nc[i_b], lx, lz), axis=1)
    la = np.linalg.norm(minimum_image(r_nc[i_t] - r_nc[j_t], lx, lz), axis=1)
    lb = np.linalg.norm(minimum_image(r_nc[k_t] - r_nc[j_t], lx, lz), axis=1)
    y = r_nc[:, 1]
    net = Network(
        r_nc=r_nc, box_x=lx, box_z=lz, i_b=i_b, j_b=j_b, k_b=mu / l_b, l0_b=l_b,
        i_t=i_t, j_t=j_t, k_t=k_t, c_t=kappa / (0.5 * (la + lb)),
        top_n=np.flatnonzero(y >= ly - 1e-9 * ly), bottom_n=np.flatnonzero(y <= 1e-9 * ly),
        box_lo=np.zeros(3), box_hi=np.array([lx, ly, lz]),
        meta=dict(generator="mikado3d", box=[lx, ly, lz], length=L, density=float(density),
                  mu=mu, kappa=kappa, seed=seed, capture=delta, prune=prune, n_rods=m,
                  n_crosslinks=int(n_x), crosslinks_per_rod=2.0 * n_x / max(m, 1)),
    )
    used = np.zeros(net.n_nodes, bool)
    used[net.i_b] = used[net.j_b] = True
    net = net.subnetwork(used)  # ends cut by a plane that no crosslink reaches
    if prune:
        net = net.largest_component()
    return net
