"""The prestrain command (issue 20, docs/prestrain.md): the response about each strained state,
na.prestrain and ``nonaffine prestrain``'s output set and exit statuses."""

from __future__ import annotations

import inspect
import json
from dataclasses import fields, replace

import numpy as np
import pandas as pd
import pytest

import nonaffine as na
from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.observables.columns import SWEEP_COLUMNS
from nonaffine.outputs.hdf5 import read_results_h5
from nonaffine.physics import bulk
from nonaffine.physics import prestrain as physics
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.pipeline.prestrain import PrestrainPlan

COLUMNS = [
    "strain",
    "shear_stress",
    "normal_stress",
    "differential_modulus",
    "energy_density",
    "n_floppy",
    "lowest_eigenvalue",
    "nonaffinity_differential",
    "excess_viscosity",
    "minimiser_iterations",
    "gradient_norm",
    "status",
]
W_LOW = 1e-10  # the lowest frequency: checked below to be << 1e-4 lambda_min / zeta at every state
OMEGA = (W_LOW, 1e-3, 1e-1, 10.0)


def _lattice():
    return diluted_triangular(12, 12, 0.7, kappa=1e-2, periodic=True, prune=True, seed=2)


def _fcc():
    return diluted_fcc(2, 4, 2, 0.75, kappa=1e-2, seed=1, periodic=True, prune=True)


def _check_limits(result, drag, eta):
    """G'(w -> 0) = K and G''/w - eta_s = (zeta / V) |u*|^2 at every state, to 1e-6."""
    cols = result.columns()
    assert result.complete and all(s == "ok" for s in cols["status"]), cols["status"]
    assert len(result.spectra) == len(result.states) >= 4
    V = result.reference.volume
    for k, (st, sp) in enumerate(zip(result.states, result.spectra)):
        assert W_LOW * drag < 1e-4 * st.lowest_eigenvalue  # the premise: w << 1e-4 lambda_min / zeta
        assert sp.omega_w[0] == W_LOW
        K = cols["differential_modulus"][k]
        assert abs(sp.G_storage_w[0] - K) <= 1e-6 * abs(K), (st.strain, sp.G_storage_w[0], K)
        # and G'(w -> 0) by a route of its own: the plain mode sum on numpy's eigh of the state's H
        net = result.networks[k]
        aff = bulk.affine_response(net)
        lam, h = np.linalg.eigh(assemble_hessian(net).toarray())
        live = lam > 1e-10 * lam.max()
        x2 = (h[:, live].T @ aff.xi_d) ** 2
        G1 = aff.G_A - np.sum(x2 * lam[live] / (lam[live] ** 2 + (W_LOW * drag) ** 2)) / V
        assert abs(G1 - K) <= 1e-6 * abs(K), (st.strain, G1, K)
        # two independent ways: the spectra's G''/w (the modal sum over the states' modes) and the
        # static solve u* = H^+ Xi of the path (its norm, in the column)
        from_spectra = sp.G_loss_w[0] / W_LOW - eta
        from_static = drag * st.nonaffine_norm2 / V
        assert cols["excess_viscosity"][k] == from_static
        assert abs(from_spectra - from_static) <= 1e-6 * from_static, (st.strain, from_spectra, from_static)
        assert from_static > 0
        lbar = np.mean(result.networks[k].bond_lengths())
        nd = st.nonaffine_norm2 / (result.reference.n_nodes * lbar**2)
        assert cols["nonaffinity_differential"][k] == pytest.approx(nd, rel=1e-12)
    K = cols["differential_modulus"]
    assert K[-1] > K[0]  # the network stiffens under strain


@pytest.mark.parametrize("make", [_lattice, _fcc], ids=["triangular", "fcc"])
def test_response_about_each_state(make):
    drag, eta = 2.0, 0.05
    result = na.prestrain(make(), [0.05, 0.1, 0.2], omega=OMEGA, drag=drag, solvent_viscosity=eta)
    _check_limits(result, drag, eta)
    assert all(s.iterations > 0 for s in result.states)  # each state a real minimisation
    assert result.exit_status == 0
    df = result.to_pandas()
    assert list(df.columns) == COLUMNS and len(df) == len(result.states)
    long = result.spectra_to_pandas()
    assert list(long.columns[:2]) == ["strain", "omega"] and len(long) == len(OMEGA) * len(result.states)


