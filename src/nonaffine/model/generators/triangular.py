"""The diluted triangular lattice of Broedersz, Mao, Lubensky and MacKintosh (Nat. Phys. 2011).

Nodes sit on a triangular lattice of spacing 1 with ``nx`` nodes per row and ``ny`` rows; x is
periodic (box length ``nx``), y is free. Straight lines of bonds along the three lattice
directions are fibres. Each bond is kept with probability ``p``; fibres have stretching modulus
``mu`` (k = mu / l0) and bending rigidity ``kappa`` (c = kappa / l0, one triplet per pair of
consecutive collinear bonds that both survive). Optionally one random bond is removed from every
fibre before dilution, so that no fibre spans the box, and the network is pruned to its largest
connected component. The top and bottom rows are the boundary; with ``intact_boundary`` their
horizontal bonds are never removed, so that they act as shear plates and no single boundary node
hangs on a floppy bond (cut_fibres still cuts them once).

With ``phantom=True`` the lattice is phantomised before any bond is cut or diluted: at every
node where three whole fibres cross (every node of a periodic lattice; interior nodes of a strip),
one of the three, chosen uniformly at random, is detached: its two bonds there are moved to a
new node at the same position, which carries that fibre's bending triplet and nothing else (the
fibre passes through the crossing without a crosslink), so the crosslinks have 4 bonds (z = 4)
and the phantom points 2. This is the phantom triangular network as the Broedersz / Sharma /
MacKintosh papers describe it (docs/prestrain.md, "Phantom lattices" says what was and was not
checked against their Methods). :func:`connectivity` counts z both ways.

With ``periodic=True`` the lattice is periodic in y too (box ``nx`` x ``ny sqrt(3)/2``, an even
number of rows so that the row offsets match across y): the bulk protocol's network
(docs/conventions.md "Bulk protocol"). It has no top and bottom rows, so ``intact_boundary``
means nothing there and is refused.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ...errors import InputError
from ..network import Network

ROW_HEIGHT = np.sqrt(3.0) / 2.0


def _lattice(nx: int, ny: int, periodic: bool = False):
    """Positions, and for each bond its ends and direction (0: 0 deg, 1: 60 deg, 2: 120 deg).

    ``periodic``: the last row bonds to the first (ny even)."""
    j, i = np.divmod(np.arange(nx * ny), nx)
    offset = 0.5 * (j % 2)
    r_nc = np.stack([i + offset, j * ROW_HEIGHT], axis=1)
    node = lambda ii, jj: (jj % ny) * nx + (ii % nx)  # noqa: E731
    ends, direction = [], []
    ends.append(np.stack([node(i, j), node(i + 1, j)], axis=1))
    direction.append(np.zeros(nx * ny, int))
    up = np.ones(nx * ny, bool) if periodic else j < ny - 1
    iu, ju = i[up], j[up]
    odd = ju % 2
    ends.append(np.stack([node(iu, ju), node(iu + odd, ju + 1)], axis=1))  # 60 degrees
    direction.append(np.ones(iu.size, int))
    ends.append(np.stack([node(iu, ju), node(iu + odd - 1, ju + 1)], axis=1))  # 120 degrees
    direction.append(np.full(iu.size, 2))
    return r_nc, np.concatenate(ends), np.concatenate(direction)


def _collinear_pairs(n: int, ends_b2: np.ndarray, dir_b: np.ndarray):
    """Pairs of bonds (into, out of) a node along the same direction: the bending triplets."""
    b_in = -np.ones((n, 3), int)
    b_out = -np.ones((n, 3), int)
    b = np.arange(len(dir_b))
    b_out[ends_b2[:, 0], dir_b] = b
    b_in[ends_b2[:, 1], dir_b] = b
    centre, d = np.nonzero((b_in >= 0) & (b_out >= 0))
    return centre, b_in[centre, d], b_out[centre, d]


def _fibre_labels(n_bonds: int, b_in: np.ndarray, b_out: np.ndarray) -> np.ndarray:
    g = coo_matrix((np.ones(b_in.size), (b_in, b_out)), shape=(n_bonds, n_bonds))
    return connected_components(g, directed=False)[1]


def _phantomise(n: int, ends: np.ndarray, dir_b: np.ndarray, rng) -> tuple[np.ndarray, np.ndarray]:
    """(ends with the detached fibres' bonds moved to the new nodes, the old node of each new
    node n + k): at every node where all three fibres pass (module docstring) one random
    direction is detached."""
    b_in = -np.ones((n, 3), int)
    b_out = -np.ones((n, 3), int)
    b = np.arange(len(dir_b))
    b_out[ends[:, 0], dir_b] = b
    b_in[ends[:, 1], dir_b] = b
    through = (b_in >= 0) & (b_out >= 0)  # (n, 3): that fibre passes through the node
    pick = rng.integers(0, 3, size=n)
    nodes = np.flatnonzero(through.all(axis=1))
    d = pick[nodes]
    copy = n + np.arange(nodes.size)
    ends = ends.copy()
    ends[b_in[nodes, d], 1] = copy
    ends[b_out[nodes, d], 0] = copy
    return ends, nodes


def connectivity(net: Network) -> dict:
    """The mean connectivity of a network two ways (counted on ``net`` as it is: after pruning
    when it was pruned).

    ``z_nodes`` = 2 N_b / N over every node; ``z_crosslinks`` = 2 (N_b - N_2) / (N - N_2), where
    the N_2 nodes of degree 2 that are the centre of a bending triplet (points inside one fibre,
    phantom points among them) are not crosslinks and their two bonds count as one segment. A
    whole phantom lattice has z_nodes = 3 and z_crosslinks = 4; a whole plain one 6 and 6.
    Also ``n_nodes``, ``n_bonds``, ``n_fibre_points`` (N_2)."""
    n, nb = net.n_nodes, net.n_bonds
    degree = np.bincount(np.concatenate([net.i_b, net.j_b]), minlength=n)
    centre = np.zeros(n, bool)
    centre[net.j_t] = True
    n2 = int(np.count_nonzero((degree == 2) & centre))
    return dict(
        n_nodes=n,
        n_bonds=nb,
        n_fibre_points=n2,
        z_nodes=2.0 * nb / n if n else float("nan"),
        z_crosslinks=2.0 * (nb - n2) / (n - n2) if n > n2 else float("nan"),
    )


def diluted_triangular(
    nx: int,
    ny: int,
    p: float = 1.0,
    *,
    mu: float = 1.0,
    kappa: float = 0.0,
    seed: int = 0,
    cut_fibres: bool = False,
    prune: bool = False,
    intact_boundary: bool = False,
    periodic: bool = False,
    phantom: bool = False,
) -> Network:
    """A diluted triangular network (see the module docstring). Lengths in lattice spacings.

    ``periodic``: periodic in x and y (``box_y = ny sqrt(3)/2``, tilt 0; ``ny`` even, at least
    4 so that no bond meets its own image), without boundary sets. ``phantom``: phantomised
    first (module docstring), then cut and diluted as a plain lattice.
    """
    if nx < 3 or ny < 2:
        raise InputError(f"triangular lattice needs nx >= 3 and ny >= 2, got nx={nx}, ny={ny}")
    if periodic:
        if ny % 2 or ny < 4:
            raise InputError(f"a periodic triangular lattice needs an even number of rows >= 4, got {ny}")
        if intact_boundary:
            raise InputError("intact_boundary means nothing for a periodic lattice (it has no top and bottom rows)")
    if not 0.0 < p <= 1.0:
        raise InputError(f"bond probability p must be in (0, 1], got {p}")
    if not (np.isfinite(mu) and np.isfinite(kappa) and mu > 0 and kappa >= 0):  # kappa = 0: central forces
        raise InputError(f"need finite mu > 0 and kappa >= 0, got mu={mu}, kappa={kappa}")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    r_nc, ends, dir_b = _lattice(nx, ny, periodic)
    if phantom:
        ends, of = _phantomise(r_nc.shape[0], ends, dir_b, rng)
        r_nc = np.concatenate([r_nc, r_nc[of]])
    n = r_nc.shape[0]
    keep = rng.random(len(dir_b)) < p
    rows = np.round(r_nc[:, 1] / ROW_HEIGHT).astype(int)
    if intact_boundary:  # the top and bottom rows stay whole horizontal fibres (shear plates)
        row_b = rows[ends[:, 0]]
        keep |= (dir_b == 0) & ((row_b == 0) | (row_b == ny - 1))
    if cut_fibres:
        _, b_in, b_out = _collinear_pairs(n, ends, dir_b)
        label = _fibre_labels(len(dir_b), b_in, b_out)
        order = rng.permutation(len(dir_b))
        first = np.unique(label[order], return_index=True)[1]  # one random bond per fibre
        keep[order[first]] = False
    ends, dir_b = ends[keep], dir_b[keep]
    centre, b_in, b_out = _collinear_pairs(n, ends, dir_b)
    net = Network(
        r_nc=r_nc,
        box_x=float(nx),
        i_b=ends[:, 0],
        j_b=ends[:, 1],
        k_b=np.full(len(ends), mu),
        l0_b=np.ones(len(ends)),
        i_t=ends[b_in, 0],
        j_t=centre,
        k_t=ends[b_out, 1],
        c_t=np.full(centre.size, kappa),
        top_n=np.zeros(0, int) if periodic else np.flatnonzero(rows == ny - 1),
        bottom_n=np.zeros(0, int) if periodic else np.flatnonzero(rows == 0),
        box_lo=np.array([0.0, 0.0]),
        box_hi=np.array([float(nx), (ny if periodic else ny - 1) * ROW_HEIGHT]),
        meta=dict(
            generator="triangular",
            nx=nx,
            ny=ny,
            p=p,
            mu=mu,
            kappa=kappa,
            seed=seed,
            cut_fibres=cut_fibres,
            prune=prune,
            intact_boundary=intact_boundary,
            **(dict(periodic=True) if periodic else {}),
            **(dict(phantom=True) if phantom else {}),
        ),
        box_y=ny * ROW_HEIGHT if periodic else None,
    )
    return net.largest_component() if prune else net
