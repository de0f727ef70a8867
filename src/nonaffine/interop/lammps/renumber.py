"""Atom IDs 1..N for LAMMPS: a data file renumbered on the way in.

LAMMPS ``dynamical_matrix`` indexes its rows and columns as if the atom IDs were 1..N: with gaps
(every pruned network has them) it writes zero rows for the missing IDs and misplaces the rest
(NOTES-interop.md: relative error 1.0, with exit 0). A :class:`~nonaffine.model.network.Network`
keeps its nodes in ascending atom-ID order, so giving atom k of that order the new ID k + 1
makes LAMMPS's own order the network's node order: nothing needs mapping back but the IDs.

:func:`renumber_data_file` rewrites only the atom-ID columns of a data file (``Atoms`` and
``Velocities``: the first; ``Bonds``, ``Angles``, ``Dihedrals``, ``Impropers``: the atoms after
the type), so LAMMPS still reads the file's own coefficients, types and positions.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from ...errors import DataFileError
from ...util.strict_numbers import strict_int

#: Data-file sections holding atom IDs, and the columns (0-based) they occupy.
ID_COLUMNS = {
    "Atoms": (0,),
    "Velocities": (0,),
    "Bonds": (2, 3),
    "Angles": (2, 3, 4),
    "Dihedrals": (2, 3, 4, 5),
    "Impropers": (2, 3, 4, 5),
}


def ids_are_consecutive(atom_id_n) -> bool:
    """True if the ascending IDs ``atom_id_n`` (N,) are exactly 1..N."""
    ids = np.asarray(atom_id_n)
    return bool(np.array_equal(ids, np.arange(1, ids.size + 1)))


def _section_names() -> set[str]:
    from ..io.lammps_data import _SECTIONS

    return set(_SECTIONS)


def renumber_data_file(source, dest, atom_id_n) -> Path:
    """Write ``source`` to ``dest`` with atom ``atom_id_n[k]`` renamed ``k + 1``.

    Parameters
    ----------
    source : path
        A LAMMPS data file (``.gz`` is read compressed); ``dest`` is written uncompressed.
    dest : path
    atom_id_n : (N,) int
        The file's atom IDs in ascending order (``Network.atom_id_n``).

    Raises
    ------
    DataFileError
        An atom-ID token that is not one of ``atom_id_n`` (the file is not the network's).
    """
    source, dest = Path(source), Path(dest)
    ids = np.asarray(atom_id_n, dtype=np.int64)
    new_of = {int(a): k + 1 for k, a in enumerate(ids)}
    names = _section_names()
    opener = gzip.open if source.suffix == ".gz" else open
    try:
        with opener(source, "rt") as fh:
            lines = fh.read().replace("\r\n", "\n").replace("\r", "\n").split("\n")
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise DataFileError(source, None, f"cannot read: {exc}") from None
    section = None
    out = [lines[0]]  # the title line is never parsed
    for lineno, line in enumerate(lines[1:], start=2):
        body, hash_, comment = line.partition("#")
        words = body.split()
        key = " ".join(words)
        if key in names:
            section = key
            out.append(line)
            continue
        cols = ID_COLUMNS.get(section)
        if not words or cols is None:
            out.append(line)
            continue
        for c in cols:
            if c < len(words):
                try:
                    words[c] = str(new_of[strict_int(words[c])])
                except (KeyError, ValueError):
                    raise DataFileError(
                        source, lineno, f"atom ID '{words[c]}' in {section} is not one of the network's atoms"
                    ) from None
        out.append(" ".join(words) + (f" {hash_}{comment}" if hash_ else ""))
    dest.write_text("\n".join(out))
    return dest
