"""The affine-solvent protocol in the user-facing paths (issue 11, items 1-2): `nonaffine spectra /
modes --protocol affine-solvent`, `[drive] protocol` in a scene, the CSV headers and results.h5.

The numbers are those of :func:`nonaffine.api.compute_bulk_spectra` (validated in test_bulk.py):
here the command line and the scene must give them exactly, on every route, and name the protocol.
The refusals are in the tables of test_bad_inputs.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from nonaffine.api import compute_bulk_spectra, compute_modes
from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics import bulk
from nonaffine.pipeline.analysis import analyse
from nonaffine.pipeline.scene import parse_scene
from nonaffine.solvers.policy import Needs

W = np.logspace(-6, 6, 13)
OMEGA = ",".join(repr(float(w)) for w in W)
ROUTES = ("auto", "modal", "direct", "krylov")
SQRT3_4 = np.sqrt(3) / 4


def _csv(path):
    text = path.read_text()
    names = text.splitlines()[0].split(",")
    header = [ln[2:] for ln in text.splitlines() if ln.startswith("# ")]
    data = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    return names, header, data


def _generate(tmp_path, name, *args):
    out = tmp_path / name
    assert main(["generate", "triangular", *args, "--periodic", "--out", str(out), "-q"]) == 0
    return out


@pytest.fixture(scope="module")
def p08(tmp_path_factory):
    """A fully periodic diluted lattice, p = 0.8 with bending, as a data file."""
    tmp = tmp_path_factory.mktemp("bulk")
    return _generate(tmp, "p08.data", "--nx", "10", "--ny", "10", "--p", "0.8", "--kappa", "0.01", "--seed", "4")


@pytest.mark.parametrize("solver", ROUTES)
def test_spectra_cli_equals_compute_bulk_spectra(p08, tmp_path, solver):
    out = tmp_path / "s.csv"
    assert (
        main(
            [
                "spectra",
                str(p08),
                "--protocol",
                "affine-solvent",
                "--omega",
                OMEGA,
                "--solver",
                solver,
                "--out",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    names, header, d = _csv(out)
    net = read_lammps_data(p08, periodic=True)
    ref, _ = compute_bulk_spectra(net, W, solver=solver)
    # the same computation: equal to the printed (repr) digits
    np.testing.assert_array_equal(d["G_storage"], ref.G_storage_w)
    np.testing.assert_array_equal(d["G_loss"], ref.G_loss_w)
    np.testing.assert_array_equal(d["nonaffinity_bulk"], ref.nonaffinity_bulk_w)
    np.testing.assert_array_equal(d["G_storage_over_G_aff"], ref.G_storage_w / ref.G_A)
    assert names == ["omega", "G_storage", "G_loss", "nonaffinity_bulk", "G_storage_over_G_aff", "G_loss_over_G_aff"]
    assert "protocol = affine-solvent" in "\n".join(header)
    assert any(h.startswith("drag zeta = 1.0; solvent_viscosity = 0.0 (off)") for h in header)
    assert any(f"G_aff = G_A = {ref.G_A!r}" in h for h in header)
    route = "modal" if solver == "auto" else solver
    line = next(h for h in header if h.startswith("solver = "))
    assert line.startswith(
        f"solver = {route}; error_estimate = {ref.error_w.max():.3e} of |G*| (requested rtol = 1e-06)"
    )
    assert ref.error_w.max() <= 1e-6
    # and the routes agree within the contract, relative to |G*|
    modal, _ = compute_bulk_spectra(net, W, solver="modal")
    mag = np.hypot(modal.G_storage_w, modal.G_loss_w)
    assert np.max(np.abs(d["G_storage"] - modal.G_storage_w) / mag) < 1e-6
    assert np.max(np.abs(d["G_loss"] - modal.G_loss_w) / mag) < 1e-6


@pytest.mark.parametrize("solver", ROUTES)
def test_perfect_periodic_lattice_is_affine_at_every_frequency(tmp_path, solver):
    """G* = G_A = sqrt(3)/4 k (k = mu / l0 = 2, bending on), G'' = 0, Gamma_bulk = 0."""
    data = _generate(tmp_path, "p1.data", "--nx", "8", "--ny", "8", "--p", "1", "--mu", "2", "--kappa", "0.3")
    out = tmp_path / "s.csv"
    assert (
        main(
            [
                "spectra",
                str(data),
                "--protocol",
                "affine-solvent",
                "--omega",
                OMEGA,
                "--solver",
                solver,
                "--out",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    _, header, d = _csv(out)
    np.testing.assert_allclose(d["G_storage"], 2 * SQRT3_4, rtol=1e-12)
    assert np.max(np.abs(d["G_loss"])) < 1e-12 * 2 * SQRT3_4
    np.testing.assert_allclose(d["G_storage_over_G_aff"], 1.0, rtol=1e-12)
    assert np.max(d["nonaffinity_bulk"]) < 1e-20


def test_solvent_viscosity_adds_i_omega_eta(p08, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["spectra", str(p08), "--protocol", "affine-solvent", "--omega", OMEGA, "-q"]
    assert main([*base, "--out", str(a)]) == 0
    assert main([*base, "--solvent-viscosity", "0.25", "--out", str(b)]) == 0
    _, _, da = _csv(a)
    _, hb, db = _csv(b)
    np.testing.assert_array_equal(db["G_storage"], da["G_storage"])
    np.testing.assert_allclose(db["G_loss"] - da["G_loss"], 0.25 * W, rtol=1e-9)
    assert any("solvent_viscosity = 0.25 (adds i w eta_s to G'')" in h for h in hb)


def test_modes_are_those_of_the_periodic_hessian(p08, tmp_path):
    out = tmp_path / "m.csv"
    assert main(["modes", str(p08), "--protocol", "affine-solvent", "--out", str(out), "-q"]) == 0
    _, header, d = _csv(out)
    ref = compute_modes(read_lammps_data(p08, periodic=True), protocol="affine-solvent")
    np.testing.assert_array_equal(d["eigenvalue"], ref.lambda_a)
    assert any(h.startswith("protocol = affine-solvent: the modes are those of H") for h in header)


def test_boundary_headers_name_their_protocol(tmp_path):
    data = tmp_path / "strip.data"
    assert main(["generate", "triangular", "--nx", "6", "--ny", "6", "--p", "1", "--out", str(data), "-q"]) == 0
    s, m = tmp_path / "s.csv", tmp_path / "m.csv"
    assert main(["spectra", str(data), "--omega", "1,2", "--out", str(s), "-q"]) == 0
    assert main(["modes", str(data), "--out", str(m), "-q"]) == 0
    assert any(h.startswith("protocol = boundary") for h in _csv(s)[1])
    assert any(h.startswith("protocol = boundary") for h in _csv(m)[1])


def test_analyse_owns_the_bulk_route():
    """One analysis: the problem carries the protocol, its drive is Xi and its read-out u*."""
    net = diluted_triangular(8, 8, 0.8, kappa=0.01, seed=2, periodic=True)
    a = analyse(net, W, needs=Needs(spectra=True, modes="all"), protocol="affine-solvent", solver="direct")
    aff = bulk.affine_response(net)
    assert a.problem.protocol == "affine-solvent" and a.route.solver == "direct"
    np.testing.assert_array_equal(a.problem.f_d, aff.xi_d)
    st = bulk.static_modulus(net, solver="direct", rtol=1e-6)
    np.testing.assert_allclose(a.problem.r_d, st.u_d, rtol=0, atol=1e-12 * np.abs(st.u_d).max())
    assert a.modes_complete and a.modes.lambda_a.size == net.n_dof  # modes of H, beside the bulk sweep
    assert a.spectra.protocol == "affine-solvent"


SCENE = """
[network]
source = "triangular"
nx = 8
ny = 8
p = 0.8
kappa = 0.01
seed = 2
[drive]
protocol = "affine-solvent"
[physics]
solvent_viscosity = 0.5
[frequencies]
min = 1e-4
max = 1e2
n = 7
[solver]
name = "{solver}"
"""


@pytest.mark.parametrize("solver", ["auto", "krylov"])
def test_scene_run_end_to_end(tmp_path, solver):
    h5py = pytest.importorskip("h5py")
    from nonaffine.outputs.hdf5 import read_results_h5

    scene = tmp_path / "bulk.toml"
    scene.write_text(SCENE.format(solver=solver))
    out = tmp_path / "out"
    assert main(["run", str(scene), "-o", str(out), "-q"]) == 0
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert "network.png" not in names  # the boundary drive's picture: dropped from the defaults
    assert {"spectra.csv", "modes.csv", "results.h5", "moduli.png", "nonaffinity.png"} <= set(names)
    net = diluted_triangular(8, 8, 0.8, kappa=0.01, seed=2, periodic=True)
    w = np.logspace(-4, 2, 7)
    ref, _ = compute_bulk_spectra(net, w, solver=solver, solvent_viscosity=0.5)
    _, header, d = _csv(out / "spectra.csv")
    np.testing.assert_array_equal(d["G_storage"], ref.G_storage_w)
    np.testing.assert_array_equal(d["G_loss"], ref.G_loss_w)
    assert any("solvent_viscosity = 0.5" in h for h in header)
    r = read_results_h5(out / "results.h5")
    assert r["attrs"]["protocol"] == "affine-solvent" and r["attrs"]["solvent_viscosity"] == 0.5
    s = r["spectra"]
    assert s["attrs"]["protocol"] == "affine-solvent" and s["attrs"]["solvent_viscosity"] == 0.5
    np.testing.assert_array_equal(s["nonaffinity_bulk"], ref.nonaffinity_bulk_w)
    np.testing.assert_array_equal(s["error_estimate"], ref.error_w)
    assert s["attrs"]["info_error_estimate"] == ref.error_w.max() <= 1e-6
    assert s["attrs"]["info_solver_error_estimate"] == ref.info.error_estimate
    assert s["G_aff"] == ref.G_A and s["G_static"] == ref.G_static
    assert "gamma_complex" not in s and "sigma" not in s and "f0" not in s["attrs"]
    assert r["network"]["attrs"]["box_y"] == net.box_y
    assert "protocol = affine-solvent" in (out / "modes.csv").read_text()
    # the scene round trip: the text stored in results.h5 parses to the same protocol
    with h5py.File(out / "results.h5", "r") as h5:
        again = parse_scene(h5.attrs["scene"])
    assert again.drive.protocol == "affine-solvent" and again.physics.solvent_viscosity == 0.5
    assert again == parse_scene(scene.read_text())


def test_scene_of_a_periodic_data_file(p08, tmp_path):
    """source = "file" is read fully periodic under the protocol: the CLI's numbers."""
    scene = tmp_path / "f.toml"
    scene.write_text(
        f'[network]\nsource = "file"\npath = "{p08}"\n[drive]\nprotocol = "affine-solvent"\n'
        f"[frequencies]\nomega = [{OMEGA}]\n[outputs]\nfigures = []\nmodes = false\nresults = false\n"
    )
    out, csv = tmp_path / "out", tmp_path / "c.csv"
    assert main(["run", str(scene), "-o", str(out), "-q"]) == 0
    assert main(["spectra", str(p08), "--protocol", "affine-solvent", "--omega", OMEGA, "--out", str(csv), "-q"]) == 0
    a, b = _csv(out / "spectra.csv")[2], _csv(csv)[2]
    for name in ("G_storage", "G_loss", "nonaffinity_bulk"):
        np.testing.assert_array_equal(a[name], b[name])


