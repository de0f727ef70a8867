"""Pieces of the paper-size workflows (issue 13 item 4): --size / --seeds, the histogram
pseudo-times behind the Fig. 2 bimodality verdict, and the Fig. 3 collapse test."""

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

from nonaffine.pipeline.ensemble import MemberResult

WORKFLOWS = Path(__file__).resolve().parents[1] / "workflows"


def _mod(name):
    sys.path.insert(0, str(WORKFLOWS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(WORKFLOWS))


def test_size_and_seeds_override_the_mode_and_name_the_folder_by_size_only():
    C = _mod("_common")
    args = C.parser("x").parse_args(["--size", "128", "--seeds", "12", "--out", "/tmp"])
    cfg, tag = C.sized(args, {"size": 256, "seeds": 25})
    assert cfg == {"size": 128, "seeds": 12} and tag == "_L128"
    cfg, tag = C.sized(C.parser("x").parse_args(["--seeds", "3", "--out", "/tmp"]), {"size": 256, "seeds": 25})
    assert cfg == {"size": 256, "seeds": 3} and tag == ""  # more seeds later resume the same store


# the suffix names the kernel, not whether it is the default: the stores of before keep their names
@pytest.mark.parametrize("kernel,suffix", [(None, "_rf"), ("metropolis", ""), ("rejection-free", "_rf")])
def test_kernel_option_reaches_the_scene_and_gets_its_own_store(tmp_path, monkeypatch, kernel, suffix):
    C = _mod("_common")
    seen = {}

    def fake_run_ensemble(scene, out, **kw):
        seen["scene"], seen["out"] = scene, out
        return None

    monkeypatch.setattr(C, "run_ensemble", fake_run_ensemble)
    argv = ["--out", str(tmp_path), "--serial"] + (["--kernel", kernel] if kernel else [])
    args = C.parser("x").parse_args(argv)
    C.run(args, "fig", C.peptide_scene(8, [10.0], [16], 1))
    assert seen["scene"].network.kernel == (kernel or "rejection-free")
    assert seen["out"].name == f"ensemble_fig{suffix}"
    # the kernel is written into the stored scene, so the folder's scene means the same under any default
    assert f'kernel = "{kernel or "rejection-free"}"' in (tmp_path / f"fig{suffix}.toml").read_text()


def test_binned_taus_give_back_the_histogram_counts():
    F = _mod("fig2_spectra")
    edges = np.logspace(-2, 2, 41)
    counts = np.zeros(40)
    counts[5], counts[30] = 70, 30
    n_dof = 200
    r = MemberResult(
        key="k",
        fingerprint="f",
        xi=10.0,
        mcs=4096,
        seed=1,
        ok=True,
        n_dof=n_dof,
        tau_edges_e=edges,
        relaxation_b=counts / (0.1 * n_dof),
        relaxation_kappa0_b=counts * 0,
    )
    tau = F._binned_taus(r)
    assert tau.size == 100
    assert np.count_nonzero(tau > 1) == 30 and np.allclose(np.unique(tau), np.sqrt(edges[[5, 30]] * edges[[6, 31]]))
    assert F._binned_taus(r, kappa0=True).size == 0


def _grid(law, seed=3):
    rng = np.random.default_rng(seed)
    out = []
    for xi in (5.0, 7.5, 10.0, 12.5):
        for t in (4**6, 4**7, 4**8, 4**9):
            for s in range(10):
                g0 = np.exp(law(xi, np.log(t)) + 0.3 * rng.standard_normal())
                out.append(
                    MemberResult(
                        key=f"{xi}{t}{s}",
                        fingerprint="f",
                        xi=xi,
                        mcs=t,
                        seed=s,
                        ok=True,
                        G0=g0,
                        G_aff=1.0,
                        omega_star=np.exp(1.5 * law(xi, np.log(t))),
                        omega_star_rise=1.0,
                    )
                )
    return out


@pytest.mark.parametrize(
    "law, collapses",
    [
        (lambda xi, lt: -0.4 * (lt - (xi - 5.0)), True),  # a function of ln t_xi only
        (lambda xi, lt: -0.4 * lt, False),  # ages alike for every xi: no collapse in t_xi
    ],
)
def test_collapse_test_tells_a_t_xi_law_from_a_t_law(law, collapses):
    F = _mod("fig3_ageing")
    rows = {m: (c2, dof, p) for m, c2, dof, p in F.collapse_test(_grid(law), "G0_over_G_aff", 5.0)}
    p_t = rows["one curve of ln t (no rescaling)"][2]
    p_x = rows["one curve of ln t_xi (collapse)"][2]
    assert rows["a line in ln t per xi (reference)"][2] > 0.01
    if collapses:
        assert p_x > 0.01 and p_t < 1e-6
    else:
        assert p_t > 0.01 and p_x < 1e-6


def test_fig3_verdicts_file_has_ratios_collapse_and_the_fig4_exponent(tmp_path):
    F = _mod("fig3_ageing")
    text = F._write_verdicts(tmp_path, _grid(lambda xi, lt: -0.4 * (lt - (xi - 5.0))), {"size": 128}, 5.0).read_text()
    rows = [ln.split(",") for ln in text.splitlines()[2:]]
    ratios = [r for r in rows if r[0].startswith("ratio") and r[1] == "G0_over_G_aff"]
    assert len(ratios) == 4 and all(r[-1].startswith("softens") for r in ratios)  # e^(-0.4 ln 64) = 0.19
    (expo,) = [r for r in rows if r[0] == "exponent"]
    assert float(expo[4]) < 2 / 3 < float(expo[5])  # ln G0 = (2/3) ln w* + noise (noise in G0 only)
