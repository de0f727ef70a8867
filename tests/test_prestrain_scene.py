"""The scene table [prestrain]: `nonaffine run` runs the sweep of `nonaffine prestrain`, and
`nonaffine ensemble` runs it per seed and aggregates sigma, K and gamma_c (docs/prestrain.md)."""

import numpy as np
import pytest

import nonaffine as na
from nonaffine.errors import SceneError
from nonaffine.observables.stiffening import critical_strain, log_slope
from nonaffine.pipeline.plan import SweepEnsemblePlan, SweepPlan
from nonaffine.pipeline.resolve import resolve_prestrain, resolve_prestrain_ensemble

SCENE = """
[network]
nx = 8
ny = 8
p = 0.7
kappa = 1e-3
seed = 2
prune = true

[drive]
protocol = "affine-solvent"

[frequencies]
omega = [1e-3, 1e-1]

[prestrain]
strains = [0.02, 0.05, 0.1, 0.2]
perturbation = 1e-7
seed = 4
"""


def _csv(path):
    import pandas as pd

    return pd.read_csv(path, comment="#")


def test_run_with_prestrain_is_the_prestrain_sweep(tmp_path):
    scene = na.load_scene(SCENE)
    plan = resolve_prestrain(scene)
    assert isinstance(plan, SweepPlan) and hash(plan) == hash(resolve_prestrain(na.load_scene(SCENE)))
    assert resolve_prestrain(na.load_scene("[network]\nnx = 8\n")) is None  # no table: no sweep
    kw = plan.kwargs()
    assert kw["strains"] == (0.02, 0.05, 0.1, 0.2) and kw["seed"] == 4 and kw["omega"] == (1e-3, 1e-1)
    na.run(scene, tmp_path / "run")
    net = na.generate.triangular(8, 8, 0.7, kappa=1e-3, seed=2, periodic=True, prune=True)
    direct = na.prestrain(net, [0.02, 0.05, 0.1, 0.2], omega=[1e-3, 1e-1], perturbation=1e-7, seed=4).to_pandas()
    table = _csv(tmp_path / "run" / "strain_sweep.csv")
    assert list(table["status"]) == list(direct["status"])
    for col in ("strain", "shear_stress", "differential_modulus", "excess_viscosity"):
        np.testing.assert_allclose(table[col], direct[col], rtol=1e-12, atol=1e-15, err_msg=col)
    assert (tmp_path / "run" / "spectra.csv").is_file() and (tmp_path / "run" / "states" / "state_004.data").is_file()


@pytest.mark.parametrize(
    "old, new, key",
    [
        ('protocol = "affine-solvent"', "", "drive.protocol"),  # the boundary protocol
        ("strains = [0.02, 0.05, 0.1, 0.2]", "", "prestrain.strains"),  # required
        ("[0.02, 0.05, 0.1, 0.2]", "[0.05, 0.02]", "prestrain.strains"),  # not increasing
        ("seed = 4", "seed = 4\nprestresses = [0.1]", "prestrain.prestresses"),
        ("seed = 4", "seed = 4\nminimiser = 'bfgs'", "prestrain.minimiser"),
        ("seed = 4", "seed = 4\ngtol = 0", "prestrain.gtol"),
    ],
)
def test_bad_prestrain_tables_name_their_key(old, new, key):
    assert old in SCENE
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        na.load_scene(SCENE.replace(old, new))
    with pytest.raises(SceneError, match=r"prestrain\.strains"):
        na.load_scene(SCENE.replace("[0.02, 0.05, 0.1, 0.2]", "[0.05, 0.02]"))


def test_ensemble_with_prestrain_aggregates_each_members_sweep(tmp_path):
    text = SCENE + "\n[ensemble]\nseeds = [2, 3]\n"
    plan = resolve_prestrain_ensemble(na.load_scene(text))
    assert isinstance(plan, SweepEnsemblePlan) and dict(plan.sweep)["omega"] is None  # static members
    assert len({mp.fingerprint for mp in plan.members}) == 2
    run = na.ensemble(text, tmp_path / "ens", serial=True)
    assert sorted(run.computed) == sorted(mp.member.key for mp in plan.members)
    grid = np.array([0, 0.02, 0.05, 0.1, 0.2])
    K = []
    for seed in (2, 3):
        net = na.generate.triangular(8, 8, 0.7, kappa=1e-3, seed=seed, periodic=True, prune=True)
        t = na.prestrain(net, grid[1:], perturbation=1e-7, seed=4).to_pandas()
        t = t[t["strain"].isin(grid) & (t["status"] == "ok")].set_index("strain").reindex(grid)
        K.append(t["differential_modulus"].to_numpy())
    K = np.array(K)
    agg = _csv(tmp_path / "ens" / "prestrain_ensemble.csv")
    np.testing.assert_allclose(agg["differential_modulus_mean"], np.nanmean(K, axis=0), rtol=1e-10)
    np.testing.assert_allclose(agg["differential_modulus_std"], np.nanstd(K, axis=0), rtol=1e-8, atol=1e-14)
    mem = _csv(tmp_path / "ens" / "prestrain_members.csv")
    np.testing.assert_array_equal(mem["gamma_c"], [critical_strain(grid, k) for k in K])
    assert (tmp_path / "ens" / "prestrain_ensemble.png").stat().st_size > 0
    again = na.ensemble(text, tmp_path / "ens", serial=True)  # resumed: nothing recomputed
    assert again.computed == [] and len(again.reused) == 2


def test_critical_strain_is_the_largest_log_slope():
    g = np.logspace(-3, 0, 31)
    gc = 0.1
    K = 1e-4 + np.clip(g - gc, 0, None) ** 0.8 + 1e-3 * g  # stiffens past gc
    x, s = log_slope(g, K)
    assert x.size == g.size and abs(np.log(critical_strain(g, K) / x[np.argmax(s)])) == 0
    assert gc < critical_strain(g, K) < 2 * gc
    assert np.isnan(critical_strain(g, g**2 * np.exp(g)))  # a maximum at the end of the sweep is not bracketed
    assert np.isnan(critical_strain(g[:2], K[:2]))
