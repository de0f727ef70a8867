"""Assemble energy, gradient and the sparse Hessian from the energy terms.

The Hessian is dN x dN (d = ``r_nc.shape[1]``, 2 or 3) with degrees of freedom ordered
(u_1x, u_1y, [u_1z,] u_2x, ...), in node order (ascending atom ID). It is evaluated at the given configuration and so includes prestress
terms when bonds are not at rest length. :func:`finite_difference_hessian` is the plain reference
beside it: central differences of the analytic gradient.
"""

from __future__ import annotations

import weakref

import numpy as np
import scipy.sparse as sp

from ..errors import RangeError
from ..model.network import Network
from .terms import TERMS


def _positions(net: Network, r_nc):
    return net.r_nc if r_nc is None else np.asarray(r_nc, dtype=float)


def energy(net: Network, r_nc=None, *, terms=TERMS) -> float:
    """Total elastic energy at positions ``r_nc`` (default: the network's own)."""
    r = _positions(net, r_nc)
    return float(sum(term.energy(net, r).sum() for term in terms))


def gradient(net: Network, r_nc=None, *, terms=TERMS) -> np.ndarray:
    """dE/dr, shape (N, d)."""
    r = _positions(net, r_nc)
    g_nc = np.zeros_like(r)
    for term in terms:
        idx = term.nodes(net)
        if idx.size:
            np.add.at(g_nc, idx.reshape(-1), term.gradient(net, r).reshape(-1, r.shape[1]))
    return g_nc


class _Pattern:
    """The sparsity pattern of the Hessian of one network's terms, and where each block entry goes.

    Every node pair (i, j) that shares a group is one dense d x d block of H (explicit zeros
    kept, as a COO sum of the blocks would give). The pairs are found once (one ``np.unique`` of
    the node-pair keys); the CSR arrays of H follow from the block rows by arithmetic, and
    ``pos[term]`` is, for every entry of that term's (G, d m, d m) blocks, its place in
    ``H.data`` (laid out as the terms lay out their blocks): assembling is then one
    ``np.bincount`` per term.
    """

    def __init__(self, net: Network, terms, d: int):
        n = net.n_nodes
        idx = [term.nodes(net) for term in terms]
        self.nnz = 0
        self.pos: list = [None] * len(idx)
        keys = [(i[:, :, None] * n + i[:, None, :]).reshape(-1) for i in idx if i.size]
        if not keys:
            return
        ukey, inv = np.unique(np.concatenate(keys), return_inverse=True)
        bi, bj = np.divmod(ukey, n)  # block row and column of each block, sorted row-major
        n_blk = ukey.size
        self.nnz = d * d * n_blk
        itype = np.int32 if max(self.nnz, d * n) < 2**31 - 1 else np.int64  # half the index traffic
        bptr = np.concatenate(([0], np.cumsum(np.bincount(bi, minlength=n))))
        # the CSR layout from scipy's BSR -> CSR of the blocks numbered 1, 2, ... (none is zero)
        numbered = np.arange(1, self.nnz + 1, dtype=float).reshape(n_blk, d, d)
        csr = sp.bsr_matrix((numbered, bj, bptr), shape=(d * n, d * n)).tocsr()
        self.indptr, self.indices = csr.indptr.astype(itype), csr.indices.astype(itype)
        where = np.empty(self.nnz, dtype=itype)  # block entry (block, alpha, beta) -> place in H.data
        where[csr.data.astype(np.intp) - 1] = np.arange(self.nnz, dtype=itype)
        where = np.ascontiguousarray(where.reshape(n_blk, d, d).transpose(1, 2, 0))  # (d, d, blocks)
        off = 0
        for t, i in enumerate(idx):
            if not i.size:
                continue
            g, m = i.shape
            blk = inv[off : off + g * m * m].reshape(g, m, m)
            off += g * m * m
            # laid out component-major, (m, d, m, d, g), as the terms lay out their blocks
            p = np.empty((m, d, m, d, g), dtype=itype)
            for a in range(m):
                for b in range(m):
                    p[a, :, b] = where[:, :, blk[:, a, b]]
            self.pos[t] = p.transpose(4, 0, 1, 2, 3).reshape(g, m * d, m * d)  # (G, d m, d m)
        self._ordered: dict = {}

    def scatter(self, t: int, H_gkk: np.ndarray) -> np.ndarray:
        """``H.data`` of term ``t``'s blocks alone: one bincount, read in the blocks' memory order
        (the terms lay them out component-major) so that neither array is copied per call."""
        order = tuple(int(a) for a in np.argsort([-s for s in H_gkk.strides], kind="stable"))
        w = H_gkk.transpose(order).reshape(-1)  # a view when the blocks are dense in some order
        key = (t, order)
        if key not in self._ordered:  # a view for the terms' own layout, a copy for another
            self._ordered[key] = self.pos[t].transpose(order).reshape(-1)
        return np.bincount(self._ordered[key], weights=w, minlength=self.nnz)


