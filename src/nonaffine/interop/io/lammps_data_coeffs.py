"""The bond and angle constants of a LAMMPS data file, for :func:`.lammps_data.read_lammps_data`:
from explicit :class:`~.lammps_coeffs.Coefficients` (a potentials file, options) or from the
file's own ``Bond Coeffs`` / ``Angle Coeffs`` sections, checked against the types the topology
uses and converted to the network's k, l0 (bonds) and c (angles) by the conventions of
:mod:`.lammps_coeffs` (docs/conventions.md).

Letters: u coefficient type row, k coefficient column, b bond, t triplet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import DataFileError
from .lammps_coeffs import ANGLE_STYLES, BOND_STYLES, Coefficients
from .lammps_sections import _Header, _per_type, _Table


@dataclass(frozen=True)
class _TypeTable:
    """Coefficients of a data file's Coeffs section: ``c_uk`` (U, k) for the sorted types ``type_u``."""

    style: str
    type_u: np.ndarray
    c_uk: np.ndarray


def _file_coefficients(sections, kind: str, header: _Header, labels, name: str) -> _TypeTable | None:
    """The data file's ``Bond Coeffs`` or ``Angle Coeffs`` section (None if there is none)."""
    sec = sections.get(f"{kind.capitalize()} Coeffs")
    if sec is None:
        return None
    styles = BOND_STYLES if kind == "bond" else ANGLE_STYLES
    style = sec.style or ("harmonic" if kind == "bond" else "cosine")
    if style not in styles:
        raise DataFileError(
            name, sec.line, f"unsupported {kind}_style '{style}' in '{sec.name}' (supported: {', '.join(styles)})"
        )
    tab = _Table(sec, (1 + styles[style],), name)
    t = tab.types(0, kind, header.counts.get(f"{kind} types", 0), labels)
    _per_type(tab, t, kind)
    c = np.stack([tab.floats(1 + j, f"{kind} coefficient") for j in range(styles[style])], axis=1)
    order = np.argsort(t)
    return _TypeTable(style, t[order], c[order])


def _coefficient_rows(source, kind: str, used: np.ndarray) -> tuple[str | None, np.ndarray, np.ndarray]:
    """Style, coefficients (U, k) of the used types and a mask of the types that have none."""
    if isinstance(source, _TypeTable):
        idx = np.minimum(np.searchsorted(source.type_u, used), source.type_u.size - 1)
        return source.style, source.c_uk[idx], source.type_u[idx] != used
    if source is None:
        return None, np.zeros((used.size, 0)), np.ones(used.size, bool)
    lookup = getattr(source, kind)
    rows = [lookup(typ) for typ in used.tolist()]
    missing = np.array([c is None for c in rows])
    width = len(next((c for c in rows if c is not None), ()))
    c_uk = np.array([(np.nan,) * width if c is None else c for c in rows], dtype=float)
    return getattr(source, f"{kind}_style"), c_uk.reshape(used.size, width), missing


def _constants(kind: str, source, t: np.ndarray, tab, name: str):
    """Per-item constants from per-type coefficients: (k_b, l0_b) for bonds, (c_t,) for angles.

    ``source`` is a :class:`Coefficients`, a :class:`_TypeTable` or None.
    """
    if t.size == 0:
        return (np.zeros(0),) * (2 if kind == "bond" else 1)
    used, first = np.unique(t, return_index=True)
    style, c_uk, missing = _coefficient_rows(source, kind, used)
    if missing.any():
        i = int(np.flatnonzero(missing)[0])
        raise DataFileError(
            name,
            tab.line(first[i]),
            f"no coefficients for {kind} type {used[i]} "
            f"(give a '{kind.capitalize()} Coeffs' section "
            f"or {kind}_coeff lines)",
        )
    values = _convert_coeffs(kind, style, c_uk, used, tab.line_l[first], name)
    table = np.zeros((int(used.max()) + 1, len(values)))
    table[used] = np.stack(values, axis=1)
    return tuple(table[t, j] for j in range(table.shape[1]))


def _convert_coeffs(kind, style, c_uk, used, line_u, name) -> tuple[np.ndarray, ...]:
    """LAMMPS coefficients ``c_uk`` of the used types -> network constants (docs/conventions.md).

    ``line_u`` is the first line using each type, for error messages.
    """
    bad = np.flatnonzero(c_uk[:, 0] <= 0 if kind == "bond" else c_uk[:, 0] < 0)
    if bad.size:  # a zero bond K is no bond; a zero angle K is kappa = 0 (central forces), allowed
        u = bad[0]
        what = "stiffness K must be positive" if kind == "bond" else "bending constant K must be >= 0"
        raise DataFileError(name, int(line_u[u]), f"{kind} type {used[u]}: {what}, got {c_uk[u, 0]:g}")
    if kind == "bond":  # harmonic: E = K (r - r0)^2
        bad = np.flatnonzero(c_uk[:, 1] < 0)
        if bad.size:
            u = bad[0]
            raise DataFileError(name, int(line_u[u]), f"bond type {used[u]} has negative rest length {c_uk[u, 1]}")
        return 2.0 * c_uk[:, 0], c_uk[:, 1]
    if style == "cosine":  # E = K (1 + cos theta)
        return (c_uk[:, 0],)
    bad = np.flatnonzero(np.abs(c_uk[:, 1] - 180.0) > 1e-9)  # harmonic: E = K (theta - theta0)^2
    if bad.size:
        u = bad[0]
        raise DataFileError(
            name,
            int(line_u[u]),
            f"angle type {used[u]} has theta0 = {c_uk[u, 1]} "
            "degrees; only straight fibres (theta0 = 180) "
            "are supported",
        )
    return (2.0 * c_uk[:, 0],)


def _choose(explicit: Coefficients | None, sections, kind: str, header, labels, name):
    """Explicit coefficients win for a kind they define; otherwise the data file's section.

    The file's section is then not parsed at all, so an unsupported style there does no harm.
    """
    if explicit is not None and getattr(explicit, f"has_{kind}s"):
        return explicit
    return _file_coefficients(sections, kind, header, labels, name)


# ================================================================================================
# Reading: the pipeline


def _style_of(source, kind: str) -> str | None:
    if isinstance(source, _TypeTable):
        return source.style
    return getattr(source, f"{kind}_style", None)
