"""Histograms on log10 bins: numerics that the solvers and the observables share.

Nothing here knows about networks or fibres (the solvers import it; :mod:`nonaffine.observables.moduli`
re-exports both names).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Histogram:
    """A histogram on log10 bins: ``edges`` (n+1,), ``centres`` (n,), ``values`` (n,)."""

    edges: np.ndarray
    centres: np.ndarray
    values: np.ndarray
    label: str


def log_bins(x: np.ndarray, n_bins: int) -> np.ndarray:
    x = x[np.isfinite(x) & (x > 0)]
    lo, hi = np.log10(x.min()), np.log10(x.max())
    if hi - lo < 1e-9:
        lo, hi = lo - 0.5, hi + 0.5
    pad = 1e-9 * (hi - lo)
    return np.logspace(lo - pad, hi + pad, n_bins + 1)
