"""Deprecated import path: use :mod:`nonaffine.physics.bulk` (moved in 0.2.0, see CHANGELOG.md).

A thin re-export kept until the open issues that name this path have landed; importing it warns.
``compute_bulk_spectra`` is now :func:`nonaffine.api.compute_bulk_spectra`, ``BulkSpectra``
:class:`nonaffine.observables.results.BulkSpectra` and ``sweep``
:func:`nonaffine.pipeline.bulk_sweep.sweep`.
"""

import warnings

from .api import compute_bulk_spectra  # noqa: F401
from .observables.results import BulkSpectra  # noqa: F401
from .physics.bulk import *  # noqa: F401,F403
from .physics.bulk import __all__ as _physics_all
from .pipeline.bulk_sweep import sweep  # noqa: F401

__all__ = [*_physics_all, "BulkSpectra", "compute_bulk_spectra", "sweep"]

warnings.warn(
    "nonaffine.bulk is deprecated: import nonaffine.physics.bulk (CHANGELOG.md, 0.2.0)",
    DeprecationWarning,
    stacklevel=2,
)
