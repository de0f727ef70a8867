"""The phantomised triangular lattice (generate triangular --phantom; docs/prestrain.md,
"Phantom lattices"): one random fibre of three passes each crossing unconnected."""

import numpy as np

import nonaffine as na
from nonaffine.cli import main


def _degree(net):
    return np.bincount(np.concatenate([net.i_b, net.j_b]), minlength=net.n_nodes)


def test_whole_periodic_phantom_lattice_has_crosslinks_of_four():
    n0 = 12 * 12
    net = na.generate.triangular(12, 12, 1.0, kappa=1e-3, seed=5, periodic=True, phantom=True)
    plain = na.generate.triangular(12, 12, 1.0, kappa=1e-3, seed=5, periodic=True)
    assert net.n_nodes == 2 * n0 and net.n_bonds == plain.n_bonds and net.n_triplets == plain.n_triplets
    deg = _degree(net)
    assert np.all(deg[:n0] == 4) and np.all(deg[n0:] == 2)
    # each phantom point sits on a lattice node and carries one straight fibre: its own triplet
    origin = {tuple(np.round(r, 9)) for r in net.r_nc[:n0]}
    assert all(tuple(np.round(r, 9)) in origin for r in net.r_nc[n0:])
    centres = np.bincount(net.j_t, minlength=net.n_nodes)
    assert np.all(centres[n0:] == 1) and np.all(centres[:n0] == 2)
    z = na.generate.connectivity(net)
    assert z["z_crosslinks"] == 4.0 and z["z_nodes"] == 3.0 and z["n_fibre_points"] == n0
    # the detached fibre is chosen at random: all three directions, about a third each
    d = net.r_nc[net.j_b] - net.r_nc[net.i_b]
    d -= np.round(d / [net.box_x, net.box_y]) * [net.box_x, net.box_y]
    ends_on_copies = (net.i_b >= n0).astype(int) + (net.j_b >= n0)  # a bond may join two phantom points
    angle = np.round(np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180).astype(int)
    counts = np.array([ends_on_copies[angle == a].sum() for a in (0, 60, 120)])
    assert counts.sum() == 2 * n0 and np.all(counts > 0.2 * 2 * n0)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)  # every bond one spacing long


def test_phantom_then_diluted_and_the_command(tmp_path):
    net = na.generate.triangular(16, 16, 0.9, kappa=1e-4, seed=2, periodic=True, phantom=True, prune=True)
    z = na.generate.connectivity(net)
    assert 3.0 < z["z_crosslinks"] < 4.0 and z["z_nodes"] < z["z_crosslinks"]
    assert max(_degree(net)) <= 4
    same = na.generate.triangular(16, 16, 0.9, kappa=1e-4, seed=2, periodic=True, phantom=True, prune=True)
    assert same == net and not (na.generate.triangular(16, 16, 0.9, seed=2, periodic=True, prune=True) == net)
    out = tmp_path / "ph.data"
    args = ["generate", "triangular", "--nx", "16", "--ny", "16", "--p", "0.9", "--kappa", "1e-4", "--seed", "2"]
    assert main([*args, "--periodic", "--phantom", "--prune", "--out", str(out)]) == 0
    back = na.read_network(out, periodic=True)
    assert na.generate.connectivity(back) == z
