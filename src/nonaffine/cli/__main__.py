"""``python -m nonaffine.cli`` (the same as ``nonaffine``; used by the MPI relaunch)."""

import sys

from . import main

sys.exit(main())
