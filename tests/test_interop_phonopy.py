"""The phonopy route, and our Hessian exported as phonopy force constants that phonopy reads."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import jittered

from nonaffine.interop.io.phonopy_io import (
    export_force_constants,
    force_constants_to_hessian,
    hessian_to_force_constants,
    xy_dataset,
)
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian

phonopy = pytest.importorskip("phonopy")  # an extra (interop); CI installs it


@pytest.fixture(scope="module")
def net():
    n = jittered(diluted_triangular(8, 6, 0.85, kappa=0.4, seed=9), 0.05, seed=3, rest_scale=0.1)
    return replace(n, mass_n=1 + 0.5 * (np.arange(n.n_nodes) % 2))


def test_force_constant_layout(net):
    H = assemble_hessian(net)
    fc = hessian_to_force_constants(H)
    assert fc.shape == (net.n_nodes, net.n_nodes, 3, 3)
    assert np.all(fc[:, :, 2, :] == 0) and np.all(fc[:, :, :, 2] == 0)
    assert abs(force_constants_to_hessian(fc) - H).max() == 0
    assert len(xy_dataset(net.n_nodes, 1e-5)["first_atoms"]) == 4 * net.n_nodes


@pytest.mark.parametrize("name", ["phonopy_params.yaml", "force_constants.hdf5", "FORCE_CONSTANTS"])
def test_export_is_read_by_phonopy(net, tmp_path, name):
    from phonopy.file_IO import parse_FORCE_CONSTANTS, read_force_constants_hdf5

    H = assemble_hessian(net)
    path = export_force_constants(net, H, tmp_path / name)
    if name.endswith(".yaml"):
        ph = phonopy.load(path, produce_fc=False, log_level=0)
        fc = ph.force_constants
        # phonopy's own Gamma-point dynamical matrix is H / sqrt(m_i m_j)
        ph.dynamical_matrix.run([0, 0, 0])
        D = ph.dynamical_matrix.dynamical_matrix.real.reshape(net.n_nodes, 3, net.n_nodes, 3)
        w = 1 / np.sqrt(np.repeat(net.mass_n, 2))
        D_ref = (H.toarray() * w[:, None] * w[None, :]).reshape(net.n_nodes, 2, net.n_nodes, 2)
        assert np.abs(D[:, :2, :, :2] - D_ref).max() <= 1e-12 * np.abs(D_ref).max()
    elif name.endswith(".hdf5"):
        fc = read_force_constants_hdf5(path)
    else:
        fc = parse_FORCE_CONSTANTS(path)
    assert abs(force_constants_to_hessian(fc) - H).max() <= 1e-12 * abs(H).max()
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.lammps
def test_phonopy_route_matches_analytic(net):
    from nonaffine.interop.route_phonopy import phonopy_hessian

    H, info = phonopy_hessian(net)
    H_ref = assemble_hessian(net)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()
    assert info.n_force_calls == 4 * net.n_nodes


@pytest.fixture(scope="module")
def net3():
    from nonaffine.model.generators.fcc import diluted_fcc

    return diluted_fcc(3, 4, 3, 0.8, kappa=1e-2, seed=2)


@pytest.mark.parametrize("which", ["net", "net3"])
def test_compact_export_loads_in_phonopy_and_gives_the_hessian(which, request, tmp_path):
    """The pair phonopy_disp.yaml + force_constants.hdf5, loaded the way docs/interop.md says."""
    from nonaffine.interop.io.phonopy_io import export_phonopy

    net = request.getfixturevalue(which)
    d = net.dimension
    H = assemble_hessian(net)
    yaml_path, fc_path = export_phonopy(net, H, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["force_constants.hdf5", "phonopy_disp.yaml"]
    assert "force_constants" not in yaml_path.read_text()  # the structure only
    ph = phonopy.load(yaml_path, force_constants_filename=fc_path, is_symmetry=False, is_nac=False, log_level=0)
    assert len(ph.supercell) == net.n_nodes
    assert np.allclose(ph.supercell.masses, net.mass_n)
    assert abs(force_constants_to_hessian(ph.force_constants, d) - H).max() <= 1e-10 * abs(H).max()
    ph.dynamical_matrix.run([0, 0, 0])
    D = ph.dynamical_matrix.dynamical_matrix.real.reshape(net.n_nodes, 3, net.n_nodes, 3)
    w = 1 / np.sqrt(np.repeat(net.mass_n, d))
    D_ref = (H.toarray() * w[:, None] * w[None, :]).reshape(net.n_nodes, d, net.n_nodes, d)
    assert np.abs(D[:, :d, :, :d] - D_ref).max() <= 1e-10 * np.abs(D_ref).max()


def test_compact_export_refuses_a_wrong_size_and_leaves_nothing(net, tmp_path):
    from nonaffine.errors import InputError
    from nonaffine.interop.io.phonopy_io import export_phonopy

    H = assemble_hessian(net)[:-2, :-2]
    with pytest.raises(InputError, match="does not fit"):
        export_phonopy(net, H, tmp_path)
    assert list(tmp_path.iterdir()) == []
