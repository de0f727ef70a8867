"""The strip under prestress (the boundary protocol of the prestrain sweep, docs/prestrain.md):
K = d sigma / d gamma along the path, G'(w -> 0) about each state equals K, newton and LAMMPS
agree, a load on a floppy mode is refused, and a state file reproduces its state's response.
LAMMPS runs in process: these tests run, they do not skip."""

import numpy as np
import pytest

import nonaffine as na
from nonaffine.cli import main
from nonaffine.errors import InputError
from nonaffine.interop.io.lammps_data import TYPE_BOTTOM, TYPE_TOP, read_lammps_data
from nonaffine.interop.lammps.prestrain import follow_prestress_path_lammps
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.physics import prestress
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import gradient

CENTRES = (0.003, 0.008, 0.0172)  # below the snap-through of this strip at sigma_0 = 0.01734
H = 2e-7  # small: the third centre is 1.3e-4 below the snap, where gamma(sigma) curves fast


@pytest.fixture(scope="module")
def strip():
    """A diluted triangular strip with bending (periodic in x, free in y, boundary rows)."""
    return diluted_triangular(12, 10, 0.8, kappa=1e-2, prune=True, seed=1)


@pytest.fixture(scope="module")
def centred_path(strip):
    values = sorted({c + e for c in CENTRES for e in (-H, 0.0, H)})
    return prestress.follow_prestress_path(strip, values, perturbation=1e-3, seed=2, predictor="tangent", gtol=1e-13)


def _at(path, s):
    (k,) = [k for k, st in enumerate(path.states) if abs(st.prestress - s) < 1e-12]
    return path.states[k], path.networks[k]


def test_every_state_is_a_real_minimum_under_its_load(strip, centred_path):
    load = prestress.strip_load(centred_path.networks[0])
    assert centred_path.complete
    for st, net in zip(centred_path.states, centred_path.networks):
        assert st.status.split(";")[0] == "ok" and "jump" not in st.status, st.prestress
        assert st.iterations > 0  # a random non-affine start every time
        g = gradient(net) - st.prestress * load.f_nc  # dE/dr = f at the minimum
        assert np.abs(g - g.mean(axis=0)).max() <= 1e-10
        assert st.shear_stress == st.prestress
        assert np.isnan(st.nonaffine_norm2) and np.isnan(st.normal_stress)
    strains = centred_path.column("strain")
    assert strains[0] == 0 and np.all(np.diff(strains) > 0) and strains[-1] > 0.1


def test_K_is_the_central_difference_of_the_path(centred_path):
    for c in CENTRES:
        st, _ = _at(centred_path, c)
        lo, hi = _at(centred_path, c - H)[0], _at(centred_path, c + H)[0]
        K_cd = 2 * H / (hi.strain - lo.strain)
        assert abs(st.differential_modulus - K_cd) <= 1e-6 * st.differential_modulus, c
    K = [_at(centred_path, c)[0].differential_modulus for c in CENTRES]
    assert abs(K[-1] / K[0] - 1) > 0.05  # the strip's K changes along the path: a real check


def test_the_snap_through_is_flagged_a_jump(strip):
    path = prestress.follow_prestress_path(strip, [0.01, 0.02], predictor="tangent")
    assert path.complete
    flags = [st.status for st in path.states]
    assert sum("jump" in f for f in flags) == 1 and any("inserted" in f for f in flags)
    (k,) = [k for k, f in enumerate(flags) if "jump" in f]
    assert path.states[k].strain - path.states[k - 1].strain > 1e-3  # a finite jump in strain
    assert path.states[k].prestress - path.states[k - 1].prestress < 2 * 1e-5 * 0.02  # refined to min_step


def test_the_strain_is_the_drive_read_out_with_the_reference_heights(centred_path):
    ref = centred_path.networks[0]
    st, net = _at(centred_path, CENTRES[-1])
    r_d = shear_drive(ref.with_positions(ref.r_nc), 1.0, balance=True).r_d
    u = net.r_nc - ref.r_nc
    assert st.strain == pytest.approx(r_d @ (u - u.mean(axis=0)).ravel(), rel=1e-12)
    own = shear_drive(net.with_positions(net.r_nc), balance=True)  # carries the reference heights
    assert np.array_equal(own.r_d, r_d)


