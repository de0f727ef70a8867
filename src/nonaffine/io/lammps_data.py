"""LAMMPS data files: read and write networks.

Mapping (docs/conventions.md): ``bond_style harmonic`` E = K (r - r0)^2 gives k_b = 2 K, l0_b = r0;
``angle_style cosine`` E = K (1 + cos theta) gives c_t = K; ``angle_style harmonic``
E = K (theta - theta0)^2 is read with c_t = 2 K (theta0 must be 180 degrees). Angles list the
centre atom second.

Atoms are stored in ascending atom ID; x is periodic with box_x = xhi - xlo; the boundary sets
are found by height (:meth:`Network.with_boundary`). Dimension (docs/conventions.md, "Three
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
(:func:`_scan`) -> header keywords (:func:`_parse_header`) -> section tables parsed column-wise
with numpy (:func:`_table`) -> atoms, masses, bonds, angles, coefficients -> :class:`Network`.
"""

from __future__ import annotations

import io
import math
import re
import types as _pytypes
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import DataFileError, InputError, NetworkError
from ..network import Network, minimum_image

# Atom types written by :func:`write_lammps_data`, so that decks can group the boundary.
TYPE_INTERIOR, TYPE_BOTTOM, TYPE_TOP = 1, 2, 3

Z_EXTENT_3D = 1e-9  # z extent / x box length above which a file is 3D unless told otherwise
Z_EXTENT_WARN = 1e-3  # a 3D decision on an extent below this (relative) is said aloud

BOND_STYLES = {"harmonic": 2}  # style: number of coefficients (K, r0)
ANGLE_STYLES = {"cosine": 1, "harmonic": 2}  # (K,) or (K, theta0 in degrees)

# ================================================================================================
# Coefficients


def _frozen_table(table) -> Mapping[int, tuple[float, ...]]:
    return _pytypes.MappingProxyType({int(t): tuple(float(v) for v in c) for t, c in table.items()})


@dataclass(frozen=True)
class Coefficients:
    """Bond and angle coefficients per type, in LAMMPS's own units and meaning.

    Parameters
    ----------
    bond_coeffs : mapping int -> (K, r0)
        ``bond_style harmonic``: E = K (r - r0)^2.
    bond_style : str
        Only ``"harmonic"``.
    angle_coeffs : mapping int -> (K,) or (K, theta0)
        ``angle_style cosine`` (K,): E = K (1 + cos theta); ``harmonic`` (K, theta0 degrees).
    angle_style : str
        ``"cosine"`` or ``"harmonic"``.
    bond_default, angle_default : tuple or None
        Coefficients of every type not in the table (from ``bond_coeff * ...``).
    """

    bond_coeffs: Mapping[int, tuple[float, ...]] = field(default_factory=dict)
    bond_style: str = "harmonic"
    angle_coeffs: Mapping[int, tuple[float, ...]] = field(default_factory=dict)
    angle_style: str = "cosine"
    bond_default: tuple[float, ...] | None = None
    angle_default: tuple[float, ...] | None = None

    def __post_init__(self):
        s = object.__setattr__
        for kind, styles in (("bond", BOND_STYLES), ("angle", ANGLE_STYLES)):
            style = getattr(self, f"{kind}_style")
            if style not in styles:
                raise InputError(f"unsupported {kind}_style '{style}' (supported: {', '.join(styles)})")
            table = _frozen_table(getattr(self, f"{kind}_coeffs"))
            default = getattr(self, f"{kind}_default")
            default = None if default is None else tuple(float(v) for v in default)
            for t, c in list(table.items()) + ([("*", default)] if default is not None else []):
                if len(c) != styles[style] or not all(math.isfinite(v) for v in c):
                    raise InputError(f"{kind} type {t}: {kind}_style {style} needs "
                                     f"{styles[style]} finite coefficients, got {c}")
                if isinstance(t, int) and t < 1:
                    raise InputError(f"{kind} type {t} must be a positive integer")
            s(self, f"{kind}_coeffs", table)
            s(self, f"{kind}_default", default)

    @property
    def has_bonds(self) -> bool:
        return bool(self.bond_coeffs) or self.bond_default is not None

    @property
    def has_angles(self) -> bool:
        return bool(self.angle_coeffs) or self.angle_default is not None

    def bond(self, t: int) -> tuple[float, ...] | None:
        """Coefficients of bond type ``t``, or None."""
        return self.bond_coeffs.get(t, self.bond_default)

    def angle(self, t: int) -> tuple[float, ...] | None:
        """Coefficients of angle type ``t``, or None."""
        return self.angle_coeffs.get(t, self.angle_default)


