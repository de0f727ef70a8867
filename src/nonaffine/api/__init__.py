"""The public Python API: the verbs users, the command line and the workflows call.

``import nonaffine as na`` exposes the main ones at the top (``na.spectra``, ``na.read_network``,
...); this package holds them all, one module per kind of work. Nothing below this layer is
public: its modules may change between minor versions (docs/design.md, CHANGELOG.md).
"""

from .response import (  # noqa: F401
    BulkSpectra,
    Modes,
    Spectra,
    check_frequencies,
    check_positive,
    compute_bulk_spectra,
    compute_modes,
    compute_slow_modes,
    compute_spectra,
)
