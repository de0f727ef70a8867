"""The bulk protocol (docs/conventions.md "Bulk protocol"): periodic networks, Lees-Edwards shear,
the affine-solvent response G*(w), and LAMMPS's own box shear as the static ground truth."""

import io
import warnings
from dataclasses import replace

import numpy as np
import pytest

from nonaffine.api import compute_bulk_spectra
from nonaffine.errors import DataFileError, InputError, NetworkError
from nonaffine.interop.io.lammps_data import format_lammps_data, read_lammps_data
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.model.network import Network
from nonaffine.physics import bulk
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian, energy, gradient

W24 = np.logspace(-12, 12, 49)  # 24 decades


def periodic(nx, ny, p=1.0, kappa=0.0, seed=1, prune=True, **kw):
    return diluted_triangular(nx, ny, p, kappa=kappa, seed=seed, periodic=True, prune=prune, **kw)


def prestressed(net, amp=0.04, seed=0):
    """Positions jittered away from the rest lengths: every bond and bend carries prestress."""
    rng = np.random.default_rng(seed)
    return net.with_positions(net.r_nc + amp * rng.standard_normal(net.r_nc.shape))


def periodic_3d(n=3, seed=0, amp=0.05):
    """A jittered simple cubic network with face diagonals, periodic in x, y and z, with bends
    along the x lines: a 3D check of Xi and G_A."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = lambda v: ((v[:, 0] % n) * n + (v[:, 1] % n)) * n + (v[:, 2] % n)  # noqa: E731
    steps = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1)]
    i_b = np.concatenate([idx(g) for _ in steps])
    j_b = np.concatenate([idx(g + np.array(s)) for s in steps])
    l0 = np.concatenate([np.full(len(g), np.linalg.norm(s)) for s in steps])
    r = g + amp * rng.standard_normal(g.shape)
    return Network(
        r_nc=r,
        box_x=n,
        i_b=i_b,
        j_b=j_b,
        k_b=np.ones(i_b.size),
        l0_b=l0,
        i_t=idx(g - [1, 0, 0]),
        j_t=idx(g),
        k_t=idx(g + [1, 0, 0]),
        c_t=np.full(len(g), 0.1),
        top_n=[],
        bottom_n=[],
        box_z=n,
        box_y=n,
        tilt_xy=0.3,
    )


# ------------------------------------------------------------------------------ periodic networks
def test_lees_edwards_minimum_image():
    net = periodic(6, 4)
    d = np.array([[0.4, net.box_y - 0.2]])  # across y: the image is shifted by the tilt
    tilted = replace(net, tilt_xy=0.7)
    assert np.allclose(tilted.minimum_image(d), [[0.4 - 0.7, -0.2]])
    assert np.allclose(net.minimum_image(d), [[0.4, -0.2]])


def test_periodic_network_refusals():
    net = periodic(6, 4)
    with pytest.raises(NetworkError, match="tilt"):
        replace(net, box_y=None, tilt_xy=0.5)
    with pytest.raises(NetworkError, match="every direction"):
        replace(net, box_x=None)
    with pytest.raises(NetworkError, match="positive"):
        replace(net, box_y=-1.0)
    with pytest.raises(NetworkError, match="periodic in every direction"):
        bulk.affine_response(diluted_triangular(6, 4))
    with pytest.raises(NetworkError, match="boundary"):
        shear_drive(net)  # no top and bottom rows: the boundary drive refuses


def test_periodic_triangular_lattice():
    net = diluted_triangular(8, 6, periodic=True)
    assert net.n_bonds == 3 * net.n_nodes and net.n_triplets == 3 * net.n_nodes
    assert np.allclose(net.bond_lengths(), 1.0)
    assert np.bincount(np.concatenate([net.i_b, net.j_b])).tolist() == [6] * net.n_nodes
    assert net.volume == pytest.approx(8 * 6 * np.sqrt(3) / 2)
    with pytest.raises(InputError, match="even"):
        diluted_triangular(8, 5, periodic=True)
    with pytest.raises(InputError, match="intact_boundary"):
        diluted_triangular(8, 6, 0.9, periodic=True, intact_boundary=True)


def test_data_file_periodic_round_trip_with_tilt():
    net = bulk.sheared(periodic(6, 4, 0.9, kappa=0.1), 0.2)  # a tilted reference cell
    text = format_lammps_data(net)
    assert f"{net.tilt_xy!r} 0.0 0.0 xy xz yz" in text
    back = read_lammps_data(io.StringIO(text), periodic=True)
    assert back == net and back.tilt_xy == net.tilt_xy
    with pytest.raises(DataFileError, match="triclinic"):
        read_lammps_data(io.StringIO(text))  # not asked to be periodic: a tilt is refused
    with pytest.raises(DataFileError, match="xz and yz"):
        read_lammps_data(io.StringIO(text.replace(" 0.0 0.0 xy xz yz", " 0.1 0.0 xy xz yz")), periodic=True)


# ------------------------------------------------------------------------- Xi and G_A, exactly
@pytest.mark.parametrize(
    "make",
    [
        lambda: prestressed(periodic(8, 8, 0.8, kappa=0.05, seed=3)),
        lambda: prestressed(bulk.sheared(periodic(6, 6, 0.9, kappa=0.2, seed=2), 0.3)),
        lambda: periodic_3d(),
    ],
    ids=["2d-prestress", "2d-tilted-prestress", "3d-tilted-prestress"],
)
def test_xi_born_and_stress_against_finite_differences(make):
    net = make()
    aff = bulk.affine_response(net)
    h = 1e-6
    xi_fd = -(gradient(bulk.sheared(net, h)) - gradient(bulk.sheared(net, -h))).reshape(-1) / (2 * h)
    assert np.abs(xi_fd - aff.xi_d).max() <= 1e-7 * np.abs(aff.xi_d).max()
    h = 1e-4
    E = lambda g: energy(bulk.sheared(net, g))  # noqa: E731
    born_fd = (E(h) - 2 * E(0.0) + E(-h)) / h**2 / net.volume
    assert born_fd == pytest.approx(aff.G_A, rel=1e-6)
    stress_fd = (E(h) - E(-h)) / (2 * h) / net.volume
    assert stress_fd == pytest.approx(aff.stress_xy, rel=1e-6, abs=1e-12)
    assert abs(aff.stress_xy) > 1e-5  # the prestress is there to be tested


def test_xi_is_zero_without_the_image_shift_it_would_not_be():
    """The Lees-Edwards shift matters: shearing positions without it gives a different force."""
    net = periodic(8, 8, 0.8, seed=3)
    r = np.array(net.r_nc)
    r[:, 0] += 1e-6 * r[:, 1]
    wrong = -(gradient(net.with_positions(r))).reshape(-1) / 1e-6
    assert np.abs(wrong - bulk.affine_response(net).xi_d).max() > 0.1


@pytest.mark.parametrize("mu, kappa", [(1.0, 0.0), (2.0, 0.3)])
@pytest.mark.parametrize("solver", ["modal", "direct", "krylov"])
def test_perfect_lattice_is_affine(solver, mu, kappa):
    net = diluted_triangular(8, 6, mu=mu, kappa=kappa, periodic=True)
    s, _ = compute_bulk_spectra(net, W24, solver=solver, accept_inaccurate=True)  # 24 decades: compared below
    assert np.abs(s.affine.xi_d).max() <= 1e-13 * mu
    ga = np.sqrt(3) / 4 * mu
    assert s.G_aff == pytest.approx(ga, rel=1e-14)
    assert np.allclose(s.G_storage_w, ga, rtol=1e-13, atol=0)
    assert np.all(np.abs(s.G_loss_w) <= 1e-13 * ga)
    assert np.all(s.nonaffinity_bulk_w <= 1e-20)


# ------------------------------------------------------------------------------- G*(w), routes
@pytest.fixture(scope="module")
def sweeps():
    out = {}
    cases = {"p0.8": (0.8, 0.0, 2), "p0.67": (0.67, 0.0, 1), "p0.67b": (0.67, 1e-3, 2), "p0.67-floppy": (0.67, 0.0, 2)}
    for key, (p, kappa, seed) in cases.items():
        net = periodic(14, 14, p, kappa=kappa, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out[key] = (
                net,
                {
                    s: compute_bulk_spectra(net, W24, solver=s, rtol=1e-8, accept_inaccurate=True)[0]
                    for s in ("modal", "direct", "krylov")
                },
            )
    return out


@pytest.mark.parametrize("key", ["p0.8", "p0.67", "p0.67b", "p0.67-floppy"])
def test_routes_agree_over_24_decades(sweeps, key):
    _, s = sweeps[key]
    ref = s["modal"]
    assert ref.G_static < 0.7 * ref.G_aff  # a non-affine network, below G_A
    if key == "p0.67":
        assert ref.G_static < 3e-3 * ref.G_aff  # near the threshold: G_A - Xi.H^+Xi/V cancels
    for name in ("direct", "krylov"):
        G = s[name].G_storage_w + 1j * s[name].G_loss_w
        Gr = ref.G_storage_w + 1j * ref.G_loss_w
        assert np.all(np.abs(G - Gr) <= 1e-6 * np.abs(Gr))  # the contract: relative to |G*|
        if key != "p0.67-floppy":  # G(0) > 0: each part to 1e-6 of itself too
            assert np.all(np.abs(s[name].G_storage_w - ref.G_storage_w) <= 1e-6 * ref.G_storage_w)
            assert np.all(np.abs(s[name].G_loss_w - ref.G_loss_w) <= 1e-6 * ref.G_loss_w)
        assert np.allclose(s[name].nonaffinity_bulk_w, ref.nonaffinity_bulk_w, rtol=1e-5)


@pytest.mark.parametrize("key", ["p0.8", "p0.67"])
def test_limits(sweeps, key):
    _, s = sweeps[key]
    for sp in s.values():
        assert sp.G_storage_w[-1] == pytest.approx(sp.G_aff, rel=1e-10)  # G'(inf) = G_A
        assert sp.G_storage_w[0] == pytest.approx(sp.G_static, rel=1e-12)  # G'(0) = G(0)
        assert np.all(np.diff(sp.G_storage_w) >= -1e-14 * sp.G_aff)  # G' rises (to round-off)
        assert np.all(sp.G_loss_w > 0)
        gam = sp.nonaffinity_bulk_w  # sum_a Xi_a^2 / (lambda_a^2 + (w zeta)^2): falls, -> 0
        assert np.all(np.diff(gam) <= 1e-12 * gam[0]) and gam[-1] < 1e-20 * gam[0]


def test_modal_sum_against_the_definition(sweeps):
    """G* = G_A - (1/V) Xi . (H + i w zeta)^-1 Xi by a dense complex solve, where it does not cancel."""
    net, s = sweeps["p0.67b"]
    H = assemble_hessian(net).toarray()
    xi, V = s["modal"].affine.xi_d, net.volume
    for w in (1e-2, 1.0, 1e2):
        G = s["modal"].G_aff - xi @ np.linalg.solve(H + 1j * w * np.eye(len(xi)), xi) / V
        k = np.argmin(abs(W24 - w))
        assert s["modal"].G_storage_w[k] == pytest.approx(G.real, rel=1e-9)
        assert s["modal"].G_loss_w[k] == pytest.approx(G.imag, rel=1e-9)
        U = np.linalg.solve(H + 1j * w * np.eye(len(xi)), xi)
        gamma = np.sum(abs(U) ** 2) / (net.n_nodes * np.mean(net.bond_lengths()) ** 2)
        assert s["modal"].nonaffinity_bulk_w[k] == pytest.approx(gamma, rel=1e-8)


def test_static_modulus_is_second_order_in_the_solve():
    """The relaxed-energy route: an error of u* enters G(0) squared; in G_A - Xi.u/V linearly."""
    net = periodic(14, 14, 0.67, seed=1)
    st = bulk.static_modulus(net, solver="direct")
    assert st.G_static < 3e-3 * st.G_A
    rng = np.random.default_rng(1)
    u_bad = st.u_d * (1 + 1e-6 * rng.standard_normal(st.u_d.size))
    E2, _ = bulk.relaxed_energy(net, u_bad)
    aff = bulk.affine_response(net)
    naive = aff.G_A - aff.xi_d @ u_bad / net.volume
    err_energy, err_naive = abs(E2 / net.volume - st.G_static), abs(naive - st.G_static)
    assert err_energy <= 1e-6 * st.G_static and err_energy <= 1e-3 * err_naive, (err_energy, err_naive)
    assert err_naive >= 1e-7 * st.G_static  # the plain form carries the error of u linearly
    modal = bulk.static_modulus(net, solver="modal")
    assert modal.G_static == pytest.approx(st.G_static, rel=1e-11)
    assert st.error_abs < 1e-9 * st.G_static


def test_solvent_viscosity_and_error_estimates(sweeps):
    net, s = sweeps["p0.8"]
    with_eta, _ = compute_bulk_spectra(net, W24, solver="direct", solvent_viscosity=0.5, accept_inaccurate=True)
    assert np.allclose(with_eta.G_storage_w, s["direct"].G_storage_w, rtol=1e-12)
    assert np.allclose(with_eta.G_loss_w - s["direct"].G_loss_w, 0.5 * W24, rtol=1e-9)
    assert with_eta.solvent_viscosity == 0.5 and s["direct"].solvent_viscosity == 0.0
    ref = s["modal"]
    for sp in s.values():  # the estimate is never below the true error (against modal)
        mag = np.hypot(ref.G_storage_w, ref.G_loss_w)
        true = np.maximum(abs(sp.G_storage_w - ref.G_storage_w), abs(sp.G_loss_w - ref.G_loss_w)) / mag
        assert np.all(true <= np.maximum(sp.error_w, 1e-13))
    with pytest.raises(InputError, match="viscosity"):
        compute_bulk_spectra(net, W24, solvent_viscosity=-1)


def test_bulk_spectra_fit_and_protocol(sweeps):
    _, s = sweeps["p0.8"]
    sp = s["direct"]
    assert sp.protocol == "affine-solvent" and sp.G_A == sp.G_aff
    fit = sp.fit()
    assert fit.G0 == pytest.approx(sp.G_static)


# -------------------------------------------------------------------------- LAMMPS ground truth
@pytest.mark.lammps
@pytest.mark.parametrize("case", ["p0.85-bend", "p0.85-central", "p0.8-tilted", "3d-tilted"])
def test_static_modulus_against_lammps_box_shear(case):
    from nonaffine.interop.lammps.static_shear import static_shear

    if case == "p0.85-bend":
        net = periodic(10, 10, 0.85, kappa=0.01, seed=4)
    elif case == "p0.85-central":
        net = periodic(10, 10, 0.85, kappa=0.0, seed=5)
    elif case == "p0.8-tilted":  # a tilted, force-free reference: sheared, rest lengths reset
        net = bulk.sheared(periodic(10, 10, 0.8, kappa=0.02, seed=6), 0.25)
        net = replace(net, l0_b=net.bond_lengths())
        assert net.tilt_xy > 2
    else:  # 3D, tilt 0.3, jittered and force-free (rest lengths reset, no bending)
        net = periodic_3d(n=3, amp=0.1)
        net = replace(net, l0_b=net.bond_lengths(), c_t=np.zeros(net.n_triplets))
    r = static_shear(net)
    assert r.relative_difference <= 1e-5, r.summary()
    assert r.G_static < 0.95 * r.G_A  # non-affine: the relaxation matters
    assert max(r.fnorm_w) <= 1e-12


@pytest.mark.lammps
def test_static_shear_from_a_data_file(tmp_path):
    from nonaffine.interop.io.lammps_data import write_lammps_data
    from nonaffine.interop.lammps.static_shear import static_shear

    net = periodic(8, 8, 0.9, kappa=0.05, seed=7)
    path = tmp_path / "a net #1.data"  # a name LAMMPS would misread: the runner links it
    write_lammps_data(net, path)
    r = static_shear(path)
    assert r.relative_difference <= 1e-5, r.summary()


def test_bulk_rheology_workflow_smoke(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "workflows" / "bulk_rheology.py"
    done = subprocess.run(
        [sys.executable, str(script), "--smoke", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [ln.split(",") for ln in (tmp_path / "bulk_delta.csv").read_text().splitlines() if not ln.startswith("#")]
    head, body = rows[0], rows[1:]
    assert len(body) == 2 and "delta_phase" in head
    for r in body:
        d = float(r[head.index("delta_phase")])
        assert np.isnan(d) or 0 < d < 1
