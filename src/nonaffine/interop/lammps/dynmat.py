"""The ``lammps`` Hessian route: LAMMPS ``dynamical_matrix``, z dropped, masses undone.

``dynamical_matrix`` displaces every atom in x, y and z (6N force evaluations) and writes a
dense 3N x 3N file of 72 N^2 bytes, so this route is for small and medium networks; the
``lammps-colored`` route (:mod:`.colored`) scales to paper-size ones.

Two runners: ``python`` (the in-process :class:`~.session.LammpsSession`, serial) and ``deck``
(``inputs/dynmat.lmp`` through ``lmp``, or ``mpiexec -n P lmp`` for P > 1).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import InputError, LammpsError
from ..io.lammps_dynmat import read_dynmat
from .deck import run_deck
from .paths import deck_path
from .session import box_holding_nodes, cutoff_for, network_session

DEFAULT_DELTA = 1e-5
#: The dense file holds 72 N^2 bytes: refuse networks whose file would exceed this.
DEFAULT_MAX_BYTES = 4e9


@dataclass(frozen=True)
class DynmatInfo:
    """How the dynamical matrix was made: ``runner`` ('python' or 'deck'), ``nprocs``,
    ``delta`` (length units), ``n_force_calls`` (6N), ``file_bytes``, ``seconds`` in LAMMPS,
    ``peak_rss_bytes`` of the LAMMPS process (deck runner only)."""

    runner: str
    nprocs: int
    delta: float
    n_force_calls: int
    file_bytes: int
    seconds: float
    peak_rss_bytes: int | None


def check_dense_size(net, max_bytes: float = DEFAULT_MAX_BYTES) -> None:
    """Raise InputError if the 3N x 3N dynamical matrix of ``net`` would exceed ``max_bytes``."""
    need = 72 * net.n_nodes**2
    if need > max_bytes:
        raise InputError(
            f"the dense dynamical matrix of {net.n_nodes} nodes needs {need / 1e9:.1f} GB "
            f"(72 N^2 bytes, limit {max_bytes / 1e9:.1f} GB): use the lammps-colored route"
        )


def dynmat_hessian(
    net,
    *,
    data=None,
    coeffs=None,
    runner: str = "python",
    nprocs: int = 1,
    delta: float | None = None,
    max_bytes: float = DEFAULT_MAX_BYTES,
) -> tuple[sp.csr_matrix, DynmatInfo]:
    """The dN x dN Hessian of ``net`` at its own positions from LAMMPS ``dynamical_matrix``.

    Parameters
    ----------
    net : Network
    data : path, optional
        The data file ``net`` was read from; LAMMPS reads it (with its own coefficients).
        Default: a data file written from ``net``.
    runner : {'python', 'deck'}
        In-process (serial only) or ``inputs/dynmat.lmp`` with ``minimize no``.
    nprocs : int
        MPI ranks for the deck runner (``mpiexec -n nprocs lmp``).
    delta : float, optional
        Displacement; default 1e-5 times the median bond length.

    Atom IDs other than 1..N (gaps, any numbering) are renumbered 1..N in ascending order on
    the way in (``dynamical_matrix`` indexes rows as if IDs were 1..N), so the matrix comes
    back in ``net``'s node order.
    """
    check_dense_size(net, max_bytes)
    if delta is None:
        delta = DEFAULT_DELTA * (float(np.median(net.bond_lengths())) if net.n_bonds else 1.0)
    if runner == "python" and nprocs != 1:
        raise InputError("the in-process dynamical matrix runs serially; use runner='deck' for MPI")
    with tempfile.TemporaryDirectory(prefix="nonaffine-dynmat-") as tmp:
        out = Path(tmp) / "dynmat.bin"
        t0 = time.perf_counter()
        rss = None
        if runner == "python":
            with network_session(net, data=data, coeffs=coeffs) as s:
                if s.nprocs != 1:
                    raise LammpsError(
                        "the in-process dynamical matrix needs one MPI rank; "
                        "run the deck with mpiexec instead (runner='deck')"
                    )
                s.dynamical_matrix(out, delta=delta)
        elif runner == "deck":
            from .renumber import ids_are_consecutive, renumber_data_file

            if data is None:
                from dataclasses import replace

                from ..io.lammps_data import write_lammps_data

                data = Path(tmp) / "network.data"
                write_lammps_data(replace(box_holding_nodes(net), atom_id_n=np.arange(1, net.n_nodes + 1)), data)
            elif not ids_are_consecutive(net.atom_id_n):
                # dynamical_matrix indexes atoms as if their IDs were 1..N (renumber.py)
                data = renumber_data_file(data, Path(tmp) / "renumbered.data", net.atom_id_n)
            variables = {
                "data": Path(data).resolve(),
                "out": out,
                "minimize": "no",
                "delta": repr(float(delta)),
                "cut": repr(cutoff_for(net)),
                "dim": net.dimension,
            }
            if coeffs is not None:  # the lines nonaffine writes, never the user's file (coeff_include)
                from .coeff_include import write_coefficient_include
                from .session import data_file_styles

                variables["coeffs"] = write_coefficient_include(
                    coeffs, Path(tmp) / "coeffs.lmp", angle_style=data_file_styles(data)["angle_style"]
                )
            res = run_deck(deck_path("dynmat.lmp"), variables, nprocs=nprocs)
            rss = res.peak_rss_bytes
        else:
            raise ValueError(f"unknown runner {runner!r}")
        seconds = time.perf_counter() - t0
        if not out.is_file():
            raise LammpsError("LAMMPS finished but wrote no dynamical matrix")
        size = out.stat().st_size
        H = read_dynmat(out, net.n_nodes, masses=net.mass_n, fmt="binary", dim=net.dimension)
    info = DynmatInfo(
        runner=runner,
        nprocs=nprocs,
        delta=float(delta),
        n_force_calls=6 * net.n_nodes,
        file_bytes=size,
        seconds=seconds,
        peak_rss_bytes=rss,
    )
    return H, info
