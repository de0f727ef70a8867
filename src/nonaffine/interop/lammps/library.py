"""Load the LAMMPS wheel in-process, and find its executables.

The ``lammps[mpi]`` wheel's ``liblammps.so`` needs ``libmpi.so.12``, which the ``mpich`` wheel
installs into ``<venv>/lib``: outside the library's rpath, and ``LD_LIBRARY_PATH`` set from
Python is too late for the dynamic loader. So :func:`load_mpi` loads that file with
``ctypes.CDLL(path, RTLD_GLOBAL)`` before the first ``lammps()`` is created; the loader then
resolves ``liblammps.so``'s dependency to the library already in the process.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.metadata
import importlib.util
import os
import shutil
import sys
from pathlib import Path

from ...errors import LammpsError

INSTALL_HINT = "install it with: pip install 'nonaffine[lammps]' (the lammps[mpi] and mpich wheels)"


class LammpsNotFoundError(LammpsError):
    """The LAMMPS wheel (or its MPI library, or the ``lmp`` executable) is not installed."""


def _mpich_library() -> Path | None:
    """Path of ``libmpi.so.12`` from the ``mpich`` wheel, or None if that wheel is missing."""
    try:
        files = importlib.metadata.files("mpich") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == "libmpi.so.12":
            path = Path(f.locate()).resolve()
            if path.exists():
                return path
    return None


@functools.cache
def load_mpi() -> str | None:
    """Load ``libmpi.so.12`` with RTLD_GLOBAL (once per process); return its path or None.

    None means the mpich wheel is not installed; a LAMMPS built against another MPI (or none)
    may still load, so the caller decides when creating ``lammps()`` fails.
    """
    path = _mpich_library()
    if path is None:
        return None
    try:
        ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    except OSError as exc:
        raise LammpsNotFoundError(f"cannot load the MPI library {path}: {exc}") from None
    return str(path)


def lammps_available() -> bool:
    """True if the LAMMPS Python module is importable (not whether ``lammps()`` will start)."""
    return importlib.util.find_spec("lammps") is not None


def new_lammps(cmdargs: list[str]):
    """A new ``lammps.lammps`` instance with ``cmdargs``, after :func:`load_mpi`.

    Raises :class:`LammpsNotFoundError` with the loader's message if the library cannot start.
    """
    if not lammps_available():
        raise LammpsNotFoundError(f"LAMMPS is not installed: {INSTALL_HINT}")
    load_mpi()
    try:
        from lammps import lammps
    except ImportError as exc:  # pragma: no cover - broken installation
        raise LammpsNotFoundError(f"cannot import LAMMPS ({exc}): {INSTALL_HINT}") from None
    try:
        return lammps(cmdargs=list(cmdargs))
    except OSError as exc:
        raise LammpsNotFoundError(f"cannot load the LAMMPS library ({exc}): {INSTALL_HINT}") from None
    except Exception as exc:  # LAMMPS raises plain Exception for a bad command line
        raise LammpsError(clean_lammps_message(str(exc))) from None


def clean_lammps_message(text: str) -> str:
    """LAMMPS's error text on one line, without source locations or the 'ERROR:' prefix.

    ``"ERROR: Unknown command: foo (src/src/input.cpp:408)\\nLast input line: foo"`` becomes
    ``"Unknown command: foo (last input line: foo)"``.
    """
    import re

    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    main, last = [], None
    for ln in lines:
        if ln.startswith("Last input line:"):
            last = ln.split(":", 1)[1].strip()
        elif ln.startswith("For more information see"):
            continue
        else:
            main.append(ln)
    msg = " ".join(main) or "unknown LAMMPS error"
    msg = re.sub(r"^(ERROR|ERROR on proc \d+)\s*:\s*", "", msg)
    msg = re.sub(r"\s*\((?:\.\./)*src/[^()]*:\d+\)", "", msg)
    if last:
        msg += f" (last input line: {last})"
    return msg


def find_executable(name: str) -> str:
    """The venv's ``lmp`` / ``mpiexec`` (beside this Python) or one on PATH."""
    here = Path(sys.executable).parent / name
    if here.exists() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise LammpsNotFoundError(f"the '{name}' executable was not found: {INSTALL_HINT}")
    return found
