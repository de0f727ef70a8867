"""Matrix-free RPY mobility products by FFT for beads on a lattice (the scalable route's M F).

The lattice networks of this project (diluted triangular lattices, and the peptide gels, which
live on the same triangular lattice) put every node on a site r = r0 + i a1 + j a2 with integer
(i, j), a1 = (s, 0) along the period and a2 = (c, h) across it. With equal bead radii the
regularised periodic RPY mobility (:mod:`nonaffine.physics.mobility_kernels`) of two sites depends only
on the offset (i - i', j - j'): M is block circulant in i (period n_x = L / s) and block
Toeplitz in j. So M F is a discrete convolution of the forces on the full lattice (zero on
empty sites) with the table of 2 x 2 blocks K(di, dj), di = 0..n_x - 1, dj = -(n_y - 1)..n_y - 1:
circular in i, zero padded to 2 n_y in j, by real FFTs (scipy.fft). The table is the very sum
the dense M uses (:func:`pair_blocks`, same image cutoff), so the product equals the dense one
to round-off (tests/test_hydro_krylov.py), with no splitting parameter and no Ewald error.

Cost: the table, about 2 N blocks times the K image shells (once); each product O(N log N) with
3 independent kernel components, for many columns at once. Why not a fast multipole method
or a split Ewald sum: measured (docs/hydrodynamics.md) one fmm3dpy product at 34,000 nodes
takes ~10 s and is free space only, while this product takes a few hundredths of a second, is
exact for the image treatment already tested, and needs no new dependency. Its limit: beads on
a lattice with one radius (a polydisperse or off-lattice network needs the dense product).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from ..errors import InputError
from .mobility_kernels import default_image_cutoff, pair_blocks

LATTICE_TOL = 1e-8  # |r - nearest site| / s above this: not on the lattice


def lattice_indices(r_nc, box_x: float):
    """Integer site indices (i, j) of nodes on a 2D lattice periodic in x, or None.

    Returns ``(i_n, j_n, a1, a2, r0)`` with r = r0 + i a1 + j a2, 0 <= i < n_x = L / s, or None
    when the nodes are not on one (2D only; every row y = y0 + j h, x spacing s dividing L).
    """
    r_nc = np.asarray(r_nc, float)
    if r_nc.ndim != 2 or r_nc.shape[1] != 2 or len(r_nc) < 2 or not box_x:
        return None
    y = r_nc[:, 1]
    ys = np.unique(y)
    if ys.size < 2:
        return None
    h = float(np.min(np.diff(ys)))
    j = np.round((y - ys[0]) / h)
    if np.abs(ys[0] + j * h - y).max() > LATTICE_TOL * h:
        return None
    # x spacing: the smallest positive x difference within a row (periodic in x)
    xs = np.sort(np.mod(r_nc[:, 0], box_x))
    s = np.inf
    for jj in np.unique(j)[:8]:
        row = np.sort(np.mod(r_nc[j == jj, 0], box_x))
        if row.size > 1:
            dx = np.diff(np.r_[row, row[0] + box_x])
            dx = dx[dx > LATTICE_TOL]
            if dx.size:
                s = min(s, float(dx.min()))
    if not np.isfinite(s) or not np.isfinite(h) or h <= 0:
        return None
    nx = int(round(box_x / s))
    if nx < 1 or abs(nx * s - box_x) > LATTICE_TOL * box_x:
        return None
    s = box_x / nx
    x0 = xs[0]
    # row shift c (a2 = (c, h)): j c = x_j - x0 (mod s) in every row; candidates from the row
    # nearest to j = 0 that is not j = 0 itself, the first that fits every node wins
    j0 = j[np.argmin(np.mod(r_nc[:, 0], box_x))]
    jr = j - j0
    others = np.flatnonzero(jr != 0)
    candidates = [0.0]
    if others.size:
        k = others[np.argmin(np.abs(jr[others]))]
        frac = np.mod(r_nc[k, 0] - x0, s)
        candidates = [(frac + m * s) / jr[k] for m in range(int(abs(jr[k])))]
    for c in candidates:
        ipos = (r_nc[:, 0] - x0 - jr * c) / s
        i = np.round(ipos)
        if np.abs(i - ipos).max() <= LATTICE_TOL:
            break
    else:
        return None
    j = jr
    i = np.mod(i, nx).astype(np.int64)
    r0 = np.array([x0, ys[0] + j0 * h])
    return i, j.astype(np.int64), np.array([s, 0.0]), np.array([c, h]), r0


class LatticeMobility:
    """M F by FFT for equal beads on a lattice periodic in x (module docstring).

    Parameters
    ----------
    r_nc : (N, 2) float
        Bead centres (length), on a lattice (:func:`lattice_indices`).
    radius : float
        Bead radius a (length), the same for every bead.
    eta : float
        Viscosity (force time / length^2).
    box_x : float
        Period in x (length).
    image_cutoff : int or None
        Images per side K, ``None``: :func:`default_image_cutoff` of the network (as the dense M).

    Raises
    ------
    InputError
        When the nodes are not on a lattice.
    """

    def __init__(self, r_nc, radius: float, eta: float, box_x: float, image_cutoff: int | None = None):
        r_nc = np.asarray(r_nc, float)
        lat = lattice_indices(r_nc, box_x)
        if lat is None:
            raise InputError("the FFT mobility product needs nodes on a lattice periodic in x")
        self.i_n, self.j_n, a1, a2, _ = lat
        self.j_n = self.j_n - self.j_n.min()
        self.nx = int(round(box_x / a1[0]))
        self.ny = int(self.j_n.max()) + 1
        self.n_nodes = len(r_nc)
        self.K = default_image_cutoff(r_nc, box_x) if image_cutoff is None else int(image_cutoff)
        di = np.arange(self.nx)
        dj = np.arange(-(self.ny - 1), self.ny)
        DI, DJ = np.meshgrid(di, dj, indexing="ij")
        disp = DI[..., None] * a1 + DJ[..., None] * a2  # (nx, 2 ny - 1, 2)
        blk = pair_blocks(disp, radius, radius, eta, box_x, self.K)  # (nx, 2ny-1, 2, 2)
        # convolution table on the padded grid (nx, 2 ny): offset dj < 0 wraps to 2 ny + dj
        self.nyp = 2 * self.ny
        table = np.zeros((2, 2, self.nx, self.nyp))
        jj = np.mod(dj, self.nyp)
        table[:, :, :, jj] = blk.transpose(2, 3, 0, 1)
        self._hat = sfft.rfft2(table, axes=(2, 3))  # (2, 2, nx, ny + 1)

    def __call__(self, F):
        """M F for F (2N,) or (2N, k) (dof order x0, y0, x1, ...)."""
        F = np.asarray(F, float)
        one = F.ndim == 1
        Fk = F.reshape(self.n_nodes, 2, -1)  # (N, 2, k)
        k = Fk.shape[2]
        grid = np.zeros((k, 2, self.nx, self.nyp))
        grid[:, :, self.i_n, self.j_n] = Fk.transpose(2, 1, 0)
        g = sfft.rfft2(grid, axes=(2, 3))
        u = np.einsum("pqab,kqab->kpab", self._hat, g)
        U = sfft.irfft2(u, s=(self.nx, self.nyp), axes=(2, 3))[:, :, self.i_n, self.j_n]  # (k, 2, N)
        U = U.transpose(2, 1, 0).reshape(2 * self.n_nodes, k)
        return U[:, 0] if one else U
