"""spectra/modes --hydrodynamics rpy through the routes: --solver hydro-krylov, auto above the
pencil's auto limit, and the refusals (one line, exit 2, no output)."""

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.solvers import policy


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hk")
    small, big, huge = d / "small.data", d / "big.data", d / "huge.data"
    write_lammps_data(diluted_triangular(10, 10, 0.8, kappa=1e-2, seed=2, intact_boundary=True), small)
    side = int(np.ceil(np.sqrt(policy.AUTO_PENCIL_MAX_DOF / 2 + 1)))  # just above the auto limit
    write_lammps_data(diluted_triangular(side, side, 0.8, kappa=1e-3, seed=1, intact_boundary=True), big)
    side = int(np.ceil(np.sqrt(policy.PENCIL_MAX_DOF / 2 + 1)))  # above the pencil's hard limit
    write_lammps_data(diluted_triangular(side, side, 0.8, kappa=1e-3, seed=1, intact_boundary=True), huge)
    return small, big, huge


def _read(path):
    return np.genfromtxt(path, delimiter=",", names=True, comments="#")


BASE = ["--hydrodynamics", "rpy", "--balance", "--omega-range", "1e-6", "1e1", "15"]


def test_named_hydro_krylov_agrees_with_the_pencil(files, tmp_path, capsys):
    small = files[0]
    hk, pe = tmp_path / "hk.csv", tmp_path / "p.csv"
    assert main(["spectra", str(small), *BASE, "--solver", "hydro-krylov", "--out", str(hk)]) == 0
    assert "solver hydro-krylov" in capsys.readouterr().err
    assert main(["spectra", str(small), *BASE, "--solver", "pencil", "--out", str(pe)]) == 0
    a, b = _read(hk), _read(pe)
    for col in ("G_storage", "G_loss"):
        assert np.max(np.abs(a[col] / b[col] - 1)) < 1e-6


def test_auto_above_the_pencil_limit_takes_hydro_krylov(files, tmp_path, capsys):
    out = tmp_path / "auto.csv"
    assert main(["spectra", str(files[1]), *BASE, "--out", str(out)]) == 0
    assert "solver hydro-krylov" in capsys.readouterr().err
    r = _read(out)
    assert np.all(np.isfinite(r["G_loss"])) and np.all(r["G_loss"] > 0)


@pytest.mark.parametrize(
    "which, args, words, code",
    [
        (
            0,
            ["spectra", "--balance", "--solver", "hydro-krylov"],
            "--solver hydro-krylov is for --hydrodynamics rpy",
            2,
        ),
        (0, ["spectra", *BASE, "--solver", "krylov"], "use auto, pencil or hydro-krylov", 2),
        (2, ["modes", "--hydrodynamics", "rpy"], "modes with rpy friction come only from the dense pencil", 2),
        # a named dense route above its memory limit: a SolverError, a refusal like the others
        (2, ["spectra", *BASE, "--solver", "pencil"], 'for spectra use solver = "hydro-krylov"', 2),
    ],
)
def test_refusals(files, tmp_path, capsys, which, args, words, code):
    out = tmp_path / "x.csv"
    assert main([args[0], str(files[which]), *args[1:], "--out", str(out)]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()
