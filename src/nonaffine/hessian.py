"""Deprecated import path: use :mod:`nonaffine.physics.hessian` (moved in 0.2.0, see CHANGELOG.md).

A thin re-export kept until the open issues that name this path have landed; importing it warns.
"""

import warnings

from .physics.hessian import *  # noqa: F401,F403

warnings.warn(
    "nonaffine.hessian is deprecated: import nonaffine.physics.hessian (CHANGELOG.md, 0.2.0)",
    DeprecationWarning,
    stacklevel=2,
)
