"""The bulk workflows: workflows/bulk_rheology.py (Delta, G(0) against p and kappa, cached per
member) and workflows/bulk_vs_boundary.py (both protocols side by side)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def read_csv(path):
    lines = [ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")]
    head = lines[0].split(",")
    body = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {k: body[:, i] for i, k in enumerate(head)}


def run(script, *args):
    done = subprocess.run(
        [sys.executable, str(ROOT / "workflows" / script), *args], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_bulk_rheology_smoke_static_and_resume(tmp_path):
    first = run("bulk_rheology.py", "--smoke", "--out", str(tmp_path))
    st = read_csv(tmp_path / "bulk_static.csv")
    assert set(st["p"]) == {0.7, 0.9} and set(st["kappa"]) == {0.0, 0.01}
    # the static modulus: positive, below the Born term, rising with p and with kappa
    assert np.all(st["G_static"] > 0) and np.all(st["G_static"] < st["G_A"])
    g = {(p, k): v for p, k, v in zip(st["p"], st["kappa"], st["G_static"])}
    assert g[(0.9, 0.0)] > g[(0.7, 0.0)] and g[(0.7, 0.01)] > g[(0.7, 0.0)]
    assert np.all(st["G_static_error"] < 1e-8 * st["G_static"])
    # every member is cached; a second run reads them and prints the same numbers
    cached = sorted(p.name for p in (tmp_path / "cache").iterdir())
    assert len(cached) == 2 + 4 and all(n.endswith(".json") for n in cached)
    assert run("bulk_rheology.py", "--smoke", "--out", str(tmp_path)) == first
    d = read_csv(tmp_path / "bulk_delta.csv")
    # Delta from the cached curves: the phase lies in (0, 1) and the narrow window is inside the wide one
    ok = np.isfinite(d["delta_phase"])
    assert np.all((d["delta_phase"][ok] > 0) & (d["delta_phase"][ok] < 1))
    assert np.all(d["n_window_narrow"] <= d["n_window"])
    s = read_csv(tmp_path / "bulk_delta_summary.csv")
    assert s["n_members"][0] == 2 and s["delta_phase_mean"][0] == pytest.approx(np.nanmean(d["delta_phase"]))


def test_bulk_vs_boundary_smoke(tmp_path):
    run("bulk_vs_boundary.py", "--smoke", "--out", str(tmp_path))
    c = read_csv(tmp_path / "bulk_vs_boundary.csv")
    w = c["omega"]
    for name in ("peptide", "lattice"):
        for proto in ("boundary", "bulk"):
            G = c[f"{name}_{proto}_G_storage_over_G_aff"]
            e = c[f"{name}_{proto}_local_exponent"]
            assert np.allclose(e, np.gradient(np.log(G), np.log(w)))
            assert np.all(np.diff(G) > -1e-9 * G[1:])  # G' never falls with w
            gam = c[f"{name}_{proto}_nonaffinity"]
            assert np.all((gam >= 0) & (gam <= 1))
        # the affine solvent: G' -> G_A and Gamma -> 0 at high w, G' <= G_A everywhere
        Gb = c[f"{name}_bulk_G_storage_over_G_aff"]
        assert Gb[-1] == pytest.approx(1.0, rel=0.05) and np.all(Gb <= 1 + 1e-9)
        assert c[f"{name}_bulk_nonaffinity"][-1] < 0.01
    s = read_csv(tmp_path / "bulk_vs_boundary_summary.csv")
    assert s["material"].size == 4 and np.all(s["G_aff"] > 0)
