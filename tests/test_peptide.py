"""Peptide self-assembly Monte Carlo, its mapping to a network, and its structure statistics."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

pytest.importorskip("numba")

from nonaffine.errors import InputError, NetworkError  # noqa: E402
from nonaffine.model.generators import peptide as pep  # noqa: E402
from nonaffine.model.generators import peptide_mc as mc  # noqa: E402
from nonaffine.model.network import Network, minimum_image  # noqa: E402
from nonaffine.pipeline.generate import generate_peptide  # noqa: E402


def _snapshot(orient_yx, **kw):
    o = np.asarray(orient_yx, np.int8)
    _, _, _, hb = pep.lattice_contacts(o)
    args = dict(
        mcs=0,
        xi=10.0,
        psi_h=1.0,
        coverage=float((o >= 0).mean()),
        seed=0,
        n_hbond=int(hb.sum()),
        n_hydrophobic=int((~hb).sum()),
    )
    args.update(kw)
    return pep.LatticeSnapshot(orient_yx=o, **args)


# ------------------------------------------------------------------------------------------------
# Monte Carlo


def _exact_boltzmann(L, n_pep, psi, psi_h):
    """Boltzmann probabilities of every state of n_pep peptides on an L x L lattice, by code."""
    codes, weights = [], []
    for sites in itertools.combinations(range(L * L), n_pep):
        for orients in itertools.product(range(3), repeat=n_pep):
            o = -np.ones(L * L, np.int64)
            o[list(sites)] = orients
            _, _, _, hb = pep.lattice_contacts(o.reshape(L, L))
            energy = -psi * hb.sum() - psi_h * (~hb).sum()
            codes.append(int(((o + 1) * 4 ** np.arange(L * L)).sum()))
            weights.append(math.exp(-energy))
    w = np.array(weights)
    return np.array(codes), w / w.sum()


def test_detailed_balance_on_a_3x3_lattice_matches_exact_boltzmann_weights():
    L, n_pep, psi, psi_h = 3, 2, 2.0, 0.7
    codes, p_exact = _exact_boltzmann(L, n_pep, psi, psi_h)
    assert codes.size == 36 * 9

    nb = mc.neighbour_table(L, L)
    state = np.empty(L * L, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = mc.seed_rng(7)
    mc.init_state(state, pos, rng)
    env = mc.environment(state, nb)
    counts = np.array(mc.count_contacts(state, nb), np.int64)
    acc = mc.acceptance_table(psi, psi_h)
    hist = np.zeros(4 ** (L * L), np.int64)
    n_samples = 1_500_000
    mc.sample_state_histogram(state, env, pos, nb, rng, acc, counts, 1000, 10, hist)  # burn in
    hist[:] = 0
    mc.sample_state_histogram(state, env, pos, nb, rng, acc, counts, n_samples, 10, hist)
    assert hist.sum() == n_samples
    p_mc = hist[codes] / n_samples
    assert p_mc.sum() == pytest.approx(1.0)  # no sample outside the state space

    tv = 0.5 * np.abs(p_mc - p_exact).sum()
    # the same test would reject a chain sampling a slightly different Hamiltonian
    _, p_wrong = _exact_boltzmann(L, n_pep, 1.5, psi_h)
    assert 0.5 * np.abs(p_wrong - p_exact).sum() > 0.05
    assert tv < 0.012, tv
    # the three kinds of state (apart, hydrophobic contact, hydrogen bond): tight check
    kinds = np.round(-np.log(p_exact / p_exact.min()), 6)
    for level in np.unique(kinds):
        sel = kinds == level
        assert p_mc[sel].sum() == pytest.approx(p_exact[sel].sum(), abs=0.003)


def test_incremental_energy_equals_recomputed_energy():
    snaps = pep.run_peptide_mc(16, 0.5, 5.0, [0, 10, 100, 400], seed=3, psi_h=0.8)
    for s in snaps:
        assert (s.n_hbond, s.n_hydrophobic) == s.recount()
        assert s.energy == pytest.approx(s.recomputed_energy(), abs=1e-9)
        assert s.n_peptides == round(0.5 * 256)
    assert snaps[-1].energy < snaps[0].energy  # aggregation lowers the energy
    assert snaps[-1].n_accepted > 0


def test_kernel_keeps_its_site_environment_consistent():
    L = 12
    nb = mc.neighbour_table(L, L)
    state = np.empty(L * L, np.int8)
    pos = np.empty(70, np.int32)
    rng = mc.seed_rng(11)
    mc.init_state(state, pos, rng)
    env = mc.environment(state, nb)
    counts = np.array(mc.count_contacts(state, nb), np.int64)
    acc = mc.acceptance_table(3.0, 1.0)
    for _ in range(5):
        mc.sweep(state, env, pos, nb, rng, acc, counts, 20_000)
        np.testing.assert_array_equal(env, mc.environment(state, nb))
        assert tuple(counts) == mc.count_contacts(state, nb)
        np.testing.assert_array_equal(np.sort(pos), np.flatnonzero(state >= 0))


def test_reproducible_by_seed_and_independent_of_chunking(monkeypatch):
    a = pep.run_peptide_mc(20, 0.525, 10.0, [50, 100], seed=5)
    b = pep.run_peptide_mc(20, 0.525, 10.0, [100], seed=5)
    c = pep.run_peptide_mc(20, 0.525, 10.0, [100], seed=6)
    monkeypatch.setattr(pep, "CHUNK_MOVES", 1000)
    d = pep.run_peptide_mc(20, 0.525, 10.0, [100], seed=5)
    np.testing.assert_array_equal(a[1].orient_yx, b[0].orient_yx)
    np.testing.assert_array_equal(a[1].orient_yx, d[0].orient_yx)
    assert a[1].n_accepted == b[0].n_accepted == d[0].n_accepted
    assert not np.array_equal(b[0].orient_yx, c[0].orient_yx)


def test_random_stream_is_stable_across_versions():
    # pinned: ensembles resume by rerunning members, which must reproduce stored results
    import zlib

    s = pep.run_peptide_mc(16, 0.5, 5.0, [50], seed=1, kernel="metropolis")[0]  # not the default
    assert (zlib.crc32(s.orient_yx.tobytes()), s.n_accepted, s.n_hbond, s.n_hydrophobic) == (1589848100, 932, 94, 139)


def test_progress_bar_reports_mcs(capsys):
    pep.run_peptide_mc(8, 0.5, 3.0, [5, 40], seed=1, progress=True)
    assert "40/40" in capsys.readouterr().err


def test_higher_xi_gives_longer_fibres():
    def mean_length(xi):
        snaps = [pep.run_peptide_mc(40, 0.4, xi, [400], seed=s)[0] for s in (1, 2)]
        return np.mean([pep.structure_stats(s).summary()["mean_fibre_length"] for s in snaps])

    low, high = mean_length(1.5), mean_length(8.0)
    assert high > 1.5 * low, (low, high)


@pytest.mark.parametrize(
    "kw",
    [
        dict(size=2),
        dict(coverage=0.0),
        dict(coverage=1.5),
        dict(xi=float("nan")),
        dict(mcs_times=[10, 5]),
        dict(mcs_times=[]),
        dict(seed=-1),
        dict(size=8.5),
    ],
)
def test_bad_parameters_raise_input_error(kw):
    args = dict(size=8, coverage=0.5, xi=3.0, mcs_times=[1], seed=0)
    args.update(kw)
    with pytest.raises(InputError):
        pep.run_peptide_mc(**args)


def test_snapshot_npz_round_trip(tmp_path):
    s = pep.run_peptide_mc(8, 0.5, 4.0, [20], seed=2)[0]
    s.to_npz(tmp_path / "s.npz")
    r = pep.LatticeSnapshot.from_npz(tmp_path / "s.npz")
    np.testing.assert_array_equal(r.orient_yx, s.orient_yx)
    assert (r.mcs, r.xi, r.seed, r.n_hbond, r.n_accepted) == (s.mcs, s.xi, s.seed, s.n_hbond, s.n_accepted)
    (tmp_path / "bad.npz").write_text("nope")
    with pytest.raises(InputError):
        pep.LatticeSnapshot.from_npz(tmp_path / "bad.npz")


# ------------------------------------------------------------------------------------------------
# mapping to a network


def test_single_vertical_chain_maps_to_a_chain_network():
    L = 6
    o = -np.ones((L, L), np.int8)
    o[:, 2] = 1  # a hydrogen-bonded chain along e_1 through every row (a ring before the cut)
    net = pep.snapshot_to_network(_snapshot(o), E_f=2.0)
    assert net.n_nodes == L
    assert net.n_bonds == L - 1  # the bond across the cut is gone
    assert net.n_triplets == L - 2
    np.testing.assert_allclose(net.k_b, 2.0)
    np.testing.assert_allclose(net.c_t, 2.0 / 12)
    np.testing.assert_allclose(net.bond_lengths(), 1.0)
    assert net.top_n.tolist() == [L - 1] and net.bottom_n.tolist() == [0]
    net.check_boundary()
    assert net.box_x == L


def test_no_spanning_cluster_raises_network_error():
    o = -np.ones((8, 8), np.int8)
    o[3, :] = 0  # a horizontal ring: touches neither the top nor the bottom row
    o[0:3, 5] = 1  # a stub from the bottom that stops short of the top
    with pytest.raises(NetworkError, match="spans"):
        pep.snapshot_to_network(_snapshot(o))


def test_cut_row_moves_the_boundary():
    o = -np.ones((8, 8), np.int8)
    o[0:4, 4] = 1  # lower chain
    o[4:8, 6] = 1  # upper chain, not touching the lower one inside the box
    o[0, 5] = 2  # a bridge joining them across the periodic boundary in y
    with pytest.raises(NetworkError):
        pep.snapshot_to_network(_snapshot(o))
    net = pep.snapshot_to_network(_snapshot(o), cut_row=4)
    assert net.n_nodes == 9 and net.n_bonds == 9  # 3 + 3 in the chains, 3 from the bridge
    net.check_boundary()


def test_prune_drops_parts_hanging_by_one_node():
    L = 8
    o = -np.ones((L, L), np.int8)
    o[:, 3] = 1  # a chain through every row
    o[2, 4] = 0  # site (4, 2) touches the chain at (3, 2) and (3, 3): a triangle, kept
    o[5, 2] = 0  # site (2, 5) touches the chain at (3, 4) and (3, 5): a triangle, kept
    o[5, 1] = 0  # site (1, 5) touches only (2, 5): it hangs by one node
    net = pep.snapshot_to_network(_snapshot(o))
    pruned = pep.snapshot_to_network(_snapshot(o), prune=True)
    assert net.n_nodes == L + 3
    assert pruned.n_nodes == L + 2 and pruned.meta["pruned"]
    assert 5 * L + 1 not in set(pruned.meta["site_n"].tolist())
    pruned.check_boundary()


def _n_floppy(net):
    from nonaffine.physics.hessian import assemble_hessian

    lam = np.linalg.eigvalsh(assemble_hessian(net).toarray())
    return int(np.sum(lam <= 1e-10 * lam.max()))


def test_prune_removes_floppy_modes_of_a_gel():
    snap = pep.run_peptide_mc(24, 0.525, 10.0, [300], seed=2)[0]
    raw = pep.snapshot_to_network(snap)
    pruned = pep.snapshot_to_network(snap, prune=True)
    assert pruned.n_nodes < raw.n_nodes
    assert 2 <= _n_floppy(pruned) < _n_floppy(raw)  # 2: rigid translations in x and y
    # no node hangs by a single bond unless bending holds it
    deg = np.bincount(np.r_[pruned.i_b, pruned.j_b], minlength=pruned.n_nodes)
    ends = set(pruned.i_t.tolist()) | set(pruned.k_t.tolist())
    assert all(n in ends for n in np.flatnonzero(deg == 1))


@pytest.fixture(scope="module")
def gel():
    snap = pep.run_peptide_mc(32, 0.525, 10.0, [600], seed=4)[0]
    return snap, pep.snapshot_to_network(snap)


def test_mapped_gel_is_a_valid_network_with_lattice_neighbour_bonds(gel):
    snap, net = gel
    assert isinstance(net, Network)
    L = snap.size
    net.check_boundary()
    site = net.meta["site_n"]
    iy, ix = np.divmod(site, L)
    assert np.all(iy[net.top_n] == L - 1) and np.all(iy[net.bottom_n] == 0)
    assert set(net.top_n) == set(np.flatnonzero(iy == L - 1))
    # every bond joins lattice neighbours and never crosses the cut in y
    dxy = {tuple(v) for v in pep.OFFSETS_K2}
    for a, b in zip(net.i_b, net.j_b):
        d = ((ix[b] - ix[a] + 1) % L - 1, iy[b] - iy[a])
        assert d in dxy
    np.testing.assert_allclose(net.bond_lengths(), 1.0, atol=1e-12)
    # bonds are exactly the contacts: hydrogen bonds have k = E_f, the others the lateral k
    o = snap.orient_yx.reshape(-1)
    n_hb = np.sum((o[site[net.i_b]] == o[site[net.j_b]]) & (net.k_b == 1.0))
    assert n_hb >= net.n_triplets > 0
    # triplets are straight, along the centre's orientation, and made of bonds of the network
    r = net.r_nc
    u = minimum_image(r[net.i_t] - r[net.j_t], net.box_x)
    v = minimum_image(r[net.k_t] - r[net.j_t], net.box_x)
    np.testing.assert_allclose(np.sum(u * v, axis=1), -1.0, atol=1e-12)
    bonds = {frozenset(p) for p in zip(net.i_b.tolist(), net.j_b.tolist())}
    for i, j, k in zip(net.i_t, net.j_t, net.k_t):
        assert frozenset((i, j)) in bonds and frozenset((j, k)) in bonds
    # one connected cluster
    assert net.largest_component().n_nodes == net.n_nodes


def test_gel_writes_a_lammps_data_file(gel, tmp_path):
    from nonaffine.interop.io.lammps_data import write_lammps_data

    _, net = gel
    write_lammps_data(net, tmp_path / "g.data")
    text = (tmp_path / "g.data").read_text()
    assert f"{net.n_nodes} atoms" in text and f"{net.n_bonds} bonds" in text
    assert f"{net.n_triplets} angles" in text


# ------------------------------------------------------------------------------------------------
# structure statistics


def test_structure_stats_of_a_hand_built_bundle_and_two_crosslinks():
    L = 12
    o = -np.ones((L, L), np.int8)
    o[3, 2:7] = 0
    o[4, 2:7] = 0  # a two-layer bundle along e_0, five peptides per layer
    o[0:9, 1] = 1  # two chains along e_1 touching its ends
    o[0:9, 7] = 1
    st = pep.structure_stats(_snapshot(o))
    assert sorted(st.chain_length_h.tolist()) == [5, 5, 9, 9]
    assert len(st.fibre_size_f) == 3 and st.n_free == 0
    bundle = int(np.flatnonzero(st.fibre_orientation_f == 0)[0])
    assert st.fibre_thickness_f[bundle] == 2
    assert st.fibre_length_f[bundle] == pytest.approx(5.5)  # layers staggered by half a site
    assert sorted(st.fibre_length_f.tolist()) == pytest.approx([5.5, 9.0, 9.0])
    assert st.crosslink_connectivity_c.tolist() == [2, 2]
    assert st.fibre_crosslinks_f[bundle] == 2
    np.testing.assert_allclose(st.crosslink_separation_x, [4.0])


def test_structure_stats_of_a_network_uses_its_cluster(gel):
    snap, net = gel
    s_net = pep.structure_stats(net)
    s_all = pep.structure_stats(snap)
    assert s_net.n_peptides == net.n_nodes <= s_all.n_peptides
    assert s_net.node_degree == pytest.approx(2 * net.n_bonds / net.n_nodes)
    summary = s_net.summary()
    assert summary["mean_fibre_thickness"] >= 1 and summary["mean_crosslink_separation"] > 0
    with pytest.raises(InputError):
        pep.structure_stats(dataclasses.replace(net, meta={}))


# ------------------------------------------------------------------------------------------------
# generate and command line


def test_generate_peptide_writes_one_file_per_snapshot(tmp_path):
    paths = generate_peptide(24, 0.525, 10.0, 300, [100], seed=1, out=tmp_path / "p.data")
    assert [p.name for p in paths] == ["p_t100.data", "p_t300.data"]
    assert all(p.exists() for p in paths)
    with pytest.raises(InputError):
        generate_peptide(24, 0.525, 10.0, 300, [400], seed=1, out=tmp_path / "q.data")


def _parser():
    from nonaffine.cli import build_parser  # the peptide options moved to nonaffine.cli.generate

    return build_parser()


def test_cli_generate_peptide(tmp_path, capsys):
    out = tmp_path / "pep.data"
    args = _parser().parse_args(
        [
            "generate",
            "peptide",
            "--size",
            "20",
            "--coverage",
            "0.525",
            "--xi",
            "10",
            "--mcs",
            "200",
            "--seed",
            "1",
            "--out",
            str(out),
            "--young",
            "2",
        ]
    )
    assert args.func(args) == 0
    assert out.exists() and str(out) in capsys.readouterr().out
    assert "Bond Coeffs" in out.read_text() and "\n1 1.0 1.0\n" in out.read_text()  # K = k/2


@pytest.mark.parametrize(
    "bad",
    [
        ["--size", "x"],
        ["--coverage", "2"],
        ["--snapshots", "10,a"],
        ["--mcs", "-3"],
        ["--young", "0"],
    ],
)
def test_cli_bad_options_raise_input_error(tmp_path, bad):
    opts = {"--size": "10", "--coverage": "0.5", "--xi": "3", "--mcs": "5", "--out": str(tmp_path / "p.data")}
    argv = ["generate", "peptide"]
    for k, v in opts.items():
        if k not in bad:
            argv += [k, v]
    with pytest.raises(InputError):  # the parser names the option (argparse types), or the command does
        args = _parser().parse_args(argv + bad)
        args.func(args)