class _CoeffBuilder:
    """Collects ``*_coeff`` lines in LAMMPS order: later lines override earlier ones."""

    def __init__(self, bond_style="harmonic", angle_style="cosine"):
        self.style = {"bond": bond_style, "angle": angle_style}
        self.table = {"bond": {}, "angle": {}}
        self.default = {"bond": None, "angle": None}

    def add(self, kind: str, words: list[str], where) -> None:
        """Add one ``TYPE V1 V2 ...`` entry; ``where`` is (path, line) for errors."""
        styles = BOND_STYLES if kind == "bond" else ANGLE_STYLES
        style = self.style[kind]
        if style not in styles:
            raise DataFileError(*where, f"unsupported {kind}_style '{style}' "
                                        f"(supported: {', '.join(styles)})")
        if len(words) != 1 + styles[style]:
            names = "TYPE K R0" if kind == "bond" else ("TYPE K" if style == "cosine" else "TYPE K THETA0")
            raise DataFileError(*where, f"{kind} coefficients '{' '.join(words)}': {kind}_style "
                                        f"{style} expects {names}")
        values = tuple(_finite(w, where, f"{kind} coefficient") for w in words[1:])
        if kind == "bond" and values[0] <= 0:
            raise DataFileError(*where, f"bond type {words[0]}: stiffness K must be positive, got {values[0]:g}")
        if kind == "bond" and values[1] < 0:
            raise DataFileError(*where, f"bond type {words[0]} has negative rest length {values[1]:g}")
        if kind == "angle" and values[0] < 0:  # K = 0 is kappa = 0: central forces, allowed
            raise DataFileError(*where, f"angle type {words[0]}: bending constant K must be >= 0, "
                                        f"got {values[0]:g}")
        lo, hi = _type_range(words[0], where, kind)
        if lo is None:  # '*': every type, overriding what came before
            self.table[kind].clear()
            self.default[kind] = values
        else:
            for t in range(lo, hi + 1):
                self.table[kind][t] = values

    def build(self, where) -> Coefficients:
        try:
            return Coefficients(self.table["bond"], self.style["bond"], self.table["angle"],
                                self.style["angle"], self.default["bond"], self.default["angle"])
        except InputError as e:
            raise DataFileError(*where, str(e)) from None


def _finite(word: str, where, what: str) -> float:
    try:
        v = float(word)
    except ValueError:
        raise DataFileError(*where, f"{what} '{word}' is not a number") from None
    if not math.isfinite(v):
        raise DataFileError(*where, f"{what} '{word}' is not finite")
    return v


def _positive_int(word: str, where, what: str) -> int:
    try:
        v = int(word)
    except ValueError:
        raise DataFileError(*where, f"{what} '{word}' is not an integer") from None
    if v < 1:
        raise DataFileError(*where, f"{what} '{word}' must be positive")
    return v


def _type_range(word: str, where, kind: str) -> tuple[int | None, int | None]:
    """LAMMPS type ranges: ``N``, ``N*M``, ``*M`` (1..M), ``*`` (all: returns None, None)."""
    if word == "*":
        return None, None
    if "*" not in word:
        t = _positive_int(word, where, f"{kind} type")
        return t, t
    lo, _, hi = word.partition("*")
    if not hi:
        raise DataFileError(*where, f"{kind} type range '{word}' needs an upper bound (write N*M)")
    lo = _positive_int(lo, where, f"{kind} type") if lo else 1
    hi = _positive_int(hi, where, f"{kind} type")
    if hi < lo:
        raise DataFileError(*where, f"{kind} type range '{word}' is empty")
    return lo, hi


def _logical_lines(text: str) -> Iterable[tuple[int, list[str]]]:
    """Words of each input-script command, comments removed, ``&`` continuations joined."""
    pending, start = [], None
    for n, raw in enumerate(text.splitlines(), start=1):
        words = raw.split("#", 1)[0].split()
        if start is None:
            start = n
        cont = bool(words) and words[-1] == "&"
        pending += words[:-1] if cont else words
        if not cont:
            if pending:
                yield start, pending
            pending, start = [], None
    if pending:
        yield start, pending


