"""The relax, hessian and crossval subcommands, and spectra --hessian: results, one-line errors
with exit status 2, and no output left behind on failure."""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import jittered

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.interop.io.lammps_dynmat import write_dynmat
from nonaffine.interop.lammps.session import box_holding_nodes
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian, gradient

pytestmark = pytest.mark.lammps


@pytest.fixture
def data(tmp_path):
    net = jittered(diluted_triangular(9, 7, 0.85, kappa=0.3, seed=12), 0.05, seed=1, rest_scale=0.1)
    path = tmp_path / "net.data"
    write_lammps_data(box_holding_nodes(net), path)
    return path


def _one_error_line(capsys, *needles):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nonaffine: error: "), err
    for n in needles:
        assert n in err[0], err[0]
    return err[0]


def _csv(path) -> dict:
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    names = lines[0].split(",")
    vals = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {n: vals[:, k] for k, n in enumerate(names)}


def _only(tmp_path, *names):
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


@pytest.mark.parametrize("np_", ["1", "2"])
def test_relax(data, tmp_path, capsys, np_):
    out = tmp_path / "relaxed.data"
    assert main(["relax", str(data), "--out", str(out), "--np", np_]) == 0
    report = capsys.readouterr().out
    assert "relaxed energy" in report and "force norm" in report
    relaxed = read_lammps_data(out)
    assert np.abs(gradient(relaxed)).max() < 1e-8  # full-precision coefficients
    _only(tmp_path, "net.data", "relaxed.data")


@pytest.mark.parametrize("source", ["analytic", "lammps", "lammps-colored", "ase", "phonopy"])
def test_hessian(data, tmp_path, capsys, source):
    if source in ("ase", "phonopy"):
        pytest.importorskip(source)
    out = tmp_path / "H.npz"
    assert main(["hessian", str(data), "--source", source, "--out", str(out)]) == 0
    assert f"route {source}" in capsys.readouterr().out
    H, H_ref = sp.load_npz(out), assemble_hessian(read_lammps_data(data))
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()


def test_hessian_colored_under_two_ranks(data, tmp_path, capsys):
    out = tmp_path / "H.npz"
    assert main(["hessian", str(data), "--source", "lammps-colored", "--np", "2", "--out", str(out)]) == 0
    report = capsys.readouterr().out.strip().splitlines()
    assert len(report) == 1 and "on 2 MPI ranks" in report[0]
    H, H_ref = sp.load_npz(out), assemble_hessian(read_lammps_data(data))
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()


def test_relax_with_a_bond_coefficient_option(data, tmp_path, capsys):
    """--bond-coeff overrides the bonds and keeps the file's angles, in LAMMPS and the reader."""
    out = tmp_path / "r.data"
    assert main(["relax", str(data), "--bond-coeff", "* 0.7 1.05", "--out", str(out)]) == 0
    relaxed = read_lammps_data(out)
    assert np.allclose(relaxed.k_b, 1.4) and np.allclose(relaxed.l0_b, 1.05)
    assert np.allclose(relaxed.c_t, read_lammps_data(data).c_t)
    assert np.abs(gradient(relaxed)).max() < 1e-8
    assert "relaxed energy" in capsys.readouterr().out


def test_crossval_passes_and_prints_the_table(data, capsys):
    assert main(["crossval", str(data), "--routes", "analytic,lammps,lammps-colored"]) == 0
    out = capsys.readouterr().out
    for word in ("route", "time [s]", "peak mem", "rel. error", "sym. error", "lammps-colored", "all routes agree"):
        assert word in out


def test_crossval_on_a_file_written_by_lammps(data, tmp_path, capsys):
    lmp_file = tmp_path / "lmp.data"
    assert main(["relax", str(data), "--out", str(lmp_file), "--writer", "lammps"]) == 0
    assert "Pair Coeffs # zero" in lmp_file.read_text()
    assert main(["crossval", str(lmp_file), "--routes", "analytic,lammps,lammps-colored,phonopy"]) == 0
    assert "all routes agree" in capsys.readouterr().out


def test_crossval_fails_when_a_route_disagrees(data, capsys, monkeypatch):
    import nonaffine.interop.routes as routes

    monkeypatch.setitem(routes.TOLERANCE, "lammps-colored", 1e-16)
    assert main(["crossval", str(data), "--routes", "analytic,lammps-colored"]) == 1
    assert "FAILED: lammps-colored" in capsys.readouterr().out


