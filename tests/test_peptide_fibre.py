"""The fibre-level peptide mapping: exact small cases, invariants on grown snapshots, the three
crosslink kinds, and energy/gradient/Hessian against finite differences."""

import math

import numpy as np
import pytest
from conftest import jittered

from nonaffine.errors import InputError, NetworkError
from nonaffine.model.generators.peptide import LatticeSnapshot, run_peptide_mc, structure_stats
from nonaffine.model.generators.peptide_fibre import fibre_network, fibres_of
from nonaffine.physics.hessian import (
    assemble_hessian,
    energy,
    finite_difference_gradient,
    finite_difference_hessian,
    gradient,
)

L = 10


def _cross_snapshot():
    """A vertical one-layer fibre V (orientation 1) on column 4 spanning rows 0..9, and a
    horizontal two-layer bundle H (orientation 0) on rows 4 and 5, columns 5..8, touching V."""
    o = -np.ones((L, L), np.int8)
    o[:, 4] = 1
    o[4, 5:9] = 0
    o[5, 5:9] = 0
    return LatticeSnapshot(orient_yx=o, mcs=0, xi=10.0, psi_h=1.0, coverage=0.2, seed=0, n_hbond=0, n_hydrophobic=0)


def _node_at(net, ix, iy):
    site = ix + L * iy
    hit = np.flatnonzero(net.meta["site_n"] == site)
    assert hit.size == 1
    return int(hit[0])


def test_cross_has_the_expected_chains_shared_node_and_constants():
    net = fibre_network(_cross_snapshot(), E_f=2.0)
    m = net.meta
    # V: 10 nodes; H: backbone row 4 from the crossing (4, 4) to the half-spacing overhang
    # at column 9 (row 5 reaches axial 10.5): 6 nodes, one shared with V
    assert net.n_nodes == 15 and m["n_fibres"] == 2 and m["n_crosslinks"] == 1
    assert net.n_bonds == 9 + 5 and net.n_triplets == 8 + 4
    assert sorted(m["fibre_thickness_f"]) == [1, 2]
    x = _node_at(net, 4, 4)
    assert m["crosslink_n"][x] == 2 and (m["crosslink_n"] == 2).sum() == 1
    thick = m["fibre_thickness_f"]
    assert np.allclose(net.k_b, 2.0 * thick[m["fibre_b"]])
    assert np.allclose(net.c_t, 2.0 * thick[m["fibre_t"]] ** 3 / 12)
    assert np.allclose(net.bond_lengths(), 1.0)
    assert np.abs(gradient(net)).max() < 1e-12  # stress free: straight chains at rest
    assert sorted(net.r_nc[net.bottom_n, 1]) == [0.0] and len(net.top_n) == 1
    assert _node_at(net, 9, 4) >= 0  # the overhang node exists


def _rotate_H(net, dphi):
    """Rotate every node of the horizontal bundle (row 4, columns 5..9) about the crossing."""
    _node_at(net, 4, 4)  # the crossing exists (raises otherwise)
    r = net.r_nc.copy()
    c, s = math.cos(dphi), math.sin(dphi)
    for ix in range(5, 10):
        i = _node_at(net, ix, 4)
        v = np.array([ix - 4.0, 0.0])  # unwrapped offset from the crossing along row 4
        r[i] = r[i] + [c * v[0] - s * v[1] - v[0], s * v[0] + c * v[1] - v[1]]
    return r


@pytest.mark.parametrize("kind,expected", [("hinged", 0.0), ("welded", 0.5), ("elastic", 0.3)])
def test_crosslink_kinds_give_their_angular_stiffness(kind, expected):
    """Turning H rigidly about the crossing by dphi costs (C / 2) dphi^2 with C = 0 (hinged);
    welded: two braces of k = min(k_V, k_H) = 1 at 60 and 120 degrees,
    C = k (cos^2 30 + cos^2 60) = 1; elastic: c_x per brace, C = 2 c_x. Here expected = C / 2."""
    cx = 0.3 if kind == "elastic" else None
    net = fibre_network(_cross_snapshot(), crosslink=kind, crosslink_bending=cx)
    n_braces = int((net.meta["kind_b"] == 1).sum())
    assert n_braces == (0 if kind == "hinged" else 2)
    for dphi in (1e-3, 2e-3):
        e = energy(net, _rotate_H(net, dphi))
        assert e == pytest.approx(expected * dphi**2, rel=2e-3, abs=1e-14)
    # the same from the Hessian: v^T H v for the unit rotation field
    v = ((_rotate_H(net, 1e-6) - net.r_nc) / 1e-6).reshape(-1)
    H = assemble_hessian(net).toarray()
    assert 0.5 * v @ H @ v == pytest.approx(expected, rel=1e-4, abs=1e-9)


