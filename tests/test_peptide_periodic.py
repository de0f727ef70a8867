"""The periodic peptide gel (``snapshot_to_network(..., periodic=True)``, ``generate peptide
--periodic``): the gel without the cut across y, a rhombic cell with tilt xy = L/2 (docs/bulk.md)."""

import re
from dataclasses import replace

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.errors import InputError, NetworkError
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.model.generators.peptide_fibre import fibre_network
from nonaffine.model.generators.peptide_mapping import (
    _triplet_sites,
    lattice_contacts,
    snapshot_to_network,
    windings,
    winds_in_y,
)
from nonaffine.model.generators.peptide_snapshot import LatticeSnapshot
from nonaffine.physics import bulk


def snapshot(L, coverage, seed=0):
    """A random lattice state: each site occupied with probability ``coverage``, random orientation."""
    rng = np.random.default_rng(seed)
    o = rng.integers(0, 3, (L, L)).astype(np.int8)
    o[rng.random((L, L)) >= coverage] = -1
    return LatticeSnapshot(
        orient_yx=o, mcs=0, xi=10.0, psi_h=1.0, coverage=coverage, seed=seed, n_hbond=0, n_hydrophobic=0
    )


def seam_contacts(orient, sites):
    """Contacts and triplets among ``sites`` that cross the seam between rows L - 1 and 0."""
    L = orient.shape[0]
    inside = np.zeros(L * L, bool)
    inside[sites] = True
    a, b, d, _ = lattice_contacts(orient)
    row = a // L
    dy = np.array([0, 1, 1])[d]
    n_b = int(np.sum(inside[a] & inside[b] & (dy == 1) & (row == L - 1)))
    m, j, p = _triplet_sites(orient, cut_y=False)
    mc, jc, pc = _triplet_sites(orient, cut_y=True)
    n_t = int(np.sum(inside[m] & inside[j] & inside[p])) - int(np.sum(inside[mc] & inside[jc] & inside[pc]))
    return n_b, n_t


def test_full_lattice_has_every_contact():
    """A fully occupied lattice, every peptide along e_1: 3 L^2 contacts and L^2 triplets
    periodic; cut, 3 L^2 - 2 L contacts (the two oblique directions across the seam) and
    L^2 - 2 L triplets (those centred on the rows next to the cut)."""
    L = 6
    snap = LatticeSnapshot(
        orient_yx=np.ones((L, L), np.int8), mcs=0, xi=10, psi_h=1, coverage=1.0, seed=0, n_hbond=0, n_hydrophobic=0
    )
    per, cut = snapshot_to_network(snap, periodic=True), snapshot_to_network(snap)
    assert per.n_nodes == cut.n_nodes == L * L
    assert per.n_bonds == 3 * L * L and cut.n_bonds == 3 * L * L - 2 * L
    assert per.n_triplets == L * L and cut.n_triplets == L * L - 2 * L
    assert per.fully_periodic and not cut.fully_periodic
    assert per.box_y == pytest.approx(L * np.sqrt(3) / 2, rel=1e-15) and per.tilt_xy == L / 2
    assert np.allclose(per.bond_lengths(), 1.0, atol=1e-12)
    # the perfect lattice is affine: Xi = 0, every contact a unit spring
    aff = bulk.affine_response(per)
    assert np.abs(aff.xi_d).max() < 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_periodic_gel_keeps_every_contact_across_the_seam(seed):
    L = 14
    snap = snapshot(L, 0.75, seed)
    per = snapshot_to_network(snap, periodic=True)
    assert per.fully_periodic and per.top_n.size == 0 and per.bottom_n.size == 0
    assert per.tilt_xy == L / 2 and per.meta["periodic"]
    # every bond at rest through the Lees-Edwards minimum image of the tilted cell
    assert np.allclose(per.bond_lengths(), 1.0, atol=1e-12)
    sites = per.meta["site_n"]
    # the cut mapping of exactly these sites, plus the seam contacts, is the periodic gel
    o = snap.orient_yx
    a, b, _, hb = lattice_contacts(o, cut_y=True)
    inside = np.zeros(L * L, bool)
    inside[sites] = True
    n_cut_b = int(np.sum(inside[a] & inside[b]))
    m, j, p = _triplet_sites(o, cut_y=True)
    n_cut_t = int(np.sum(inside[m] & inside[j] & inside[p]))
    n_seam_b, n_seam_t = seam_contacts(o, sites)
    assert n_seam_b > 0
    assert per.n_bonds == n_cut_b + n_seam_b
    assert per.n_triplets == n_cut_t + n_seam_t
    # the cluster: the largest one of the periodic contact graph, and it winds around y
    assert windings(L, sites, *lattice_contacts(o)[:2])[1]
    # the non-periodic gel of the same snapshot (a subset of these sites when its cluster is
    # part of the periodic one) has no more bonds among its sites than the periodic gel
    cut = snapshot_to_network(snap)
    both = np.intersect1d(cut.meta["site_n"], sites)
    if both.size == cut.n_nodes:
        n_b, _ = seam_contacts(o, cut.meta["site_n"])
        assert cut.n_bonds + n_b <= per.n_bonds


