"""Writing LAMMPS data files (the reader is :mod:`nonaffine.interop.io.lammps_data`, which re-exports
:func:`format_lammps_data` and :func:`write_lammps_data`).

Atom types 1 interior, 2 bottom, 3 top (``TYPE_*``). A network carrying strain read-out heights
(``meta[physics.drive.READOUT_KEY]``, the states of the strip under prestress) also gets one
header comment per boundary atom, ``# nonaffine top|bottom ID Y``: LAMMPS skips comments, the
reader takes the boundary sets and the heights from them. 2D networks are written with z = 0 and
``-0.5 0.5 zlo zhi``, 3D ones with their z and z bounds (docs/conventions.md).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ...model.network import Network
from ...util.version import __version__
from .lammps_coeffs import _g

# Atom types written by :func:`write_lammps_data`, so that decks can group the boundary.
TYPE_INTERIOR, TYPE_BOTTOM, TYPE_TOP = 1, 2, 3


# ================================================================================================
# Writing


def _types(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique rows of ``values`` (M, k) and the 1-based type of each row."""
    if values.shape[0] == 0:
        return np.zeros((0, values.shape[1])), np.zeros(0, np.int64)
    uniq, inv = np.unique(values, axis=0, return_inverse=True)
    return uniq, inv.reshape(-1) + 1


def format_lammps_data(net: Network, *, atom_style: str = "angle", title: str | None = None) -> str:
    """The text of a LAMMPS data file for ``net`` (``atom_style`` bond, angle or molecular).

    Atom types: 1 interior, 2 bottom, 3 top (one type per role and mass if masses differ within
    a role). One bond type per distinct (k_b, l0_b), one angle type per distinct c_t. Reading
    the file back gives an equal network if the boundary sets are those of the height rule and
    ``box_hi[0] - box_lo[0] == box_x`` in floating point (LAMMPS itself only sees xhi - xlo).
    """
    if atom_style not in ("bond", "angle", "molecular"):
        raise ValueError(f"unsupported atom_style {atom_style!r}")
    if atom_style == "bond" and net.n_triplets:
        raise ValueError("atom_style bond cannot hold bending triplets; use angle or molecular")
    n = net.n_nodes
    atype = np.full(n, TYPE_INTERIOR)
    atype[net.bottom_n] = TYPE_BOTTOM
    atype[net.top_n] = TYPE_TOP
    # one atom type per (boundary role, mass); keep it simple: the three roles, mass per role
    masses = {}
    for t in (TYPE_INTERIOR, TYPE_BOTTOM, TYPE_TOP):
        m = net.mass_n[atype == t]
        masses[t] = float(m[0]) if m.size else 1.0
    uniform_roles = all(np.all(net.mass_n[atype == t] == masses[t]) for t in masses)
    if not uniform_roles:  # distinct masses: one type per (role, mass)
        key = np.stack([atype, net.mass_n], axis=1)
        uniq, atype = _types(key)
        masses = {i + 1: float(uniq[i, 1]) for i in range(uniq.shape[0])}
    bond_uniq, btype = _types(np.stack([net.k_b, net.l0_b], axis=1))
    ang_uniq, ttype = _types(net.c_t.reshape(-1, 1))
    ids = net.atom_id_n
    lo, hi = np.array(net.box_lo, float), np.array(net.box_hi, float)
    y = net.r_nc[:, 1]
    if net.fully_periodic:  # periodic in y: the box is the cell (atoms outside are images)
        hi[1] = lo[1] + net.box_y
    elif y.min() < lo[1] or y.max() > hi[1]:  # moved nodes (relaxed, jittered): LAMMPS and the reader
        pad = 1e-6 * max(1.0, float(np.ptp(y)))  # need every atom inside the box in free y
        lo[1], hi[1] = min(lo[1], y.min() - pad), max(hi[1], y.max() + pad)
    title = " ".join((title or f"LAMMPS data file written by nonaffine {__version__}").split())
    out = io.StringIO()
    w = out.write
    w(f"{title}\n\n")
    w(f"{n} atoms\n{net.n_bonds} bonds\n")
    if atom_style != "bond":
        w(f"{net.n_triplets} angles\n")
    w(f"{len(masses)} atom types\n{max(len(bond_uniq), 1)} bond types\n")
    if atom_style != "bond":
        w(f"{max(len(ang_uniq), 1)} angle types\n")
    zlohi = f"{_g(lo[2])} {_g(hi[2])}" if net.dimension == 3 else "-0.5 0.5"
    w(f"\n{_g(lo[0])} {_g(hi[0])} xlo xhi\n{_g(lo[1])} {_g(hi[1])} ylo yhi\n{zlohi} zlo zhi\n")
    if net.fully_periodic:  # a triclinic box (LAMMPS shears only those): the cell's own tilt
        w(f"{_g(net.tilt_xy)} 0.0 0.0 xy xz yz\n")
    w(_carried_boundary_lines(net))
    w("\nMasses\n\n")
    w("".join(f"{t} {_g(masses[t])}\n" for t in sorted(masses)))
    if len(bond_uniq):
        w("\nBond Coeffs # harmonic\n\n")
        w("".join(f"{t} {_g(k / 2)} {_g(l0)}\n" for t, (k, l0) in enumerate(bond_uniq, start=1)))
    if atom_style != "bond" and len(ang_uniq):
        w("\nAngle Coeffs # cosine\n\n")
        w("".join(f"{t} {_g(c)}\n" for t, (c,) in enumerate(ang_uniq, start=1)))
    w(f"\nAtoms # {atom_style}\n\n")
    x_n, y_n = net.r_nc[:, 0].tolist(), net.r_nc[:, 1].tolist()
    z_n = net.r_nc[:, 2].tolist() if net.dimension == 3 else [0.0] * n
    w("".join(f"{i} 1 {t} {x!r} {y!r} {z!r}\n" for i, t, x, y, z in zip(ids.tolist(), atype.tolist(), x_n, y_n, z_n)))
    if net.n_bonds:
        w("\nBonds\n\n")
        w(
            "".join(
                f"{b} {t} {i} {j}\n"
                for b, t, i, j in zip(
                    range(1, net.n_bonds + 1), btype.tolist(), ids[net.i_b].tolist(), ids[net.j_b].tolist()
                )
            )
        )
    if atom_style != "bond" and net.n_triplets:
        w("\nAngles\n\n")
        w(
            "".join(
                f"{a} {t} {i} {j} {k}\n"
                for a, t, i, j, k in zip(
                    range(1, net.n_triplets + 1),
                    ttype.tolist(),
                    ids[net.i_t].tolist(),
                    ids[net.j_t].tolist(),
                    ids[net.k_t].tolist(),
                )
            )
        )
    return out.getvalue()


