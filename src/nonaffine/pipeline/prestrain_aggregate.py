"""Aggregate a prestrain ensemble (docs/prestrain.md, "Ensembles"): per requested strain, the
mean and standard deviation (ddof 0) over the members that reached it of sigma, K, the excess
viscosity, the longest relaxation time tau_max = zeta / lambda_min and the differential
non-affinity; per member gamma_c (:func:`nonaffine.observables.stiffening.critical_strain`), then
its statistics.

- ``prestrain_members.csv``  one row per member: seed, ok, sizes, complete, states, gamma_c,
  the largest d ln K / d ln gamma, K at strain 0, seconds.
- ``prestrain_ensemble.csv`` one row per requested strain: n_members and the mean / std columns.
- ``prestrain_gamma_c.csv``  one row: the members with a gamma_c, its mean, std, median, min, max.
- ``prestrain_ensemble.png`` the members' K(gamma), their mean, gamma_c (outputs.figures_sweeps).

A member's value at a strain is left out (NaN) when the state is not an ``ok`` minimum (failed,
or any flag); inserted states (the jump refinement) are not requested strains and are not rows.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..observables.stiffening import critical_strain, log_slope
from ..outputs.tables import format_csv
from ..util.atomic import atomic_write_text
from ..util.version import __version__

SWEEP_AGGREGATE_FILES = (
    "prestrain_members.csv",
    "prestrain_ensemble.csv",
    "prestrain_gamma_c.csv",
    "prestrain_ensemble.png",
)
QUANTITIES = {  # column stem -> the member array it is read from
    "shear_stress": "shear_stress_s",
    "differential_modulus": "differential_modulus_s",
    "excess_viscosity": "excess_viscosity_s",
    "tau_max": None,  # drag / lowest_eigenvalue_s
    "nonaffinity_differential": "nonaffinity_s",
}


def requested_strains(sweep) -> np.ndarray:
    """The sweep's strains with 0 prepended (physics.prestrain.strain_list)."""
    from ..physics.prestrain import strain_list

    return strain_list(dict(sweep)["strains"])


def on_grid(member, grid: np.ndarray, drag: float) -> dict[str, np.ndarray]:
    """{stem: (len(grid),)} the member's values at the requested strains (NaN where the state is
    missing or not ok)."""
    out = {k: np.full(grid.size, np.nan) for k in QUANTITIES}
    if not member.ok:
        return out
    status = member.status_s.split("|")
    for s, g in enumerate(np.asarray(member.strain_s, float)):
        hit = np.flatnonzero(np.isclose(grid, g, rtol=1e-12, atol=0))
        if hit.size == 0 or status[s] != "ok":
            continue
        for stem, name in QUANTITIES.items():
            if name is None:
                lam = float(member.lowest_eigenvalue_s[s])
                out[stem][hit[0]] = drag / lam if lam > 0 else np.nan
            else:
                out[stem][hit[0]] = float(getattr(member, name)[s])
    return out


def _stats(a):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a strain no member reached stays NaN
        return np.nanmean(a, axis=0), np.nanstd(a, axis=0)


def write_sweep_aggregate(plan, results, out_dir) -> list[Path]:
    """The tables and the figure of the module docstring; returns the files written."""
    from ..outputs.figures_sweeps import plot_sweep_ensemble
    from .prestrain_write import sweep_provenance

    out_dir = Path(out_dir)
    sweep = dict(plan.sweep)
    grid = requested_strains(plan.sweep)
    drag = float(sweep["drag"])
    head = [
        f"nonaffine {__version__} prestrain ensemble of {plan.source}",
        f"the static sweep of each member (minimiser {sweep['minimiser']}, gtol {sweep['gtol']:g}, predictor "
        f"{sweep['predictor']}), simulation units (moduli and stresses force / length in 2D); docs/prestrain.md",
        *sweep_provenance(plan.sweep, plan.source).merged(scene_sha256=plan.scene_sha256).lines(),
    ]
    per = [on_grid(r, grid, drag) for r in results]
    gamma_c = np.array([critical_strain(grid, p["differential_modulus"]) for p in per])
    slope_max = np.array(
        [np.max(s) if (s := log_slope(grid, p["differential_modulus"])[1]).size else np.nan for p in per]
    )
    members: dict[str, Any] = {  # column -> values, one per member
        "seed": [r.seed for r in results],
        "ok": [int(r.ok) for r in results],
        "n_nodes": [r.n_nodes for r in results],
        "n_bonds": [r.n_bonds for r in results],
        "complete": [int(r.complete) for r in results],
        "n_states": [0 if r.strain_s is None else int(np.size(r.strain_s)) for r in results],
        "gamma_c": gamma_c,
        "max_log_slope": slope_max,
        "K_at_0": [p["differential_modulus"][0] for p in per],
        "seconds": [r.seconds for r in results],
    }
    files = [out_dir / "prestrain_members.csv"]
    atomic_write_text(
        files[-1],
        format_csv(
            members,
            head
            + [
                "gamma_c: the strain of the largest d ln K / d ln gamma over the requested ok states "
                "(observables.stiffening; NaN when that maximum is at an end of the sweep); max_log_slope its value"
            ],
        ),
    )
    table = {"strain": grid, "n_members": np.sum(np.isfinite([p["differential_modulus"] for p in per]), axis=0)}
    for stem in QUANTITIES:
        table[f"{stem}_mean"], table[f"{stem}_std"] = _stats(np.array([p[stem] for p in per]).reshape(len(per), -1))
    files.append(out_dir / "prestrain_ensemble.csv")
    atomic_write_text(
        files[-1],
        format_csv(
            table,
            head
            + [
                "per requested strain: mean and std (ddof 0) over the members whose state there is an ok minimum "
                "(n_members of them); tau_max = zeta / lowest_eigenvalue, the longest relaxation time (time)",
            ],
        ),
    )
    ok = gamma_c[np.isfinite(gamma_c)]
    row = {
        "n_members": [len(results)],
        "n_with_gamma_c": [ok.size],
        "gamma_c_mean": [ok.mean() if ok.size else np.nan],
        "gamma_c_std": [ok.std() if ok.size else np.nan],
        "gamma_c_median": [np.median(ok) if ok.size else np.nan],
        "gamma_c_min": [ok.min() if ok.size else np.nan],
        "gamma_c_max": [ok.max() if ok.size else np.nan],
    }
    files.append(out_dir / "prestrain_gamma_c.csv")
    atomic_write_text(
        files[-1], format_csv(row, head + ["gamma_c statistics over the members that have one (std ddof 0)"])
    )
    files.append(out_dir / "prestrain_ensemble.png")
    K = np.array([p["differential_modulus"] for p in per]).reshape(len(per), -1)
    plot_sweep_ensemble(files[-1], grid, K, gamma_c, title=f"{len(results)} members of {Path(plan.source).name}")
    return files


__all__ = ["QUANTITIES", "SWEEP_AGGREGATE_FILES", "on_grid", "requested_strains", "write_sweep_aggregate"]
