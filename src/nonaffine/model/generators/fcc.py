"""The diluted FCC lattice: the 3D fibre model of Broedersz, Mao, Lubensky and MacKintosh
(Nat. Phys. 2011).

Nodes sit on a face-centred cubic lattice with nearest-neighbour spacing 1: the integer points
(i, j, k) with i + j + k even, scaled by 1/sqrt(2), for i < 2 nx, j < ny, k < 2 nz. So ``nx``
and ``nz`` count conventional cubic cells along the periodic x and z (box lengths
``sqrt(2) nx`` and ``sqrt(2) nz``), and ``ny`` counts the (010) atomic layers along the free y
(spacing 1/sqrt(2)); N = 2 nx ny nz. Every node has 12 nearest neighbours along 6 line
directions, (1, +-1, 0), (1, 0, +-1), (0, 1, +-1): straight lines of bonds along them are the
fibres. Each bond is kept with probability ``p``; fibres have stretching modulus ``mu``
(k = mu / l0) and bending rigidity ``kappa`` (c = kappa / l0, one triplet per pair of consecutive
collinear bonds that both survive). The top and bottom layers (largest and smallest y) are the
boundary; with ``intact_boundary`` their in-layer bonds (directions (1, 0, +-1)) are never
removed, so that they act as shear plates. ``prune`` keeps the largest connected component.

With ``periodic=True`` y is periodic too (box ``sqrt(2) nx`` x ``ny / sqrt(2)`` x ``sqrt(2) nz``,
tilt 0; ``ny`` even so that the parity i + j + k matches across y, and at least 4 so that no
two bonds join the same pair of nodes): the bulk protocol's network (docs/conventions.md "Bulk
protocol"), without boundary sets. The periodicity is data: each axis has its grid period and
whether it wraps, and one rule makes the bonds of every axis.

The perfect lattice (p = 1) is stress-free and every node is a centre of inversion, so under the
boundary shear drive its response is affine: G'(w -> 0) = G_aff = k / sqrt(2) and Gamma = 0.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ..network import Network

SPACING = 1.0 / np.sqrt(2.0)  # grid unit: nearest neighbours are (1, 1, 0) grid units apart
DIRECTIONS = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]])


def _lattice(nx: int, ny: int, nz: int, periodic_y: bool = False):
    """Grid points (M, 3) int, and for each bond its ends (B, 2) and direction index (B,).

    x and z wrap (grid periods 2 nx, 2 nz), y wraps when ``periodic_y`` (period ny)."""
    size = np.array([2 * nx, ny, 2 * nz])
    wraps = np.array([True, bool(periodic_y), True])
    i, j, k = np.meshgrid(np.arange(2 * nx), np.arange(ny), np.arange(2 * nz), indexing="ij")
    g = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)
    g = g[(g.sum(axis=1) % 2) == 0]
    g = g[np.lexsort((g[:, 0], g[:, 2], g[:, 1]))]  # node order: by layer y, then z, then x
    index = -np.ones((2 * nx, ny, 2 * nz), np.int64)
    index[g[:, 0], g[:, 1], g[:, 2]] = np.arange(len(g))
    ends, direction = [], []
    for d, e in enumerate(DIRECTIONS):
        t = g + e
        ok = np.all(wraps | ((t >= 0) & (t < size)), axis=1)  # inside along every free axis
        t = t[ok] % size
        ends.append(np.stack([np.flatnonzero(ok), index[t[:, 0], t[:, 1], t[:, 2]]], axis=1))
        direction.append(np.full(int(ok.sum()), d))
    return g, np.concatenate(ends), np.concatenate(direction)


def _collinear_pairs(n: int, ends_b2: np.ndarray, dir_b: np.ndarray):
    """Pairs of bonds (into, out of) a node along the same direction: the bending triplets."""
    b_in = -np.ones((n, len(DIRECTIONS)), int)
    b_out = -np.ones((n, len(DIRECTIONS)), int)
    b = np.arange(len(dir_b))
    b_out[ends_b2[:, 0], dir_b] = b
    b_in[ends_b2[:, 1], dir_b] = b
    centre, d = np.nonzero((b_in >= 0) & (b_out >= 0))
    return centre, b_in[centre, d], b_out[centre, d]


def diluted_fcc(
    nx: int,
    ny: int,
    nz: int,
    p: float = 1.0,
    *,
    mu: float = 1.0,
    kappa: float = 0.0,
    seed: int = 0,
    prune: bool = False,
    intact_boundary: bool = False,
    periodic: bool = False,
) -> Network:
    """A diluted FCC network (see the module docstring). Lengths in nearest-neighbour spacings.

    Parameters
    ----------
    nx, nz : int >= 2
        Conventional cubic cells along the periodic x and z.
    ny : int >= 2
        Atomic (010) layers along the free y (``periodic``: along the periodic y, even, >= 4).
    p : float in (0, 1]
        Probability that a bond is kept.
    mu, kappa : float
        Stretching modulus (k = mu / l0, l0 = 1) and bending rigidity (c = kappa / l0).
    periodic : bool
        Periodic in y too (``box_y = ny / sqrt(2)``), without boundary sets.
    """
    for name, v, lo in (("nx", nx, 2), ("ny", ny, 2), ("nz", nz, 2)):
        if int(v) != v or v < lo:
            raise InputError(f"fcc lattice needs {name} >= {lo} (an integer), got {name}={v}")
    if not 0.0 < p <= 1.0:
        raise InputError(f"bond probability p must be in (0, 1], got {p}")
    if periodic and (ny % 2 or ny < 4):
        raise InputError(f"a periodic fcc lattice needs an even number of layers ny >= 4, got {ny}")
    if periodic and intact_boundary:
        raise InputError("intact_boundary means nothing for a periodic lattice (it has no top and bottom layers)")
    if not (mu > 0 and kappa >= 0):
        raise InputError(f"need mu > 0 and kappa >= 0, got mu={mu}, kappa={kappa}")
    rng = np.random.default_rng(seed)
    g, ends, dir_b = _lattice(int(nx), int(ny), int(nz), periodic)
    n = len(g)
    keep = rng.random(len(dir_b)) < p
    layer = g[:, 1]
    if intact_boundary:  # the top and bottom layers stay whole in-layer fibres (shear plates)
        lb = layer[ends[:, 0]]
        keep |= (DIRECTIONS[dir_b, 1] == 0) & ((lb == 0) | (lb == ny - 1))
    ends, dir_b = ends[keep], dir_b[keep]
    centre, b_in, b_out = _collinear_pairs(n, ends, dir_b)
    lx, lz = 2 * nx * SPACING, 2 * nz * SPACING
    net = Network(
        r_nc=g * SPACING,
        box_x=lx,
        box_z=lz,
        i_b=ends[:, 0],
        j_b=ends[:, 1],
        k_b=np.full(len(ends), float(mu)),
        l0_b=np.ones(len(ends)),
        i_t=ends[b_in, 0],
        j_t=centre,
        k_t=ends[b_out, 1],
        c_t=np.full(centre.size, float(kappa)),
        top_n=np.zeros(0, int) if periodic else np.flatnonzero(layer == ny - 1),
        bottom_n=np.zeros(0, int) if periodic else np.flatnonzero(layer == 0),
        box_lo=np.zeros(3),
        box_hi=np.array([lx, (ny if periodic else ny - 1) * SPACING, lz]),
        box_y=ny * SPACING if periodic else None,
        meta=dict(
            generator="fcc",
            nx=int(nx),
            ny=int(ny),
            nz=int(nz),
            p=p,
            mu=mu,
            kappa=kappa,
            seed=seed,
            prune=prune,
            intact_boundary=intact_boundary,
            **(dict(periodic=True) if periodic else {}),
        ),
    )
    return net.largest_component() if prune else net
