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
