"""Deprecated import path: use :mod:`nonaffine.physics.rigidity` (moved in 0.2.0, see CHANGELOG.md).

A thin re-export kept until the open issues that name this path have landed; importing it warns.
"""

import warnings

from .physics.rigidity import *  # noqa: F401,F403

warnings.warn(
    "nonaffine.rigidity is deprecated: import nonaffine.physics.rigidity (CHANGELOG.md, 0.2.0)",
    DeprecationWarning,
    stacklevel=2,
)
