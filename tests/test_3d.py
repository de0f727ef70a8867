"""3D networks validated like 2D: the perfect FCC slab against its exact layer chain (G' -> G_aff,
Gamma = 0 by inversion symmetry), solver agreement over 24 decades on a diluted FCC network,
rigid-part pruning with three translations, LAMMPS data files in 3D, and the Mikado generator.
The analytic 3D Hessian against finite differences (straight, prestressed, bent) is in
test_terms.py, with the 2D states."""

import io
import warnings

import numpy as np
import pytest

from nonaffine.api import compute_spectra
from nonaffine.errors import DataFileError, InputError
from nonaffine.interop.io.lammps_data import format_lammps_data, read_lammps_data
from nonaffine.model.generators.fcc import SPACING, diluted_fcc
from nonaffine.model.generators.mikado3d import mikado3d
from nonaffine.physics.drive import affine_modulus, shear_drive
from nonaffine.physics.hessian import assemble_hessian, finite_difference_hessian
from nonaffine.physics.rigidity import rigid_part, trivial_modes
from nonaffine.solvers import partial

OMEGA_24 = np.logspace(-12, 12, 49)


def fcc_layer_chain(omega, k, zeta, layers, f0=1.0):
    """G*(w) of the perfect FCC slab with (010) layers: each layer moves as one in x.

    Per node, the two bonds (+-1, 1, 0)/sqrt(2) to the next layer couple x by k n_x^2 = k/2 each,
    k in all; in-layer bonds and (0, 1, +-1) bonds have n_x n_y = 0 and carry nothing. One node
    per unit area in a layer, so sigma = f0, and gamma = (X_top - X_bot) / height.
    """
    out = []
    for w in omega:
        A = np.zeros((layers, layers), complex)
        for j in range(layers):
            A[j, j] = 1j * w * zeta
            for nb in (j - 1, j + 1):
                if 0 <= nb < layers:
                    A[j, j] += k
                    A[j, nb] -= k
        f = np.zeros(layers)
        f[0], f[-1] = -f0, f0
        X = np.linalg.solve(A, f)
        gamma = (X[-1] - X[0]) / ((layers - 1) * SPACING)
        out.append(f0 / gamma)  # G' + i G'' = sigma / gamma*, sigma = f0
    return np.array(out)


@pytest.mark.parametrize("solver", ["modal", "direct", "krylov"])
def test_perfect_fcc_slab_is_affine_and_matches_its_layer_chain(solver):
    k, zeta = 1.0, 0.7
    net = diluted_fcc(3, 6, 3, 1.0, mu=k)
    assert net.dimension == 3 and net.n_dof == 3 * net.n_nodes
    omega = np.logspace(-6, 3, 19)
    s, _ = compute_spectra(net, omega, drag=zeta, solver=solver)
    assert s.G_aff == pytest.approx(k / np.sqrt(2), rel=1e-14)
    assert s.G_storage_w[0] == pytest.approx(s.G_aff, rel=1e-8)
    G = fcc_layer_chain(omega, k, zeta, 6)
    np.testing.assert_allclose(s.G_storage_w, G.real, rtol=1e-6)
    np.testing.assert_allclose(s.G_loss_w, G.imag, rtol=1e-6)
    assert np.max(s.nonaffinity_w) < 1e-20  # inversion symmetry: only round-off is transverse


def test_fcc_drive_stress_and_affine_modulus_in_3d():
    net = diluted_fcc(2, 4, 3, 1.0)
    d = shear_drive(net)
    assert d.dimension == 3 and d.length_z == pytest.approx(net.box_z)
    assert d.sigma == pytest.approx(net.top_n.size / (net.box_x * net.box_z))
    assert d.f_d[0::3].sum() == pytest.approx(0.0) and not d.f_d[1::3].any() and not d.f_d[2::3].any()
    # G_aff by hand: V = L_x L_z height, bonds with n_x n_y = +-1/2
    n = net.bond_vectors() / net.bond_lengths()[:, None]
    V = net.box_x * net.box_z * (net.y_top - net.y_bottom)
    assert affine_modulus(net, d) == pytest.approx(np.sum((n[:, 0] * n[:, 1]) ** 2) / V, rel=1e-14)


