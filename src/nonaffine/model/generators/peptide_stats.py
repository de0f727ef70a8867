"""Fibre, chain and crosslink statistics of a peptide snapshot or network (Rizzi, Head, Auer, PRL 2015)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ..network import Network
from .peptide_lattice import AXIAL_D2
from .peptide_mapping import _components, lattice_contacts
from .peptide_snapshot import LatticeSnapshot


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
            n_peptides=self.n_peptides,
            n_fibres=len(self.fibre_size_f),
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
            raise InputError(
                "structure_stats needs a snapshot or a network made by "
                "snapshot_to_network (its meta holds the lattice sites)"
            )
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
        n_peptides=int(occ.sum()),
        n_free=int((occ & ~in_chain).sum()),
        chain_length_h=chain_length,
        fibre_size_f=fibre_size,
        fibre_length_f=length,
        fibre_thickness_f=thickness,
        fibre_orientation_f=fibre_orient,
        fibre_crosslinks_f=per_fibre,
        crosslink_connectivity_c=conn,
        crosslink_separation_x=gaps,
        meta=dict(size=L, cut_y=cut_y),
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
            for t in indices[indptr[s] : indptr[s + 1]]:
                if seen[t]:
                    continue
                seen[t] = True
                ddx = (ix[t] - ix[s] + 1) % L - 1  # neighbour offsets are -1, 0 or 1
                ddy = (iy[t] - iy[s] + 1) % L - 1
                ux[t] = ux[s] + ddx
                uy[t] = uy[s] + ddy
                stack.append(int(t))
    return ux, uy
