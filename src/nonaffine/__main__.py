"""``python -m nonaffine`` (the same as ``nonaffine``)."""

import sys

from .cli import main

sys.exit(main())