def test_minimum_image_in_z_matters():
    net = diluted_fcc(2, 3, 2, 1.0, kappa=0.2)
    assert np.allclose(net.bond_lengths(), 1.0)  # bonds across the z boundary are wrapped
    H = assemble_hessian(net).toarray()
    assert np.abs(H - finite_difference_hessian(net)).max() < 1e-6 * np.abs(H).max()


@pytest.fixture(scope="module")
def diluted():
    """Diluted FCC with bending, its rigid part: about 1,500 dof."""
    net = diluted_fcc(4, 16, 4, 0.6, kappa=1e-3, seed=2, intact_boundary=True, prune=True)
    rigid, report = rigid_part(net)
    return rigid, report


def test_rigid_part_has_three_trivial_translations(diluted):
    net, report = diluted
    assert report.n_trivial == 3
    T = trivial_modes(net)
    assert T.shape == (net.n_dof, 3)
    np.testing.assert_allclose(T.T @ T, np.eye(3), atol=1e-14)
    assert np.abs(assemble_hessian(net) @ T).max() < 1e-12


def test_modal_direct_krylov_agree_over_24_decades_in_3d(diluted):
    net, _ = diluted
    assert 1000 < net.n_dof < 20000
    m, _ = compute_spectra(net, OMEGA_24, solver="modal")
    assert m.info.floppy_force_fraction < 1e-10
    for solver in ("direct", "krylov"):
        # 24 decades at rtol 1e-8: krylov's estimate is above it (1e-7; refused without the
        # opt-in), what is checked here is the agreement with modal
        s, _ = compute_spectra(net, OMEGA_24, solver=solver, rtol=1e-8, accept_inaccurate=True)
        assert np.max(np.abs(s.G_storage_w / m.G_storage_w - 1)) < 1e-6, solver
        assert np.max(np.abs(s.G_loss_w / m.G_loss_w - 1)) < 1e-6, solver
        dG = np.abs(s.nonaffinity_w - m.nonaffinity_w)
        if solver == "direct":
            assert dG.max() < 1e-6
        else:  # krylov's Gamma: the subspace's absolute accuracy between the rates (test_krylov);
            # Gamma is outside krylov's rtol contract (docs/solvers.md): measured 1.2e-4 below
            # lambda_max / 5 with the floppy threshold from the spectrum (poles down to n eps)
            lam_max = partial.largest_eigenvalue(assemble_hessian(net))
            assert dG.max() < 5e-3 and dG[OMEGA_24 < lam_max / 5].max() < 3e-4
    assert np.max(m.nonaffinity_w) > 1e-3  # diluted: the response is not affine


def test_data_file_round_trip_in_3d_gives_identical_spectra(diluted, tmp_path):
    net, _ = diluted
    path = tmp_path / "fcc.data"
    path.write_text(format_lammps_data(net))
    text = path.read_text()
    assert "zlo zhi" in text and "-0.5 0.5 zlo zhi" not in text
    back = read_lammps_data(path)
    assert back.dimension == 3 and back.box_z == net.box_z
    np.testing.assert_array_equal(back.r_nc, net.r_nc)
    assert np.array_equal(np.sort(back.top_n), np.sort(net.top_n))
    omega = np.logspace(-6, 3, 10)
    a, _ = compute_spectra(net, omega, solver="direct")
    b, _ = compute_spectra(back, omega, solver="direct")
    np.testing.assert_array_equal(a.G_storage_w, b.G_storage_w)
    np.testing.assert_array_equal(a.G_loss_w, b.G_loss_w)


def _flat_file(dz):
    from nonaffine.model.generators import diluted_triangular

    text = format_lammps_data(diluted_triangular(4, 4, 1.0))
    lines = text.splitlines()
    start = lines.index("Atoms # angle") + 2
    parts = lines[start].split()
    parts[-1] = repr(dz)
    lines[start] = " ".join(parts)
    return "\n".join(lines) + "\n"


