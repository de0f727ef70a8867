"""rigid_part: floppy parts removed, a plateau of G' restored, rigid networks left alone."""

from dataclasses import replace

import numpy as np
import pytest

from nonaffine.api import compute_spectra
from nonaffine.errors import NetworkError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.rigidity import rigid_part

OMEGA = np.logspace(-8, 1, 19)


def _with_dangling_node(net):
    """``net`` plus one node hanging from node 0 by a single spring (a one-node floppy part)."""
    n = net.n_nodes
    r = np.vstack([net.r_nc, net.r_nc[0] + [0.3, 0.4]])
    return replace(
        net,
        r_nc=r,
        i_b=np.append(net.i_b, 0),
        j_b=np.append(net.j_b, n),
        k_b=np.append(net.k_b, 1.0),
        l0_b=np.append(net.l0_b, 0.5),
        atom_id_n=np.arange(1, n + 2),
        mass_n=None,
        box_lo=None,
        box_hi=None,
    )


def test_rigid_network_is_left_alone():
    net = diluted_triangular(12, 12, 0.9, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    for method in ("dense", "shift-invert"):
        out, rep = rigid_part(net, method=method)
        assert out is net and not rep.changed
        assert rep.n_floppy_final == 2 and rep.iterations == 1


def test_dangling_node_is_removed_exactly():
    net = diluted_triangular(10, 10, 1.0, kappa=1e-3, seed=1)
    out, rep = rigid_part(_with_dangling_node(net))
    assert out == replace(net, meta=out.meta)
    assert rep.removed_per_iteration == (1,) and rep.floppy_per_iteration == (3, 2)


@pytest.mark.parametrize("method", ["dense", "shift-invert"])
def test_flowing_network_gets_a_plateau(flowing_network, method):
    with pytest.warns(RuntimeWarning, match="floppy"):
        before, _ = compute_spectra(flowing_network, OMEGA, balance=True, solver="modal", accept_inaccurate=True)
    assert before.info.floppy_force_fraction > 1e-3  # the drive pushes floppy parts
    assert before.G_storage_w[0] / before.G_aff < 1e-6  # so G' -> 0 as w -> 0
    net, rep = rigid_part(flowing_network, method=method)
    assert rep.changed and rep.n_floppy_final == rep.n_trivial == 2
    after, _ = compute_spectra(net, OMEGA, balance=True, solver="modal")
    fit = after.fit()
    assert after.info.floppy_force_fraction < 1e-10
    assert fit.plateau_variation < 1e-6 and fit.G0 / after.G_aff > 1e-3
    assert after.G_storage_w[-1] > 10 * fit.G0  # and the rise above w*


def test_peptide_network_rigid_part_has_plateau():
    from nonaffine.model.generators.peptide import run_peptide_mc, snapshot_to_network

    # the seed was chosen with the Metropolis stream (the default before): the network is the
    # point here, not the kernel (with the rejection-free default this seed's rigid part loses
    # the bottom boundary, as about one seed in three does at L = 32 with either kernel)
    snap = run_peptide_mc(32, 0.525, 10.0, [1024], 1, kernel="metropolis")[-1]
    raw = snapshot_to_network(snap)  # dangling peptides, n_top != n_bottom
    assert raw.top_n.size != raw.bottom_n.size
    with pytest.warns(RuntimeWarning, match="floppy"):
        plain, _ = compute_spectra(raw, OMEGA, solver="modal", accept_inaccurate=True)
    assert plain.info.floppy_force_fraction > 1e-3 and plain.G_storage_w[0] / plain.G_aff < 1e-6
    net, rep = rigid_part(raw)
    assert rep.n_nodes_out < rep.n_nodes_in and rep.n_floppy_final == 2
    s, _ = compute_spectra(net, OMEGA, balance=True, solver="modal")
    fit = s.fit()
    assert s.info.floppy_force_fraction < 1e-10
    assert fit.plateau_variation < 1e-4 and 1e-4 < fit.G0 / s.G_aff < 0.5 and fit.Gamma0 > 0
    assert np.isfinite(fit.omega_star) and 0.3 < fit.delta < 1.2
    # the dense and the shift-invert floppy subspaces remove the same nodes
    dense, _ = rigid_part(raw, method="dense")
    assert np.array_equal(dense.atom_id_n, net.atom_id_n)


def test_no_rigid_part_is_an_error():
    net = diluted_triangular(10, 10, 0.5, kappa=0.0, seed=1, prune=True)
    with pytest.raises(NetworkError, match="rigid"):
        rigid_part(net)


def test_generate_peptide_rigid_writes_the_rigid_part(tmp_path):
    from nonaffine.cli import main
    from nonaffine.interop.io.lammps_data import read_lammps_data

    out = tmp_path / "pep.data"  # the network of the test above (its seed: Metropolis's stream)
    assert (
        main(
            [
                "generate",
                "peptide",
                "--size",
                "32",
                "--coverage",
                "0.525",
                "--xi",
                "10",
                "--mcs",
                "1024",
                "--seed",
                "1",
                "--kernel",
                "metropolis",
                "--out",
                str(out),
                "--rigid",
                "--no-progress",
            ]
        )
        == 0
    )
    net = read_lammps_data(out)
    again, rep = rigid_part(net)
    assert not rep.changed and rep.n_floppy_final == 2
    s, _ = compute_spectra(net, OMEGA, balance=True)
    assert s.info.floppy_force_fraction < 1e-10 and s.fit().plateau_variation < 1e-4