#: header comment lines of a carried boundary: ``# nonaffine top|bottom ID Y`` (module docstring)
CARRIED_PREFIX = "# nonaffine"


def _carried_boundary_lines(net: Network) -> str:
    """Header comments naming each boundary atom and its read-out height, when ``net`` carries
    read-out heights (a state of the strip under prestress, :mod:`nonaffine.physics.prestress`);
    LAMMPS skips them, the reader takes the boundary sets and heights from them."""
    from ...physics.drive import READOUT_KEY

    carried = net.meta.get(READOUT_KEY)
    if not carried or net.fully_periodic:
        return ""
    rows = [("top", i) for i in net.top_n.tolist()] + [("bottom", i) for i in net.bottom_n.tolist()]
    ids = net.atom_id_n
    if not all(int(ids[i]) in carried for _, i in rows):
        return ""
    head = f"\n{CARRIED_PREFIX} boundary sets and strain read-out heights (reference state), one atom a line\n"
    return head + "".join(
        f"{CARRIED_PREFIX} {role} {int(ids[i])} {float(carried[int(ids[i])])!r}\n" for role, i in rows
    )


def write_lammps_data(net: Network, path, *, atom_style: str = "angle") -> None:
    """Write ``net`` as a LAMMPS data file, atomically (temporary file, then rename)."""
    from ...util.atomic import atomic_write_text

    atomic_write_text(Path(path), format_lammps_data(net, atom_style=atom_style))
