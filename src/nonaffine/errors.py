"""Typed exceptions of nonaffine.

Every error a user can cause by bad input derives from :class:`InputError`; the command line
prints its message on one line and exits with status 2. Messages name the file and line, or the
field, that is wrong.
"""

from __future__ import annotations


class NonaffineError(Exception):
    """Base class of every error raised on purpose by nonaffine."""


class InputError(NonaffineError):
    """Bad input from the user: a file, a scene, an option or a network that cannot be used."""


class DataFileError(InputError):
    """A malformed or unsupported LAMMPS data file (or potentials file)."""

    def __init__(self, path, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {message}")


class SceneError(InputError):
    """A scene file with an unknown, missing or ill-typed field."""

    def __init__(self, path, field: str | None, message: str):
        self.path = str(path)
        self.field = field
        where = self.path if field is None else f"{self.path}: field '{field}'"
        super().__init__(f"{where}: {message}")


class NetworkError(InputError):
    """A network that violates an invariant (dangling bond end, zero-length bond, no boundary)."""


class WriteError(InputError):
    """An output that could not be written (no space left, a file-size limit, a name too long);
    the message says what was left as it was."""


class RangeError(InputError):
    """A number beyond double precision: a result that overflows in the input's units, or a
    dimensionless group of the input (bending against stretching, w zeta / lambda_max) that
    double precision cannot resolve. The message names the quantity."""


class LammpsError(NonaffineError):
    """LAMMPS is missing or failed; the message carries LAMMPS's own words."""


class SolverError(NonaffineError):
    """A solver could not reach the requested accuracy or was asked for something it cannot do."""


class AccuracyError(SolverError):
    """A result whose achieved error estimate is above the requested rtol, refused (the
    contract of :func:`nonaffine.pipeline.analysis.analyse`): ``estimate``, ``rtol`` and the
    ``route`` that gave it. Kept instead with ``accept_inaccurate=True`` (CLI
    ``--accept-inaccurate``, scene ``[solver] accept_inaccurate = true``)."""

    def __init__(self, message: str, *, estimate: float, rtol: float, route: str):
        self.estimate = float(estimate)
        self.rtol = float(rtol)
        self.route = route
        super().__init__(message)


#: The optional dependencies and the extra of ``pyproject.toml`` that installs each.
EXTRAS = {
    "dask": "dask",
    "distributed": "dask",
    "lammps": "lammps",
    "mpi4py": "lammps",
    "ase": "ase",
    "phonopy": "phonopy",
}


def missing_extra(exc: ImportError) -> str | None:
    """The one-line message for an ImportError of an optional dependency, else None."""
    root = (getattr(exc, "name", None) or "").split(".")[0]
    if root not in EXTRAS:
        return None
    return f"{root} is not installed: pip install 'nonaffine[{EXTRAS[root]}]'"