def test_dimension_rule_of_data_files():
    assert read_lammps_data(io.StringIO(_flat_file(0.0))).dimension == 2
    assert read_lammps_data(io.StringIO(_flat_file(1e-10))).dimension == 2  # below 1e-9 L_x
    with pytest.warns(UserWarning, match="read as 3D"):
        assert read_lammps_data(io.StringIO(_flat_file(1e-6))).dimension == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_lammps_data(io.StringIO(_flat_file(0.5))).dimension == 3
        assert read_lammps_data(io.StringIO(_flat_file(0.0)), dimension=3).dimension == 3
    with pytest.raises(DataFileError, match="read as 2D"):
        read_lammps_data(io.StringIO(_flat_file(0.5)), dimension=2)
    with pytest.raises(InputError):
        read_lammps_data(io.StringIO(_flat_file(0.0)), dimension=4)


def test_mikado3d_is_connected_with_the_documented_statistics():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    L, delta, rho = 3.0, 0.15, 1.0
    net = mikado3d((8.0, 8.0, 8.0), L, rho, seed=3, capture=delta, prune=True)
    n = net.n_nodes
    g = coo_matrix((np.ones(net.n_bonds), (net.i_b, net.j_b)), shape=(n, n))
    assert connected_components(g, directed=False)[0] == 1
    assert net.dimension == 3 and net.top_n.size > 0 and net.bottom_n.size > 0
    assert net.meta["n_rods"] == 512
    # (pi / 2) rho L^2 delta crosslinks per uncut rod; rods cut by the planes have fewer, and
    # the contact region's end caps (order delta / L, larger for near-parallel pairs) add some
    expected = 0.5 * np.pi * rho * L**2 * delta
    # every close approach is a crosslink (none dropped); end caps add some, cut rods have fewer
    assert net.meta["dropped_contacts"] == 0 and net.meta["n_crosslinks"] == net.meta["n_contacts"]
    assert net.meta["triangle_contacts"] > 0 and net.meta["n_bond_crosslinks"] > 0
    assert 0.85 * expected < net.meta["crosslinks_per_rod"] < 1.15 * expected  # measured 1.03
    assert np.all(net.bond_lengths() > 0) and np.allclose(net.bond_lengths(), net.l0_b)
    # triplets run along rods: both of a triplet's bonds exist, and every rod is straight
    from nonaffine.physics.terms import bend

    assert net.n_triplets > 0
    key = set(zip(np.minimum(net.i_b, net.j_b).tolist(), np.maximum(net.i_b, net.j_b).tolist()))
    for i, j, k in zip(net.i_t.tolist(), net.j_t.tolist(), net.k_t.tolist()):
        assert (min(i, j), max(i, j)) in key and (min(j, k), max(j, k)) in key
    cos = bend._geometry(net, net.r_nc)[-1]
    assert np.max(1 + cos) < 1e-13
    assert net.meta["projection_residual"] < 1e-12 * L
    assert 0 < net.meta["projection_max_move"] < 2 * delta
    with pytest.raises(InputError, match="half"):
        mikado3d((4.0, 8.0, 8.0), L, rho)


