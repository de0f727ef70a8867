"""LAMMPS data files: read and write networks.

Mapping (docs/conventions.md): ``bond_style harmonic`` E = K (r - r0)^2 gives k_b = 2 K, l0_b = r0;
``angle_style cosine`` E = K (1 + cos theta) gives c_t = K; ``angle_style harmonic``
E = K (theta - theta0)^2 is read with c_t = 2 K (theta0 must be 180 degrees). Angles list the
centre atom second.

Atoms are stored in ascending atom ID; x is periodic with box_x = xhi - xlo; the boundary sets
are found by height (:meth:`Network.with_boundary`), or named in the header comments ``# nonaffine
top|bottom ID Y`` with the strain read-out heights (a state of the strip under prestress;
:mod:`.lammps_write`). Dimension (docs/conventions.md, "Three
dimensions"): a file is read as 3D when the caller says so (``dimension=3``) or when the z extent
of its nodes exceeds ``Z_EXTENT_3D`` (1e-9) of the x box length; a 3D network is also periodic in
z, box_z = zhi - zlo. Otherwise z is dropped (2D). A 3D decision on a z extent below
``Z_EXTENT_WARN`` (1e-3) of the x box length warns (z jitter in what may be a 2D file). 2D
networks are written with z = 0 and ``-0.5 0.5 zlo zhi``; 3D ones with their z and z bounds.

Coefficients come from the data file's ``Bond Coeffs`` / ``Angle Coeffs`` sections, or from a
:class:`Coefficients` (a potentials file, command-line options). An explicit ``coeffs`` wins:
if it holds bond coefficients they replace the file's ``Bond Coeffs`` section as a whole, and
likewise for angles; a part it leaves empty is taken from the file.

Every malformed or unsupported input raises :class:`~nonaffine.errors.DataFileError` naming the
file and, where there is one, the 1-based line.

Reading is a pipeline of small steps: text -> lines split into header and sections
(:func:`~.lammps_sections._scan`) -> header keywords (``_parse_header``) -> section tables
parsed column-wise with numpy (``_Table``) -> atoms, masses, bonds, angles, coefficients ->
:class:`Network`. The modules: :mod:`.lammps_coeffs` (coefficients, potentials files, the
text of a source), :mod:`.lammps_sections` (header, sections, tables), this one (atoms,
topology, the pipeline), :mod:`.lammps_data_coeffs` (the constants: the file's Coeffs sections
or explicit coefficients), :mod:`.lammps_write` (writing). The public names are importable
from here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from ...errors import DataFileError, InputError, NetworkError
from ...model.network import Network, minimum_image
from ...physics.drive import READOUT_KEY
from .lammps_coeffs import (  # noqa: F401  (public names re-exported: the module's API)
    ANGLE_STYLES,
    BOND_STYLES,
    Coefficients,
    _read_text,
    format_coefficients,
    parse_coeff_options,
    read_coefficients,
)
from .lammps_data_coeffs import _choose, _constants, _style_of
from .lammps_sections import (  # noqa: F401  (_SECTIONS: lammps/renumber.py)
    _ATOM_COLUMNS,
    _MAX_TOPOLOGY,
    _SECTIONS,
    _STYLE_BY_COLUMNS,
    _UNSUPPORTED_SECTIONS,
    _check_section_lengths,
    _Header,
    _per_type,
    _scan,
    _Section,
    _Table,
    _type_labels,
)
from .lammps_write import (  # noqa: F401
    TYPE_BOTTOM,
    TYPE_INTERIOR,
    TYPE_TOP,
    format_lammps_data,
    write_lammps_data,
)

Z_EXTENT_3D = 1e-9  # z extent / x box length above which a file is 3D unless told otherwise
Z_EXTENT_WARN = 1e-3  # a 3D decision on an extent below this (relative) is said aloud


# ================================================================================================
# Reading: atoms, masses, bonds, angles


@dataclass
class _Atoms:
    id_n: np.ndarray
    type_n: np.ndarray
    r_nc: np.ndarray
    style: str


def _atom_style(sec: _Section, requested: str | None, name: str) -> str:
    style = requested or sec.style
    if style is None:
        first = sec.text_l[0].split() if sec.text_l else []
        if len(first) not in _STYLE_BY_COLUMNS:
            raise DataFileError(
                name,
                int(sec.line_l[0]) if len(sec.line_l) else sec.line,
                f"cannot infer the atom style from {len(first)} columns; name it as 'Atoms # STYLE'",
            )
        return _STYLE_BY_COLUMNS[len(first)]
    if style not in _ATOM_COLUMNS:
        where = "requested" if requested else f"named on line {sec.line}"
        raise DataFileError(
            name,
            None if requested else sec.line,
            f"unsupported atom style '{style}' ({where}; supported: {', '.join(_ATOM_COLUMNS)})",
        )
    return style


#: An atom may lie this far (relative to the box height) outside the box in the free direction y:
#: round-off of a box written from the atoms' extent; LAMMPS would lose an atom beyond it.
BOX_TOL = 1e-6


def _check_free_direction(tab, ids: np.ndarray, y: np.ndarray, header: _Header, name: str) -> None:
    """Every atom inside the box in y, the free direction (x is periodic: any x is an image)."""
    if "ylo yhi" not in header.box:
        return
    lo, hi = header.box["ylo yhi"]
    tol = BOX_TOL * max(hi - lo, 1.0)
    out = np.flatnonzero((y < lo - tol) | (y > hi + tol))
    if out.size:
        i = int(out[0])
        raise DataFileError(
            name,
            tab.line(i),
            f"atom {ids[i]} at y = {y[i]:g} is outside the box ({lo:g} {hi:g} ylo yhi) in y, its free direction",
        )


def _parse_atoms(sec: _Section, header: _Header, style: str, labels, name: str, periodic: bool = False) -> _Atoms:
    cols = _ATOM_COLUMNS[style]
    nc = len(cols)
    tab = _Table(sec, (nc, nc + 3), name)
    ids = tab.ints(cols.index("id"), "atom ID")
    if np.any(ids < 1):
        i = int(np.flatnonzero(ids < 1)[0])
        raise DataFileError(name, tab.line(i), f"atom ID {ids[i]} must be positive")
    atype = tab.types(cols.index("type"), "atom", header.counts.get("atom types", 0), labels)
    if "mol" in cols:
        tab.ints(cols.index("mol"), "molecule ID")
    if "q" in cols:
        tab.floats(cols.index("q"), "charge")
    x = tab.floats(cols.index("x"), "x coordinate")
    y = tab.floats(cols.index("y"), "y coordinate")
    z = tab.floats(cols.index("z"), "z coordinate")
    if not periodic:
        _check_free_direction(tab, ids, y, header, name)
    tab.image_flags(nc)
    order = np.argsort(ids, kind="stable")
    sid = ids[order]
    dup = np.flatnonzero(sid[1:] == sid[:-1])
    if dup.size:
        i = int(order[dup[0] + 1])
        first = tab.line(order[dup[0]])
        raise DataFileError(name, tab.line(i), f"duplicate atom ID {ids[i]} (also on line {first})")
    return _Atoms(sid, atype[order], np.stack([x[order], y[order], z[order]], axis=1), style)


def _masses(sections, header: _Header, atoms: _Atoms, labels, name: str) -> np.ndarray:
    """Mass of each atom from the Masses section (1 when the file has none)."""
    sec = sections.get("Masses")
    if sec is None:
        return np.ones(atoms.id_n.size)
    tab = _Table(sec, (2,), name)
    nt = header.counts.get("atom types", 0)
    t = tab.types(0, "atom", nt, labels)
    _per_type(tab, t, "atom")
    m = tab.floats(1, "mass")
    if np.any(m <= 0):
        i = int(np.flatnonzero(m <= 0)[0])
        raise DataFileError(name, tab.line(i), f"mass {m[i]} of atom type {t[i]} must be positive")
    mass_of_type = np.full(nt + 1, np.nan)
    mass_of_type[t] = m
    return mass_of_type[atoms.type_n]


def _atom_index(tab: _Table, ids: np.ndarray, sorted_ids: np.ndarray, what: str) -> np.ndarray:
    """Node indices of the atom IDs ``ids`` (M,) taken from ``tab``; a missing ID is an error."""
    idx = np.searchsorted(sorted_ids, ids)
    idx_c = np.minimum(idx, sorted_ids.size - 1)
    bad = sorted_ids[idx_c] != ids
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DataFileError(
            tab.name, tab.line(i), f"{what} refers to atom ID {ids[i]}, which is not in the Atoms section"
        )
    return idx_c


def _topology(sections, key: str, natoms: int, header: _Header, atoms: _Atoms, labels, name: str):
    """Types, node indices (one array per atom column) and table of the Bonds or Angles section."""
    sec = sections.get(key)
    kind = key[:-1].lower()
    if sec is None or not sec.text_l:
        return np.zeros(0, np.int64), [np.zeros(0, np.int64)] * natoms, None
    tab = _Table(sec, (2 + natoms,), name)
    tab.ints(0, f"{kind} ID")
    t = tab.types(1, kind, header.counts.get(f"{kind} types", 0), labels)
    idx = [_atom_index(tab, tab.ints(2 + a, "atom ID"), atoms.id_n, kind) for a in range(natoms)]
    for a in range(natoms):
        for b in range(a + 1, natoms):
            same = idx[a] == idx[b]
            if same.any() and (natoms == 2 or 1 in (a, b)):
                i = int(np.flatnonzero(same)[0])
                raise DataFileError(name, tab.line(i), f"{kind} repeats atom {atoms.id_n[idx[a][i]]}")
    return t, idx, tab


def _check_bond_lengths(tab, i_b, j_b, r_nc, box_x, name, box_z=None, box_y=None, tilt_xy=0.0) -> None:
    """No bond of zero length, which Network would refuse without naming the line."""
    if tab is None:
        return
    d = minimum_image(r_nc[j_b] - r_nc[i_b], box_x, box_z, box_y, tilt_xy)
    zero = np.flatnonzero(np.linalg.norm(d, axis=1) <= 0)
    if zero.size:
        i = int(zero[0])
        raise DataFileError(name, tab.line(i), "bond has zero length (after the minimum image in x)")


def _check_not_a_cell(tab, i_b, j_b, r_nc, box_y, name) -> None:
    """A file with an ``xy xz yz`` line (a triclinic box: periodic in y for LAMMPS, and how
    nonaffine writes fully periodic cells) read as free in y: refuse it when a bond spans more
    than half the box height, a bond across the cell boundary, which the free-y reading would
    turn into a long stretched bond."""
    if tab is None or i_b.size == 0:
        return
    dy = np.abs(r_nc[j_b, 1] - r_nc[i_b, 1])
    far = np.flatnonzero(dy > 0.5 * box_y)
    if far.size:
        raise DataFileError(
            name,
            tab.line(int(far[0])),
            "the box is triclinic (an 'xy xz yz' line) and this "
            "bond crosses it in y: a fully periodic cell, read it as periodic "
            '(--protocol affine-solvent, [drive] protocol = "affine-solvent", periodic=True)',
        )


def _box(header: _Header, name: str, periodic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    for key in ("xlo xhi", "ylo yhi"):
        if key not in header.box:
            raise DataFileError(name, None, f"the header has no '{key}' line")
    for key, (lo, hi) in ((k, header.box[k]) for k in ("xlo xhi", "ylo yhi", "zlo zhi") if k in header.box):
        if not hi > lo:
            raise DataFileError(name, header.line[key], f"'{lo} {hi} {key}': the box must have positive size")
    tilt = header.box.get("xy xz yz", (0.0, 0.0, 0.0))
    if periodic and any(v != 0 for v in tilt[1:]):
        raise DataFileError(name, header.line["xy xz yz"], "only an xy tilt is supported (xz and yz must be 0)")
    if not periodic and any(v != 0 for v in tilt):
        raise DataFileError(
            name,
            header.line["xy xz yz"],
            "triclinic boxes (non-zero xy xz yz tilt) are only read as fully periodic networks (periodic=True)",
        )
    (xlo, xhi), (ylo, yhi) = header.box["xlo xhi"], header.box["ylo yhi"]
    zlo, zhi = header.box.get("zlo zhi", (-0.5, 0.5))
    return np.array([xlo, ylo, zlo]), np.array([xhi, yhi, zhi])


def _dimension(r_n3: np.ndarray, box_x: float, requested: int | None, header: _Header, name: str) -> int:
    """2 or 3: as requested, else 3 when the nodes' z extent exceeds Z_EXTENT_3D box_x."""
    extent = float(np.ptp(r_n3[:, 2])) if r_n3.shape[0] else 0.0
    if requested is not None:
        if requested not in (2, 3):
            raise InputError(f"dimension must be 2 or 3, got {requested}")
        if requested == 2 and extent > Z_EXTENT_3D * box_x:
            raise DataFileError(
                name,
                None,
                f"read as 2D, but the nodes' z extent is {extent:g} "
                f"({extent / box_x:.1e} of the x box length): "
                "read it as 3D, or flatten z in the file",
            )
        return requested
    if extent <= Z_EXTENT_3D * box_x:
        return 2
    if extent < Z_EXTENT_WARN * box_x:
        import warnings

        warnings.warn(
            f"{name}: read as 3D because the nodes' z extent is {extent:g} "
            f"({extent / box_x:.1e} of the x box length); if this is z jitter in a 2D "
            "file, flatten z or read it with dimension 2",
            stacklevel=3,
        )
    return 3


