"""The ``phonopy`` Hessian route: phonopy's force-constant fit with LAMMPS forces.

The displacement dataset, structures and conversions are :mod:`nonaffine.interop.io.phonopy_io`
(its module docstring says how the cell is built); this module runs the displacements through
LAMMPS and fits the force constants.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..model.network import Network
from .io.phonopy_io import force_constants_to_hessian, network_to_phonopy, xy_dataset


@dataclass(frozen=True)
class PhonopyInfo:
    """``delta`` (length units), ``n_force_calls`` (4N), ``seconds``."""

    delta: float
    n_force_calls: int
    seconds: float


def phonopy_hessian(
    net: Network, *, data=None, coeffs=None, delta: float | None = None
) -> tuple[sp.csr_matrix, PhonopyInfo]:
    """The 2N x 2N Hessian from phonopy force constants with LAMMPS forces (Gamma point,
    symmetry off, x/y displacements only). ``delta`` defaults to 1e-5 x the median bond."""
    from .lammps.session import network_session

    if delta is None:
        delta = 1e-5 * (float(np.median(net.bond_lengths())) if net.n_bonds else 1.0)
    d = net.dimension
    ph = network_to_phonopy(net)
    ph.dataset = xy_dataset(net.n_nodes, delta, d)
    t0 = time.perf_counter()
    forces = np.zeros((2 * d * net.n_nodes, net.n_nodes, 3))
    with network_session(net, data=data, coeffs=coeffs) as s:
        for k, disp in enumerate(ph.dataset["first_atoms"]):
            r = np.array(net.r_nc, dtype=float)
            r[disp["number"]] += np.asarray(disp["displacement"])[:d]
            forces[k, :, :d] = s.forces(r)
        calls = s.n_force_calls
    ph.forces = forces
    ph.produce_force_constants(show_drift=False)
    seconds = time.perf_counter() - t0
    return force_constants_to_hessian(ph.force_constants, d), PhonopyInfo(
        delta=float(delta), n_force_calls=calls, seconds=seconds
    )