def test_G_storage_at_low_frequency_about_each_state_equals_K(strip):
    result = na.prestrain(strip, prestress=[0.004, 0.01, 0.017], protocol="boundary", omega=[1e-8, 1.0])
    assert result.complete and result.protocol == "boundary"
    for st, sp in zip(result.states, result.spectra):
        assert abs(sp.G_storage_w[0] - st.differential_modulus) <= 1e-6 * st.differential_modulus, st.prestress
    cols = result.columns()
    assert list(cols)[:2] == ["prestress", "strain"]
    assert np.all(np.isnan(cols["nonaffinity_differential"])) and np.all(np.isnan(cols["excess_viscosity"]))
    long = result.spectra_columns()
    assert list(long)[:3] == ["prestress", "strain", "omega"] and long["prestress"].size == 8


def test_newton_and_lammps_agree_in_strain_and_K(strip):
    values = [0.002, 0.005, 0.01, 0.017]
    newton = prestress.follow_prestress_path(strip, values, perturbation=1e-3, seed=3)
    lmp = follow_prestress_path_lammps(strip, values, perturbation=1e-3, seed=3)
    assert newton.complete and lmp.complete and len(newton.states) == len(lmp.states) == 5
    g_max = abs(newton.states[-1].strain)
    for a, b, m in zip(newton.states, lmp.states, lmp.minima):
        assert b.status == "ok" and m.iterations > 0 and m.fnorm <= 1e-10, (b.prestress, m.stop)
        assert abs(a.strain - b.strain) <= 1e-8 * g_max, a.prestress
        assert b.differential_modulus == pytest.approx(a.differential_modulus, rel=1e-6)


def test_a_load_on_a_floppy_mode_is_refused(tmp_path, capsys):
    floppy = diluted_triangular(12, 10, 0.6, kappa=0.0, prune=True, seed=1)  # central forces, below rigidity
    with pytest.raises(InputError, match="floppy"):
        prestress.follow_prestress_path(floppy, [0.01])
    data = tmp_path / "floppy.data"
    _write(floppy, data)
    out = tmp_path / "loaded"
    code = main(["prestrain", str(data), "--protocol", "boundary", "--prestress", "0.01", "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "floppy" in err[0] and "Traceback" not in err[0]
    assert not out.exists()


def _write(net, path):
    from nonaffine.interop.io.lammps_data import write_lammps_data

    write_lammps_data(net, path)


def test_a_state_file_keeps_the_boundary_and_reproduces_its_spectra(strip, tmp_path, capsys):
    data = tmp_path / "strip.data"
    _write(strip, data)
    out = tmp_path / "loaded"
    args = ["--omega", "1e-6,1e-2,1"]
    code = main(
        ["prestrain", str(data), "--protocol", "boundary", "--prestress", "0.005,0.017", *args, "--out", str(out), "-q"]
    )
    assert code == 0
    import pandas as pd

    sweep = pd.read_csv(out / "strain_sweep.csv", comment="#")
    long = pd.read_csv(out / "spectra.csv", comment="#")
    assert list(sweep.columns[:2]) == ["prestress", "strain"] and (sweep.status == "ok").all()
    state = out / "states" / "state_002.data"
    net = read_lammps_data(state)
    assert np.array_equal(net.top_n, strip.top_n) and np.array_equal(net.bottom_n, strip.bottom_n)
    text = state.read_text().split("Atoms", 1)[1]
    rows = [line.split() for line in text.splitlines()[1:] if line.strip()][: net.n_nodes]
    types = {int(row[0]): int(row[2]) for row in rows}
    assert {types[i + 1] for i in strip.top_n} == {TYPE_TOP} and {types[i + 1] for i in strip.bottom_n} == {TYPE_BOTTOM}
    again = tmp_path / "state2.csv"
    assert main(["spectra", str(state), "--balance", *args, "--out", str(again), "-q"]) == 0
    block = long[long.prestress == 0.017]
    mine = pd.read_csv(again, comment="#")
    for col in ("G_storage", "G_loss"):
        assert np.allclose(block[col].values, mine[col].values, rtol=1e-9, atol=0)
    assert block.G_storage.values[0] == pytest.approx(sweep.differential_modulus.values[2], rel=1e-6)