def test_boundary_results_name_the_protocol(tmp_path):
    from nonaffine.outputs.hdf5 import read_results_h5

    scene = tmp_path / "b.toml"
    scene.write_text("[network]\nnx = 6\nny = 6\n[frequencies]\nn = 3\n[outputs]\nfigures = []\n")
    out = tmp_path / "out"
    assert main(["run", str(scene), "-o", str(out), "-q"]) == 0
    r = read_results_h5(out / "results.h5")
    assert r["attrs"]["protocol"] == "boundary" and r["spectra"]["attrs"]["protocol"] == "boundary"
    assert "solvent_viscosity" in r["attrs"]["not_applicable"]
    assert any(h.startswith("protocol = boundary") for h in _csv(out / "spectra.csv")[1])


def test_strip_read_as_periodic_leaves_no_output(tmp_path, capsys):
    """A boundary-drive data file (no bond across y) under the protocol: refused, nothing written."""
    data = tmp_path / "strip.data"
    assert main(["generate", "triangular", "--nx", "6", "--ny", "6", "--p", "1", "--out", str(data), "-q"]) == 0
    scene = tmp_path / "s.toml"
    scene.write_text(f'[network]\nsource = "file"\npath = "{data}"\n[drive]\nprotocol = "affine-solvent"\n')
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["run", str(scene), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no bond of this one crosses the cell boundary in y" in err[0]
    assert not out.exists()


def test_3d_periodic_data_file(tmp_path):
    """A 3D fully periodic, tilted, jittered cell through the command line: bulk's numbers, 3D units."""
    from test_bulk import periodic_3d

    from nonaffine.interop.io.lammps_data import write_lammps_data

    net = periodic_3d(n=3, amp=0.1)
    data, out = tmp_path / "p3.data", tmp_path / "p3.csv"
    write_lammps_data(net, data)
    assert main(["spectra", str(data), "--protocol", "affine-solvent", "--omega", OMEGA, "--out", str(out), "-q"]) == 0
    _, header, d = _csv(out)
    ref, _ = compute_bulk_spectra(read_lammps_data(data, periodic=True), W)
    np.testing.assert_array_equal(d["G_storage"], ref.G_storage_w)
    assert ref.G_static < 0.9 * ref.G_A  # non-affine: a test of the numbers, not of an affine cell
    direct, _ = compute_bulk_spectra(net, W, solver="direct")  # the generated cell, another route
    np.testing.assert_allclose(d["G_storage"], direct.G_storage_w, rtol=1e-6)
    assert "force/area, the 3D modulus" in header[1]
