"""Networks as ``ase.Atoms``, an ASE calculator that drives LAMMPS, and the ``ase`` Hessian route.

:func:`network_to_atoms` keeps everything a :class:`~nonaffine.network.Network` holds:

- ``arrays``: ``atom_id`` (N,) int, ``top`` and ``bottom`` (N,) bool, masses as ASE masses;
- ``info``: ``bond_i``, ``bond_j`` (0-based node indices), ``bond_k``, ``bond_l0`` (B,);
  ``triplet_i``, ``triplet_j`` (centre), ``triplet_k``, ``triplet_c`` (T,); ``box_x`` (float or
  None), ``box_lo``, ``box_hi`` (2,), ``bending_form``.

Positions get z = 0; the cell is (box_x, y extent, 1) with pbc (True, False, False) for a
network periodic in x. :func:`atoms_to_network` is the inverse (a round trip is exact).

The ``ase`` route (:func:`ase_hessian`) runs ASE's own finite differences
(``ase.vibrations.Vibrations``, central, +-x, +-y, +-z on every atom) with
:class:`LammpsNetworkCalculator`, which sends x and y to LAMMPS and returns zero z forces, so
2D needs no special cell handling; the x/y block of ASE's Hessian is the result. ASE's
``LAMMPSlib`` is not used: it needs metal units and ``dimension 2`` breaks its ``set_cell``.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from ..network import Network

_INFO_KEYS = ("bond_i", "bond_j", "bond_k", "bond_l0", "triplet_i", "triplet_j", "triplet_k",
              "triplet_c", "box_x", "box_lo", "box_hi")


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
    atoms = Atoms(symbols=["X"] * n, positions=pos, cell=cell,
                  pbc=(net.box_x is not None, False, net.box_z is not None))
    atoms.set_masses(net.mass_n)
    atoms.set_array("atom_id", np.array(net.atom_id_n))
    top = np.zeros(n, bool)
    top[net.top_n] = True
    bottom = np.zeros(n, bool)
    bottom[net.bottom_n] = True
    atoms.set_array("top", top)
    atoms.set_array("bottom", bottom)
    atoms.info.update(
        bond_i=np.array(net.i_b), bond_j=np.array(net.j_b), bond_k=np.array(net.k_b),
        bond_l0=np.array(net.l0_b), triplet_i=np.array(net.i_t), triplet_j=np.array(net.j_t),
        triplet_k=np.array(net.k_t), triplet_c=np.array(net.c_t), box_x=net.box_x,
        box_lo=np.array(net.box_lo), box_hi=np.array(net.box_hi), bending_form=net.bending_form,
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
        r_nc=np.array(atoms.positions[:, :d]), box_x=info["box_x"], box_z=info.get("box_z"),
        i_b=info["bond_i"], j_b=info["bond_j"], k_b=info["bond_k"], l0_b=info["bond_l0"],
        i_t=info["triplet_i"], j_t=info["triplet_j"], k_t=info["triplet_k"],
        c_t=info["triplet_c"], top_n=top, bottom_n=bottom,
        atom_id_n=arrays["atom_id"] if "atom_id" in arrays else np.arange(1, n + 1),
        mass_n=atoms.get_masses(), box_lo=info["box_lo"], box_hi=info["box_hi"],
        bending_form=info.get("bending_form", "cosine"),
    )


def _calculator_base():
    _need_ase()
    from ase.calculators.calculator import Calculator, all_changes

    return Calculator, all_changes


class LammpsNetworkCalculator:
    """Factory for an ASE calculator computing energy and forces of a network with LAMMPS.

    ``LammpsNetworkCalculator(session)`` returns an ``ase.calculators.calculator.Calculator``
    whose ``calculate`` sends the atoms' x and y (ascending atom-ID order, as the network) to
    ``session`` (a :class:`nonaffine.lammps.session.LammpsSession`) and returns its energy and
    forces, with zero z forces. Units are the data file's own.
    """

    def __new__(cls, session):
        Calculator, all_changes = _calculator_base()

        class _Calc(Calculator):
            implemented_properties = ["energy", "forces"]

            def __init__(self, session):
                super().__init__()
                self.session = session
                self.n_calls = 0

            def calculate(self, atoms=None, properties=("energy", "forces"),
                          system_changes=all_changes):
                super().calculate(atoms, properties, system_changes)
                d = self.session.dim
                f_nd = self.session.forces(self.atoms.positions[:, :d])
                f = np.zeros((len(self.atoms), 3))
                f[:, :d] = f_nd
                self.n_calls += 1
                self.results = {"energy": self.session.energy(), "forces": f}

        _Calc.__name__ = _Calc.__qualname__ = "LammpsNetworkCalculator"
        return _Calc(session)


@dataclass(frozen=True)
class AseInfo:
    """``delta`` (length units), ``n_force_calls`` (6N + 1), ``seconds``."""

    delta: float
    n_force_calls: int
    seconds: float


def ase_hessian(net: Network, *, data=None, coeffs=None,
                delta: float | None = None) -> tuple[sp.csr_matrix, AseInfo]:
    """The dN x dN Hessian from ``ase.vibrations.Vibrations`` with LAMMPS forces.

    ``delta`` defaults to 1e-5 times the median bond length. ASE symmetrises its Hessian. Its
    cache goes to a fresh temporary folder (ASE silently reuses an existing one).
    """
    _need_ase()
    from ase.vibrations import Vibrations

    from ..lammps.session import network_session

    if delta is None:
        delta = 1e-5 * (float(np.median(net.bond_lengths())) if net.n_bonds else 1.0)
    atoms = network_to_atoms(net)
    with network_session(net, data=data, coeffs=coeffs) as s, \
            tempfile.TemporaryDirectory(prefix="nonaffine-ase-") as tmp:
        atoms.calc = LammpsNetworkCalculator(s)
        t0 = time.perf_counter()
        vib = Vibrations(atoms, delta=delta, nfree=2, name=str(Path(tmp) / "vib"))
        with contextlib.redirect_stdout(None):
            vib.run()
        H3 = vib.get_vibrations().get_hessian_2d()
        seconds = time.perf_counter() - t0
        calls = atoms.calc.n_calls
        vib.clean()
    n, d = net.n_nodes, net.dimension
    H = H3.reshape(n, 3, n, 3)[:, :d, :, :d].reshape(d * n, d * n)
    H = sp.csr_matrix(H)
    H.eliminate_zeros()
    return H, AseInfo(delta=float(delta), n_force_calls=calls, seconds=seconds)
