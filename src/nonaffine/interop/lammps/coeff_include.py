"""The only coefficient commands LAMMPS is given: lines nonaffine writes from parsed numbers.

A user's potentials file is never handed to LAMMPS ``include`` (a ``shell touch PWNED`` line in
it would run): it is read by :func:`nonaffine.interop.io.lammps_coeffs.read_coefficients`, which
refuses every command but the coefficient ones, and :func:`write_coefficient_include` writes
``bond_coeff`` / ``angle_coeff`` lines with the numbers read (``repr`` of each float: digits,
``.``, ``e``, ``-`` only; types are integers or ``*``). No ``$``, ``#``, quote or ``&`` can
appear in them, so LAMMPS's variable substitution and comment rules have nothing to act on.
"""

from __future__ import annotations

from pathlib import Path

from ..io.lammps_coeffs import Coefficients, format_coefficients, read_coefficients
from .paths import is_verbatim


def coefficient_commands(coeffs: Coefficients, *, angle_style: str = "cosine") -> str:
    """The ``bond_coeff`` / ``angle_coeff`` commands of ``coeffs`` (``*`` first, then each type).

    ``angle_style`` is the style LAMMPS already runs (from the data file, ``fibre_styles.lmp``):
    an ``angle_style`` command is added only when ``coeffs`` defines angles in another style
    (re-issuing the style clears the data file's angle coefficients, so it is not repeated).
    """
    lines = [ln for ln in format_coefficients(coeffs).splitlines() if ln.split()[0] in ("bond_coeff", "angle_coeff")]
    if coeffs.has_angles and coeffs.angle_style != angle_style:
        lines.insert(0, f"angle_style {coeffs.angle_style}")
    for ln in lines:  # the numbers' repr: no LAMMPS syntax can be in them
        if not all(is_verbatim(w) or w == "*" for w in ln.split()):  # pragma: no cover - defensive
            raise AssertionError(f"a generated coefficient line is not plain: {ln!r}")
    return "\n".join(lines) + "\n"


def write_coefficient_include(coeffs, dest, *, angle_style: str = "cosine") -> Path:
    """Write the commands of ``coeffs`` (a :class:`Coefficients`, or a potentials file's path,
    read and checked by ``read_coefficients``) to ``dest`` for ``include``; return ``dest``."""
    if not isinstance(coeffs, Coefficients):
        coeffs = read_coefficients(coeffs)
    dest = Path(dest)
    dest.write_text(coefficient_commands(coeffs, angle_style=angle_style))
    return dest