def test_crosslink_parameters_are_checked():
    snap = _cross_snapshot()
    with pytest.raises(InputError, match="crosslink_bending"):
        fibre_network(snap, crosslink="elastic")
    with pytest.raises(InputError, match="elastic"):
        fibre_network(snap, crosslink="welded", crosslink_bending=1.0)
    with pytest.raises(InputError, match="crosslink must be"):
        fibre_network(snap, crosslink="glued")
    with pytest.raises(InputError):
        fibre_network(snap, E_f=0.0)
    with pytest.raises(InputError, match="bundle"):
        fibre_network(snap, bundle="solid")


def test_decoupled_bundle_law_and_trimmed_ends():
    snap = _cross_snapshot()
    net = fibre_network(snap, bundle="decoupled")
    thick = net.meta["fibre_thickness_f"]
    assert np.allclose(net.c_t, thick[net.meta["fibre_t"]] / 12)
    trimmed = fibre_network(snap, dangling="trim")
    # H's chain beyond the crossing is a dangling end: trimmed to the crossing, it has no
    # segment left and drops out of the spanning part; V reaches both boundaries and stays
    assert trimmed.n_nodes == 10 and trimmed.n_triplets == 8


@pytest.mark.parametrize("seed", [1, 4, 6])
def test_trimmed_ends_on_grown_gels(seed):
    """dangling = "trim" on grown gels, where some fibres touch no other fibre and no boundary
    row (their trimmed extent is empty: before the fix its size wrapped around int64 to 2 and
    gave a zero-length bond): every trimmed node is a node of the untrimmed network, every
    segment at its rest length 1, and the trim removes nodes."""
    from nonaffine.model.generators.peptide import run_peptide_mc

    snap = run_peptide_mc(32, 0.525, 10.0, [1024], seed, kernel="rejection-free")[0]
    kept = fibre_network(snap, crosslink="welded")
    trimmed = fibre_network(snap, crosslink="welded", dangling="trim")
    assert 0 < trimmed.n_nodes < kept.n_nodes
    site = {tuple(np.round(r, 9)) for r in kept.r_nc}
    assert all(tuple(np.round(r, 9)) in site for r in trimmed.r_nc)
    seg = trimmed.meta["kind_b"] == 0
    length = np.linalg.norm(trimmed.minimum_image(trimmed.r_nc[trimmed.j_b] - trimmed.r_nc[trimmed.i_b]), axis=1)
    np.testing.assert_allclose(length[seg], 1.0, atol=1e-12)
    np.testing.assert_allclose(length, trimmed.l0_b, atol=1e-12)


def test_no_spanning_fibre_is_an_error():
    o = -np.ones((L, L), np.int8)
    o[4, 2:7] = 0
    snap = LatticeSnapshot(orient_yx=o, mcs=0, xi=10.0, psi_h=1.0, coverage=0.05, seed=0, n_hbond=0, n_hydrophobic=0)
    with pytest.raises(NetworkError, match="spans"):
        fibre_network(snap)


@pytest.mark.parametrize("closed", [True, False])
def test_fibre_around_the_box_is_a_ring(closed):
    """A row fibre that closes on itself (or is as long as the box as a staggered bundle) is a
    ring of L nodes; a vertical fibre broken by it gives two chains sharing the crossing."""
    o = -np.ones((L, L), np.int8)
    o[:, 3] = 1
    if closed:
        o[4, :] = 0
    else:  # two staggered layers, not closed, together as long as the box: axial 3..11.5
        o[4, 1:8] = 0
        o[5, 5:10] = 0
    snap = LatticeSnapshot(orient_yx=o, mcs=0, xi=10.0, psi_h=1.0, coverage=0.2, seed=0, n_hbond=0, n_hydrophobic=0)
    net = fibre_network(snap, crosslink="welded")
    assert bool(fibres_of(o)[4].any()) is closed
    ring = np.flatnonzero(np.isclose(net.r_nc[:, 1], 4 * np.sqrt(3) / 2))
    assert ring.size == L
    seg = net.meta["kind_b"] != 1
    on_ring = np.isin(net.i_b, ring) & np.isin(net.j_b, ring) & seg
    assert on_ring.sum() == L  # closed: L bonds around the row
    assert np.abs(gradient(net)).max() < 1e-12
    for state in (jittered(net, 0.05, seed=1),):
        H = assemble_hessian(state).toarray()
        assert np.abs(H - finite_difference_hessian(state)).max() <= 1e-6 * np.abs(H).max()


