"""nonaffine: linear viscoelastic response of disordered fibre networks from their normal modes.

The method is that of Rizzi, Auer and Head, "Importance of non-affine viscoelastic response in
disordered fibre networks", arXiv:1512.06738. Conventions are documented in README.md and follow
docs/conventions.md. The public API is every name of ``__all__`` (docs/api.md)::

    import nonaffine as na
    net = na.generate.triangular(24, 24, 0.8, kappa=1e-3, seed=1)
    s = na.spectra(net, np.logspace(-6, 1, 30), balance=True)
    s.to_pandas()

The names are imported when first used (PEP 562), so ``import nonaffine`` loads no numpy.

Array names carry their shape in a suffix of letters:

    n  node            c  Cartesian component (2)        b  bond        t  bending triplet
    d  degree of freedom (2 N, x and y interleaved)      w  frequency   a  mode
"""

from .api import EXPORTS as _EXPORTS

__all__ = ["__version__", *_EXPORTS]  # noqa: PLE0604  (strings: the keys of EXPORTS)


def __getattr__(name: str):
    if name == "__version__":
        from .util.version import __version__ as value
    elif name in _EXPORTS:
        from . import api

        value = api.resolve(name)
    else:
        raise AttributeError(f"module 'nonaffine' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