def _brute_force_contacts(box, L, rho, seed, delta):
    """Pairs of rods (segments clipped to the slab 0 <= y <= LY) closer than delta, over the nine
    images in x and z: the distance from a point of segment a to segment b is convex along a,
    so a ternary search finds the segment distance (independent of the generator's closed form)."""
    from nonaffine.model.generators.mikado3d import _rods

    lx, ly, lz = box
    c, u, _, _, lo, hi = _rods(np.random.default_rng(seed), int(round(rho * lx * ly * lz)), box, L)
    p0, q0 = c + lo[:, None] * u, c + hi[:, None] * u
    i, j = np.triu_indices(len(c), 1)
    best = np.full(i.size, np.inf)

    def to_segment(x, a, b):
        d = b - a
        t = np.clip(np.einsum("pc,pc->p", x - a, d) / np.einsum("pc,pc->p", d, d), 0, 1)
        return np.linalg.norm(x - a - t[:, None] * d, axis=1)

    for sx in (-lx, 0.0, lx):
        for sz in (-lz, 0.0, lz):
            sh = np.array([sx, 0.0, sz])
            near = np.linalg.norm(c[j] + sh - c[i], axis=1) < L + delta  # others cannot be
            a, b, pa, qa = p0[i][near], q0[i][near], p0[j][near] + sh, q0[j][near] + sh
            f = lambda s: to_segment(a + s[:, None] * (b - a), pa, qa)  # noqa: E731
            s_lo, s_hi = np.zeros(a.shape[0]), np.ones(a.shape[0])
            for _ in range(80):
                m1, m2 = s_lo + (s_hi - s_lo) / 3, s_hi - (s_hi - s_lo) / 3
                left = f(m1) < f(m2)
                s_hi, s_lo = np.where(left, m2, s_hi), np.where(left, s_lo, m1)
            best[near] = np.minimum(best[near], f(0.5 * (s_lo + s_hi)))
    return int(np.sum(best < delta))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_mikado3d_crosslinks_every_close_approach(seed):
    """The crosslink count equals a brute-force count of rod pairs closer than delta."""
    for rho in (0.5, 1.0):
        net = mikado3d((8.0, 8.0, 8.0), 3.0, rho, seed=seed, capture=0.15)
        n = _brute_force_contacts((8.0, 8.0, 8.0), 3.0, rho, seed, 0.15)
        assert n > 100
        assert net.meta["n_crosslinks"] == n and net.meta["dropped_contacts"] == 0


def test_mikado3d_dense_network_is_rigid_with_bending_and_floppy_without():
    """Well above the counting threshold (~10/3 crosslinks per rod), with kappa > 0 the pruned
    network is mostly rigid: rigid_part keeps most nodes, spanning top to bottom, and a dense
    eigh of that part has exactly the 3 translations as zero modes. Without bending the rods are
    chains of freely jointed straight bonds: every chain node moves sideways at no linear cost."""
    from nonaffine.physics.rigidity import rigid_part

    box, rho = (6.5, 3.0, 6.5), 2.5
    net = mikado3d(box, 3.0, rho, kappa=1e-2, seed=1, capture=0.15, prune=True)
    assert net.meta["crosslinks_per_rod"] > 4.5
    part, report = rigid_part(net)
    assert part.n_nodes > 0.8 * net.n_nodes and part.top_n.size and part.bottom_n.size
    lam = np.linalg.eigvalsh(assemble_hessian(part).toarray())
    assert np.sum(lam < 1e-12 * lam[-1]) == 3 and lam[3] > 1e-12 * lam[-1]
    flex = mikado3d(box, 3.0, rho, kappa=0.0, seed=1, capture=0.15, prune=True)
    lam0 = np.linalg.eigvalsh(assemble_hessian(flex).toarray())
    assert np.sum(lam0 < 1e-12 * lam0[-1]) > 0.3 * flex.n_dof


def _lammps_or_skip():
    from nonaffine.interop.routes import route_available

    why = route_available("lammps")
    if why:
        pytest.skip(why)


@pytest.mark.parametrize("route", ["lammps", "lammps-colored", "ase", "phonopy"])
@pytest.mark.parametrize("state", ["straight", "prestressed"])
def test_lammps_hessian_in_3d_equals_the_analytic_one(route, state):
    """LAMMPS with ``dimension 3`` and no enforce2d: all 3N rows of dynamical_matrix kept; ASE
    and phonopy displace in x, y and z."""
    from conftest import jittered

    from nonaffine.interop.routes import hessian_from_route, relative_error, route_available

    _lammps_or_skip()
    if route_available(route):
        pytest.skip(route_available(route))
    net = diluted_fcc(2, 4, 2, 0.9, kappa=0.3, seed=1)
    if state == "prestressed":
        net = jittered(net, 0.05, seed=1, rest_scale=0.1)
    H, _ = hessian_from_route(net, route)
    assert H.shape == (3 * net.n_nodes, 3 * net.n_nodes)
    assert relative_error(H, assemble_hessian(net)) < 1e-6


