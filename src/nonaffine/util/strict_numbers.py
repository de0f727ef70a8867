"""One strict ASCII number syntax for every number read from text: files and options.

Python's ``int()`` and ``float()`` accept more than C's ``strtol`` / ``strtod`` (and LAMMPS's
``utils::numeric``): digit separators (``1_0`` is 10), any Unicode digit (``١``, fullwidth
``１.０``) and surrounding Unicode whitespace. A coordinate ``1_0.0`` read as 10.0 is a wrong
network with exit 0, so every reader goes through the syntax defined here instead:

- integers: ``[+-]?[0-9]+`` (ASCII digits only; no ``1e3``, ``2.5``, ``0x10``, ``1_0``);
- reals: ``[+-]?`` then digits with an optional ``.`` and fraction (``1``, ``1.``, ``.5``,
  ``1.5``) and an optional exponent ``[eE][+-]?[0-9]+``, or ``inf``, ``infinity``, ``nan`` in
  any case (as ``strtod`` spells them; LAMMPS refuses them outright, and every caller here that
  needs a finite value refuses them after parsing, with a message naming the value). Hex floats
  (``0x1p3``), which ``strtod`` would take but LAMMPS does not, are refused.

:func:`strict_float` and :func:`strict_int` check one word against the regular expressions
:data:`FLOAT_RE` and :data:`INT_RE`. The column readers :func:`strict_floats` and
:func:`strict_ints` take the words of a whole column (from ``str.split``, so without blanks):
they convert with ``float`` / ``int`` and then check that the column is ASCII without ``_``,
which for blank-free words that ``float`` / ``int`` accept is the same syntax as the regular
expressions (the one difference of ``float`` and ``strtod``'s decimal syntax being Unicode
digits, blanks and ``_``), at a tenth of the cost of a match per word; a failing column is
then matched word by word to name the first bad word.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported by the column readers only: the options' syntax loads none
    import numpy as np

_REAL = r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[iI][nN][fF](?:[iI][nN][iI][tT][yY])?|[nN][aA][nN])"
#: The real-number syntax (C ``strtod``'s decimal form, ``inf`` / ``nan`` included), ASCII only.
FLOAT_RE = re.compile(_REAL, re.ASCII)
#: The integer syntax (C ``strtol`` base 10), ASCII only.
INT_RE = re.compile(r"[+-]?[0-9]+", re.ASCII)


class NumberSyntaxError(ValueError):
    """A word that is not a number in the strict syntax; ``index`` is its place in a column
    (0 for a single word) and ``word`` the word itself."""

    def __init__(self, word: str, kind: str, index: int = 0):
        super().__init__(f"not {'an integer' if kind == 'int' else 'a number'}: {word!r}")
        self.word, self.index = word, index


def is_float(word: str) -> bool:
    """True if ``word`` is a real number in the strict syntax (``inf`` and ``nan`` included)."""
    return FLOAT_RE.fullmatch(word) is not None


def strict_float(word: str) -> float:
    """``word`` as a float (possibly inf or nan); :class:`NumberSyntaxError` if it is not one."""
    if FLOAT_RE.fullmatch(word) is None:
        raise NumberSyntaxError(word, "float")
    return float(word)


def strict_int(word: str) -> int:
    """``word`` as an int; :class:`NumberSyntaxError` if it is not ``[+-]?[0-9]+``."""
    if INT_RE.fullmatch(word) is None:
        raise NumberSyntaxError(word, "int")
    return int(word)


def _plain(words: Sequence[str]) -> bool:
    s = "".join(words)
    return s.isascii() and "_" not in s


def _first_bad(words: Sequence[str], rx, kind: str) -> NumberSyntaxError:
    for i, w in enumerate(words):
        if rx.fullmatch(w) is None:
            return NumberSyntaxError(w, kind, i)
    raise AssertionError("no bad word")  # pragma: no cover - called only for a failing column


def strict_floats(words: Sequence[str]) -> np.ndarray:
    """Blank-free words as a float64 array (inf and nan allowed: the caller checks finiteness);
    :class:`NumberSyntaxError` naming the first word that is not a number."""
    import numpy as np

    try:
        v = np.array(list(map(float, words)), dtype=float)
    except ValueError:
        raise _first_bad(words, FLOAT_RE, "float") from None
    if not _plain(words):
        raise _first_bad(words, FLOAT_RE, "float")
    return v


def strict_ints(words: Sequence[str]) -> np.ndarray:
    """Blank-free words as an int64 array; :class:`NumberSyntaxError` naming the first word that
    is not an integer (OverflowError past int64)."""
    import numpy as np

    try:
        v = np.array(list(map(int, words)), dtype=np.int64)
    except ValueError:
        raise _first_bad(words, INT_RE, "int") from None
    if not _plain(words):
        raise _first_bad(words, INT_RE, "int")
    return v
