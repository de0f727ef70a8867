"""The peptide lattice: geometry, constants and the argument checks shared by the peptide modules.

Lattice (sheared coordinates): site ``(ix, iy)``, index ``s = iy * L + ix``, position
``r = (ix + iy / 2, iy sqrt(3) / 2)``; directions ``e_0 = (1, 0)``, ``e_1 = (0, 1)``,
``e_2 = (-1, 1)`` in ``(ix, iy)`` (:mod:`nonaffine.model.generators.peptide`).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError

OFFSETS_K2 = np.array([(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)], dtype=np.int64)
SQRT3_2 = math.sqrt(3.0) / 2.0
# e_k . unit(e_d) for the lattice basis e_0 = (1, 0), e_1 = (1/2, sqrt 3/2): axial coordinate of a
# site along direction d is ix * AXIAL[d, 0] + iy * AXIAL[d, 1]
AXIAL_D2 = np.array([(1.0, 0.5), (0.5, 1.0), (-0.5, 0.5)])
MIN_SIZE = 3  # below 3 a site would meet the same neighbour twice
# The Monte Carlo kernels, the default first (docs/peptide_model.md, 4b "Default kernel"): one
# place for the API, the scene, the command line and the workflows (this module needs no numba)
KERNELS = ("rejection-free", "metropolis")
DEFAULT_KERNEL = KERNELS[0]


# ------------------------------------------------------------------------------------------------
# validation


def _check_size(size) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise InputError(f"size must be an integer, got {size!r}")
    if not MIN_SIZE <= size <= 4096:
        raise InputError(f"size must be between {MIN_SIZE} and 4096, got {size}")
    return int(size)


def _check_real(name, value, *, low=None, high=None, low_open=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise InputError(f"{name} must be {'>' if low_open else '>='} {low}, got {v}")
    if high is not None and v > high:
        raise InputError(f"{name} must be <= {high}, got {v}")
    return v


def _check_int(name, value, *, low=0) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise InputError(f"{name} must be >= {low}, got {value}")
    return int(value)