def test_the_api_defaults_are_the_plans():
    sig = inspect.signature(na.prestrain).parameters
    for f in fields(PrestrainPlan):
        if f.name in sig and f.name not in ("omega", "strains"):
            assert sig[f.name].default == f.default, f.name


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """``nonaffine prestrain`` of a periodic lattice into a fresh folder."""
    tmp = tmp_path_factory.mktemp("prestrain")
    data = tmp / "per.data"
    write_lammps_data(_lattice(), data)
    out = tmp / "strained"
    omega = ",".join(repr(w) for w in OMEGA)
    code = main(["prestrain", str(data), "--strain", "0.05,0.1,0.2", "--omega", omega, "--out", str(out), "-q"])
    return tmp, data, out, code


def test_the_command_writes_the_whole_set(swept):
    tmp, data, out, code = swept
    assert code == 0
    top = json.loads((out / ".nonaffine-manifest.json").read_text())["files"]
    assert sorted(top) == sorted(
        ["strain_sweep.csv", "spectra.csv", "results.h5", "stiffening.png", "moduli.png", "nonaffinity.png"]
    )
    states = json.loads((out / "states" / ".nonaffine-manifest.json").read_text())["files"]
    assert states == [f"state_{k:03d}.data" for k in range(4)]
    sweep = pd.read_csv(out / "strain_sweep.csv", comment="#")
    assert list(sweep.columns) == COLUMNS
    assert list(sweep.strain) == [0.0, 0.05, 0.1, 0.2] and set(sweep.status) == {"ok"}
    header = (out / "strain_sweep.csv").read_text().splitlines()[1:4]
    assert header[1].startswith("# units:") and "force/length" in header[1]
    spectra = pd.read_csv(out / "spectra.csv", comment="#")
    assert list(spectra.columns[:4]) == ["strain", "omega", "G_storage", "G_loss"]
    assert len(spectra) == 4 * len(OMEGA)
    # the command's numbers are na.prestrain's
    ref = na.prestrain(na.read_network(data, periodic=True), [0.05, 0.1, 0.2], omega=OMEGA)
    cols = ref.columns()
    for name, kind in SWEEP_COLUMNS:
        if kind != "text":
            np.testing.assert_allclose(sweep[name], cols[name], rtol=1e-12, atol=0, err_msg=name)
    h5 = read_results_h5(out / "results.h5")
    assert h5["attrs"]["kind"] == "prestrain" and h5["attrs"]["exit_status"] == 0
    np.testing.assert_array_equal(h5["strain_sweep"]["differential_modulus"], sweep.differential_modulus)
    assert set(h5["states"]) - {"attrs"} == {f"state_{k:03d}" for k in range(4)}
    assert "spectra" in h5["states"]["state_002"]


def test_a_state_file_reproduces_its_spectra(swept):
    tmp, data, out, code = swept
    csv = tmp / "s2.csv"
    omega = ",".join(repr(w) for w in OMEGA)
    args = ["spectra", str(out / "states" / "state_002.data"), "--protocol", "affine-solvent", "--omega", omega]
    assert main([*args, "--out", str(csv), "-q"]) == 0
    one = pd.read_csv(csv, comment="#")
    block = pd.read_csv(out / "spectra.csv", comment="#").query("strain == 0.1").reset_index(drop=True)
    assert len(block) == len(one)
    for c in one.columns:
        np.testing.assert_allclose(block[c], one[c], rtol=1e-12, atol=0, err_msg=c)
    net = na.read_network(out / "states" / "state_002.data", periodic=True)
    assert net.tilt_xy == pytest.approx(0.1 * net.box_y, rel=1e-12)


def _saddle_beyond(monkeypatch, strain):
    """Make the path see a saddle at every state past ``strain`` (by its tilt)."""
    real = physics._spectrum
    box = {}

    def fake(H):
        basis, n_floppy, lowest, saddle = real(H)
        if box["net"].tilt_xy > strain * box["net"].box_y + 1e-12:
            return basis, n_floppy, -abs(lowest), True
        return basis, n_floppy, lowest, saddle

    real_response = physics.state_response

    def response(net, strain_, found, **kw):
        box["net"] = net
        return real_response(net, strain_, found, **kw)

    monkeypatch.setattr(physics, "_spectrum", fake)
    monkeypatch.setattr(physics, "state_response", response)


