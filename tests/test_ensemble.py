"""Ensembles: members from the scene, dask or serial runs, aggregates, and resumability after kill -9."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nonaffine.errors import InputError, SceneError
from nonaffine.pipeline.ensemble import MemberResult, member_path, members_of, run_ensemble
from nonaffine.pipeline.scene import parse_scene

PEPTIDE = """
[network]
source = "peptide"
size = 24
mcs = 1024
prune = true
rigid = true
[drive]
balance = true
[frequencies]
min = 1e-8
max = 1e2
n = 21
[outputs]
figures = []
[ensemble]
seeds = {seeds}
kappa0 = true
"""

TRIANGULAR = """
[network]
nx = 10
ny = 10
p = 0.7
prune = true
rigid = true
intact_boundary = true
[frequencies]
n = 33
[ensemble]
seeds = [3, 5, 7]
"""


def read_csv(path) -> dict:
    """{column: array} of a nonaffine CSV (commented header lines, then names, then numbers)."""
    lines = [ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]]).reshape(-1, len(names))
    return {n: data[:, i] for i, n in enumerate(names)}


def test_scene_ensemble_table():
    s = parse_scene(PEPTIDE.format(seeds=3) + "xi = [5.0, 10.0]\nmcs = [64, 256]\n")
    keys = [m.key for m in members_of(s)]
    assert len(keys) == 12 and keys[0] == "xi5_t64_s1" and keys[-1] == "xi10_t256_s3"
    assert [m.seed for m in members_of(parse_scene(TRIANGULAR))] == [3, 5, 7]
    assert len(members_of(parse_scene("[network]\nseed = 4\n"))) == 1
    for text, field in (
        (PEPTIDE.format(seeds=0), "ensemble.seeds"),
        (PEPTIDE.format(seeds="[1, 1]"), "ensemble.seeds"),
        (PEPTIDE.format(seeds="2.5"), "ensemble.seeds"),
        (TRIANGULAR + "xi = [5.0]\n", "ensemble.xi"),
        (TRIANGULAR + "bins = 0\n", "ensemble.bins"),
        (TRIANGULAR + "colour = 1\n", "ensemble.colour"),
    ):
        with pytest.raises(SceneError, match=field.replace(".", r"\.")):
            parse_scene(text)


def test_serial_ensemble_aggregates_mean_and_std(tmp_path):
    scene = parse_scene(TRIANGULAR)
    run = run_ensemble(scene, tmp_path, serial=True)
    assert sorted(run.computed) == sorted(m.key for m in members_of(scene)) and not run.reused
    members = [MemberResult.from_npz(member_path(tmp_path, m)) for m in members_of(scene)]
    assert all(r.ok for r in members)
    spec = read_csv(tmp_path / "ensemble_spectra.csv")
    G = np.array([r.G_storage_w / r.G_aff for r in members])
    np.testing.assert_allclose(spec["G_storage_over_G_aff_mean"], G.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(spec["G_storage_over_G_aff_std"], G.std(axis=0), rtol=1e-12, atol=1e-15)
    fits = read_csv(tmp_path / "ensemble_fits.csv")
    assert int(fits["n_members"][0]) == 3
    assert fits["omega_star_rad_per_s_mean"][0] == pytest.approx(
        np.mean([r.omega_star for r in members]) / (3 * np.pi * 1e-3 / 1e9), rel=1e-12
    )
    rel = read_csv(tmp_path / "ensemble_relaxation.csv")
    assert np.all(np.isfinite(rel["relaxation_mean"]))
    assert any(
        "units" in ln for ln in (tmp_path / "ensemble_spectra.csv").read_text().splitlines() if ln.startswith("# ")
    )  # the header comments state the units
    for name in ("ensemble_moduli.png", "ensemble_relaxation.png", "ensemble_ipr.png"):
        assert (tmp_path / name).stat().st_size > 0
    again = run_ensemble(scene, tmp_path, serial=True)
    assert not again.computed and len(again.reused) == 3


def test_changed_scene_in_same_folder_is_an_error(tmp_path):
    run_ensemble(parse_scene(TRIANGULAR), tmp_path, serial=True)
    with pytest.raises(InputError, match="different scene"):
        run_ensemble(parse_scene(TRIANGULAR.replace("p = 0.7", "p = 0.75")), tmp_path, serial=True)


def test_cli_errors(tmp_path, capsys):
    from nonaffine.cli import main as cli_main

    def main(argv):
        return cli_main(["ensemble", *argv])

    scene = tmp_path / "s.toml"
    scene.write_text(TRIANGULAR)
    assert main([str(scene), "-o", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[ensemble]\nseeds = 'many'\n")
    assert main([str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "ensemble.seeds" in err


def _ensemble_cmd(scene, out):
    return [sys.executable, "-m", "nonaffine", "ensemble", str(scene), "-o", str(out), "--workers", "1", "-q"]


@pytest.mark.dask
def test_kill_and_resume_redoes_only_unfinished(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(PEPTIDE.format(seeds=8))
    n_members = 8
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        _ensemble_cmd(scene, out), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    members = out / "members"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(members.glob("*.npz"))) < 2 and proc.poll() is None:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver, the scheduler and the worker: kill -9
    proc.wait()
    finished = {p.name: (p.stat().st_mtime_ns, MemberResult.from_npz(p)) for p in members.glob("*.npz")}
    assert 2 <= len(finished) < n_members, f"kill came too late or too early: {len(finished)} finished"
    assert not (out / "ensemble_fits.csv").exists()

    done = subprocess.run(_ensemble_cmd(scene, out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = {p.name: p for p in members.glob("*.npz")}
    assert len(after) == n_members
    for name, (mtime, before) in finished.items():  # finished members were not recomputed
        assert after[name].stat().st_mtime_ns == mtime
        again = MemberResult.from_npz(after[name])
        assert (again.computed_at, again.pid) == (before.computed_at, before.pid)

    ref = tmp_path / "uninterrupted"
    full = subprocess.run(_ensemble_cmd(scene, ref), capture_output=True, text=True, timeout=300)
    assert full.returncode == 0, full.stderr
    for name in ("ensemble_spectra.csv", "ensemble_fits.csv", "ensemble_relaxation.csv", "ensemble_members.csv"):
        a, b = read_csv(out / name), read_csv(ref / name)
        for col in a:
            if col != "seconds":
                np.testing.assert_allclose(a[col], b[col], rtol=1e-10, atol=0, equal_nan=True, err_msg=col)


@pytest.mark.dask
def test_dask_local_cluster_matches_serial(tmp_path):
    scene = parse_scene(TRIANGULAR)
    run_ensemble(scene, tmp_path / "serial", serial=True)
    run = run_ensemble(scene, tmp_path / "dask", workers=2)
    assert len(run.computed) == 3
    a, b = (read_csv(tmp_path / d / "ensemble_spectra.csv") for d in ("serial", "dask"))
    np.testing.assert_allclose(a["G_storage_over_G_aff_mean"], b["G_storage_over_G_aff_mean"], rtol=1e-8)


def test_large_network_route_matches_dense(monkeypatch):
    """The KPM + slow-modes route of big members against the dense one, on a small network."""
    import nonaffine.pipeline.ensemble as E
    from nonaffine.solvers import policy

    scene = parse_scene(TRIANGULAR.replace("nx = 10", "nx = 16").replace("ny = 10", "ny = 16"))
    m = members_of(scene)[0]
    dense = E.compute_member(scene, m)
    monkeypatch.setattr(policy, "ENSEMBLE_DENSE_MAX_DOF", 10)
    monkeypatch.setattr(policy, "ENSEMBLE_SLOW_MODES", 40)
    sparse = E.compute_member(scene, m)
    assert dense.ok and sparse.ok and sparse.G0 == pytest.approx(dense.G0, rel=1e-8)
    dlog = np.diff(np.log10(dense.tau_edges_e))
    assert (sparse.relaxation_b * dlog).sum() == pytest.approx((dense.relaxation_b * dlog).sum(), abs=0.01)
    assert np.abs(sparse.relaxation_b - dense.relaxation_b).max() < 0.05 * dense.relaxation_b.max()
    np.testing.assert_equal(sparse.tau_m, dense.tau_m)  # equal, or both NaN (no interior peak)


@pytest.mark.dask
def test_existing_scheduler(tmp_path):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        run = run_ensemble(parse_scene(TRIANGULAR), tmp_path, scheduler=cluster.scheduler_address)
    assert len(run.computed) == 3 and (tmp_path / "ensemble_fits.csv").exists()
    with pytest.raises(InputError, match="scheduler"):
        run_ensemble(parse_scene(TRIANGULAR), tmp_path / "x", scheduler="tcp://127.0.0.1:9")