@pytest.mark.parametrize("route", ["lammps", "lammps-colored"])
def test_lammps_hessian_of_a_mikado3d_network_equals_the_analytic_one(route, tmp_path):
    """Shared crosslink nodes, crosslink bonds of their own stiffness and rest length, and
    straight rods with bending: LAMMPS sees the Hessian the package assembles, from the data file."""
    from nonaffine.interop.io.lammps_data import write_lammps_data
    from nonaffine.interop.routes import hessian_from_route, relative_error, route_available

    _lammps_or_skip()
    if route_available(route):
        pytest.skip(route_available(route))
    net = mikado3d((6.5, 3.0, 6.5), 3.0, 1.5, kappa=1e-2, seed=1, capture=0.15, prune=True)
    assert net.meta["n_bond_crosslinks"] > 0 and net.meta["n_node_crosslinks"] > 0
    write_lammps_data(net, tmp_path / "rods.data")
    back = read_lammps_data(tmp_path / "rods.data")
    H, _ = hessian_from_route(back, route)
    assert relative_error(H, assemble_hessian(net)) < 1e-6


def test_lammps_deck_runner_in_3d():
    from conftest import jittered

    from nonaffine.interop.lammps.dynmat import dynmat_hessian
    from nonaffine.interop.routes import relative_error

    _lammps_or_skip()
    net = jittered(diluted_fcc(2, 4, 2, 0.9, kappa=0.3, seed=1), 0.05, seed=1, rest_scale=0.1)
    H, _ = dynmat_hessian(net, runner="deck")
    assert relative_error(H, assemble_hessian(net)) < 1e-6


def test_ase_atoms_round_trip_in_3d():
    pytest.importorskip("ase")
    from nonaffine.interop.io.ase_io import atoms_to_network, network_to_atoms

    net = diluted_fcc(2, 3, 2, 0.9, kappa=0.2, seed=4)
    atoms = network_to_atoms(net)
    assert tuple(atoms.pbc) == (True, False, True)
    assert atoms_to_network(atoms) == net


def test_dynmat_file_round_trip_in_3d(tmp_path):
    from nonaffine.interop.io.lammps_dynmat import load_hessian_file, write_dynmat

    net = diluted_fcc(2, 3, 2, 0.9, kappa=0.2, seed=5)
    H = assemble_hessian(net)
    write_dynmat(H, tmp_path / "d.bin", masses=net.mass_n, dim=3)
    back = load_hessian_file(tmp_path / "d.bin", net)
    assert back.shape == H.shape
    assert abs(back - H).max() <= 1e-15 * abs(H).max()


def test_cli_generates_3d_networks_and_refuses_foreign_options(tmp_path, capsys):
    from nonaffine.cli import main

    fcc = tmp_path / "fcc.data"
    assert (
        main(
            [
                "generate",
                "fcc",
                "--nx",
                "2",
                "--ny",
                "4",
                "--nz",
                "2",
                "--p",
                "1",
                "--kappa",
                "0",
                "--seed",
                "1",
                "--intact-boundary",
                "--out",
                str(fcc),
            ]
        )
        == 0
    )
    assert read_lammps_data(fcc) == diluted_fcc(2, 4, 2, 1.0, kappa=0.0, seed=1, intact_boundary=True)
    rods = tmp_path / "rods.data"
    assert (
        main(
            [
                "generate",
                "mikado3d",
                "--box",
                "8",
                "8",
                "8",
                "--length",
                "3",
                "--density",
                "1",
                "--kappa",
                "0",
                "--seed",
                "3",
                "--prune",
                "--out",
                str(rods),
            ]
        )
        == 0
    )
    assert read_lammps_data(rods).dimension == 3
    capsys.readouterr()
    for argv in (
        ["generate", "fcc", "--length", "3"],  # a mikado3d option
        [
            "generate",
            "mikado3d",
            "--box",
            "8",
            "8",
            "8",
            "--length",
            "3",
            "--density",
            "1",
            "--nx",
            "3",
        ],  # an fcc option
        ["generate", "mikado3d", "--box", "8", "8", "8", "--length", "3", "--density", "1", "--intact-boundary"],
    ):  # an fcc option
        bad = tmp_path / "bad.data"
        try:
            code = main([*argv, "--out", str(bad)])
        except SystemExit as e:  # argparse refuses an unknown option by exiting
            code = e.code
        assert code == 2
        assert not bad.exists()
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("nonaffine: error:")