def test_a_saddle_ends_the_sweep_with_exit_3_and_a_whole_set(tmp_path, monkeypatch, capsys):
    data = tmp_path / "per.data"
    write_lammps_data(_lattice(), data)
    _saddle_beyond(monkeypatch, 0.1)
    out = tmp_path / "strained"
    code = main(["prestrain", str(data), "--strain", "0.05,0.1,0.2,0.3", "--omega", "1e-3,1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "ended at state 3" in err and "saddle" in err
    sweep = pd.read_csv(out / "strain_sweep.csv", comment="#")
    assert list(sweep.strain) == [0.0, 0.05, 0.1, 0.2]  # the states reached, then the saddle's row
    assert list(sweep.status) == ["ok", "ok", "ok", "saddle"]
    last = sweep.iloc[-1]
    assert np.isnan(last.differential_modulus) and np.isnan(last.excess_viscosity) and last.lowest_eigenvalue < 0
    assert np.isfinite(last.shear_stress)
    spectra = pd.read_csv(out / "spectra.csv", comment="#")
    assert sorted(set(spectra.strain)) == [0.0, 0.05, 0.1]  # no response about the saddle
    states = json.loads((out / "states" / ".nonaffine-manifest.json").read_text())["files"]
    assert states == [f"state_{k:03d}.data" for k in range(4)]
    top = json.loads((out / ".nonaffine-manifest.json").read_text())["files"]
    assert "strain_sweep.csv" in top and "results.h5" in top and "stiffening.png" in top
    h5 = read_results_h5(out / "results.h5")
    assert h5["attrs"]["complete"] == np.False_ and h5["attrs"]["exit_status"] == 3


def test_a_state_that_does_not_converge_ends_the_sweep(tmp_path, capsys):
    data = tmp_path / "per.data"
    write_lammps_data(_lattice(), data)
    out = tmp_path / "strained"
    args = ["--strain", "0.1,0.2", "--max-iter", "1", "--perturbation", "0.05", "--no-figures"]
    code = main(["prestrain", str(data), *args, "--out", str(out), "-q"])
    assert code == 3
    sweep = pd.read_csv(out / "strain_sweep.csv", comment="#")
    assert list(sweep.status) == ["not-converged"] and sweep.minimiser_iterations[0] == 1
    assert not (out / "spectra.csv").exists()  # no state with a response
    assert (out / "states" / "state_000.data").is_file()


def test_a_response_error_is_flagged_not_dropped():
    plan_rtol = 1e-17  # no estimate meets it: every state is flagged, none dropped
    result = na.prestrain(_lattice(), [0.1], omega=(1e-3, 1.0), rtol=plan_rtol)
    assert result.complete and len(result.states) == 2
    assert all("response-error" in s.status.split(";") for s in result.states)
    assert all(sp is not None for sp in result.spectra)


def test_a_rerun_replaces_the_set(swept, tmp_path):
    tmp, data, out, code = swept
    again = tmp_path / "again"
    assert (
        main(
            ["prestrain", str(data), "--strain", "0.05,0.1", "--omega", "1", "--no-figures", "--out", str(again), "-q"]
        )
        == 0
    )
    assert (
        main(["prestrain", str(data), "--strain", "0.05", "--omega", "1", "--no-figures", "--out", str(again), "-q"])
        == 0
    )
    assert sorted(p.name for p in (again / "states").glob("*.data")) == ["state_000.data", "state_001.data"]
    assert len(pd.read_csv(again / "strain_sweep.csv", comment="#")) == 2


def test_the_plan_is_checked_before_any_work():
    net = _lattice()
    with pytest.raises(na.InputError, match="strictly increasing"):
        PrestrainPlan(net, (0.2, 0.1))
    with pytest.raises(na.InputError, match="prestress"):
        PrestrainPlan(net, (0.1,), protocol="boundary")
    with pytest.raises(na.InputError, match="periodic"):
        PrestrainPlan(diluted_triangular(6, 6), (0.1,))
    plan = PrestrainPlan(net, (0.1,))
    with pytest.raises(na.InputError, match="minimiser"):
        replace(plan, minimiser="lbfgs")


@pytest.mark.parametrize("make", [_lattice, _fcc])
def test_newton_and_lammps_sweeps_agree(make):
    """The same sweep through the public API with either minimiser (the pipeline's one choice):
    sigma to 1e-8 and K to 1e-6 of their largest values, the same statuses."""
    net = make()
    strains = (0.05, 0.1, 0.15)
    a = na.prestrain(net, strains, minimiser="newton", figures=False)
    b = na.prestrain(net, strains, minimiser="lammps", figures=False)
    sa, sb = (np.array([s.shear_stress for s in r.states]) for r in (a, b))
    ka, kb = (np.array([s.differential_modulus for s in r.states]) for r in (a, b))
    assert np.abs(sa - sb).max() <= 1e-8 * np.abs(sa).max()
    assert np.abs(ka - kb).max() <= 1e-6 * np.abs(ka).max()
    assert [s.status for s in a.states] == [s.status for s in b.states]
    assert b.minimiser == "lammps" and all(s.iterations > 0 for s in b.states)
