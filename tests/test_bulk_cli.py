"""The bulk protocol's commands: generate triangular --periodic and static-shear."""

import re

import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data


def test_periodic_lattice_and_lammps_static_shear_agree(tmp_path, capsys):
    pytest.importorskip("lammps")
    data = tmp_path / "per.data"
    assert (
        main(
            [
                "generate",
                "triangular",
                "--nx",
                "10",
                "--ny",
                "10",
                "--p",
                "0.85",
                "--kappa",
                "0.01",
                "--seed",
                "3",
                "--periodic",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    net = read_lammps_data(data, periodic=True)
    assert net.fully_periodic
    capsys.readouterr()
    assert main(["static-shear", str(data)]) == 0
    out = capsys.readouterr().out
    rel = float(re.search(r"relative difference (\S+);", out).group(1))
    assert rel < 1e-5, out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--ny", "10", "--periodic", "--intact-boundary"], "means nothing"),
        (["--ny", "9", "--periodic"], "even number of rows"),
    ],
)
def test_periodic_lattice_refusals(tmp_path, capsys, argv, words):
    out = tmp_path / "x.data"
    assert main(["generate", "triangular", "--nx", "10", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not out.exists()
