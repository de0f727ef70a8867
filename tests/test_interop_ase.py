"""Network <-> ase.Atoms, and the ase Hessian route (ASE's Vibrations with LAMMPS forces)."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import jittered

from nonaffine.errors import InputError
from nonaffine.interop.io.ase_io import atoms_to_network, network_to_atoms
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian

ase = pytest.importorskip("ase")  # an extra (interop); CI installs it


@pytest.fixture(scope="module")
def net():
    n = jittered(diluted_triangular(8, 6, 0.85, kappa=0.4, seed=8), 0.05, seed=2, rest_scale=0.1)
    return replace(n, mass_n=1 + np.arange(n.n_nodes) % 3, atom_id_n=2 * np.arange(n.n_nodes) + 1)


def test_atoms_round_trip_is_exact(net):
    atoms = network_to_atoms(net)
    assert len(atoms) == net.n_nodes and tuple(atoms.pbc) == (True, False, False)
    assert np.array_equal(atoms.get_masses(), net.mass_n)
    assert np.all(atoms.positions[:, 2] == 0)
    assert atoms.info["bond_k"].shape == (net.n_bonds,)
    assert atoms_to_network(atoms) == net
    assert atoms_to_network(atoms.copy()) == net  # ASE's copy keeps info and arrays


def test_plain_atoms_are_refused():
    with pytest.raises(InputError, match="hold no fibre network"):
        atoms_to_network(ase.Atoms("H2", positions=[[0, 0, 0], [1, 0, 0]]))


@pytest.mark.lammps
def test_ase_route_matches_analytic(net):
    from nonaffine.interop.route_ase import ase_hessian

    H, info = ase_hessian(net)
    H_ref = assemble_hessian(net)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()
    assert info.n_force_calls == 6 * net.n_nodes + 1
