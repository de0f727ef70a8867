"""Bending at the centre node of consecutive bonds: LAMMPS ``angle_style cosine``.

.. math:: E_t = c_t (1 + \\cos\\theta_t), \\qquad
          \\cos\\theta = \\frac{a \\cdot b}{|a| |b|},\\; a = r_i - r_j,\\; b = r_k - r_j

Near a straight fibre (theta = pi - d) this is (c/2) d^2. Derivatives are taken with respect to
``a`` and ``b`` and mapped to the nodes by the chain rule (r_i: +a, r_k: +b, r_j: -a - b). The
form has no singularity at theta = pi, which is why it is used instead of ``angle_style
harmonic`` (docs/conventions.md).
"""

from __future__ import annotations

import numpy as np

NAME = "bend"

# d(a, b) / d(r_i, r_j, r_k): a = r_i - r_j, b = r_k - r_j
_J = np.array([[1.0, -1.0, 0.0], [0.0, -1.0, 1.0]])


def nodes(net) -> np.ndarray:
    return np.stack([net.i_t, net.j_t, net.k_t], axis=1)


def _geometry(net, r_nc):
    a = net.minimum_image(r_nc[net.i_t] - r_nc[net.j_t])
    b = net.minimum_image(r_nc[net.k_t] - r_nc[net.j_t])
    la = np.linalg.norm(a, axis=1)
    lb = np.linalg.norm(b, axis=1)
    ah = a / la[:, None]
    bh = b / lb[:, None]
    cos = np.einsum("tc,tc->t", ah, bh)
    return ah, bh, la, lb, cos


def energy(net, r_nc) -> np.ndarray:
    *_, cos = _geometry(net, r_nc)
    return net.c_t * (1.0 + cos)


def _first(ah, bh, la, lb, cos):
    g_a = (bh - cos[:, None] * ah) / la[:, None]
    g_b = (ah - cos[:, None] * bh) / lb[:, None]
    return g_a, g_b


def gradient(net, r_nc) -> np.ndarray:
    ah, bh, la, lb, cos = _geometry(net, r_nc)
    g_a, g_b = _first(ah, bh, la, lb, cos)
    c = net.c_t[:, None]
    return np.stack([c * g_a, -c * (g_a + g_b), c * g_b], axis=1)


def hessian_blocks(net, r_nc) -> np.ndarray:
    ah, bh, la, lb, cos = _geometry(net, r_nc)
    g_a, g_b = _first(ah, bh, la, lb, cos)
    d = ah.shape[1]
    eye = np.eye(d)
    P_a = eye - ah[:, :, None] * ah[:, None, :]
    P_b = eye - bh[:, :, None] * bh[:, None, :]
    outer = lambda u, v: u[:, :, None] * v[:, None, :]  # noqa: E731
    c3 = cos[:, None, None]
    la3, lb3 = la[:, None, None], lb[:, None, None]
    # second derivatives of cos(theta) with respect to a and b
    d_aa = -(outer(ah, g_a) + outer(g_a, ah)) / la3 - c3 * P_a / la3**2
    d_bb = -(outer(bh, g_b) + outer(g_b, bh)) / lb3 - c3 * P_b / lb3**2
    d_ab = (P_b / lb3 - outer(ah, g_b)) / la3
    n_t = net.n_triplets
    H_ab = np.empty((n_t, 2, d, 2, d))  # (t, p, alpha, q, beta), p, q in {a, b}
    H_ab[:, 0, :, 0, :] = d_aa
    H_ab[:, 1, :, 1, :] = d_bb
    H_ab[:, 0, :, 1, :] = d_ab
    H_ab[:, 1, :, 0, :] = np.swapaxes(d_ab, 1, 2)
    H = np.einsum("pi,tpaqb,qj->tiajb", _J, H_ab, _J) * net.c_t[:, None, None, None, None]
    return H.reshape(n_t, 3 * d, 3 * d)
