"""Assemble energy, gradient and the sparse Hessian from the energy terms.

The Hessian is dN x dN (d = ``r_nc.shape[1]``, 2 or 3) with degrees of freedom ordered
(u_1x, u_1y, [u_1z,] u_2x, ...), in node order (ascending atom ID). It is evaluated at the given configuration and so includes prestress
terms when bonds are not at rest length. :func:`finite_difference_hessian` is the plain reference
beside it: central differences of the analytic gradient.
"""

from __future__ import annotations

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


def assemble_hessian(net: Network, r_nc=None, *, terms=TERMS, bending_scale: float = 1.0) -> sp.csr_matrix:
    """The analytic Hessian, a symmetric ``scipy.sparse.csr_matrix`` of shape (dN, dN).

    ``bending_scale`` multiplies every bending block (0 switches bending off, as the paper's
    kappa = 0 spectra do) without building a new network.
    """
    r = _positions(net, r_nc)
    d = r.shape[1]
    rows, cols, vals = [], [], []
    itype = np.int32 if net.n_dof < 2**31 - 1 else np.int64  # half the index traffic
    for term in terms:
        idx_gm = term.nodes(net)
        if idx_gm.size == 0:
            continue
        H_gkk = term.hessian_blocks(net, r)
        if term.NAME == "bend" and bending_scale != 1.0:
            H_gkk = H_gkk * bending_scale
        m = idx_gm.shape[1]
        dof_gk = (d * idx_gm[:, :, None] + np.arange(d)).reshape(-1, d * m).astype(itype)
        shape = (dof_gk.shape[0], d * m, d * m)
        rows.append(np.broadcast_to(dof_gk[:, :, None], shape).reshape(-1))
        cols.append(np.broadcast_to(dof_gk[:, None, :], shape).reshape(-1))
        vals.append(H_gkk.reshape(-1))
    n = net.n_dof
    if not rows:
        return sp.csr_matrix((n, n))
    H = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    H = H.tocsr()
    H.sum_duplicates()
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