@pytest.fixture(scope="module")
def grown():
    return run_peptide_mc(24, 0.525, 10.0, [256], seed=3)[-1]


def test_fibres_match_structure_stats_when_nothing_crosses_the_cut(grown):
    o = np.array(grown.orient_yx)
    o[-1, :] = -1  # an empty top row: the cut and the periodic analyses see the same fibres
    snap = LatticeSnapshot(
        orient_yx=o,
        mcs=grown.mcs,
        xi=grown.xi,
        psi_h=grown.psi_h,
        coverage=grown.coverage,
        seed=grown.seed,
        n_hbond=0,
        n_hydrophobic=0,
    )
    fib, ux, uy, _, closed = fibres_of(o)
    assert not closed.any()
    st = structure_stats(snap)
    nf = fib.max() + 1
    assert nf == st.fibre_size_f.size
    flat = o.reshape(-1).astype(int)
    sites = np.flatnonzero(fib >= 0)
    line = np.where(flat[sites] == 0, uy[sites], np.where(flat[sites] == 1, ux[sites], ux[sites] + uy[sites]))
    thick = np.bincount(np.unique(np.stack([fib[sites], line]), axis=1)[0], minlength=nf)
    assert sorted(thick) == sorted(st.fibre_thickness_f)


@pytest.mark.parametrize("kind", ["hinged", "welded", "elastic"])
def test_grown_network_invariants(grown, kind):
    net = fibre_network(grown, E_f=1.5, crosslink=kind, crosslink_bending=0.05 if kind == "elastic" else None)
    m = net.meta
    thick = m["fibre_thickness_f"]
    seg = m["kind_b"] == 0
    assert np.allclose(net.k_b[seg], 1.5 * thick[m["fibre_b"][seg]])
    assert np.allclose(net.c_t, 1.5 * thick[m["fibre_t"]] ** 3 / 12)
    assert np.allclose(net.l0_b, net.bond_lengths())
    assert np.allclose(net.bond_lengths()[seg], 1.0)
    assert np.abs(gradient(net)).max() < 1e-10
    # node count: the chains' nodes, less one per extra fibre at a shared node
    assert m["n_nodes_all"] <= m["chain_nodes_f"].sum()
    assert net.n_nodes <= m["n_nodes_all"]
    assert m["n_crosslinks"] > 0 and (m["crosslink_n"] >= 2).any()
    if kind == "hinged":
        assert not (m["kind_b"] != 0).any()
    else:
        assert (m["kind_b"] != 0).any()
    net.check_boundary()


def test_node_count_is_chain_nodes_less_merges(grown):
    net = fibre_network(grown)
    m = net.meta
    # every crosslink merges two chain nodes into one (none if a third fibre already merged
    # them, or the crossing fell beyond the cut), so the count lies between these bounds
    n_chain = int(m["chain_nodes_f"].sum())
    assert n_chain - m["n_crosslinks"] <= m["n_nodes_all"] < n_chain
    # and a shared node is shared by as many fibres as meet there: at most three directions
    assert m["crosslink_n"].max() <= 3


@pytest.mark.parametrize("kind", ["hinged", "welded", "elastic"])
def test_energy_gradient_hessian_against_finite_differences(kind):
    net = fibre_network(_cross_snapshot(), crosslink=kind, crosslink_bending=0.2 if kind == "elastic" else None)
    for state in (jittered(net, 0.05, seed=1, rest_scale=0.05), jittered(net, 0.15, seed=2)):
        g = gradient(state)
        g_fd = finite_difference_gradient(state, h=1e-6)
        assert np.abs(g - g_fd).max() <= 1e-7 * max(np.abs(g_fd).max(), 1.0)
        H = assemble_hessian(state).toarray()
        H_fd = finite_difference_hessian(state, h=1e-6)
        assert np.abs(H - H_fd).max() <= 1e-6 * np.abs(H_fd).max()