def _check_supported(header: _Header, sections, name: str) -> None:
    """Atoms present; no dihedrals, impropers or extended particles (their energy would be lost)."""
    for key in ("dihedrals", "impropers", "ellipsoids", "lines", "triangles", "bodies"):
        if header.counts.get(key, 0) > 0:
            raise DataFileError(
                name, header.line[key], f"{key} are not supported (the header declares {header.counts[key]})"
            )
    for key in _UNSUPPORTED_SECTIONS:
        if key in sections:
            raise DataFileError(name, sections[key].line, f"'{key}' sections are not supported")
    if "Atoms" not in sections:
        raise DataFileError(name, None, "the file has no 'Atoms' section")
    if header.counts.get("atoms", 0) == 0:
        raise DataFileError(name, sections["Atoms"].line, "the file has no atoms")


def _check_topology(header: _Header, style: str, name: str) -> None:
    for level, key in ((1, "bonds"), (2, "angles")):
        if header.counts.get(key, 0) > 0 and _MAX_TOPOLOGY[style] < level:
            raise DataFileError(name, header.line[key], f"atom style '{style}' cannot hold {key}")


_CARRIED_RE = re.compile(r"^# nonaffine (top|bottom) (\d+) (\S+)[ \t]*$", re.MULTILINE)


