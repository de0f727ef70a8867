"""Writing result files safely (``na.files``): whole or not at all, in the CSV layout of the outputs.

Thin wrappers of :mod:`nonaffine.util.atomic`, :func:`nonaffine.outputs.tables.format_csv` and
:func:`nonaffine.outputs.outputset.check_output_dir`.
"""

from __future__ import annotations

from pathlib import Path


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically: a temporary file beside it, fsynced, then renamed.

    Parameters
    ----------
    path : str or Path
        The file (replaced if it exists); its folder must exist.
    text : str

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        When the folder does not exist.
    """
    from ..util.atomic import atomic_write_text as _write

    _write(path, text)
    return Path(path)


def atomic_path(path):
    """A context manager yielding a temporary path beside ``path``; renamed to ``path`` if the block succeeds.

    Parameters
    ----------
    path : str or Path
        The file to create or replace; its folder must exist.

    Returns
    -------
    context manager
        ``with atomic_path(p) as tmp:`` write ``tmp`` (e.g. ``fig.savefig(tmp)``); on an
        exception the temporary file is removed and ``p`` is left as it was.
    """
    from ..util.atomic import atomic_path as _atomic_path

    return _atomic_path(path)


def format_csv(columns: dict, comments) -> str:
    """CSV text in the layout of every file nonaffine writes.

    Parameters
    ----------
    columns : dict of str to (n_rows,) array_like
        Column name to values, in order (names may not hold ``#`` or ``,``).
    comments : sequence of str
        Lines written after the names, each prefixed with ``# `` (units, conventions).

    Returns
    -------
    str
        The names line, the ``#`` comment lines (the last says how to read the file), then the
        rows: ``pandas.read_csv(path, comment="#")`` reads it.
    """
    from ..outputs.tables import format_csv as _format_csv

    return _format_csv(columns, list(comments))


def check_output_dir(path) -> Path:
    """``path`` as an output folder: existing and writable, or creatable (its parent exists).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Path
        The folder (not created).

    Raises
    ------
    InputError
        With one line saying why it cannot be an output folder.
    """
    from ..outputs.outputset import check_output_dir as _check

    return _check(path)


__all__ = ["atomic_path", "atomic_write_text", "check_output_dir", "format_csv"]
