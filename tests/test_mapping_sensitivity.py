"""workflows/mapping_sensitivity.py (issue 25, docs/preregistration.md): --quick end to end (L = 40,
not study data), the preregistered columns, one node set and shared controls, the replacement
rule, resuming a killed run, the refused store, and the sparse route against the dense one."""

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflows"))
import _mapping_sensitivity_report as MR  # noqa: E402
import mapping_sensitivity as MS  # noqa: E402

COLUMNS = (
    "crosslink,brace_scale,bundle,t,n_seeds,G0_ratio,G0_ratio_lo,G0_ratio_hi,slow_fraction,"
    "slow_fraction_kappa0_pure,slow_fraction_kappa0_braces,bimodal_members,delta_median,"
    "G0_over_nu_wstar_fit,G0_over_nu_wstar_rise"
).split(",")


def rows(path):
    return list(csv.DictReader(ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")))


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("ms")
    assert MS.main(["--quick", "--out", str(out)]) == 0
    return out


def test_columns_rows_and_the_full_grid(quick):
    text = (quick / "mapping_sensitivity_L40.csv").read_text()
    assert text.splitlines()[0].split(",") == COLUMNS
    assert "E_f = 1e+09 Pa" in text and "full grid (8 points)" in text
    r = rows(quick / "mapping_sensitivity_L40.csv")
    assert len(r) == 16 and {x["crosslink"] for x in r} == {"welded"}
    assert {(x["bundle"], float(x["brace_scale"])) for x in r} == set(MS.ORDER)
    assert all(int(x["n_seeds"]) == 3 for x in r)
    for b, s in MS.ORDER:  # the ratio is the point's, the same on both rows
        pair = [x for x in r if x["bundle"] == b and float(x["brace_scale"]) == s]
        assert [int(x["t"]) for x in pair] == list(MS.TIMES)
        assert len({(x["G0_ratio"], x["G0_ratio_lo"], x["G0_ratio_hi"]) for x in pair}) == 1
        assert float(pair[0]["G0_ratio_lo"]) < float(pair[0]["G0_ratio"]) < float(pair[0]["G0_ratio_hi"])


def test_replacement_rule_and_the_ratio_from_the_members(quick):
    store = quick / "members_L40"
    seeds, bad = MS.counting_seeds(store, MS.MODES["quick"], compute=False)
    assert seeds == [1, 2, 4] and bad == [3]  # seed 3 has no rigid part at 4^9: the next seed counts
    assert "not counting: [3]" in (quick / "mapping_sensitivity_L40.csv").read_text()
    members = MS.load_point(store, seeds, ("coupled", 0.1))
    g = {k: m[0]["G0"] / m[0]["G_aff"] for k, m in members.items()}
    R = np.exp(np.mean([np.log(g[(s, 4**9)] / g[(s, 4**6)]) for s in seeds]))
    (row,) = [
        x for x in rows(quick / "mapping_sensitivity_L40.csv") if x["bundle"] == "coupled" and x["brace_scale"] == "0.1"
    ][:1]
    assert float(row["G0_ratio"]) == pytest.approx(R, rel=1e-5)


def test_one_node_set_and_shared_controls(quick):
    store = quick / "members_L40"
    rec = MS.base(store, 40, 1)
    dec, cou = rec[4**6]
    assert np.array_equal(dec.atom_id_n, cou.atom_id_n) and not np.array_equal(dec.c_t, cou.c_t)
    r = rows(quick / "mapping_sensitivity_L40.csv")
    for t in MS.TIMES:
        at = [x for x in r if int(x["t"]) == t]
        assert len({x["slow_fraction_kappa0_pure"] for x in at}) == 1  # no braces, no bending: one network
        for s in (1.0, 0.3, 0.1, 0.03):
            assert len({x["slow_fraction_kappa0_braces"] for x in at if float(x["brace_scale"]) == s}) == 1
        # softer braces: more slow modes in today's control (braces kept), and with bending on
        braces = {
            float(x["brace_scale"]): float(x["slow_fraction_kappa0_braces"]) for x in at if x["bundle"] == "coupled"
        }
        assert braces[0.03] > braces[0.1] > braces[0.3] > braces[1.0]


def test_verdicts_name_the_criteria_and_the_l256_point(quick):
    text = (quick / "mapping_sensitivity_L40_verdicts.csv").read_text()
    assert "too few seeds" in text  # 3 seeds: the softening criterion needs 10
    assert "pure kappa = 0 control (primary)" in text and "today's control" in text
    assert "L = 256 point, section 6" in text and (quick / "mapping_sensitivity_L40.png").stat().st_size > 20000


def test_a_killed_run_resumes_and_a_foreign_store_is_refused(quick, tmp_path, capsys):
    before = (quick / "mapping_sensitivity_L40.csv").read_text()
    victim = quick / "members_L40" / "grid" / "coupled_b0.03_t4096_s2.npz"
    victim.unlink()
    assert MS.main(["--quick", "--out", str(quick)]) == 0
    assert victim.exists() and (quick / "mapping_sensitivity_L40.csv").read_text() == before
    assert "coupled x 0.03, seed 2, t 4096" in capsys.readouterr().err  # only that member computed again
    assert MS.main(["--quick", "--stored", "--out", str(quick)]) == 0
    store = tmp_path / "members_L40"
    store.mkdir()
    (store / "settings.json").write_text('{"format": 0}\n')
    with pytest.raises(SystemExit) as exc:
        MS.main(["--quick", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "other settings" in capsys.readouterr().err


def test_sparse_route_agrees_with_the_dense_one(quick, monkeypatch):
    dec, _ = MS.base(quick / "members_L40", 40, 1)[4**6]
    net = MS.na.generate.with_brace_scale(dec, 0.1)
    dense = MS.grid_member(net, 4**6)
    H0 = MS.N.assemble_hessian(MS.na.generate.central_force_control(dec))
    pure = MS.control_member(H0, dec.n_dof, exact_count=True)
    monkeypatch.setattr(MS, "DENSE_MAX_DOF", 10)
    kpm = MS.grid_member(net, 4**6)
    pure_kpm = MS.control_member(H0, dec.n_dof, exact_count=True)
    assert (dense["route"], kpm["route"], pure_kpm["route"]) == ("dense", "kpm", "kpm")
    assert kpm["n_floppy"] == dense["n_floppy"] and pure_kpm["n_floppy"] == pure["n_floppy"] == pure["n_floppy_dense"]
    e = MS.TAU_EDGES
    for a, b in ((dense, kpm), (pure, pure_kpm)):
        assert MR._slow(b["relaxation_b"], e) == pytest.approx(MR._slow(a["relaxation_b"], e), abs=0.01)
        assert np.sum(b["relaxation_b"]) == pytest.approx(np.sum(a["relaxation_b"]), rel=0.02)


def test_grid_label_bootstrap_and_points():
    assert MR.grid_label({("decoupled", 1.0), ("decoupled", 0.1)}, MS.ORDER) == "reduced grid: decoupled x {1, 0.1}"
    lo, hi = MR.paired_bootstrap(np.log([0.5, 0.6, 0.4, 0.55]))
    assert 0.4 < lo < np.exp(np.mean(np.log([0.5, 0.6, 0.4, 0.55]))) < hi < 0.6
    assert MR.paired_bootstrap(np.log([0.5, 0.6])) == MR.paired_bootstrap(np.log([0.5, 0.6]))  # default_rng(25)
    assert MS.parse_points("coupled:0.3,decoupled:1") == (("decoupled", 1.0), ("coupled", 0.3))
    with pytest.raises(MS.na.InputError):
        MS.parse_points("decoupled:0.5")


def test_l256_rule_skips_points_without_a_verdict():
    from types import SimpleNamespace as NS

    def point(verdict):
        return {"softening": NS(verdict=verdict), 4096: {"bimodal_pure": NS(holds=False)}}

    out = {("coupled", 1.0): point("undecided"), ("coupled", 0.3): point("too few seeds")}
    out[("coupled", 0.1)] = point("softens")
    assert MR.select_l256(out)[0] == ("coupled", 0.1)  # rule 3: the largest brace_scale with a verdict that differs
    out[("coupled", 0.1)] = point("too few seeds")
    assert MR.select_l256(out) == (("decoupled", 0.03), "rule 4 (no earlier rule selects)")
    out[("coupled", 0.03)] = {**point("softens"), 4096: {"bimodal_pure": NS(holds=True)}}
    assert MR.select_l256(out)[0] == ("coupled", 0.03)  # rule 1 before rule 3