def _carried_boundary(text: str):
    """(top IDs, bottom IDs, {ID: height}) from the header comments of a carried boundary
    (:func:`.lammps_write._carried_boundary_lines`), or None when the file has none."""
    rows = _CARRIED_RE.findall(text)
    if not rows:
        return None
    top = [int(i) for role, i, _ in rows if role == "top"]
    bottom = [int(i) for role, i, _ in rows if role == "bottom"]
    return top, bottom, {int(i): float(y) for _, i, y in rows}


def read_lammps_data(
    source,
    *,
    coeffs: Coefficients | None = None,
    boundary_tol: float | None = None,
    atom_style: str | None = None,
    allow_no_bonds: bool = False,
    dimension: int | None = None,
    periodic: bool = False,
) -> Network:
    """Read a LAMMPS data file as a :class:`Network`.

    Parameters
    ----------
    source : str, Path or text stream
        The data file (a ``.gz`` path is decompressed).
    coeffs : Coefficients, optional
        Bond / angle coefficients. Where it defines bonds (angles) it replaces the file's
        ``Bond Coeffs`` (``Angle Coeffs``) section; otherwise the file's section is used.
    boundary_tol : float, optional
        Height tolerance of the boundary sets (default: :func:`default_boundary_tol`).
    atom_style : str, optional
        Overrides the ``Atoms # style`` comment: atomic, charge, bond, angle, molecular, full.
        Without either, the style is inferred from the number of columns.
    allow_no_bonds : bool
        Read a file without bonds (atomic styles) instead of refusing it: such a network has
        no response to compute.
    dimension : 2, 3 or None
        Read as 2D or 3D; ``None`` decides from the nodes' z extent (module docstring). Asking
        for 2D when the nodes do not share one z is an error, not a silent projection.

    Returns
    -------
    Network
        Nodes in ascending atom ID, box_x = xhi - xlo, masses from ``Masses`` (1 if absent).
        ``meta`` holds ``source``, ``title``, ``atom_style``, ``bond_style`` and ``angle_style``
        (no per-atom data: :meth:`Network.subnetwork` would not keep it in step).

    Raises
    ------
    DataFileError
        For every malformed or unsupported file, naming the file and line.
    """
    text, name = _read_text(source)
    header, sections, eof = _scan(text, name)
    _check_section_lengths(header, sections, eof, name)
    _check_supported(header, sections, name)
    style = _atom_style(sections["Atoms"], atom_style, name)
    _check_topology(header, style, name)
    lo, hi = _box(header, name, periodic)
    labels = {k: _type_labels(sections, k, header, name) for k in ("atom", "bond", "angle")}
    atoms = _parse_atoms(sections["Atoms"], header, style, labels["atom"], name, periodic)
    mass_n = _masses(sections, header, atoms, labels["atom"], name)
    box_x = float(hi[0] - lo[0])
    d = _dimension(atoms.r_nc, box_x, dimension, header, name)
    r_nc, lo, hi = atoms.r_nc[:, :d], lo[:d], hi[:d]
    box_z = float(hi[2] - lo[2]) if d == 3 else None
    bt, (i_b, j_b), btab = _topology(sections, "Bonds", 2, header, atoms, labels["bond"], name)
    if i_b.size == 0 and not allow_no_bonds:
        raise DataFileError(name, None, "the network has no bonds (a 'Bonds' section is needed)")
    box_y = float(hi[1] - lo[1]) if periodic else None
    tilt_xy = float(header.box.get("xy xz yz", (0.0,))[0]) if periodic else 0.0
    _check_bond_lengths(btab, i_b, j_b, r_nc, box_x, name, box_z, box_y, tilt_xy)
    if not periodic and "xy xz yz" in header.box:
        _check_not_a_cell(btab, i_b, j_b, r_nc, float(hi[1] - lo[1]), name)
    at, (i_t, j_t, k_t), atab = _topology(sections, "Angles", 3, header, atoms, labels["angle"], name)
    bc = _choose(coeffs, sections, "bond", header, labels["bond"], name)
    ac = _choose(coeffs, sections, "angle", header, labels["angle"], name)
    k_b, l0_b = _constants("bond", bc, bt, btab, name)
    (c_t,) = _constants("angle", ac, at, atab, name)
    meta = {
        "source": name,
        "title": header.title,
        "atom_style": style,
        "bond_style": _style_of(bc, "bond"),
        "angle_style": _style_of(ac, "angle"),
    }
    if d == 3:
        meta["dimension"] = 3
    if periodic:
        meta["periodic"] = True
    try:
        net = Network(
            r_nc,
            box_x,
            i_b,
            j_b,
            k_b,
            l0_b,
            i_t,
            j_t,
            k_t,
            c_t,
            top_n=np.zeros(0, np.int64),
            bottom_n=np.zeros(0, np.int64),
            atom_id_n=atoms.id_n,
            mass_n=mass_n,
            box_lo=lo,
            box_hi=hi,
            meta=meta,
            box_z=box_z,
            box_y=box_y,
            tilt_xy=tilt_xy,
        )
        if periodic:
            return net
        carried = _carried_boundary(text)
        if carried is None:
            return net.with_boundary(tol=boundary_tol)
        top, bottom, heights = carried
        return replace(net.with_boundary_ids(top, bottom), meta={**net.meta, READOUT_KEY: heights})
    except NetworkError as e:
        raise DataFileError(name, None, str(e)) from None
