"""Checks of numbers given by a caller: InputError with the name and the value, never NaN through."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def check_positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"{name} must be positive and finite, got {value}")
    return float(value)


def check_frequencies(omega_w) -> np.ndarray:
    w = np.asarray(omega_w, float).reshape(-1)
    if w.size == 0:
        raise InputError("no frequencies given")
    bad = ~(np.isfinite(w) & (w > 0))
    if bad.any():
        raise InputError(f"frequencies must be positive and finite, got {w[bad][0]}")
    return w
