"""LAMMPS data files, first steps of reading: text -> header and sections -> section tables.

Part of the reader :mod:`nonaffine.interop.io.lammps_data` (its docstring describes the pipeline).
Every malformed input raises :class:`~nonaffine.errors.DataFileError` naming the file and the
1-based line.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ...errors import DataFileError
from ...util.strict_numbers import NumberSyntaxError, is_float, strict_floats, strict_int, strict_ints
from .lammps_coeffs import _finite

# ================================================================================================
# Reading: text and sections

# Header keywords that carry a count, and box keywords with their number of values.
_HEADER_COUNTS = (
    "atoms",
    "bonds",
    "angles",
    "dihedrals",
    "impropers",
    "atom types",
    "bond types",
    "angle types",
    "dihedral types",
    "improper types",
    "extra bond per atom",
    "extra angle per atom",
    "extra dihedral per atom",
    "extra improper per atom",
    "extra special per atom",
    "ellipsoids",
    "lines",
    "triangles",
    "bodies",
)
_HEADER_BOX = {"xlo xhi": 2, "ylo yhi": 2, "zlo zhi": 2, "xy xz yz": 3}
_HEADER_GENERAL_TRICLINIC = ("avec", "bvec", "cvec", "abc origin")

# Sections and the header count that gives their number of lines.
_SECTIONS = {
    "Atoms": "atoms",
    "Velocities": "atoms",
    "Masses": "atom types",
    "Bonds": "bonds",
    "Angles": "angles",
    "Dihedrals": "dihedrals",
    "Impropers": "impropers",
    "Pair Coeffs": "atom types",
    "PairIJ Coeffs": "atom type pairs",
    "Bond Coeffs": "bond types",
    "Angle Coeffs": "angle types",
    "Dihedral Coeffs": "dihedral types",
    "Improper Coeffs": "improper types",
    "BondBond Coeffs": "angle types",
    "BondAngle Coeffs": "angle types",
    "MiddleBondTorsion Coeffs": "dihedral types",
    "EndBondTorsion Coeffs": "dihedral types",
    "AngleTorsion Coeffs": "dihedral types",
    "AngleAngleTorsion Coeffs": "dihedral types",
    "BondBond13 Coeffs": "dihedral types",
    "AngleAngle Coeffs": "improper types",
    "Atom Type Labels": "atom types",
    "Bond Type Labels": "bond types",
    "Angle Type Labels": "angle types",
    "Dihedral Type Labels": "dihedral types",
    "Improper Type Labels": "improper types",
    "Ellipsoids": "ellipsoids",
    "Lines": "lines",
    "Triangles": "triangles",
    "Bodies": "bodies",
}
_UNSUPPORTED_SECTIONS = ("Dihedrals", "Impropers", "Ellipsoids", "Lines", "Triangles", "Bodies")

# Atoms columns per atom style; each may be followed by three image flags.
_ATOM_COLUMNS = {
    "atomic": ("id", "type", "x", "y", "z"),
    "charge": ("id", "type", "q", "x", "y", "z"),
    "bond": ("id", "mol", "type", "x", "y", "z"),
    "angle": ("id", "mol", "type", "x", "y", "z"),
    "molecular": ("id", "mol", "type", "x", "y", "z"),
    "full": ("id", "mol", "type", "q", "x", "y", "z"),
}
_STYLE_BY_COLUMNS = {5: "atomic", 6: "molecular", 7: "full", 8: "atomic", 9: "molecular", 10: "full"}
_MAX_TOPOLOGY = {"atomic": 0, "charge": 0, "bond": 1, "angle": 2, "molecular": 2, "full": 2}


@dataclass
class _Section:
    """One section: keyword, style comment, keyword line, data lines (comments removed)."""

    name: str
    style: str | None
    line: int
    line_l: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    text_l: list[str] = field(default_factory=list)


@dataclass
class _Header:
    counts: dict[str, int]
    box: dict[str, tuple[float, ...]]
    title: str
    line: dict[str, int]  # line of each keyword, for error messages


_SECTION_RE = re.compile(
    r"^[ \t]*("
    + "|".join(k.replace(" ", r"[ \t]+") for k in sorted(_SECTIONS, key=len, reverse=True))
    + r")[ \t]*(?:#([^\n]*))?$",
    re.MULTILINE,
)


def _scan(text: str, name: str) -> tuple[_Header, dict[str, _Section], int]:
    """Split ``text`` into title, header and sections; also return the number of the last line.

    Section keywords are found with one regular expression over the whole text, and each
    section's lines are then handled as a block: this is the part that must be fast.
    """
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise DataFileError(name, None, "the file is empty")
    title_end = text.find("\n") + 1 or len(text)  # LAMMPS always skips the first line
    if not text.isascii():
        _refuse_non_ascii(text, title_end, name)
    sections: dict[str, _Section] = {}
    line, pos, header = 2, title_end, None
    current: _Section | None = None  # the section whose body the next keyword ends
    for m in _SECTION_RE.finditer(text, title_end):
        body = text[pos : m.start()]
        if header is None:
            header = _parse_header(_block(body, line), text[:title_end].strip(), name)
        else:
            current.line_l, current.text_l = _block(body, line)
        line += body.count("\n")
        key = " ".join(m.group(1).split())
        if key in sections:
            raise DataFileError(name, line, f"second '{key}' section (the first is at line {sections[key].line})")
        words = (m.group(2) or "").split()
        current = sections[key] = _Section(key, words[0] if words else None, line)
        pos = m.end() + 1
        line += 1
    body = text[pos:]
    if header is None:
        header = _parse_header(_block(body, line), text[:title_end].strip(), name)
    else:
        current.line_l, current.text_l = _block(body, line)
    return header, sections, text.count("\n", 0, len(text.rstrip("\n"))) + 1


def _refuse_non_ascii(text: str, title_end: int, name: str) -> None:
    """Outside the title and ``#`` comments a data file is ASCII: LAMMPS splits words on ASCII
    blanks only and reads ASCII digits only (a no-break space or a fullwidth digit is no blank
    and no digit to it; Python's split and float would take them)."""
    for n, raw in enumerate(text[title_end:].split("\n"), start=2):
        data = raw.split("#", 1)[0]
        if not data.isascii():
            ch = next(c for c in data if not c.isascii())
            raise DataFileError(
                name,
                n,
                f"non-ASCII character {ch!r} (U+{ord(ch):04X}) in '{data.strip()}': numbers and words are ASCII",
            )


def _block(body: str, first_line: int) -> tuple[np.ndarray, list[str]]:
    """Line numbers and text (comments and blank lines removed) of the lines of ``body``."""
    lines = body.split("\n")
    if "#" in body:
        lines = [s.split("#", 1)[0] for s in lines]
    keep = [i for i, s in enumerate(lines) if s and not s.isspace()]
    return first_line + np.array(keep, dtype=np.int64), [lines[i].strip() for i in keep]


def _parse_header(header_l: tuple[np.ndarray, list[str]], title: str, name: str) -> _Header:
    """Header keywords: counts (``N atoms``), box bounds and tilt (``xlo xhi``, ``xy xz yz``)."""
    counts: dict[str, int] = {}
    box: dict[str, tuple[float, ...]] = {}
    line: dict[str, int] = {}
    for n, content in zip(header_l[0].tolist(), header_l[1]):
        words = content.split()
        k = next((i for i, w in enumerate(words) if w[0].isalpha() and not _is_number(w)), len(words))
        key, values = " ".join(words[k:]), words[:k]
        if key in _HEADER_COUNTS:
            if len(values) != 1:
                raise DataFileError(name, n, f"header line '{content}': expected 'N {key}'")
            try:
                v = strict_int(values[0])
            except ValueError:
                raise DataFileError(name, n, f"'{values[0]} {key}': the count is not an integer") from None
            if v < 0:
                raise DataFileError(name, n, f"'{content}': negative count")
            target = counts
        elif key in _HEADER_BOX:
            if len(values) != _HEADER_BOX[key]:
                raise DataFileError(
                    name, n, f"header line '{content}': expected {_HEADER_BOX[key]} numbers before '{key}'"
                )
            v = tuple(_finite(w, (name, n), f"'{key}' value") for w in values)
            target = box
        elif key in _HEADER_GENERAL_TRICLINIC:
            raise DataFileError(name, n, f"general triclinic boxes ('{key}') are not supported")
        elif not key:
            raise DataFileError(name, n, f"header line '{content}' has no keyword")
        else:
            raise DataFileError(name, n, f"unknown header keyword or section '{key}'")
        if key in target:
            raise DataFileError(name, n, f"header keyword '{key}' given twice")
        target[key], line[key] = v, n
    return _Header(counts, box, title, line)


def _is_number(word: str) -> bool:
    return is_float(word)


def _expected_lines(sec: _Section, header: _Header, name: str) -> int:
    key = _SECTIONS[sec.name]
    if key == "atom type pairs":
        nt = header.counts.get("atom types", 0)
        return nt * (nt + 1) // 2
    if key not in header.counts:
        raise DataFileError(name, sec.line, f"'{sec.name}' section but the header has no '{key}' line")
    return header.counts[key]


def _check_section_lengths(header: _Header, sections: dict[str, _Section], eof: int, name: str) -> None:
    """Every section holds exactly as many lines as the header declares."""
    last = max(sections.values(), key=lambda s: s.line, default=None)
    for sec in sections.values():
        want, have = _expected_lines(sec, header, name), len(sec.text_l)
        if have == want:
            continue
        if have > want:
            n = int(sec.line_l[want])
            extra = sec.text_l[want]
            if extra[0].isalpha():
                raise DataFileError(name, n, f"unknown section '{extra}'")
            raise DataFileError(
                name,
                n,
                f"'{sec.name}' section has {have} lines, more than the "
                f"{want} the header declares ('{_SECTIONS[sec.name]}')",
            )
        if sec is last:
            raise DataFileError(
                name,
                eof,
                f"the file ends after {have} of the {want} lines of "
                f"the '{sec.name}' section (line {sec.line}): truncated?",
            )
        raise DataFileError(
            name,
            sec.line,
            f"'{sec.name}' section has {have} lines, fewer than the "
            f"{want} the header declares ('{_SECTIONS[sec.name]}')",
        )
    for key, section in (("atoms", "Atoms"), ("bonds", "Bonds"), ("angles", "Angles")):
        if header.counts.get(key, 0) > 0 and section not in sections:
            raise DataFileError(
                name,
                eof,
                f"the header declares {header.counts[key]} {key} but there is no '{section}' section: truncated?",
            )


# ================================================================================================
# Reading: section tables


class _Table:
    """The data lines of a section split into words, checked for their number of columns."""

    def __init__(self, sec: _Section, ncols: Iterable[int], name: str):
        self.sec, self.name = sec, name
        self.words = list(map(str.split, sec.text_l))
        allowed = sorted(set(ncols))
        lengths = np.fromiter(map(len, self.words), dtype=np.int64, count=len(self.words))
        bad = ~np.isin(lengths, allowed)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            expect = " or ".join(map(str, allowed))
            raise DataFileError(
                name, int(sec.line_l[i]), f"'{sec.name}' line has {lengths[i]} values, expected {expect}"
            )
        self.lengths = lengths
        self.line_l = np.asarray(sec.line_l, dtype=np.int64)

    def __len__(self):
        return len(self.words)

    def line(self, i) -> int:
        return int(self.line_l[i])

    def _words(self, j: int) -> list[str]:
        return [w[j] for w in self.words]

    def floats(self, j: int, what: str) -> np.ndarray:
        """Column ``j`` as finite floats."""
        words = self._words(j)
        try:
            v = strict_floats(words)
        except NumberSyntaxError as e:
            raise DataFileError(self.name, self.line(e.index), f"{what} '{e.word}' is not a number") from None
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataFileError(self.name, self.line(i), f"{what} '{words[i]}' is not finite")
        return v

    def ints(self, j: int, what: str, *, labels: Mapping[str, int] | None = None) -> np.ndarray:
        """Column ``j`` as int64; words found in ``labels`` (type labels) are mapped first."""
        words = self._words(j)
        if labels:
            words = [str(labels.get(w, w)) for w in words]
        try:
            return strict_ints(words)
        except (NumberSyntaxError, OverflowError) as e:
            i = e.index if isinstance(e, NumberSyntaxError) else _first_overflow(words)
            raise DataFileError(
                self.name,
                self.line(i),
                f"{what} '{words[i]}' is not an integer" + (" or a type label" if labels else ""),
            ) from None

    def image_flags(self, ncol: int) -> None:
        """Check the optional image flags after column ``ncol`` are integers (they are unused)."""
        rows = np.flatnonzero(self.lengths > ncol)
        for j in range(ncol, ncol + 3):
            for i in rows:
                try:
                    strict_int(self.words[i][j])
                except ValueError:
                    raise DataFileError(
                        self.name, self.line(i), f"image flag '{self.words[i][j]}' is not an integer"
                    ) from None

    def types(self, j: int, kind: str, ntypes: int, labels) -> np.ndarray:
        """Column ``j`` as types in 1..ntypes (``kind`` names them: atom, bond, angle)."""
        t = self.ints(j, f"{kind} type", labels=labels)
        bad = (t < 1) | (t > ntypes)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataFileError(
                self.name,
                self.line(i),
                f"{kind} type {t[i]} is outside 1..{ntypes} (the header declares {ntypes} {kind} types)",
            )
        return t


def _first_overflow(words: list[str]) -> int:
    """The first of ``words`` (integers, all) that does not fit an int64."""
    lim = np.iinfo(np.int64)
    return next((i for i, w in enumerate(words) if not lim.min <= int(w) <= lim.max), 0)


def _type_labels(sections, kind: str, header: _Header, name: str) -> dict[str, int]:
    """Type label map of a ``{Kind} Type Labels`` section, or an empty dict."""
    sec = sections.get(f"{kind.capitalize()} Type Labels")
    if sec is None:
        return {}
    tab = _Table(sec, (2,), name)
    types = tab.types(0, kind, header.counts.get(f"{kind} types", 0), None)
    return {w[1]: int(t) for w, t in zip(tab.words, types)}


def _per_type(tab: _Table, types: np.ndarray, kind: str) -> None:
    """Each type appears at most once in a Masses / Coeffs section."""
    _, first, counts = np.unique(types, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = types[first[counts > 1][0]]
        i = int(np.flatnonzero(types == dup)[1])
        raise DataFileError(tab.name, tab.line(i), f"{kind} type {dup} is listed twice in '{tab.sec.name}'")
