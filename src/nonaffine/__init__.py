"""nonaffine: linear viscoelastic response of disordered fibre networks from their normal modes.

The method is that of Rizzi, Auer and Head, "Importance of non-affine viscoelastic response in
disordered fibre networks", arXiv:1512.06738. Conventions are documented in README.md and follow
docs/conventions.md.

Array names carry their shape in a suffix of letters:

    n  node            c  Cartesian component (2)        b  bond        t  bending triplet
    d  degree of freedom (2 N, x and y interleaved)      w  frequency   a  mode
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nonaffine")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"

from .model.network import Network  # noqa: E402

__all__ = ["Network", "__version__"]