def test_spectra_from_a_dynmat(data, tmp_path):
    net = read_lammps_data(data)
    write_dynmat(assemble_hessian(net), tmp_path / "dm.bin", masses=net.mass_n)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    args = ["spectra", str(data), "--omega", "0.01,0.1,1", "-q"]
    assert main(args + ["--out", str(a)]) == 0
    assert main(args + ["--hessian", str(tmp_path / "dm.bin"), "--out", str(b)]) == 0
    va, vb = _csv(a), _csv(b)
    assert va.keys() == vb.keys() and "G_storage" in va
    for name in va:
        assert np.allclose(va[name], vb[name], rtol=1e-6, atol=0), name


# ------------------------------------------------------------------------------- bad input
def test_spectra_rejects_wrong_size_and_truncated_dynmat(data, tmp_path, capsys):
    net = read_lammps_data(data)
    small = diluted_triangular(4, 3, 1.0)
    write_dynmat(assemble_hessian(small), tmp_path / "small.bin")
    full = tmp_path / "full.bin"
    write_dynmat(assemble_hessian(net), full)
    (tmp_path / "trunc.bin").write_bytes(full.read_bytes()[:-4096])
    out = tmp_path / "s.csv"
    for name, needle in (("small.bin", "but the network has"), ("trunc.bin", "truncated")):
        code = main(["spectra", str(data), "--omega", "1", "-q", "--hessian", str(tmp_path / name), "--out", str(out)])
        assert code == 2
        _one_error_line(capsys, name, needle)
    assert not out.exists()


def test_missing_network_file(tmp_path, capsys):
    for cmd in (["relax"], ["hessian", "--source", "lammps-colored"], ["crossval"]):
        out = tmp_path / "o.out"
        argv = [cmd[0], str(tmp_path / "missing.data"), *cmd[1:]]
        if cmd[0] != "crossval":
            argv += ["--out", str(out)]
        assert main(argv) == 2
        _one_error_line(capsys, "missing.data")
        _only(tmp_path)


def test_lammps_error_in_relax_is_one_line(data, tmp_path, capsys):
    bad = tmp_path / "bad.lmp"
    bad.write_text("bond_coeff * 1.0 1.0\nbond_coeff 99999 1.0 1.0\n")  # nonaffine reads it; LAMMPS refuses type 99999
    out = tmp_path / "r.data"
    assert main(["relax", str(data), "--coeffs", str(bad), "--out", str(out), "--writer", "lammps"]) == 2
    _one_error_line(capsys, "LAMMPS", "bond_coeff 99999")
    _only(tmp_path, "net.data", "bad.lmp")


def test_deck_error_under_mpiexec_is_one_line(data, tmp_path, capsys):
    # relax reads (checks) the data file itself before LAMMPS does, so the LAMMPS error comes
    # from a coefficient type that nonaffine reads but LAMMPS refuses (the data file has 1 type)
    bad = tmp_path / "bad.lmp"
    bad.write_text("bond_coeff * 1.0 1.0\nbond_coeff 99999 1.0 1.0\n")
    out = tmp_path / "r.data"
    assert main(["relax", str(data), "--coeffs", str(bad), "--out", str(out), "--np", "2", "--writer", "lammps"]) == 2
    _one_error_line(capsys, "LAMMPS failed running minimize.lmp")
    _only(tmp_path, "net.data", "bad.lmp")


def test_missing_lammps(data, tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "lammps" else real(name, *a))
    out = tmp_path / "H.npz"
    assert main(["hessian", str(data), "--source", "lammps-colored", "--out", str(out)]) == 2
    _one_error_line(capsys, "lammps is not installed", "pip install")
    assert main(["relax", str(data), "--out", str(out)]) == 2
    _one_error_line(capsys, "LAMMPS is not installed")
    _only(tmp_path, "net.data")


def test_bad_options(data, tmp_path, capsys):
    out = tmp_path / "H.npz"
    assert main(["hessian", str(data), "--source", "ase", "--np", "2", "--out", str(out)]) == 2
    _one_error_line(capsys, "runs on one process")
    assert main(["crossval", str(data), "--routes", "analytic,magic"]) == 2
    _one_error_line(capsys, "unknown route(s) magic")
    assert main(["hessian", str(data), "--source", "lammps", "--max-nodes", "5", "--out", str(out)]) == 2
    _one_error_line(capsys, "limited to 5 nodes")
    _only(tmp_path, "net.data")
