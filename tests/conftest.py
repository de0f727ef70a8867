import importlib.util

import numpy as np
import pytest

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.network import Network


def jittered(net: Network, scale: float, seed: int = 0, rest_scale: float = 0.0) -> Network:
    """A prestressed copy: positions jittered, rest lengths off the actual lengths."""
    rng = np.random.default_rng(seed)
    r = net.r_nc + scale * rng.standard_normal(net.r_nc.shape)
    from dataclasses import replace

    l0 = net.l0_b * (1 + rest_scale * rng.standard_normal(net.n_bonds))
    return replace(net, r_nc=r, l0_b=l0)


@pytest.fixture
def floppy_network():
    """Disordered, with internal floppy parts (not driven)."""
    return diluted_triangular(16, 14, 0.62, kappa=1e-3, seed=3, prune=True, intact_boundary=True)


@pytest.fixture
def flowing_network():
    """Disordered, with floppy modes the boundary force drives (the network flows)."""
    return diluted_triangular(16, 14, 0.62, kappa=1e-3, seed=3, prune=True)


# ------------------------------------------------------------------ optional dependencies
#: marker -> (module whose absence skips the test, the extra that installs it)
OPTIONAL = {"lammps": ("lammps", "lammps"), "dask": ("distributed", "dask")}


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def pytest_collection_modifyitems(config, items):
    """Tests marked ``lammps`` or ``dask`` are skipped, with the reason, where the extra is absent
    (and run where it is installed). ASE and phonopy tests use pytest.importorskip."""
    for marker, (module, extra) in OPTIONAL.items():
        if _installed(module):
            continue
        skip = pytest.mark.skip(reason=f"{module} is not installed (pip install 'nonaffine[{extra}]')")
        for item in items:
            if marker in item.keywords:
                item.add_marker(skip)
