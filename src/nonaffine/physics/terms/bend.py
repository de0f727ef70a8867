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
    """(T, 3 d, 3 d) blocks: a view of an array laid out component-major, (3, d, 3, d, T), so that
    every operation below runs over the T triplets at once (the assembly reads it in that order)."""
    ah, bh, la, lb, cos = _geometry(net, r_nc)
    g_a, g_b = _first(ah, bh, la, lb, cos)
    d, n_t = ah.shape[1], net.n_triplets
    ah, bh, g_a, g_b = ah.T, bh.T, g_a.T, g_b.T  # (d, T)
    c_t = net.c_t
    cos_aa, cos_bb = cos / la**2, cos / lb**2
    H = np.empty((3, d, 3, d, n_t))  # (node, alpha, node, beta, t)
    for x in range(d):
        for y in range(d):
            p_a = (x == y) - ah[x] * ah[y]
            p_b = (x == y) - bh[x] * bh[y]
            # c times the second derivatives of cos(theta) with respect to a and b: aa, bb are
            # symmetric in (x, y) bit for bit, ab's mirror is ba
            aa = c_t * (-(ah[x] * g_a[y] + g_a[x] * ah[y]) / la - cos_aa * p_a)
            bb = c_t * (-(bh[x] * g_b[y] + g_b[x] * bh[y]) / lb - cos_bb * p_b)
            ab = c_t * ((p_b / lb - ah[x] * g_b[y]) / la)
            H[0, x, 0, y] = aa
            H[2, x, 2, y] = bb
            H[0, x, 2, y] = ab
            H[2, y, 0, x] = ab
    # the chain rule to the nodes (i: +a, j: -a - b, k: +b), written out: each block is the
    # transpose of its mirror bit for bit, so the assembled H is exactly symmetric
    aa, bb, ab, ba = H[0, :, 0], H[2, :, 2], H[0, :, 2], H[2, :, 0]  # (d, d, T)
    ij = -(aa + ab)
    kj = -(ba + bb)
    H[0, :, 1] = ij
    H[1, :, 0] = ij.swapaxes(0, 1)
    H[2, :, 1] = kj
    H[1, :, 2] = kj.swapaxes(0, 1)
    H[1, :, 1] = (aa + bb) + (ab + ba)
    return H.transpose(4, 0, 1, 2, 3).reshape(n_t, 3 * d, 3 * d)
