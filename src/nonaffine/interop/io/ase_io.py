"""Networks as ``ase.Atoms`` (both ways). The ``ase`` Hessian route is :mod:`nonaffine.interop.route_ase`.

:func:`network_to_atoms` keeps everything a :class:`~nonaffine.model.network.Network` holds:

- ``arrays``: ``atom_id`` (N,) int, ``top`` and ``bottom`` (N,) bool, masses as ASE masses;
- ``info``: ``bond_i``, ``bond_j`` (0-based node indices), ``bond_k``, ``bond_l0`` (B,);
  ``triplet_i``, ``triplet_j`` (centre), ``triplet_k``, ``triplet_c`` (T,); ``box_x`` (float or
  None), ``box_lo``, ``box_hi`` (2,), ``bending_form``.

Positions get z = 0; the cell is (box_x, y extent, 1) with pbc (True, False, False) for a
network periodic in x. :func:`atoms_to_network` is the inverse (a round trip is exact).
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ...model.network import Network

_INFO_KEYS = (
    "bond_i",
    "bond_j",
    "bond_k",
    "bond_l0",
    "triplet_i",
    "triplet_j",
    "triplet_k",
    "triplet_c",
    "box_x",
    "box_lo",
    "box_hi",
)


def _need_ase():
    try:
        import ase  # noqa: F401
    except ImportError:
        raise InputError("ASE is not installed: pip install 'nonaffine[ase]'") from None


def network_to_atoms(net: Network):
    """An ``ase.Atoms`` holding ``net`` (see the module docstring for where each field goes)."""
    _need_ase()
    from ase import Atoms

    n, d = net.n_nodes, net.dimension
    pos = np.zeros((n, 3))
    pos[:, :d] = net.r_nc
    lx = net.box_x if net.box_x is not None else float(net.box_hi[0] - net.box_lo[0])
    ly = float(net.box_hi[1] - net.box_lo[1])
    lz = 1.0 if d == 2 else (net.box_z if net.box_z is not None else float(net.box_hi[2] - net.box_lo[2]))
    cell = np.diag([lx, ly if ly > 0 else 1.0, lz if lz > 0 else 1.0])
    atoms = Atoms(
        symbols=["X"] * n, positions=pos, cell=cell, pbc=(net.box_x is not None, False, net.box_z is not None)
    )
    atoms.set_masses(net.mass_n)
    atoms.set_array("atom_id", np.array(net.atom_id_n))
    top = np.zeros(n, bool)
    top[net.top_n] = True
    bottom = np.zeros(n, bool)
    bottom[net.bottom_n] = True
    atoms.set_array("top", top)
    atoms.set_array("bottom", bottom)
    atoms.info.update(
        bond_i=np.array(net.i_b),
        bond_j=np.array(net.j_b),
        bond_k=np.array(net.k_b),
        bond_l0=np.array(net.l0_b),
        triplet_i=np.array(net.i_t),
        triplet_j=np.array(net.j_t),
        triplet_k=np.array(net.k_t),
        triplet_c=np.array(net.c_t),
        box_x=net.box_x,
        box_lo=np.array(net.box_lo),
        box_hi=np.array(net.box_hi),
        bending_form=net.bending_form,
    )
    if d == 3:
        atoms.info.update(dimension=3, box_z=net.box_z)
    return atoms


def atoms_to_network(atoms) -> Network:
    """The :class:`Network` stored in ``atoms`` by :func:`network_to_atoms`.

    Raises InputError if ``atoms`` lacks the bond and triplet fields.
    """
    missing = [k for k in _INFO_KEYS if k not in atoms.info]
    if missing:
        raise InputError(f"these Atoms hold no fibre network: info lacks {', '.join(missing)}")
    n = len(atoms)
    info = atoms.info
    arrays = atoms.arrays
    top = np.flatnonzero(arrays["top"]) if "top" in arrays else np.zeros(0, int)
    bottom = np.flatnonzero(arrays["bottom"]) if "bottom" in arrays else np.zeros(0, int)
    d = int(info.get("dimension", 2))
    return Network(
        r_nc=np.array(atoms.positions[:, :d]),
        box_x=info["box_x"],
        box_z=info.get("box_z"),
        i_b=info["bond_i"],
        j_b=info["bond_j"],
        k_b=info["bond_k"],
        l0_b=info["bond_l0"],
        i_t=info["triplet_i"],
        j_t=info["triplet_j"],
        k_t=info["triplet_k"],
        c_t=info["triplet_c"],
        top_n=top,
        bottom_n=bottom,
        atom_id_n=arrays["atom_id"] if "atom_id" in arrays else np.arange(1, n + 1),
        mass_n=atoms.get_masses(),
        box_lo=info["box_lo"],
        box_hi=info["box_hi"],
        bending_form=info.get("bending_form", "cosine"),
    )