def read_coefficients(path) -> Coefficients:
    """Coefficients from a LAMMPS potentials / include file.

    Understands ``bond_style harmonic``, ``angle_style cosine|harmonic``, ``bond_coeff TYPE K R0``
    and ``angle_coeff TYPE K [THETA0]`` (TYPE may be ``N``, ``N*M``, ``*M`` or ``*``); other
    commands are ignored. A ``*_coeff`` line is read with the style in force at that point
    (default harmonic bonds, cosine angles); a later style command that changes it is an error.
    """
    text, name = _read_text(path)
    b = _CoeffBuilder()
    seen_coeff = {"bond": False, "angle": False}
    for n, words in _logical_lines(text):
        cmd = words[0]
        if cmd in ("bond_style", "angle_style"):
            kind = cmd.split("_")[0]
            if len(words) != 2:
                raise DataFileError(name, n, f"'{' '.join(words)}': expected '{cmd} STYLE' "
                                             "(hybrid and style arguments are not supported)")
            styles = BOND_STYLES if kind == "bond" else ANGLE_STYLES
            if words[1] not in styles:
                raise DataFileError(name, n, f"unsupported {cmd} '{words[1]}' "
                                             f"(supported: {', '.join(styles)})")
            if seen_coeff[kind] and words[1] != b.style[kind]:
                raise DataFileError(name, n, f"{cmd} changes after {kind}_coeff lines")
            b.style[kind] = words[1]
        elif cmd in ("bond_coeff", "angle_coeff"):
            kind = cmd.split("_")[0]
            b.add(kind, words[1:], (name, n))
            seen_coeff[kind] = True
    return b.build((name, None))


def parse_coeff_options(bond_coeffs: list[str], angle_coeffs: list[str], bond_style: str = "harmonic",
                        angle_style: str = "cosine", *, source: str = "command line") -> Coefficients:
    """Coefficients from option strings: bonds ``"TYPE K R0"``, angles ``"TYPE K [THETA0]"``.

    TYPE may be ``N``, ``N*M``, ``*M`` or ``*``. Errors are :class:`DataFileError` with
    ``source`` in place of a file name.
    """
    b = _CoeffBuilder(bond_style, angle_style)
    for kind, opts in (("bond", bond_coeffs or ()), ("angle", angle_coeffs or ())):
        for s in opts:
            words = str(s).replace(",", " ").split()
            if not words:
                raise DataFileError(source, None, f"empty {kind} coefficient option")
            b.add(kind, words, (source, None))
    return b.build((source, None))


def format_coefficients(coeffs: Coefficients) -> str:
    """LAMMPS commands (``*_style``, ``*_coeff``) for ``coeffs``; :func:`read_coefficients` reads them."""
    out = [f"bond_style {coeffs.bond_style}", f"angle_style {coeffs.angle_style}"]
    for kind in ("bond", "angle"):
        default = getattr(coeffs, f"{kind}_default")
        if default is not None:
            out.append(f"{kind}_coeff * " + " ".join(map(_g, default)))
        for t, c in sorted(getattr(coeffs, f"{kind}_coeffs").items()):
            out.append(f"{kind}_coeff {t} " + " ".join(map(_g, c)))
    return "\n".join(out) + "\n"


# ================================================================================================
# Reading: text and sections

# Header keywords that carry a count, and box keywords with their number of values.
_HEADER_COUNTS = (
    "atoms", "bonds", "angles", "dihedrals", "impropers", "atom types", "bond types",
    "angle types", "dihedral types", "improper types", "extra bond per atom",
    "extra angle per atom", "extra dihedral per atom", "extra improper per atom",
    "extra special per atom", "ellipsoids", "lines", "triangles", "bodies",
)
_HEADER_BOX = {"xlo xhi": 2, "ylo yhi": 2, "zlo zhi": 2, "xy xz yz": 3}
_HEADER_GENERAL_TRICLINIC = ("avec", "bvec", "cvec", "abc origin")