#: id(network) -> {(terms, d): _Pattern}, each entry dropped when its network is collected
_PATTERNS: dict[int, dict] = {}


def _pattern(net: Network, terms, d: int) -> _Pattern:
    """The pattern of ``net`` under ``terms``, built once per network (networks are frozen:
    their arrays are read-only) and kept while the network lives."""
    key = (tuple(terms), d)
    cache = _PATTERNS.get(id(net))
    if cache is None:
        try:
            weakref.finalize(net, _PATTERNS.pop, id(net), None)
        except TypeError:  # not weakly referable: nothing kept
            return _Pattern(net, terms, d)
        cache = _PATTERNS[id(net)] = {}
    if key not in cache:
        cache[key] = _Pattern(net, terms, d)
    return cache[key]


def assemble_hessian(net: Network, r_nc=None, *, terms=TERMS, bending_scale: float = 1.0) -> sp.csr_matrix:
    """The analytic Hessian, a symmetric ``scipy.sparse.csr_matrix`` of shape (dN, dN).

    ``bending_scale`` multiplies every bending block (0 switches bending off, as the paper's
    kappa = 0 spectra do) without building a new network. The sparsity pattern is built once per
    network and term set (:class:`_Pattern`, kept while the network lives); each call computes
    the terms' blocks and scatters them into it. Canonical CSR (sorted indices, no duplicates;
    the zeros inside the blocks are stored).
    """
    r = _positions(net, r_nc)
    d = r.shape[1]
    n = net.n_dof
    pat = _pattern(net, terms, d)
    if pat.nnz == 0:
        return sp.csr_matrix((n, n))
    data = None
    for t, term in enumerate(terms):
        if pat.pos[t] is None:
            continue
        H_gkk = term.hessian_blocks(net, r)
        if term.NAME == "bend" and bending_scale != 1.0:
            H_gkk = H_gkk * bending_scale
        part = pat.scatter(t, H_gkk)
        data = part if data is None else np.add(data, part, out=data)
    H = sp.csr_matrix((data, pat.indices, pat.indptr), shape=(n, n))
    H.has_sorted_indices = True
    H.has_canonical_format = True
    return H


def check_bending_resolved(net: Network, bending_scale: float = 1.0) -> None:
    """RangeError when the bending group c / (k l^2) (largest c_t, largest k_b, median bond
    length l) is positive but below the round-off of stretching (eps): its blocks would vanish
    in the sum of the Hessian, and the answer would be that of no bending."""
    if net.n_bonds == 0 or np.size(net.c_t) == 0 or bending_scale == 0:
        return
    length = float(np.median(net.bond_lengths()))
    ratio = bending_scale * float(np.max(np.abs(net.c_t))) / length / length / float(np.max(np.abs(net.k_b)))
    eps = np.finfo(float).eps
    if 0 < ratio < eps:
        raise RangeError(
            f"bending c / (k l^2) = {ratio:.3g} is below the round-off of stretching ({eps:.3g}): double "
            "precision cannot resolve it beside the bonds; set the bending to 0, or coefficients within range"
        )


def finite_difference_gradient(net: Network, r_nc=None, *, h: float = 1e-6, terms=TERMS) -> np.ndarray:
    """Central differences of :func:`energy`, shape (N, d). The reference for tests."""
    r = _positions(net, r_nc).copy()
    g = np.zeros_like(r)
    for i in range(r.shape[0]):
        for c in range(r.shape[1]):
            r[i, c] += h
            ep = energy(net, r, terms=terms)
            r[i, c] -= 2 * h
            em = energy(net, r, terms=terms)
            r[i, c] += h
            g[i, c] = (ep - em) / (2 * h)
    return g


def finite_difference_hessian(net: Network, r_nc=None, *, h: float = 1e-6, terms=TERMS) -> np.ndarray:
    """Dense central differences of :func:`gradient`, shape (dN, dN). The reference for tests."""
    r = _positions(net, r_nc).copy()
    n, d = r.shape
    H = np.zeros((d * n, d * n))
    for i in range(n):
        for c in range(d):
            r[i, c] += h
            gp = gradient(net, r, terms=terms).reshape(-1)
            r[i, c] -= 2 * h
            gm = gradient(net, r, terms=terms).reshape(-1)
            r[i, c] += h
            H[:, d * i + c] = (gp - gm) / (2 * h)
    return 0.5 * (H + H.T)
