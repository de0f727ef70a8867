"""LAMMPS bond and angle coefficients: potentials files, command-line options, their text.

Mapping (docs/conventions.md): ``bond_style harmonic`` E = K (r - r0)^2 gives k_b = 2 K, l0_b = r0;
``angle_style cosine`` E = K (1 + cos theta) gives c_t = K; ``angle_style harmonic``
E = K (theta - theta0)^2 is read with c_t = 2 K (theta0 must be 180 degrees). Part of the LAMMPS
data-file reader (:mod:`nonaffine.interop.io.lammps_data`), which re-exports the public names.
"""

from __future__ import annotations

import math
import types as _pytypes
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import DataFileError, InputError
from ...util.strict_numbers import strict_float, strict_int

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
                    raise InputError(
                        f"{kind} type {t}: {kind}_style {style} needs {styles[style]} finite coefficients, got {c}"
                    )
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
            raise DataFileError(*where, f"unsupported {kind}_style '{style}' (supported: {', '.join(styles)})")
        if len(words) != 1 + styles[style]:
            names = "TYPE K R0" if kind == "bond" else ("TYPE K" if style == "cosine" else "TYPE K THETA0")
            raise DataFileError(
                *where, f"{kind} coefficients '{' '.join(words)}': {kind}_style {style} expects {names}"
            )
        values = tuple(_finite(w, where, f"{kind} coefficient") for w in words[1:])
        if kind == "bond" and values[0] <= 0:
            raise DataFileError(*where, f"bond type {words[0]}: stiffness K must be positive, got {values[0]:g}")
        if kind == "bond" and values[1] < 0:
            raise DataFileError(*where, f"bond type {words[0]} has negative rest length {values[1]:g}")
        if kind == "angle" and values[0] < 0:  # K = 0 is kappa = 0: central forces, allowed
            raise DataFileError(*where, f"angle type {words[0]}: bending constant K must be >= 0, got {values[0]:g}")
        lo, hi = _type_range(words[0], where, kind)
        if lo is None:  # '*': every type, overriding what came before
            self.table[kind].clear()
            self.default[kind] = values
        else:
            for t in range(lo, hi + 1):
                self.table[kind][t] = values

    def build(self, where) -> Coefficients:
        try:
            return Coefficients(
                self.table["bond"],
                self.style["bond"],
                self.table["angle"],
                self.style["angle"],
                self.default["bond"],
                self.default["angle"],
            )
        except InputError as e:
            raise DataFileError(*where, str(e)) from None


def _finite(word: str, where, what: str) -> float:
    try:
        v = strict_float(word)
    except ValueError:
        raise DataFileError(*where, f"{what} '{word}' is not a number") from None
    if not math.isfinite(v):
        raise DataFileError(*where, f"{what} '{word}' is not finite")
    return v


def _positive_int(word: str, where, what: str) -> int:
    try:
        v = strict_int(word)
    except ValueError:
        raise DataFileError(*where, f"{what} '{word}' is not an integer") from None
    if v < 1:
        raise DataFileError(*where, f"{what} '{word}' must be positive")
    return v


#: Widest ``N*M`` type range read (each type is stored): '*' covers any number of types.
MAX_RANGE_TYPES = 10**6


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
    if hi - lo >= MAX_RANGE_TYPES:
        raise DataFileError(
            *where, f"{kind} type range '{word}' spans more than {MAX_RANGE_TYPES} types (use '*' for every type)"
        )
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


#: Commands a potentials file may hold besides the coefficient ones: settings that the shared
#: include files (``potentials/``) make themselves, so they are read as data and then ignored.
#: Any other command (``shell``, ``include``, ``variable``, ``python``, ``if``, ``jump``, ...)
#: is refused: LAMMPS is never handed a user's file, only the coefficient lines nonaffine
#: writes from the numbers read here (docs/interop.md, "What reaches LAMMPS").
IGNORED_SETTINGS = {
    "units": ("lj",),
    "pair_style": None,
    "pair_coeff": None,
    "comm_modify": None,
    "neighbor": None,
    "neigh_modify": None,
}