@pytest.mark.parametrize("kappa", [0.0, 1e-2, 1.0])
def test_mikado3d_with_bending_is_at_mechanical_equilibrium(kappa):
    """Rods projected to intersect at their contacts stay straight, so no term exerts a force."""
    from nonaffine.physics.hessian import gradient  # checked against finite differences in test_terms

    net = mikado3d((8.0, 8.0, 8.0), 3.0, 1.0, kappa=kappa, seed=3, capture=0.15, prune=True)
    assert net.n_triplets > 100 and (kappa == 0 or net.c_t.min() > 0)
    g = np.abs(gradient(net)).max()
    assert g < 1e-9 * (1 + kappa)  # forces in units of mu = 1 (k l = mu; bending ~ kappa / l^2)
    # a state displaced by 1e-3 L off its rods is far from that (the test can fail)
    r = net.r_nc.copy()
    r[net.j_t[:20]] += 0.003
    g_kinked = np.abs(gradient(net, r)).max()
    assert g < 1e-9 * g_kinked


def test_mikado3d_with_bending_modal_equals_direct_at_low_frequency():
    """The generated state is an equilibrium: its Hessian is positive semi-definite with exact
    zero modes, and the response from the eigenmodes equals the direct solve's down to low w.
    (Networks this size are floppy: freely hinged straight rods need about 10/3 crosslinks
    each, and rigid_part finds no spanning rigid part here; the floppy modes carry G'' at low w,
    and G' there is the stiff part's.)"""
    net = mikado3d((8.0, 8.0, 8.0), 3.0, 1.0, kappa=1e-2, seed=3, capture=0.15, prune=True)
    lam = np.linalg.eigvalsh(assemble_hessian(net).toarray())
    assert lam[0] > -1e-12 * lam[-1]  # no negative curvature: not a saddle
    omega = np.logspace(-8, 2, 11)
    # the network flows (its estimate is inf: refused without the opt-in); compared here
    m, _ = compute_spectra(net, omega, solver="modal", accept_inaccurate=True)
    d, _ = compute_spectra(net, omega, solver="direct", accept_inaccurate=True)
    np.testing.assert_allclose(d.G_loss_w, m.G_loss_w, rtol=1e-7)
    big = m.G_storage_w > 1e-8 * m.G_storage_w.max()  # G' above the round-off of the floppy part
    assert big.sum() >= 6
    np.testing.assert_allclose(d.G_storage_w[big], m.G_storage_w[big], rtol=1e-6)
    # the same contacts without bending: the same positions, a softer network
    flex = mikado3d((8.0, 8.0, 8.0), 3.0, 1.0, kappa=0.0, seed=3, capture=0.15, prune=True)
    assert np.array_equal(flex.r_nc, net.r_nc)
    f, _ = compute_spectra(flex, omega[big], solver="direct")
    assert np.all(f.G_storage_w <= d.G_storage_w[big] * (1 + 1e-9))


FCC_SCENE = """
[network]
source = "{source}"
{extra}
nx = 3
ny = 4
nz = 2
p = 1.0
kappa = 0.0
intact_boundary = true
[frequencies]
omega = [1e-8, 1e-2]
[solver]
name = "direct"
[outputs]
modes = true
results = true
figures = []
"""


