"""Deprecated import path: use :mod:`nonaffine.observables.verdicts` (moved in 0.2.0, see CHANGELOG.md).

A thin re-export kept until the open issues that name this path have landed; importing it warns.
"""

import warnings

from .observables.verdicts import *  # noqa: F401,F403

warnings.warn(
    "nonaffine.verdicts is deprecated: import nonaffine.observables.verdicts (CHANGELOG.md, 0.2.0)",
    DeprecationWarning,
    stacklevel=2,
)
