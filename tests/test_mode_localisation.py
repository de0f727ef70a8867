"""workflows/mode_localisation.py: the window modes against dense eigh (--quick), and the verdict rule."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflows"))
import mode_localisation as ML  # noqa: E402


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("loc")
    assert ML.main(["--quick", "--out", str(out)]) == 0
    return out


def test_window_modes_are_dense_eigenpairs_with_their_pr_and_bending_share(quick):
    members = sorted((quick / "members_L40").glob("*.npz"))
    assert len(members) == 2
    for p in members:
        m = ML._npz_load(p)
        lam_max = m["lam_max"]
        np.testing.assert_allclose(m["lam"], m["dense_lam"], rtol=0, atol=1e-10 * lam_max)
        assert m["res"].max() < 1e-9
        # PR and bending share of a mode are defined where its eigenvalue is not degenerate
        simple = m["dense_gap"] > 1e-6 * lam_max
        assert simple.sum() > 0.8 * simple.size
        np.testing.assert_allclose(m["pr"][simple], m["dense_pr"][simple], rtol=1e-6)
        np.testing.assert_allclose(m["bend"][simple], m["dense_bend"][simple], atol=1e-6)
        assert m["n_floppy0"] == m["dense_n_floppy0"] > 0.2 * m["n_dof"]  # kappa = 0: exact count
        assert m["n_floppy"] == 2  # the translations, dropped from the slowest window
        # the windows span the spectrum: slow tail, the fast peak, the band edge
        tau, tau_m = m["tau"], m["tau_m"]
        assert (tau > 10 * tau_m).sum() >= 20 and ((tau > tau_m / 2) & (tau < 2 * tau_m)).sum() >= 20
        assert np.isclose(m["lam"].max(), lam_max, rtol=1e-8)
        assert np.unique(np.round(m["lam"] / lam_max, 12)).size == m["lam"].size  # no mode twice


def test_outputs_state_units_and_the_criterion(quick):
    for name in (
        "mode_localisation_L40_modes.csv",
        "mode_localisation_L40_windows.csv",
        "mode_localisation_L40_members.csv",
        "mode_localisation_L40_verdict.csv",
    ):
        text = (quick / name).read_text()
        assert "E_f = 1e+09 Pa" in text
    assert "fixed before the runs" in (quick / "mode_localisation_L40_verdict.csv").read_text()
    assert (quick / "mode_localisation_L40.png").stat().st_size > 10000


def test_verdict_rule():
    assert ML.verdict([1.5, 1.6, 1.7, 1.4])["verdict"] == "reproduced"
    assert ML.verdict([0.5, 0.6, 0.7])["verdict"] == "not reproduced"
    assert ML.verdict([0.8, 1.3, 1.1])["verdict"] == "inconclusive"
    assert ML.verdict([1.5, 1.6, 0.99, 1.7])["verdict"] != "reproduced"  # one member below 1
    v = ML.verdict([2.0, 2.0 * np.e])
    assert v["gmean"] == pytest.approx(2 * np.sqrt(np.e)) and v["low"] < v["gmean"] < v["high"]


def test_an_output_path_that_is_a_file_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as exc:
        ML.main(["--quick", "--out", str(f)])
    assert exc.value.code == 2