# Sections and the header count that gives their number of lines.
_SECTIONS = {
    "Atoms": "atoms", "Velocities": "atoms", "Masses": "atom types", "Bonds": "bonds",
    "Angles": "angles", "Dihedrals": "dihedrals", "Impropers": "impropers",
    "Pair Coeffs": "atom types", "PairIJ Coeffs": "atom type pairs",
    "Bond Coeffs": "bond types", "Angle Coeffs": "angle types",
    "Dihedral Coeffs": "dihedral types", "Improper Coeffs": "improper types",
    "BondBond Coeffs": "angle types", "BondAngle Coeffs": "angle types",
    "MiddleBondTorsion Coeffs": "dihedral types", "EndBondTorsion Coeffs": "dihedral types",
    "AngleTorsion Coeffs": "dihedral types", "AngleAngleTorsion Coeffs": "dihedral types",
    "BondBond13 Coeffs": "dihedral types", "AngleAngle Coeffs": "improper types",
    "Atom Type Labels": "atom types", "Bond Type Labels": "bond types",
    "Angle Type Labels": "angle types", "Dihedral Type Labels": "dihedral types",
    "Improper Type Labels": "improper types",
    "Ellipsoids": "ellipsoids", "Lines": "lines", "Triangles": "triangles", "Bodies": "bodies",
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


def _read_text(source) -> tuple[str, str]:
    """The whole text of ``source`` (path, ``.gz`` path or text stream) and its name."""
    if hasattr(source, "read"):
        name = str(getattr(source, "name", "<stream>"))
        try:
            text = source.read()
        except (OSError, UnicodeDecodeError) as e:
            raise DataFileError(name, None, f"cannot read: {e}") from None
        if isinstance(text, bytes):
            try:
                text = text.decode()
            except UnicodeDecodeError as e:
                raise DataFileError(name, None, f"not a text file: {e}") from None
        return text, name
    path = Path(source)
    try:
        if path.suffix == ".gz":
            import gzip

            with gzip.open(path, "rt") as f:
                return f.read(), str(path)
        return path.read_text(), str(path)
    except UnicodeDecodeError as e:
        raise DataFileError(path, None, f"not a text file: {e}") from None
    except (OSError, EOFError, zlib.error) as e:  # BadGzipFile: OSError; truncated: EOFError
        raise DataFileError(path, None, f"cannot read: {getattr(e, 'strerror', None) or e}") from None


_SECTION_RE = re.compile(
    r"^[ \t]*(" + "|".join(k.replace(" ", r"[ \t]+") for k in sorted(_SECTIONS, key=len, reverse=True))
    + r")[ \t]*(?:#([^\n]*))?$", re.MULTILINE)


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
    sections: dict[str, _Section] = {}
    line, pos, header = 2, title_end, None
    for m in _SECTION_RE.finditer(text, title_end):
        body = text[pos:m.start()]
        if header is None:
            header = _parse_header(_block(body, line), text[:title_end].strip(), name)
        else:
            current.line_l, current.text_l = _block(body, line)
        line += body.count("\n")
        key = " ".join(m.group(1).split())
        if key in sections:
            raise DataFileError(name, line, f"second '{key}' section "
                                            f"(the first is at line {sections[key].line})")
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
                v = int(values[0])
            except ValueError:
                raise DataFileError(name, n, f"'{values[0]} {key}': the count is not an integer") from None
            if v < 0:
                raise DataFileError(name, n, f"'{content}': negative count")
            target = counts
        elif key in _HEADER_BOX:
            if len(values) != _HEADER_BOX[key]:
                raise DataFileError(name, n, f"header line '{content}': expected "
                                             f"{_HEADER_BOX[key]} numbers before '{key}'")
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
    try:
        float(word)
    except ValueError:
        return False
    return True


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
            raise DataFileError(name, n, f"'{sec.name}' section has {have} lines, more than the "
                                         f"{want} the header declares ('{_SECTIONS[sec.name]}')")
        if sec is last:
            raise DataFileError(name, eof, f"the file ends after {have} of the {want} lines of "
                                           f"the '{sec.name}' section (line {sec.line}): truncated?")
        raise DataFileError(name, sec.line, f"'{sec.name}' section has {have} lines, fewer than the "
                                            f"{want} the header declares ('{_SECTIONS[sec.name]}')")
    for key, section in (("atoms", "Atoms"), ("bonds", "Bonds"), ("angles", "Angles")):
        if header.counts.get(key, 0) > 0 and section not in sections:
            raise DataFileError(name, eof, f"the header declares {header.counts[key]} {key} "
                                           f"but there is no '{section}' section: truncated?")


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
            raise DataFileError(name, int(sec.line_l[i]), f"'{sec.name}' line has {lengths[i]} values, "
                                                     f"expected {expect}")
        self.lengths = lengths
        self.line_l = np.asarray(sec.line_l, dtype=np.int64)

    def __len__(self):
        return len(self.words)

    def line(self, i) -> int:
        return int(self.line_l[i])

    def _words(self, j: int) -> list[str]:
        return [w[j] for w in self.words]

    def _first_bad(self, words: list[str], convert) -> int:
        for i, w in enumerate(words):
            try:
                convert(w)
            except (ValueError, OverflowError):
                return i
        return 0

    def floats(self, j: int, what: str) -> np.ndarray:
        """Column ``j`` as finite floats."""
        words = self._words(j)
        try:
            v = np.array(list(map(float, words)), dtype=float)
        except ValueError:
            i = self._first_bad(words, float)
            raise DataFileError(self.name, self.line(i), f"{what} '{words[i]}' is not a number") from None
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
            return np.array(list(map(int, words)), dtype=np.int64)
        except (ValueError, OverflowError):
            i = self._first_bad(words, lambda w: np.int64(int(w)))
            raise DataFileError(self.name, self.line(i), f"{what} '{words[i]}' is not an integer"
                                + (" or a type label" if labels else "")) from None

    def image_flags(self, ncol: int) -> None:
        """Check the optional image flags after column ``ncol`` are integers (they are unused)."""
        rows = np.flatnonzero(self.lengths > ncol)
        for j in range(ncol, ncol + 3):
            for i in rows:
                try:
                    int(self.words[i][j])
                except ValueError:
                    raise DataFileError(self.name, self.line(i), f"image flag '{self.words[i][j]}' "
                                                                 "is not an integer") from None

    def types(self, j: int, kind: str, ntypes: int, labels) -> np.ndarray:
        """Column ``j`` as types in 1..ntypes (``kind`` names them: atom, bond, angle)."""
        t = self.ints(j, f"{kind} type", labels=labels)
        bad = (t < 1) | (t > ntypes)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataFileError(self.name, self.line(i), f"{kind} type {t[i]} is outside 1..{ntypes} "
                                                         f"(the header declares {ntypes} {kind} types)")
        return t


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
            raise DataFileError(name, int(sec.line_l[0]) if len(sec.line_l) else sec.line,
                                f"cannot infer the atom style from {len(first)} columns; "
                                "name it as 'Atoms # STYLE'")
        return _STYLE_BY_COLUMNS[len(first)]
    if style not in _ATOM_COLUMNS:
        where = "requested" if requested else f"named on line {sec.line}"
        raise DataFileError(name, None if requested else sec.line,
                            f"unsupported atom style '{style}' ({where}; supported: "
                            f"{', '.join(_ATOM_COLUMNS)})")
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
        raise DataFileError(name, tab.line(i), f"atom {ids[i]} at y = {y[i]:g} is outside the box "
                                               f"({lo:g} {hi:g} ylo yhi) in y, its free direction")


def _parse_atoms(sec: _Section, header: _Header, style: str, labels, name: str,
                 periodic: bool = False) -> _Atoms:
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
        raise DataFileError(tab.name, tab.line(i), f"{what} refers to atom ID {ids[i]}, "
                                                   "which is not in the Atoms section")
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


def _check_bond_lengths(tab, i_b, j_b, r_nc, box_x, name, box_z=None, box_y=None,
                        tilt_xy=0.0) -> None:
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
        raise DataFileError(name, tab.line(int(far[0])), "the box is triclinic (an 'xy xz yz' line) and this "
                            "bond crosses it in y: a fully periodic cell, read it as periodic "
                            "(--protocol affine-solvent, [drive] protocol = \"affine-solvent\", periodic=True)")


# ================================================================================================
# Reading: coefficients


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
        raise DataFileError(name, sec.line, f"unsupported {kind}_style '{style}' in '{sec.name}' "
                                            f"(supported: {', '.join(styles)})")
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
        raise DataFileError(name, tab.line(first[i]), f"no coefficients for {kind} type {used[i]} "
                                                      f"(give a '{kind.capitalize()} Coeffs' section "
                                                      f"or {kind}_coeff lines)")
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
            raise DataFileError(name, int(line_u[u]), f"bond type {used[u]} has negative rest "
                                                      f"length {c_uk[u, 1]}")
        return 2.0 * c_uk[:, 0], c_uk[:, 1]
    if style == "cosine":  # E = K (1 + cos theta)
        return (c_uk[:, 0],)
    bad = np.flatnonzero(np.abs(c_uk[:, 1] - 180.0) > 1e-9)  # harmonic: E = K (theta - theta0)^2
    if bad.size:
        u = bad[0]
        raise DataFileError(name, int(line_u[u]), f"angle type {used[u]} has theta0 = {c_uk[u, 1]} "
                                                  "degrees; only straight fibres (theta0 = 180) "
                                                  "are supported")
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


def _box(header: _Header, name: str, periodic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    for key in ("xlo xhi", "ylo yhi"):
        if key not in header.box:
            raise DataFileError(name, None, f"the header has no '{key}' line")
    for key, (lo, hi) in ((k, header.box[k]) for k in ("xlo xhi", "ylo yhi", "zlo zhi") if k in header.box):
        if not hi > lo:
            raise DataFileError(name, header.line[key], f"'{lo} {hi} {key}': the box must have "
                                                        "positive size")
    tilt = header.box.get("xy xz yz", (0.0, 0.0, 0.0))
    if periodic and any(v != 0 for v in tilt[1:]):
        raise DataFileError(name, header.line["xy xz yz"], "only an xy tilt is supported (xz and "
                                                           "yz must be 0)")
    if not periodic and any(v != 0 for v in tilt):
        raise DataFileError(name, header.line["xy xz yz"], "triclinic boxes (non-zero xy xz yz "
                                                           "tilt) are only read as fully periodic "
                                                           "networks (periodic=True)")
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
            raise DataFileError(name, None, f"read as 2D, but the nodes' z extent is {extent:g} "
                                            f"({extent / box_x:.1e} of the x box length): "
                                            "read it as 3D, or flatten z in the file")
        return requested
    if extent <= Z_EXTENT_3D * box_x:
        return 2
    if extent < Z_EXTENT_WARN * box_x:
        import warnings

        warnings.warn(f"{name}: read as 3D because the nodes' z extent is {extent:g} "
                      f"({extent / box_x:.1e} of the x box length); if this is z jitter in a 2D "
                      "file, flatten z or read it with dimension 2", stacklevel=3)
    return 3


def _check_supported(header: _Header, sections, name: str) -> None:
    """Atoms present; no dihedrals, impropers or extended particles (their energy would be lost)."""
    for key in ("dihedrals", "impropers", "ellipsoids", "lines", "triangles", "bodies"):
        if header.counts.get(key, 0) > 0:
            raise DataFileError(name, header.line[key], f"{key} are not supported (the header "
                                                        f"declares {header.counts[key]})")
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


def read_lammps_data(source, *, coeffs: Coefficients | None = None, boundary_tol: float | None = None,
                     atom_style: str | None = None, allow_no_bonds: bool = False,
                     dimension: int | None = None, periodic: bool = False) -> Network:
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
    meta = {"source": name, "title": header.title, "atom_style": style,
            "bond_style": _style_of(bc, "bond"), "angle_style": _style_of(ac, "angle")}
    if d == 3:
        meta["dimension"] = 3
    if periodic:
        meta["periodic"] = True
    try:
        net = Network(r_nc, box_x, i_b, j_b, k_b, l0_b, i_t, j_t, k_t, c_t,
                      top_n=np.zeros(0, np.int64), bottom_n=np.zeros(0, np.int64),
                      atom_id_n=atoms.id_n, mass_n=mass_n, box_lo=lo, box_hi=hi, meta=meta,
                      box_z=box_z, box_y=box_y, tilt_xy=tilt_xy)
        return net if periodic else net.with_boundary(tol=boundary_tol)
    except NetworkError as e:
        raise DataFileError(name, None, str(e)) from None


def _style_of(source, kind: str) -> str | None:
    if isinstance(source, _TypeTable):
        return source.style
    return getattr(source, f"{kind}_style", None)


# ================================================================================================
# Writing


def _g(x: float) -> str:
    """Shortest text that reads back to the same float64."""
    return repr(float(x))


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
    w("".join(f"{i} 1 {t} {x!r} {y!r} {z!r}\n"
              for i, t, x, y, z in zip(ids.tolist(), atype.tolist(), x_n, y_n, z_n)))
    if net.n_bonds:
        w("\nBonds\n\n")
        w("".join(f"{b} {t} {i} {j}\n" for b, t, i, j in
                  zip(range(1, net.n_bonds + 1), btype.tolist(), ids[net.i_b].tolist(),
                      ids[net.j_b].tolist())))
    if atom_style != "bond" and net.n_triplets:
        w("\nAngles\n\n")
        w("".join(f"{a} {t} {i} {j} {k}\n" for a, t, i, j, k in
                  zip(range(1, net.n_triplets + 1), ttype.tolist(), ids[net.i_t].tolist(),
                      ids[net.j_t].tolist(), ids[net.k_t].tolist())))
    return out.getvalue()


def write_lammps_data(net: Network, path, *, atom_style: str = "angle") -> None:
    """Write ``net`` as a LAMMPS data file, atomically (temporary file, then rename)."""
    from .atomic import atomic_write_text

    atomic_write_text(Path(path), format_lammps_data(net, atom_style=atom_style))