def test_scene_fcc_source_and_dimension_reach_the_outputs(tmp_path):
    """[network] source = "fcc" builds the generator's network; modes.csv and results.h5 say
    the dimension, as the spectra header does; the perfect slab's static G' is G_aff."""
    import h5py

    from nonaffine.pipeline.run import run_scene
    from nonaffine.pipeline.scene import parse_scene

    scene = parse_scene(FCC_SCENE.format(source="fcc", extra="dimension = 3"))
    res = run_scene(scene, tmp_path / "out")
    assert res.network == diluted_fcc(3, 4, 2, 1.0, kappa=0.0, seed=1, intact_boundary=True)
    assert res.spectra.G_storage_w[0] == pytest.approx(res.spectra.G_aff, rel=1e-8)
    text = (tmp_path / "out" / "modes.csv").read_text()
    assert f"# dimension = 3: 3 displacement components per node, 3 x {res.network.n_nodes} modes" in text
    assert "dimension = 3" in (tmp_path / "out" / "spectra.csv").read_text()
    with h5py.File(tmp_path / "out" / "results.h5") as h5:
        assert h5.attrs["dimension"] == 3 and h5["network"].attrs["dimension"] == 3
        assert h5["network"].attrs["box_z"] == res.network.box_z
    # a 2D run says 2
    res2 = run_scene(
        parse_scene(FCC_SCENE.replace("nz = 2\n", "").format(source="triangular", extra="")), tmp_path / "out2"
    )
    assert "# dimension = 2:" in (tmp_path / "out2" / "modes.csv").read_text()
    with h5py.File(tmp_path / "out2" / "results.h5") as h5:
        assert h5.attrs["dimension"] == 2 and "box_z" not in h5["network"].attrs
    assert res2.network.dimension == 2


def test_scene_dimension_key_reaches_the_data_file_reader(tmp_path):
    from nonaffine.errors import SceneError
    from nonaffine.pipeline.run import run_scene
    from nonaffine.pipeline.scene import parse_scene

    (tmp_path / "flat.data").write_text(_flat_file(0.5))  # z extent 0.5: read as 3D by the rule
    base = FCC_SCENE.replace('source = "{source}"', 'source = "file"\npath = "flat.data"')
    base = "\n".join(
        line for line in base.splitlines() if not line.startswith(("nx", "ny", "nz", "p ", "kappa", "intact"))
    )
    for extra, dim in (("", 3), ("dimension = 3", 3)):
        scene = parse_scene(base.format(extra=extra), base_dir=str(tmp_path))
        assert run_scene(scene, tmp_path / f"o{dim}{extra[:3]}").network.dimension == dim
    scene = parse_scene(base.format(extra="dimension = 2"), base_dir=str(tmp_path))
    with pytest.raises(DataFileError, match="read as 2D"):
        run_scene(scene, tmp_path / "o2")
    for extra, match in (("dimension = 4", "network.dimension"),):
        with pytest.raises(SceneError, match=match):
            parse_scene(base.format(extra=extra), base_dir=str(tmp_path))
    with pytest.raises(SceneError, match="generates 3D"):
        parse_scene(FCC_SCENE.format(source="fcc", extra="dimension = 2"))
    with pytest.raises(SceneError, match="generates 2D"):
        parse_scene(FCC_SCENE.replace("nz = 2\n", "").format(source="triangular", extra="dimension = 3"))
    with pytest.raises(SceneError, match="network.nz"):
        parse_scene(FCC_SCENE.replace("nz = 2", "nz = 1").format(source="fcc", extra=""))


def test_default_fcc_scene_parses_and_builds_a_3d_rigid_network():
    from pathlib import Path

    from nonaffine.pipeline.run import build_network_with_report
    from nonaffine.pipeline.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "inputs" / "fcc_scene.toml")
    assert scene.network.source == "fcc" and scene.network.dimension == 3
    net, report = build_network_with_report(scene)
    assert net.dimension == 3 and report.n_trivial == 3 and net.n_dof > 1000
