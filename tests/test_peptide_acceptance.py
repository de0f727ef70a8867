"""Issue 4's acceptance run: a 64 x 64 peptide gel at xi = 10, t = 4096 MCS responds non-affinely."""

import numpy as np
import pytest

from nonaffine.api import compute_spectra
from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data


@pytest.mark.parametrize("rigid", [False, True])
def test_paper_like_gel_is_nonaffine_and_stiffens(tmp_path, rigid):
    out = tmp_path / "pep.data"
    args = [
        "generate",
        "peptide",
        "--size",
        "64",
        "--coverage",
        "0.525",
        "--xi",
        "10",
        "--mcs",
        "4096",
        "--seed",
        "1",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(args + (["--rigid"] if rigid else [])) == 0
    net = read_lammps_data(out)
    omega = np.logspace(-8, 2, 11)
    s, _ = compute_spectra(net, omega, balance=True, solver="direct")
    g = s.G_storage_w / s.G_aff
    assert g[0] < 0.05  # well below the affine modulus
    assert s.nonaffinity_w[0] > 0.05
    assert np.all(np.diff(s.G_storage_w) > 0) and g[-1] > 100 * g[0]  # stiffens with w
    if rigid:  # the rigid part has a true plateau: flat over the lowest decade
        assert abs(g[1] / g[0] - 1) < 0.02
