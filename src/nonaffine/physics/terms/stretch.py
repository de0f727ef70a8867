"""Stretching of bonds: harmonic springs.

.. math:: E_b = \\tfrac{k_b}{2} (|r_j - r_i| - l_{0,b})^2

With ``n = d / l`` the unit bond vector, the (r_j, r_j) block of the Hessian is
``k n n^T + k (l - l0) / l (I - n n^T)``; the second term is the prestress (tension) term.
"""

from __future__ import annotations

import numpy as np

NAME = "stretch"


def nodes(net) -> np.ndarray:
    return np.stack([net.i_b, net.j_b], axis=1)


def _geometry(net, r_nc):
    d_bc = net.bond_vectors(r_nc)
    l_b = np.linalg.norm(d_bc, axis=1)
    return d_bc, l_b


def energy(net, r_nc) -> np.ndarray:
    _, l_b = _geometry(net, r_nc)
    return 0.5 * net.k_b * (l_b - net.l0_b) ** 2


def gradient(net, r_nc) -> np.ndarray:
    d_bc, l_b = _geometry(net, r_nc)
    g_bc = (net.k_b * (l_b - net.l0_b) / l_b)[:, None] * d_bc  # dE/dr_j
    return np.stack([-g_bc, g_bc], axis=1)


def hessian_blocks(net, r_nc) -> np.ndarray:
    """(B, 2 d, 2 d) blocks: a view of an array laid out component-major, (2, d, 2, d, B), so that
    every operation runs over the B bonds at once (the assembly reads it in that order)."""
    d_bc, l_b = _geometry(net, r_nc)
    n_cb = (d_bc / l_b[:, None]).T  # (d, B)
    d = n_cb.shape[0]
    k = net.k_b
    tension = k * (l_b - net.l0_b) / l_b
    H = np.empty((2, d, 2, d, net.n_bonds))  # (node, alpha, node, beta, b)
    for x in range(d):
        for y in range(d):
            nn = n_cb[x] * n_cb[y]
            K = k * nn + tension * ((x == y) - nn)  # k n n^T + tension (I - n n^T)
            H[0, x, 0, y] = K
            H[1, x, 1, y] = K
            np.negative(K, out=H[0, x, 1, y])
            np.negative(K, out=H[1, x, 0, y])
    return H.transpose(4, 0, 1, 2, 3).reshape(net.n_bonds, 2 * d, 2 * d)
