"""A frozen dataclass of numbers, strings and arrays as one ``.npz`` file (the ensemble member
stores): written atomically, read through our own file handle (numpy's ``np.load(path)`` leaks
its handle when the zip is corrupt), None stored as NaN and given back as None."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from .atomic import atomic_path


def write_record(record, path) -> None:
    """``record``'s fields as arrays in ``path`` (temporary file beside it, then rename)."""
    data: dict[str, Any] = {}  # field name -> its value as an array (numbers, strings, NaN for None)
    for f in fields(record):
        v = getattr(record, f.name)
        data[f.name] = np.asarray(np.nan if v is None else v)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **data)


def read_record(cls, path, *, arrays, flags, optional=()) -> dict[str, Any]:
    """The keyword arguments of ``cls`` stored in ``path``: 0-d arrays as scalars, the fields
    named in ``arrays`` None unless stored as arrays, those in ``flags`` as bool; a field named
    in ``optional`` may be absent (a file of an older format)."""
    with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
        kw: dict[str, Any] = {}  # field name -> its value (numbers, strings, arrays)
        for f in fields(cls):
            if f.name not in z.files and f.name in optional:
                continue
            v = z[f.name]
            kw[f.name] = v.item() if v.ndim == 0 else v
    for name in arrays:
        if not isinstance(kw.get(name), np.ndarray):
            kw[name] = None
    for name in flags:
        kw[name] = bool(kw[name])
    return kw
