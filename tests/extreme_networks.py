"""Networks at the extremes of the default settings (issue 9 item 2), shared by
tests/test_defaults_extremes.py and benchmarks/agreement_table.py."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian


def lattice(kappa: float):
    """The 20 x 20 diluted triangular lattice at p = 0.8 (bending kappa of stretching 1), its
    largest component with the shear plates intact: with little or no bending it keeps
    dangling parts that are floppy or nearly (the drive does not reach them)."""
    return diluted_triangular(20, 20, 0.8, kappa=kappa, seed=1, prune=True, intact_boundary=True)


def dangling():
    """Floppy dangling parts that the drive does not reach: p = 0.7, no bending, the shear
    plates intact (28 floppy modes, drive share on them 3e-12)."""
    return diluted_triangular(20, 20, 0.7, kappa=0.0, seed=1, prune=True, intact_boundary=True)


def flowing():
    """Floppy parts that the drive moves (the network flows, G' -> 0): near the rigidity
    threshold (p = 0.62), no bending. Its G' at w zeta below about 1e-8 lambda_max is set by
    floppy eigenvalues at the round-off level, which no double-precision route resolves."""
    return diluted_triangular(16, 14, 0.62, kappa=0.0, seed=3, prune=True, intact_boundary=True)


def floating():
    """Floating pieces: a rigid disc inside the network cut loose (every bond and bending
    triplet across its rim removed) and three nodes stripped of all their bonds; bending 1e-6."""
    net = diluted_triangular(20, 20, 0.8, kappa=1e-6, seed=1, prune=True, intact_boundary=True)
    centre = net.r_nc.mean(axis=0)
    inside = np.linalg.norm(net.r_nc - centre, axis=1) < 2.6
    lone = np.zeros(net.n_nodes, bool)
    lone[np.argsort(np.linalg.norm(net.r_nc - centre - [5.0, 0.0], axis=1))[:1]] = True
    lone[np.argsort(np.linalg.norm(net.r_nc - centre + [5.0, 0.0], axis=1))[:2]] = True
    group = np.where(inside, 1, 0) + np.where(lone, 2 + np.arange(net.n_nodes), 0)
    kb = group[net.i_b] == group[net.j_b]
    kt = (group[net.i_t] == group[net.j_t]) & (group[net.j_t] == group[net.k_t])
    return replace(
        net,
        i_b=net.i_b[kb],
        j_b=net.j_b[kb],
        k_b=net.k_b[kb],
        l0_b=net.l0_b[kb],
        i_t=net.i_t[kt],
        j_t=net.j_t[kt],
        k_t=net.k_t[kt],
        c_t=net.c_t[kt],
    )


NETWORKS = {
    "lattice 20x20 p=0.8, bending 1e-2": lambda: lattice(1e-2),
    "lattice 20x20 p=0.8, bending 1e-6": lambda: lattice(1e-6),
    "lattice 20x20 p=0.8, bending 1e-10": lambda: lattice(1e-10),
    "lattice 20x20 p=0.8, bending 0": lambda: lattice(0.0),
    "dangling floppy parts (p=0.7, bending 0)": dangling,
    "floating pieces (bending 1e-6)": floating,
}
# the drive on floppy modes: G'' is compared, G' only through the error estimate
FLOWING = {"flowing: driven floppy parts (p=0.62, bending 0)": flowing}


def sweep(net, decades: int = 12, n: int = 49, drag: float = 1.0):
    """w from 1e-decades to 1e+decades times the fastest relaxation rate lambda_max / zeta."""
    H = assemble_hessian(net)
    lam_max = float(np.linalg.eigvalsh(H.toarray()).max())
    return lam_max / drag * np.logspace(-decades, decades, n)
