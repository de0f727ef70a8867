"""spectra/modes --hydrodynamics rpy: the pencil route from the command line."""

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators import diluted_triangular


@pytest.fixture(scope="module")
def net_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("hydro") / "h.data"
    write_lammps_data(diluted_triangular(10, 10, 0.8, kappa=0.01, seed=2, prune=True), p)
    return p


def _read(path):
    return np.genfromtxt(path, delimiter=",", names=True, comments="#")


def test_rpy_spectra_keep_the_static_modulus_and_lower_the_dissipation(net_file, tmp_path):
    free, rpy = tmp_path / "free.csv", tmp_path / "rpy.csv"
    base = ["spectra", str(net_file), "--omega-range", "1e-5", "1e1", "13", "--balance"]
    assert main(base + ["--out", str(free)]) == 0
    assert main(base + ["--hydrodynamics", "rpy", "--bead-radius", "0.5", "--out", str(rpy)]) == 0
    f, r = _read(free), _read(rpy)
    assert abs(r["G_storage"][0] / f["G_storage"][0] - 1) < 1e-4  # static limit: friction-free
    assert np.all(r["G_loss"] < f["G_loss"])  # touching beads drag the solvent along


def test_rpy_modes_are_the_pencil_modes(net_file, tmp_path):
    out = tmp_path / "m.csv"
    assert main(["modes", str(net_file), "--hydrodynamics", "rpy", "--out", str(out)]) == 0
    assert "pencil (H, Z)" in out.read_text()
    m = _read(out)
    assert np.all(m["eigenvalue"] > 0)


@pytest.mark.parametrize(
    "extra, words",
    [
        ([], "needs --balance"),
        (["--balance", "--solver", "krylov"], "supports only scalar friction"),
        (["--balance", "--bead-radius", "0"], "--bead-radius"),
    ],
)
def test_rpy_refusals(net_file, tmp_path, capsys, extra, words):
    out = tmp_path / "x.csv"
    assert main(["spectra", str(net_file), "--hydrodynamics", "rpy", *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()
