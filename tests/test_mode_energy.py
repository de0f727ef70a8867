"""Bending share of mode energies and the kappa = 0 control."""

from dataclasses import replace

import numpy as np
import pytest

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.network import Network
from nonaffine.observables.mode_energy import bending_share, bond_share, mode_energies
from nonaffine.observables.verdicts import bimodal_verdict
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.solvers import modal


def _chain(c=0.5, k=2.0):
    """Three nodes on a straight line along x, two bonds, one bending triplet."""
    r = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    return Network(
        r_nc=r,
        box_x=None,
        i_b=[0, 1],
        j_b=[1, 2],
        k_b=[k, k],
        l0_b=[1.0, 1.0],
        i_t=[0],
        j_t=[1],
        k_t=[2],
        c_t=[c],
        top_n=[2],
        bottom_n=[0],
    )


def test_pure_stretching_and_pure_bending_displacements():
    net = _chain()
    stretch_mode = np.array([-1.0, 0, 0, 0, 1.0, 0])  # ends pulled apart along the chain
    bend_mode = np.array([0, 1.0, 0, -2.0, 0, 1.0])  # centre out of line, lengths kept to 1st order
    s = bending_share(net, np.stack([stretch_mode, bend_mode], axis=1))
    assert s[0] == pytest.approx(0.0, abs=1e-14)
    assert s[1] == pytest.approx(1.0, abs=1e-14)
    translation = np.array([1.0, 0, 1.0, 0, 1.0, 0])
    assert np.isnan(bending_share(net, translation)[0])  # no energy: undefined


def test_chain_eigenmodes_split_into_stretching_and_bending():
    net = _chain()
    basis = modal.decompose(assemble_hessian(net), vectors=True)
    s = bending_share(net, basis.h_da)
    live = ~basis.floppy_a
    assert np.all(np.isfinite(s[live])) and np.all(np.isnan(s[basis.floppy_a]) | (s[basis.floppy_a] >= 0))
    # a straight chain: longitudinal modes stretch only, the transverse mode bends only
    assert sorted(np.round(s[live], 12)) == [0.0, 0.0, 1.0]


def test_only_bending_triplets_give_share_one():
    net = diluted_triangular(5, 5, 1.0, kappa=0.3)
    bent_only = replace(net, k_b=np.zeros(net.n_bonds))
    me = mode_energies(bent_only)
    live = np.isfinite(me.tau_a)
    assert live.sum() > 0
    assert np.allclose(me.bending_share_a[live], 1.0, atol=1e-10)
    assert me.n_floppy0 == bent_only.n_dof  # nothing is left at kappa = 0


def test_shares_add_up_and_bond_share_of_all_bonds_is_the_stretching_share():
    net = diluted_triangular(6, 6, 0.8, kappa=0.05, seed=4)
    basis = modal.decompose(assemble_hessian(net), vectors=True)
    h = basis.h_da[:, ~basis.floppy_a]
    b = bending_share(net, h)
    s = bond_share(net, h, np.ones(net.n_bonds, bool))
    assert np.allclose(b + s, 1.0, atol=1e-10)
    half = np.arange(net.n_bonds) % 2 == 0
    assert np.allclose(bond_share(net, h, half) + bond_share(net, h, ~half), s, atol=1e-10)


def test_kappa0_control_counts_floppy_modes_and_keeps_a_rigid_lattice():
    full = diluted_triangular(6, 6, 1.0, kappa=0.1)
    me = mode_energies(full)
    assert me.n_floppy0 == me.n_floppy  # a full triangular lattice is rigid without bending
    diluted = diluted_triangular(8, 8, 0.6, kappa=0.1, seed=1)
    me = mode_energies(diluted)
    assert me.n_floppy0 > me.n_floppy
    assert np.isinf(me.tau0_a).sum() == me.n_floppy0
    assert me.tau_a.size == me.tau0_a.size == diluted.n_dof


def test_broedersz_lattice_slow_peak_is_bending_and_vanishes_at_kappa0():
    """The outside check of issue 13: p = 0.6, bending 1e-3 of stretching: a second peak of
    bending-dominated slow modes that disappears at kappa = 0; at 1/12 one peak only."""
    net = diluted_triangular(16, 16, 0.6, kappa=1e-3, seed=1)
    me = mode_energies(net)
    v = bimodal_verdict(me.tau_a, me.tau0_a)
    assert v.holds, v.reason
    n, share = me.band_share(v.slow_tau / 3, np.inf)
    assert n > 0 and share > 0.85
    n_fast, share_fast = me.band_share(0, 10 * v.fast_tau)
    assert share_fast < 0.05
    stiff = mode_energies(diluted_triangular(16, 16, 0.6, kappa=1 / 12, seed=1))
    assert not bimodal_verdict(stiff.tau_a, stiff.tau0_a).holds
