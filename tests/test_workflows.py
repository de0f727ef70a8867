"""The three figure workflows run end to end (--smoke sizes; --quick is the documented mode)."""

import subprocess
import sys
from pathlib import Path

import pytest

WORKFLOWS = Path(__file__).resolve().parents[1] / "workflows"


def _run(script, out, *extra):
    cmd = [sys.executable, str(WORKFLOWS / script), "--smoke", "--out", str(out), "--workers", "2", *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def _csv_columns(path):
    lines = [ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")]
    return lines[0].split(","), len(lines) - 1


@pytest.mark.parametrize(
    "script, outputs",
    [
        (
            "fig2_spectra.py",
            [
                "fig2_spectra.png",
                "fig2_spectra.csv",
                "fig2_relaxation.csv",
                "fig2_strip_control.csv",
                "fig2_summary.csv",
            ],
        ),
        ("fig3_ageing.py", ["fig3_ageing.png", "fig3_ageing.csv"]),
    ],
)
def test_workflow_writes_figures_and_csv(tmp_path, script, outputs):
    _run(script, tmp_path)
    for name in outputs:
        assert (tmp_path / name).stat().st_size > 0, name
    for name in outputs:
        if name.endswith(".csv"):
            text = (tmp_path / name).read_text()
            assert "E_f = 1e+09 Pa" in text  # experimental units stated
            cols, rows = _csv_columns(tmp_path / name)
            assert rows > 0


def test_fig4_reuses_the_fig3_ensemble(tmp_path):
    _run("fig3_ageing.py", tmp_path)
    done = _run("fig4_plateau_vs_threshold.py", tmp_path)
    assert "0 computed" in done.stderr
    assert (tmp_path / "fig4_plateau_vs_threshold.png").stat().st_size > 0
    cols, rows = _csv_columns(tmp_path / "fig4_fit.csv")
    assert "exponent_groups" in cols and rows == 1


def test_strain_stiffening_smoke(tmp_path):
    """workflows/strain_stiffening.py: each member's gamma_c is na.critical_strain of its own
    cached sweep on the grid, and the tables and both figures are written."""
    import json

    import numpy as np

    import nonaffine as na

    _run("strain_stiffening.py", tmp_path)
    for name in ("strain_stiffening.png", "strain_dynamics.png", "stiffening_summary.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    cols, rows = _csv_columns(tmp_path / "stiffening_members.csv")
    lines = [ln for ln in (tmp_path / "stiffening_members.csv").read_text().splitlines() if not ln.startswith("#")]
    table = {c: np.array([float(x) for x in col]) for c, col in zip(cols, zip(*(ln.split(",") for ln in lines[1:])))}
    cached = sorted((tmp_path / "cache").glob("*.json"))
    assert rows == len(cached) == 2 and {"gamma_c", "f", "z_crosslinks", "gamma_eta_peak"} <= set(cols)
    for path in cached:
        m = json.loads(path.read_text())
        grid = np.array(sorted({g for g, s in zip(m["strain"], m["status"]) if "inserted" not in s}))
        K = np.array(
            [
                k if s == "ok" else np.nan
                for g, k, s in zip(m["strain"], m["differential_modulus"], m["status"])
                if "inserted" not in s
            ]
        )
        want = na.critical_strain(grid, K)
        got = table["gamma_c"][table["seed"] == m["seed"]][0]
        assert (np.isnan(want) and np.isnan(got)) or got == want