def _ignored_setting(words: list[str], name, n) -> None:
    cmd = words[0]
    if cmd not in IGNORED_SETTINGS:
        raise DataFileError(
            name,
            n,
            f"'{cmd}' is not a coefficient command: a potentials file holds bond_style, angle_style, "
            "bond_coeff and angle_coeff lines (and the ignored settings "
            f"{', '.join(IGNORED_SETTINGS)}); nothing else is read or passed to LAMMPS",
        )
    allowed = IGNORED_SETTINGS[cmd]
    if allowed is not None and words[1:] != list(allowed[:1]):
        raise DataFileError(name, n, f"'{' '.join(words)}': only '{cmd} {allowed[0]}' is supported")


def read_coefficients(path) -> Coefficients:
    """Coefficients from a LAMMPS potentials / include file.

    Understands ``bond_style harmonic``, ``angle_style cosine|harmonic``, ``bond_coeff TYPE K R0``
    and ``angle_coeff TYPE K [THETA0]`` (TYPE may be ``N``, ``N*M``, ``*M`` or ``*``); the
    settings of :data:`IGNORED_SETTINGS` are ignored and every other command is refused. A
    ``*_coeff`` line is read with the style in force at that point (default harmonic bonds,
    cosine angles); a later style command that changes it is an error. Later lines override
    earlier ones for the same type, as in LAMMPS.
    """
    text, name = _read_text(path)
    for n, raw in enumerate(text.splitlines() if not text.isascii() else (), start=1):
        if not raw.split("#", 1)[0].isascii():  # LAMMPS splits on ASCII blanks, reads ASCII digits
            raise DataFileError(name, n, f"non-ASCII character in '{raw.strip()}' (outside a comment)")
    b = _CoeffBuilder()
    seen_coeff = {"bond": False, "angle": False}
    for n, words in _logical_lines(text):
        cmd = words[0]
        if cmd not in ("bond_style", "angle_style", "bond_coeff", "angle_coeff"):
            _ignored_setting(words, name, n)
        elif cmd in ("bond_style", "angle_style"):
            kind = cmd.split("_")[0]
            if len(words) != 2:
                raise DataFileError(
                    name,
                    n,
                    f"'{' '.join(words)}': expected '{cmd} STYLE' (hybrid and style arguments are not supported)",
                )
            styles = BOND_STYLES if kind == "bond" else ANGLE_STYLES
            if words[1] not in styles:
                raise DataFileError(name, n, f"unsupported {cmd} '{words[1]}' (supported: {', '.join(styles)})")
            if seen_coeff[kind] and words[1] != b.style[kind]:
                raise DataFileError(name, n, f"{cmd} changes after {kind}_coeff lines")
            b.style[kind] = words[1]
        elif cmd in ("bond_coeff", "angle_coeff"):
            kind = cmd.split("_")[0]
            b.add(kind, words[1:], (name, n))
            seen_coeff[kind] = True
    return b.build((name, None))


def parse_coeff_options(
    bond_coeffs: list[str],
    angle_coeffs: list[str],
    bond_style: str = "harmonic",
    angle_style: str = "cosine",
    *,
    source: str = "command line",
) -> Coefficients:
    """Coefficients from option strings: bonds ``"TYPE K R0"``, angles ``"TYPE K [THETA0]"``.

    TYPE may be ``N``, ``N*M``, ``*M`` or ``*``; ``*`` sets the types no other option names,
    whatever the order. A type given twice (also through overlapping ranges, or ``*`` twice) is
    refused: options have no "later wins". Errors are :class:`DataFileError` with ``source`` in
    place of a file name.
    """
    b = _CoeffBuilder(bond_style, angle_style)
    for kind, opts in (("bond", bond_coeffs or ()), ("angle", angle_coeffs or ())):
        given: dict[int | None, str] = {}  # type (None: '*') -> the option that set it
        for s in opts:
            words = str(s).replace(",", " ").split()
            if not words:
                raise DataFileError(source, None, f"empty {kind} coefficient option")
            lo, hi = _type_range(words[0], (source, None), kind)
            for t in [None] if lo is None else range(lo, hi + 1):
                if t in given:
                    what = "every type ('*')" if t is None else f"{kind} type {t}"
                    raise DataFileError(
                        source, None, f"{what} is given twice: '{given[t]}' and '{' '.join(words)}' (give each once)"
                    )
                given[t] = " ".join(words)
            table = dict(b.table[kind])
            b.add(kind, words, (source, None))
            if lo is None:  # '*' is the default for the types not given: order does not matter
                b.table[kind].update(table)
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


def _g(x: float) -> str:
    """Shortest text that reads back to the same float64."""
    return repr(float(x))
