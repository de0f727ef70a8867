"""The ``ase`` Hessian route: ASE's own finite differences with LAMMPS forces.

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

from ..model.network import Network
from .io.ase_io import _need_ase, network_to_atoms


def _calculator_base():
    _need_ase()
    from ase.calculators.calculator import Calculator, all_changes

    return Calculator, all_changes


class LammpsNetworkCalculator:
    """Factory for an ASE calculator computing energy and forces of a network with LAMMPS.

    ``LammpsNetworkCalculator(session)`` returns an ``ase.calculators.calculator.Calculator``
    whose ``calculate`` sends the atoms' x and y (ascending atom-ID order, as the network) to
    ``session`` (a :class:`nonaffine.interop.lammps.session.LammpsSession`) and returns its energy and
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

            def calculate(self, atoms=None, properties=("energy", "forces"), system_changes=all_changes):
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


def ase_hessian(net: Network, *, data=None, coeffs=None, delta: float | None = None) -> tuple[sp.csr_matrix, AseInfo]:
    """The dN x dN Hessian from ``ase.vibrations.Vibrations`` with LAMMPS forces.

    ``delta`` defaults to 1e-5 times the median bond length. ASE symmetrises its Hessian. Its
    cache goes to a fresh temporary folder (ASE silently reuses an existing one).
    """
    _need_ase()
    from ase.vibrations import Vibrations

    from .lammps.session import network_session

    if delta is None:
        delta = 1e-5 * (float(np.median(net.bond_lengths())) if net.n_bonds else 1.0)
    atoms = network_to_atoms(net)
    with (
        network_session(net, data=data, coeffs=coeffs) as s,
        tempfile.TemporaryDirectory(prefix="nonaffine-ase-") as tmp,
    ):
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
