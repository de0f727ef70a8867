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
    d_bc, l_b = _geometry(net, r_nc)
    n_bc = d_bc / l_b[:, None]
    nn_bcc = n_bc[:, :, None] * n_bc[:, None, :]
    d = d_bc.shape[1]
    eye = np.eye(d)
    k = net.k_b[:, None, None]
    tension = (net.k_b * (l_b - net.l0_b) / l_b)[:, None, None]
    K_bcc = k * nn_bcc + tension * (eye - nn_bcc)
    H = np.empty((net.n_bonds, 2 * d, 2 * d))
    H[:, :d, :d] = K_bcc
    H[:, d:, d:] = K_bcc
    H[:, :d, d:] = -K_bcc
    H[:, d:, :d] = -K_bcc
    return H
