"""The decks of inputs/ under the plain ``lmp`` binary and under ``mpiexec -n 2 lmp``: relaxed
data files, binary dynamical matrices equal to the analytic Hessian, spectra from them."""

import numpy as np
import pytest
from conftest import jittered

from nonaffine.api import compute_spectra
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.interop.io.lammps_dynmat import load_hessian_file, read_dynmat
from nonaffine.interop.lammps.deck import run_deck
from nonaffine.interop.lammps.paths import deck_path
from nonaffine.interop.lammps.session import LammpsRunError, box_holding_nodes
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian, gradient

pytestmark = pytest.mark.lammps


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A prestressed network with bending (package-written) and the same network relaxed by
    LAMMPS's own write_data (a file carrying LAMMPS's Coeffs, Pair Coeffs, image flags)."""
    d = tmp_path_factory.mktemp("decks")
    net = jittered(diluted_triangular(10, 8, 0.85, kappa=0.2, seed=6), 0.05, seed=3, rest_scale=0.05)
    pre = d / "pre.data"
    write_lammps_data(box_holding_nodes(net), pre)
    lmp_written = d / "lammps_written.data"
    run_deck(deck_path("minimize.lmp"), {"data": pre, "out": lmp_written})
    return {"dir": d, "pre": pre, "lmp_written": lmp_written}


@pytest.mark.parametrize("nprocs", [1, 2])
def test_minimize_deck(files, nprocs):
    out = files["dir"] / f"min{nprocs}.data"
    res = run_deck(deck_path("minimize.lmp"), {"data": files["pre"], "out": out}, nprocs=nprocs)
    (line,) = res.printed("nonaffine: relaxed energy")
    fnorm = float(line.split()[-1])
    assert fnorm < 1e-8 and res.nprocs == nprocs
    relaxed = read_lammps_data(out)
    # the written coefficients have 6 digits (write_data's %g), hence the loose bound
    assert np.abs(gradient(relaxed)).max() < 1e-3
    assert relaxed.n_nodes == read_lammps_data(files["pre"]).n_nodes


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("which", ["pre", "lmp_written"])
def test_dynmat_deck_matches_analytic_and_gives_the_same_spectra(files, nprocs, which):
    """The deck minimises (default) and writes the matrix; compare at the relaxed state."""
    d = files["dir"]
    out, relaxed = d / f"dm_{which}_{nprocs}.bin", d / f"relaxed_{which}_{nprocs}.data"
    run_deck(deck_path("dynmat.lmp"), {"data": files[which], "out": out, "relaxed": relaxed}, nprocs=nprocs)
    # relaxed positions with the original coefficients (write_data rounds them to 6 digits)
    net = read_lammps_data(files[which]).with_positions(read_lammps_data(relaxed).r_nc)
    assert out.stat().st_size == 72 * net.n_nodes**2
    H_ref = assemble_hessian(net)
    H = read_dynmat(out, net.n_nodes, masses=net.mass_n)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()
    omega = np.logspace(-4, 1, 7)
    s_ref, _ = compute_spectra(net, omega, solver="direct")
    s_lmp, _ = compute_spectra(net, omega, solver="direct", hessian=load_hessian_file(out, net))
    for a in ("G_storage_w", "G_loss_w", "nonaffinity_w"):
        ref, got = getattr(s_ref, a), getattr(s_lmp, a)
        assert np.abs(got - ref).max() <= 1e-6 * np.abs(ref).max(), a


def test_dynmat_deck_without_minimisation_at_the_files_positions(files):
    out = files["dir"] / "dm_nomin.bin"
    run_deck(deck_path("dynmat.lmp"), {"data": files["pre"], "out": out, "minimize": "no"})
    net = read_lammps_data(files["pre"])
    H_ref = assemble_hessian(net)  # prestressed: tension terms included
    H = read_dynmat(out, net.n_nodes, masses=net.mass_n)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()


def test_deck_cutoff_is_measured_for_long_bonds(tmp_path):
    """Bonds of length 4: the default cutoff would lose bond atoms; fibre_cutoff.lmp finds it."""
    from dataclasses import replace

    net = diluted_triangular(8, 6, 0.9, kappa=0.1, seed=1)
    big = replace(
        net, r_nc=4 * net.r_nc, box_x=4 * net.box_x, l0_b=4 * net.l0_b, box_lo=4 * net.box_lo, box_hi=4 * net.box_hi
    )
    write_lammps_data(big, tmp_path / "big.data")
    res = run_deck(
        deck_path("dynmat.lmp"), {"data": tmp_path / "big.data", "out": tmp_path / "dm.bin", "minimize": "no"}
    )
    assert any("cutoff 12" in ln for ln in res.printed())
    H = read_dynmat(tmp_path / "dm.bin", big.n_nodes)
    H_ref = assemble_hessian(big)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()


@pytest.mark.parametrize("nprocs", [1, 2])
def test_dynmat_deck_with_coefficients_in_a_separate_file(tmp_path, nprocs):
    """A data file without Coeffs sections, its coefficients given by -var coeffs FILE."""
    import re

    net = diluted_triangular(8, 6, 0.9, kappa=0.2, seed=2)  # one bond type, one angle type
    write_lammps_data(net, tmp_path / "full.data")
    text = (tmp_path / "full.data").read_text()
    bare = re.sub(r"\n(Bond|Angle) Coeffs # \w+\n\n[^\n]+\n", "\n", text)
    assert "Coeffs" not in bare
    (tmp_path / "bare.data").write_text(bare)
    (tmp_path / "coeffs.lmp").write_text("bond_coeff 1 0.5 1.0\nangle_coeff 1 0.2\n")
    run_deck(
        deck_path("dynmat.lmp"),
        {"data": tmp_path / "bare.data", "out": tmp_path / "d.bin", "coeffs": tmp_path / "coeffs.lmp"},
        nprocs=nprocs,
    )
    H, H_ref = read_dynmat(tmp_path / "d.bin", net.n_nodes), assemble_hessian(net)
    assert abs(H - H_ref).max() <= 1e-6 * abs(H_ref).max()


def test_deck_error_is_one_line_with_lammps_text(tmp_path):
    with pytest.raises(LammpsRunError) as exc:
        run_deck(deck_path("minimize.lmp"), {"data": tmp_path / "missing.data", "out": tmp_path / "o.data"})
    msg = str(exc.value)
    assert "minimize.lmp" in msg and "Cannot open file" in msg and "\n" not in msg
    assert not (tmp_path / "o.data").exists()
