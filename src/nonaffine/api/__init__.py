"""The public Python API: the verbs users, the command line and the workflows call.

``import nonaffine as na`` exposes every name of :data:`EXPORTS` at the top (``na.spectra``,
``na.read_network``, ...); this package holds them, one module per kind of work, and imports
each module only when one of its names is first used (PEP 562), so ``import nonaffine`` stays
cheap. Nothing below this layer is public: its modules may change between minor versions
(docs/design.md, CHANGELOG.md). docs/api.md is generated from the docstrings here
(``python docs/gen_api.py``).
"""

from __future__ import annotations

import importlib

#: public name -> (module, attribute); attribute None: the module itself (a namespace)
EXPORTS: dict[str, tuple[str, str | None]] = {
    # networks
    "Network": ("nonaffine.model.network", "Network"),
    "read_network": ("nonaffine.api.network", "read_network"),
    "write_network": ("nonaffine.api.network", "write_network"),
    "rigid_part": ("nonaffine.api.network", "rigid_part"),
    "generate": ("nonaffine.api.generate", None),
    # response
    "spectra": ("nonaffine.api.response", "spectra"),
    "modes": ("nonaffine.api.response", "modes"),
    "static_modulus": ("nonaffine.api.response", "static_modulus"),
    "Spectra": ("nonaffine.observables.results", "Spectra"),
    "BulkSpectra": ("nonaffine.observables.results", "BulkSpectra"),
    "Modes": ("nonaffine.observables.results", "Modes"),
    "compute_spectra": ("nonaffine.api.response", "compute_spectra"),
    "compute_bulk_spectra": ("nonaffine.api.response", "compute_bulk_spectra"),
    "compute_modes": ("nonaffine.api.response", "compute_modes"),
    "compute_slow_modes": ("nonaffine.api.response", "compute_slow_modes"),
    # strained networks
    "prestrain": ("nonaffine.api.prestrain", "prestrain"),
    "PrestrainResult": ("nonaffine.observables.results", "PrestrainResult"),
    "critical_strain": ("nonaffine.api.stiffening", "critical_strain"),
    "stiffening_slope": ("nonaffine.api.stiffening", "stiffening_slope"),
    # scenes
    "Scene": ("nonaffine.pipeline.scene", "Scene"),
    "load_scene": ("nonaffine.api.scenes", "load_scene"),
    "member_scene": ("nonaffine.api.scenes", "member_scene"),
    "build_network": ("nonaffine.api.scenes", "build_network"),
    "run": ("nonaffine.api.scenes", "run"),
    "ensemble": ("nonaffine.api.scenes", "ensemble"),
    # LAMMPS
    "static_shear": ("nonaffine.api.lammps", "static_shear"),
    # units and errors
    "ExperimentalUnits": ("nonaffine.outputs.common", "ExperimentalUnits"),
    "NonaffineError": ("nonaffine.errors", "NonaffineError"),
    "InputError": ("nonaffine.errors", "InputError"),
    "SceneError": ("nonaffine.errors", "SceneError"),
    # namespaces of the advanced names
    "analysis": ("nonaffine.api.analysis", None),
    "numerics": ("nonaffine.api.numerics", None),
    "files": ("nonaffine.api.files", None),
    "figures": ("nonaffine.api.figures", None),
}

#: importable from ``nonaffine.api`` for code written against the old ``nonaffine/api.py``, not
#: top-level names
COMPAT: dict[str, tuple[str, str | None]] = {
    "check_frequencies": ("nonaffine.util.checks", "check_frequencies"),
    "check_positive": ("nonaffine.util.checks", "check_positive"),
}

__all__ = list(EXPORTS)


def resolve(name: str):
    """The object a public (or compatibility) name stands for, importing its module.

    Parameters
    ----------
    name : str
        A key of :data:`EXPORTS` or :data:`COMPAT`.

    Returns
    -------
    object
        The function, class or namespace module.

    Raises
    ------
    AttributeError
        For any other name.
    """
    try:
        module, attr = EXPORTS[name] if name in EXPORTS else COMPAT[name]
    except KeyError:
        raise AttributeError(f"module 'nonaffine.api' has no attribute {name!r}") from None
    mod = importlib.import_module(module)
    return mod if attr is None else getattr(mod, attr)


def __getattr__(name: str):
    value = resolve(name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(EXPORTS) | set(COMPAT))