def test_windings_of_simple_clusters():
    L = 8
    a, b, _, _ = lattice_contacts(np.zeros((L, L), np.int8))
    row = np.arange(L) * L + 3  # a column (direction e_1): winds in y only
    assert windings(L, row, a, b) == (False, True)
    assert windings(L, np.arange(L), a, b) == (True, False)  # one full row: x only
    assert windings(L, np.array([0, 1, L, L + 1]), a, b) == (False, False)  # a rhombus


def test_no_winding_cluster_is_refused():
    o = -np.ones((8, 8), np.int8)
    o[:, 2] = 1
    o[3, 2] = -1  # a column with a gap: spans nothing
    snap = LatticeSnapshot(orient_yx=o, mcs=0, xi=10, psi_h=1, coverage=0.1, seed=0, n_hbond=0, n_hydrophobic=0)
    with pytest.raises(NetworkError, match="winds around"):
        snapshot_to_network(snap, periodic=True)
    o[3, 2] = 1
    net = snapshot_to_network(
        LatticeSnapshot(orient_yx=o, mcs=0, xi=10, psi_h=1, coverage=0.1, seed=0, n_hbond=0, n_hydrophobic=0),
        periodic=True,
    )
    assert net.n_nodes == 8 and net.n_bonds == 8 and net.n_triplets == 8  # a ring through the seam


def test_periodic_refusals():
    snap = snapshot(10, 0.8)
    with pytest.raises(InputError, match="cut_row"):
        snapshot_to_network(snap, periodic=True, cut_row=3)
    with pytest.raises(InputError, match="fibre mapping has no periodic variant"):
        fibre_network(snap, periodic=True)


