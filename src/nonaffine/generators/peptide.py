"""Peptide gel networks from a lattice model of peptide self-assembly.

A documented reconstruction (docs/peptide_model.md) of the model of Rizzi, Head and Auer,
PRL 114, 078102 (2015): peptides on a periodic ``L x L`` triangular lattice, each with an
orientation (its hydrogen-bond direction, one of the three lattice directions), evolved by
Metropolis Monte Carlo (hops to empty neighbour sites and rotations). A snapshot is mapped to an
elastic :class:`~nonaffine.network.Network` (:func:`snapshot_to_network`) and characterised as
in the PRL (:func:`structure_stats`).

Lattice (sheared coordinates): site ``(ix, iy)``, index ``s = iy * L + ix``, position
``r = (ix + iy / 2, iy sqrt(3) / 2)``; directions ``e_0 = (1, 0)``, ``e_1 = (0, 1)``,
``e_2 = (-1, 1)`` in ``(ix, iy)``. Array suffixes as in the package docstring plus ``y, x``
(lattice row, column), ``p`` peptide, ``f`` fibre, ``h`` hydrogen-bonded chain, ``c`` crosslink,
``x`` crosslink gap.

Energy in kT, per occupied nearest-neighbour pair:

.. math:: E = -\\psi N_{hb} - \\psi_h N_{hp}, \\qquad \\psi = \\xi \\psi_h
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, NetworkError, NonaffineError
from ..network import Network

OFFSETS_K2 = np.array([(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)], dtype=np.int64)
SQRT3_2 = math.sqrt(3.0) / 2.0
# e_k . unit(e_d) for the lattice basis e_0 = (1, 0), e_1 = (1/2, sqrt 3/2): axial coordinate of a
# site along direction d is ix * AXIAL[d, 0] + iy * AXIAL[d, 1]
AXIAL_D2 = np.array([(1.0, 0.5), (0.5, 1.0), (-0.5, 0.5)])
MIN_SIZE = 3  # below 3 a site would meet the same neighbour twice
CHUNK_MOVES = 1 << 22  # moves per compiled call: keeps the progress bar alive
KERNELS = ("metropolis", "rejection-free")  # docs/peptide_model.md, "Kernels"


def _mc():
    try:
        from . import peptide_mc
    except ImportError as exc:  # numba is a core dependency: a broken installation
        raise InputError(
            f"the peptide Monte Carlo needs numba ({exc}): pip install 'nonaffine' (numba>=0.59)") from None
    return peptide_mc


# ------------------------------------------------------------------------------------------------
# validation

def _check_size(size) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise InputError(f"size must be an integer, got {size!r}")
    if not MIN_SIZE <= size <= 4096:
        raise InputError(f"size must be between {MIN_SIZE} and 4096, got {size}")
    return int(size)


def _check_real(name, value, *, low=None, high=None, low_open=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise InputError(f"{name} must be {'>' if low_open else '>='} {low}, got {v}")
    if high is not None and v > high:
        raise InputError(f"{name} must be <= {high}, got {v}")
    return v


def _check_int(name, value, *, low=0) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise InputError(f"{name} must be >= {low}, got {value}")
    return int(value)


def n_peptides_for(size: int, coverage: float) -> int:
    """Number of peptides ``round(coverage L^2)`` (at least 1)."""
    size = _check_size(size)
    coverage = _check_real("coverage", coverage, low=0.0, high=1.0, low_open=True)
    return max(1, int(round(coverage * size * size)))


# ------------------------------------------------------------------------------------------------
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


@dataclass(frozen=True, eq=False)
class LatticeSnapshot:
    """State of the peptide lattice at one time.

    Parameters
    ----------
    orient_yx : (L, L) int8
        ``-1`` for an empty site, else the orientation (hydrogen-bond direction) 0, 1, 2 of the
        peptide on site ``(ix, iy)`` (row ``iy``, column ``ix``).
    mcs : int
        Time in Monte Carlo steps (one MCS = one attempted move per peptide).
    xi, psi_h : float
        Anisotropy ``psi / psi_h`` and hydrophobic bond strength (kT).
    coverage : float
        Requested coverage (the realised one is :attr:`n_peptides` / L^2).
    seed : int
        Seed of the run.
    n_hbond, n_hydrophobic : int
        Numbers of hydrogen-bond and hydrophobic pairs, tracked incrementally by the run.
    n_accepted : int
        Accepted moves since the start of the run.
    """

    orient_yx: np.ndarray
    mcs: int
    xi: float
    psi_h: float
    coverage: float
    seed: int
    n_hbond: int
    n_hydrophobic: int
    n_accepted: int = 0

    def __post_init__(self):
        o = np.array(self.orient_yx, dtype=np.int8, copy=True)
        if o.ndim != 2 or o.shape[0] != o.shape[1] or o.shape[0] < MIN_SIZE:
            raise InputError(f"orientation array must be L x L with L >= {MIN_SIZE}, got {o.shape}")
        if o.min() < -1 or o.max() > 2:
            raise InputError("orientation array entries must be -1 (empty), 0, 1 or 2")
        o.setflags(write=False)
        object.__setattr__(self, "orient_yx", o)
        for name in ("mcs", "seed", "n_hbond", "n_hydrophobic", "n_accepted"):
            object.__setattr__(self, name, int(getattr(self, name)))
        for name in ("xi", "psi_h", "coverage"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def size(self) -> int:
        return self.orient_yx.shape[0]

    @property
    def psi(self) -> float:
        return self.xi * self.psi_h

    @property
    def occupied_yx(self) -> np.ndarray:
        return self.orient_yx >= 0

    @property
    def n_peptides(self) -> int:
        return int(np.count_nonzero(self.orient_yx >= 0))

    @property
    def energy(self) -> float:
        """Energy (kT) from the incrementally tracked contact numbers."""
        return -self.psi * self.n_hbond - self.psi_h * self.n_hydrophobic

    def recount(self) -> tuple[int, int]:
        """``(n_hbond, n_hydrophobic)`` recomputed from the orientations."""
        _, _, _, hb = lattice_contacts(self.orient_yx)
        return int(hb.sum()), int((~hb).sum())

    def recomputed_energy(self) -> float:
        n_hb, n_hp = self.recount()
        return -self.psi * n_hb - self.psi_h * n_hp

    # -- persistence ------------------------------------------------------------------------
    def to_npz(self, path) -> None:
        from ..io.atomic import atomic_path

        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, orient_yx=self.orient_yx, **{
                k: np.asarray(getattr(self, k)) for k in _SCALARS})

    @classmethod
    def from_npz(cls, path) -> LatticeSnapshot:
        from ..errors import DataFileError

        try:
            with np.load(path) as z:
                kw = {k: z[k][()] for k in ("orient_yx", *_SCALARS)}
        except (OSError, KeyError, ValueError) as exc:
            raise DataFileError(path, None, f"not a peptide lattice snapshot ({exc})") from None
        return cls(**kw)


_SCALARS = ("mcs", "xi", "psi_h", "coverage", "seed", "n_hbond", "n_hydrophobic", "n_accepted")


# ------------------------------------------------------------------------------------------------
def run_peptide_mc(size: int, coverage: float, xi: float, mcs_times, seed: int,
                   psi_h: float = 1.0, progress: bool = False,
                   kernel: str = "metropolis") -> list[LatticeSnapshot]:
    """Run the lattice Monte Carlo and return snapshots at the requested times.

    Parameters
    ----------
    size : int
        Lattice side L (periodic L x L triangular lattice), at least 3.
    coverage : float
        Fraction of occupied sites, 0 < coverage <= 1; ``round(coverage L^2)`` peptides.
    xi : float
        Anisotropy ``psi / psi_h``; the hydrogen-bond strength is ``psi = xi psi_h``.
    mcs_times : sequence of int
        Strictly increasing snapshot times in MCS (0 is the random initial state).
    seed : int
        Seed, 0 <= seed < 2**63. The same seed gives the same snapshots bit for bit.
    psi_h : float
        Hydrophobic bond strength in kT.
    progress : bool
        Show a tqdm progress bar (in MCS) on stderr.
    kernel : {"metropolis", "rejection-free"}
        Metropolis attempts (:func:`peptide_mc.sweep`) or the rejection-free n-fold way
        (:func:`peptide_kmc.run`, after Metropolis while that accepts more than 2 % of its
        attempts): the same process in distribution, with the same clock in MCS, but other
        random numbers, so other snapshots for one seed (docs/peptide_model.md, "Kernels").

    Returns
    -------
    list of LatticeSnapshot, one per time in ``mcs_times``.
    """
    size = _check_size(size)
    n_pep = n_peptides_for(size, coverage)
    xi = _check_real("xi", xi, low=0.0, low_open=True)
    psi_h = _check_real("psi_h", psi_h, low=0.0, low_open=True)
    seed = _check_int("seed", seed)
    if seed >= 2**63:
        raise InputError(f"seed must be below 2**63, got {seed}")
    if kernel not in KERNELS:
        raise InputError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    times = [_check_int("MCS time", t) for t in mcs_times]
    if not times:
        raise InputError("no snapshot times given")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise InputError(f"snapshot times must be strictly increasing, got {times}")

    k = _mc()
    nb = k.neighbour_table(size, size)
    state = np.empty(size * size, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = k.seed_rng(seed)
    k.init_state(state, pos, rng)
    env = k.environment(state, nb)
    counts = np.array(k.count_contacts(state, nb), np.int64)
    acc = k.acceptance_table(xi * psi_h, psi_h)
    params = dict(xi=xi, psi_h=psi_h, coverage=float(coverage), seed=seed)
    if kernel == "metropolis":
        def advance(n):
            return k.sweep(state, env, pos, nb, rng, acc, counts, n)
    else:
        from .peptide_kmc import rejection_free

        advance = rejection_free(state, env, pos, nb, rng, acc, counts)

    from tqdm.auto import tqdm

    snaps = []
    now = 0
    accepted = 0
    mcs_per_chunk = max(1, CHUNK_MOVES // n_pep)
    with tqdm(total=times[-1], unit="MCS", disable=not progress, desc="peptide MC",
              file=sys.stderr) as bar:
        for t_snap in times:
            while now < t_snap:
                step = min(mcs_per_chunk, t_snap - now)
                accepted += int(advance(step * n_pep))
                now += step
                bar.update(step)
            snaps.append(LatticeSnapshot(
                orient_yx=state.reshape(size, size), mcs=now, n_hbond=int(counts[0]),
                n_hydrophobic=int(counts[1]), n_accepted=accepted, **params))
    return snaps


# ------------------------------------------------------------------------------------------------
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


def _prune_to_block(orient_yx, site_n, a_q, b_q) -> np.ndarray:
    """Sites of the largest biconnected block of a cluster (bonds plus bending braces)."""
    n = orient_yx.size
    inside = np.zeros(n, bool)
    inside[site_n] = True
    keep = inside[a_q] & inside[b_q]
    m, _, p = _triplet_sites(orient_yx, cut_y=True)
    kt = inside[m] & inside[p]
    mask = largest_block(n, np.r_[a_q[keep], m[kt]], np.r_[b_q[keep], p[kt]])
    return np.flatnonzero(mask)


def snapshot_to_network(snap: LatticeSnapshot, E_f: float = 1.0, *, lateral_ratio: float = 1.0,
                        kappa: float | None = None, cut_row: int = 0,
                        prune: bool = False) -> Network:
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
        Keep only the largest biconnected block (see above); it must still span.

    Raises
    ------
    NetworkError
        If no cluster (or, with ``prune``, no block) spans the box from bottom to top.
    """
    E_f = _check_real("E_f", E_f, low=0.0, low_open=True)
    lateral_ratio = _check_real("lateral_ratio", lateral_ratio, low=0.0)
    kappa = E_f / 12.0 if kappa is None else _check_real("kappa", kappa, low=0.0)
    L = snap.size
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
            f"xi={snap.xi:g}, {snap.n_peptides} peptides)")
    sizes = np.bincount(label[occupied], minlength=label.max() + 1)
    best = spanning[np.argmax(sizes[spanning])]
    site_n = np.flatnonzero(occupied & (label == best))
    if prune:
        site_n = _prune_to_block(orient, site_n, a_q, b_q)
        rows = site_n // L
        if not (np.any(rows == 0) and np.any(rows == L - 1)):
            raise NetworkError(
                f"after pruning dangling parts no block spans the box from bottom to top "
                f"(L={L}, t={snap.mcs} MCS, xi={snap.xi:g})")
    node_of = -np.ones(L * L, np.int64)
    node_of[site_n] = np.arange(site_n.size)

    keep = (node_of[a_q] >= 0) & (node_of[b_q] >= 0)
    i_b, j_b, hb_b = node_of[a_q[keep]], node_of[b_q[keep]], hb_q[keep]
    k_b = np.where(hb_b, E_f, lateral_ratio * E_f)

    # triplets: centre j with hydrogen bonds to j - e_o and j + e_o (not across the cut)
    minus_t, centre_t, plus_t = _triplet_sites(orient, cut_y=True)
    kt = (node_of[minus_t] >= 0) & (node_of[centre_t] >= 0) & (node_of[plus_t] >= 0)
    i_t, j_t, k_t = node_of[minus_t[kt]], node_of[centre_t[kt]], node_of[plus_t[kt]]

    iy, ix = np.divmod(site_n, L)
    o_n = flat[site_n].astype(np.int64)
    r_nc = np.stack([np.mod(ix + 0.5 * iy, L), SQRT3_2 * iy], axis=1)
    meta = dict(generator="peptide", lattice_size=L, cut_row=cut_row, pruned=bool(prune),
                site_n=site_n, orient_n=o_n, mcs=snap.mcs, xi=snap.xi, psi_h=snap.psi_h, seed=snap.seed,
                coverage=snap.coverage, E_f=E_f, k_hbond=E_f, k_hydrophobic=lateral_ratio * E_f,
                kappa=kappa)
    return Network(
        r_nc=r_nc, box_x=float(L),
        i_b=i_b, j_b=j_b, k_b=k_b, l0_b=np.ones(i_b.size),
        i_t=i_t, j_t=j_t, k_t=k_t, c_t=np.full(j_t.size, kappa),
        top_n=np.flatnonzero(iy == L - 1), bottom_n=np.flatnonzero(iy == 0),
        box_lo=np.array([0.0, 0.0]), box_hi=np.array([float(L), SQRT3_2 * (L - 1)]),
        meta=meta,
    )


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class StructureStats:
    """Structure of a peptide network, as characterised by Rizzi, Head and Auer (PRL 2015).

    Definitions (reconstructed, see docs/peptide_model.md); lengths in lattice spacings:

    - a *chain* is a maximal run of hydrogen-bonded peptides (``chain_length_h``, >= 2);
    - a *fibre* is a connected set of peptides that have at least one hydrogen bond, joined by
      hydrogen bonds and by lateral contacts between peptides of the same orientation (a bundle
      of parallel chains). ``fibre_thickness_f`` is the number of lattice lines (layers) it
      occupies, ``fibre_length_f`` its extent along its axis (+1), ``fibre_size_f`` its peptides;
    - a *crosslink* is a connected patch of contacts between peptides of different fibres;
      ``crosslink_connectivity_c`` is the number of fibres it joins, and
      ``crosslink_separation_x`` the axial distances between consecutive crosslinks along each
      fibre.
    - ``node_degree`` is the mean number of bonds per node of the elastic network (for a
      network; NaN for a whole snapshot).
    """

    n_peptides: int
    n_free: int
    chain_length_h: np.ndarray
    fibre_size_f: np.ndarray
    fibre_length_f: np.ndarray
    fibre_thickness_f: np.ndarray
    fibre_orientation_f: np.ndarray
    fibre_crosslinks_f: np.ndarray
    crosslink_connectivity_c: np.ndarray
    crosslink_separation_x: np.ndarray
    node_degree: float = float("nan")
    meta: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Means of the distributions (NaN where a distribution is empty)."""
        def mean(a):
            return float(np.mean(a)) if len(a) else float("nan")

        return dict(
            n_peptides=self.n_peptides, n_fibres=len(self.fibre_size_f),
            n_crosslinks=len(self.crosslink_connectivity_c),
            free_fraction=self.n_free / self.n_peptides if self.n_peptides else float("nan"),
            mean_chain_length=mean(self.chain_length_h),
            mean_fibre_length=mean(self.fibre_length_f),
            mean_fibre_thickness=mean(self.fibre_thickness_f),
            mean_crosslink_separation=mean(self.crosslink_separation_x),
            mean_crosslink_connectivity=mean(self.crosslink_connectivity_c),
            mean_crosslinks_per_fibre=mean(self.fibre_crosslinks_f),
            node_degree=self.node_degree,
        )


def structure_stats(obj) -> StructureStats:
    """Fibre, chain and crosslink statistics of a :class:`LatticeSnapshot` or of a network.

    A snapshot is analysed whole (periodic in x and y). A :class:`Network` must come from
    :func:`snapshot_to_network` (it carries the lattice sites in ``meta``); only its cluster is
    analysed, with the y periodicity cut as in the network.
    """
    if isinstance(obj, LatticeSnapshot):
        return _lattice_stats(np.asarray(obj.orient_yx), cut_y=False)
    if isinstance(obj, Network):
        m = obj.meta
        if m.get("generator") != "peptide" or "site_n" not in m:
            raise InputError("structure_stats needs a snapshot or a network made by "
                             "snapshot_to_network (its meta holds the lattice sites)")
        L = int(m["lattice_size"])
        orient = -np.ones(L * L, np.int8)
        orient[np.asarray(m["site_n"])] = np.asarray(m["orient_n"])
        st = _lattice_stats(orient.reshape(L, L), cut_y=True)
        deg = 2.0 * obj.n_bonds / obj.n_nodes
        return StructureStats(**{**st.__dict__, "node_degree": deg})
    raise InputError(f"structure_stats takes a LatticeSnapshot or a Network, got {type(obj)}")


def _lattice_stats(orient_yx: np.ndarray, *, cut_y: bool) -> StructureStats:
    L = orient_yx.shape[0]
    flat = orient_yx.reshape(-1).astype(np.int64)
    occ = flat >= 0
    a, b, d, hb = lattice_contacts(orient_yx, cut_y=cut_y)
    n = L * L
    # chains: components of the hydrogen-bond graph
    in_chain = np.zeros(n, bool)
    in_chain[a[hb]] = in_chain[b[hb]] = True
    chain = _components(n, a[hb], b[hb])
    chain_length = np.bincount(chain[in_chain])
    chain_length = chain_length[chain_length >= 2]
    # fibres: hydrogen bonds plus same-orientation lateral contacts between chain members
    same = (flat[a] == flat[b]) & in_chain[a] & in_chain[b]
    fl = _components(n, a[same], b[same])
    fibre_sites = np.flatnonzero(in_chain)
    uniq, fibre_of_site = np.unique(fl[fibre_sites], return_inverse=True)
    fib = -np.ones(n, np.int64)
    fib[fibre_sites] = fibre_of_site
    nf = uniq.size
    fibre_size = np.bincount(fibre_of_site, minlength=nf)
    fibre_orient = np.zeros(nf, np.int64)
    fibre_orient[fibre_of_site] = flat[fibre_sites]
    iy, ix = np.divmod(np.arange(n), L)
    line = np.stack([iy, ix, (ix + iy) % L])[flat.clip(0), np.arange(n)]
    layers = np.unique(np.stack([fib[fibre_sites], line[fibre_sites]]), axis=1)
    thickness = np.bincount(layers[0], minlength=nf)
    # axial coordinates from unwrapped lattice coordinates within each fibre
    ux, uy = _unwrap(n, L, a[same], b[same], fibre_sites)
    zeta = ux * AXIAL_D2[flat.clip(0), 0] + uy * AXIAL_D2[flat.clip(0), 1]
    zf = zeta[fibre_sites]
    zmax = np.full(nf, -np.inf)
    zmin = np.full(nf, np.inf)
    np.maximum.at(zmax, fibre_of_site, zf)
    np.minimum.at(zmin, fibre_of_site, zf)
    length = zmax - zmin + 1.0
    # crosslinks: patches of contacts between different fibres
    inter = (fib[a] >= 0) & (fib[b] >= 0) & (fib[a] != fib[b])
    touching = np.zeros(n, bool)
    touching[a[inter]] = touching[b[inter]] = True
    patch_edge = inter | (same & touching[a] & touching[b])
    patch = _components(n, a[patch_edge], b[patch_edge])
    xs = np.flatnonzero(touching)
    if xs.size:
        pairs = np.unique(np.stack([patch[xs], fib[xs]]), axis=1)  # (crosslink, fibre) pairs
        _, conn = np.unique(pairs[0], return_counts=True)
        per_fibre = np.bincount(pairs[1], minlength=nf)
        # crosslink position along a fibre: mean axial coordinate of its peptides in the patch
        key = patch[xs] * nf + fib[xs]
        ukey, inv = np.unique(key, return_inverse=True)
        pos = np.bincount(inv, weights=zeta[xs]) / np.bincount(inv)
        f_of = ukey % nf
        order = np.lexsort((pos, f_of))
        f_sorted, p_sorted = f_of[order], pos[order]
        same_f = f_sorted[1:] == f_sorted[:-1]
        gaps = np.diff(p_sorted)[same_f]
    else:
        conn = np.zeros(0, np.int64)
        per_fibre = np.zeros(nf, np.int64)
        gaps = np.zeros(0)
    return StructureStats(
        n_peptides=int(occ.sum()), n_free=int((occ & ~in_chain).sum()),
        chain_length_h=chain_length, fibre_size_f=fibre_size, fibre_length_f=length,
        fibre_thickness_f=thickness, fibre_orientation_f=fibre_orient,
        fibre_crosslinks_f=per_fibre, crosslink_connectivity_c=conn,
        crosslink_separation_x=gaps, meta=dict(size=L, cut_y=cut_y),
    )


def _unwrap(n: int, L: int, a, b, sites):
    """Unwrapped lattice coordinates (float) of ``sites`` by breadth-first search over edges."""
    from scipy.sparse import coo_matrix

    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)).tocsr()
    g = (g + g.T).tocsr()
    indptr, indices = g.indptr, g.indices
    iy, ix = np.divmod(np.arange(n), L)
    ux = ix.astype(float)
    uy = iy.astype(float)
    seen = np.zeros(n, bool)
    for root in sites:
        if seen[root]:
            continue
        seen[root] = True
        stack = [int(root)]
        while stack:
            s = stack.pop()
            for t in indices[indptr[s]:indptr[s + 1]]:
                if seen[t]:
                    continue
                seen[t] = True
                ddx = (ix[t] - ix[s] + 1) % L - 1  # neighbour offsets are -1, 0 or 1
                ddy = (iy[t] - iy[s] + 1) % L - 1
                ux[t] = ux[s] + ddx
                uy[t] = uy[s] + ddy
                stack.append(int(t))
    return ux, uy


# ------------------------------------------------------------------------------------------------
def snapshot_paths(out, times) -> list[Path]:
    """Output file per snapshot: ``out`` itself for one time, ``STEM_t{T}SUFFIX`` for several."""
    out = Path(out)
    if len(times) == 1:
        return [out]
    return [out.with_name(f"{out.stem}_t{t}{out.suffix}") for t in times]


def generate_peptide(size: int, coverage: float, xi: float, mcs: int, snapshots=None,
                     seed: int = 0, out="peptide.data", *, psi_h: float = 1.0, E_f: float = 1.0,
                     prune: bool = False, rigid: bool = False, progress: bool = False,
                     kernel: str = "metropolis") -> list[Path]:
    """Run the model, map each snapshot to a network, write one LAMMPS data file per snapshot.

    The snapshot times are ``snapshots`` (each at most ``mcs``) together with ``mcs``. Nothing
    is written unless every snapshot has a spanning cluster. ``E_f`` and ``prune`` are passed
    to :func:`snapshot_to_network`; ``rigid`` then keeps only the rigid part of each network
    (:func:`nonaffine.rigidity.rigid_part`: no floppy mode but the two translations).

    Returns
    -------
    list of Path, the files written, in time order.
    """
    from ..io.lammps_data import write_lammps_data

    mcs = _check_int("mcs", mcs)
    extra = [] if snapshots is None else [_check_int("snapshot time", t) for t in snapshots]
    late = [t for t in extra if t > mcs]
    if late:
        raise InputError(f"snapshot times {late} are after the end of the run (mcs={mcs})")
    times = sorted(set(extra) | {mcs})
    snaps = run_peptide_mc(size, coverage, xi, times, seed, psi_h=psi_h, progress=progress,
                           kernel=kernel)
    nets = [snapshot_to_network(s, E_f=E_f, prune=prune) for s in snaps]
    if rigid:
        from ..rigidity import rigid_part

        nets = [rigid_part(net)[0] for net in nets]
    paths = snapshot_paths(out, times)
    for net, path in zip(nets, paths):
        write_lammps_data(net, path)
    return paths


# ------------------------------------------------------------------------------------------------
def add_peptide_parser(generate_subparsers):
    """Register ``peptide`` on the subparsers of ``nonaffine generate``; returns the parser."""
    p = generate_subparsers.add_parser(
        "peptide", help="peptide gel network from the self-assembly lattice Monte Carlo",
        description="Grow a peptide gel on an L x L triangular lattice by Monte Carlo and write "
                    "the spanning cluster of each snapshot as a LAMMPS data file.")
    p.add_argument("--size", required=True, metavar="L", help="lattice side L")
    p.add_argument("--coverage", required=True, metavar="THETA", help="fraction of occupied sites")
    p.add_argument("--xi", required=True, metavar="XI", help="anisotropy psi / psi_h")
    p.add_argument("--mcs", required=True, metavar="T", help="run length in Monte Carlo steps")
    p.add_argument("--snapshots", metavar="T1,T2,...",
                   help="further snapshot times (each <= T); files get a _t{T} suffix")
    p.add_argument("--seed", default="0", metavar="S", help="random seed (default 0)")
    p.add_argument("--out", required=True, metavar="FILE.data", help="output LAMMPS data file")
    p.add_argument("--psi-h", default="1.0", metavar="PSI_H",
                   help="hydrophobic bond strength in kT (default 1)")
    p.add_argument("--young", default="1.0", metavar="E_F",
                   help="fibre Young's modulus in simulation units (default 1)")
    p.add_argument("--prune-dangling", action="store_true",
                   help="keep only the largest biconnected block (drops parts hanging by one node)")
    p.add_argument("--rigid", action="store_true",
                   help="keep only the rigid part: drop every node that moves in a floppy mode other "
                        "than the translations (G' then has a plateau with a balanced drive)")
    p.add_argument("--kernel", default="metropolis", choices=KERNELS,
                   help="Monte Carlo kernel: Metropolis attempts, or the rejection-free n-fold way "
                        "(same process in distribution, faster once few moves are accepted)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cli_generate_peptide)
    return p


def _opt_int(name, text, low=None, high=None) -> int:
    try:
        v = int(str(text).strip())
    except ValueError:
        raise InputError(f"option {name} must be an integer, got {text!r}") from None
    if (low is not None and v < low) or (high is not None and v > high):
        raise InputError(f"option {name} must be in {low}..{'' if high is None else high}, got {v}")
    return v


def _opt_float(name, text, low=None, high=None, low_open=True) -> float:
    try:
        v = float(str(text).strip())
    except ValueError:
        raise InputError(f"option {name} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"option {name} must be finite, got {text!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise InputError(f"option {name} must be {'>' if low_open else '>='} {low:g}, got {v:g}")
    if high is not None and v > high:
        raise InputError(f"option {name} must be <= {high:g}, got {v:g}")
    return v


def _cli_generate_peptide(args) -> int:
    snapshots = None
    if args.snapshots:
        snapshots = [_opt_int("--snapshots", t, 0) for t in str(args.snapshots).split(",") if t.strip()]
    out = Path(args.out)
    if out.suffix == "":
        raise InputError(f"option --out must name a file such as pep.data, got {args.out!r}")
    progress = not args.no_progress and sys.stderr.isatty()
    from ..limits import lattice_bytes, memory_problem

    size, coverage = _opt_int("--size", args.size, MIN_SIZE, 4096), _opt_float("--coverage", args.coverage, 0.0, 1.0)
    problem = memory_problem(lattice_bytes(size * size * coverage), f"a gel of {size} x {size} sites")
    if problem:
        raise InputError(f"--size {size}: {problem}")
    paths = generate_peptide(
        _opt_int("--size", args.size, MIN_SIZE, 4096), _opt_float("--coverage", args.coverage, 0.0, 1.0),
        _opt_float("--xi", args.xi, 0.0), _opt_int("--mcs", args.mcs, 0), snapshots,
        _opt_int("--seed", args.seed, 0, 2**63 - 1), out, psi_h=_opt_float("--psi-h", args.psi_h, 0.0),
        E_f=_opt_float("--young", args.young, 0.0), prune=args.prune_dangling, rigid=args.rigid,
        progress=progress, kernel=args.kernel)
    for p in paths:
        print(p)
    return 0