def test_pruned_periodic_gel_is_a_biconnected_winding_block():
    snap = snapshot(16, 0.7, 4)
    full = snapshot_to_network(snap, periodic=True)
    pr = snapshot_to_network(snap, periodic=True, prune=True)
    assert pr.fully_periodic and pr.n_nodes <= full.n_nodes
    assert set(pr.meta["site_n"]) <= set(full.meta["site_n"])
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    # no node whose removal disconnects (bonds plus the triplet braces i - k)
    n = pr.n_nodes
    i = np.r_[pr.i_b, pr.i_t]
    j = np.r_[pr.j_b, pr.k_t]
    for cut in range(0, n, max(1, n // 25)):
        keep = (i != cut) & (j != cut)
        g = coo_matrix((np.ones(keep.sum()), (i[keep], j[keep])), shape=(n, n))
        assert connected_components(g, directed=False)[0] == 2  # the removed node and the rest


def test_data_file_round_trips_with_its_tilt(tmp_path):
    net = snapshot_to_network(snapshot(12, 0.8, 3), periodic=True)
    path = tmp_path / "pep.data"
    write_lammps_data(net, path)
    text = path.read_text()
    assert re.search(r"^6(\.0)? 0(\.0)? 0(\.0)? xy xz yz$", text, re.M), text[:400]
    back = read_lammps_data(path, periodic=True)
    assert back.fully_periodic and back.tilt_xy == net.tilt_xy
    assert back.box_y == pytest.approx(net.box_y, rel=1e-15)
    assert back.n_bonds == net.n_bonds and back.n_triplets == net.n_triplets
    assert np.allclose(back.bond_lengths(), 1.0, atol=1e-12)
    a, b = bulk.static_modulus(net), bulk.static_modulus(back)
    assert b.G_static == pytest.approx(a.G_static, rel=1e-9) and b.G_A == pytest.approx(a.G_A, rel=1e-12)
    with pytest.raises(Exception, match="periodic"):  # a tilted box is only read fully periodic
        read_lammps_data(path)


@pytest.mark.lammps
@pytest.mark.parametrize("L, seed", [(12, 3), (13, 1)])
def test_static_modulus_of_periodic_gel_against_lammps(L, seed):
    """tilt L/2 is the skew limit of LAMMPS's triclinic box: the deck shears it to L/2 +- g L_y
    from there (odd and even L: the tilt a whole or half lattice spacing)."""
    pytest.importorskip("lammps")
    from nonaffine.interop.lammps.static_shear import static_shear

    net = snapshot_to_network(snapshot(L, 0.85, seed), periodic=True)
    assert net.tilt_xy == L / 2
    r = static_shear(net)
    assert r.G_static > 1e-3 * r.G_A  # rigid, and non-affine
    assert r.G_static < 0.95 * r.G_A
    assert r.relative_difference <= 1e-5, r.summary()
    assert max(r.fnorm_w) <= 1e-12


def test_cli_generate_peptide_periodic_and_static_shear(tmp_path, capsys):
    out = tmp_path / "pep.data"
    assert (
        main(
            [
                "generate",
                "peptide",
                "--size",
                "16",
                "--coverage",
                "0.6",
                "--xi",
                "10",
                "--mcs",
                "50",
                "--seed",
                "2",
                "--periodic",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    net = read_lammps_data(out, periodic=True)
    assert net.fully_periodic and net.tilt_xy == 8.0
    assert np.allclose(net.bond_lengths(), 1.0, atol=1e-12)
    try:
        import lammps  # noqa: F401
    except ImportError:
        return
    capsys.readouterr()
    assert main(["static-shear", str(out)]) == 0
    text = capsys.readouterr().out
    rel = float(re.search(r"relative difference (\S+);", text).group(1))
    g0 = float(re.search(r"G\(0\) nonaffine (\S+)", text).group(1))
    assert g0 > 1e-3  # this gel is rigid (measured 0.0134, G_A 0.180)
    assert rel < 1e-5, text


def test_cli_generate_peptide_periodic_rigid(tmp_path):
    """--periodic --rigid: every node that moves in a floppy mode other than the translations
    goes, and what is left still winds around the cell in y."""
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.solvers import modal

    full, rigid = tmp_path / "full.data", tmp_path / "rigid.data"
    common = [
        "--size",
        "24",
        "--coverage",
        "0.525",
        "--xi",
        "10",
        "--mcs",
        "600",
        "--seed",
        "1",
        "--periodic",
        "--no-progress",
    ]
    assert main(["generate", "peptide", *common, "--out", str(full)]) == 0
    assert main(["generate", "peptide", *common, "--rigid", "--out", str(rigid)]) == 0
    a, b = read_lammps_data(full, periodic=True), read_lammps_data(rigid, periodic=True)
    n_floppy = [int(modal.decompose(assemble_hessian(n), vectors=False).floppy_a.sum()) for n in (a, b)]
    assert n_floppy[0] > 2 and n_floppy[1] == 2, n_floppy
    assert b.n_nodes < a.n_nodes and b.fully_periodic and b.tilt_xy == 12.0
    assert winds_in_y(b)
    st = bulk.static_modulus(b)
    assert st.G_static > 1e-6 * st.G_A


def test_winds_in_y():
    from nonaffine.model.generators.triangular import diluted_triangular

    cell = diluted_triangular(8, 8, 1.0, periodic=True)
    assert winds_in_y(cell)
    assert winds_in_y(bulk.sheared(cell, 0.3))  # under a tilt too
    raw = cell.r_nc[cell.j_b] - cell.r_nc[cell.i_b]
    inside = np.abs(raw[:, 1] - cell.minimum_image(raw)[:, 1]) < 1e-9  # not through the seam
    assert inside.sum() == cell.n_bonds - 2 * 8  # the two oblique bonds of every column
    cut = replace(cell, i_b=cell.i_b[inside], j_b=cell.j_b[inside], k_b=cell.k_b[inside], l0_b=cell.l0_b[inside])
    assert not winds_in_y(cut)
    assert (
        winds_in_y(replace(cell, i_b=cell.i_b[~inside][:1], j_b=cell.j_b[~inside][:1], k_b=[1.0], l0_b=[1.0])) is False
    )  # one bond through the seam closes no cycle
