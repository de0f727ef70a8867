"""Aggregate ensemble members: mean and standard deviation over seeds, per (xi, mcs).

Tables (every one states its units in its header; experimental units per docs/conventions.md, the
scene's ``[units]`` values, E_f = 1e9 Pa, a = 10 nm, nu = 1e-3 Pa s by default):

- ``ensemble_members.csv``  one row per member: fit numbers, sizes, solver checks.
- ``ensemble_fits.csv``     per (xi, mcs): mean and std over the members of G0/G_aff, G0 (Pa),
  w* two ways (the fit crossing and where G' = 1.5 G0, simulation and rad/s) and how many
  members have them differ by more than a factor 2, the E_f-free ratio G0 / (nu w*) beside the
  paper's, the E_f (and k per contact) that reproduce the paper's plateau and w* (t = 4^6, 4^9),
  Gamma0, delta, tau_m (simulation and s; how many members have an interior peak, and the fast
  peak of the mean density), plateau variation, floppy modes with bending and at kappa = 0.
- ``ensemble_spectra.csv``  per (xi, mcs) and w: mean and std of G'/G_aff, G''/G_aff, Gamma, G' (Pa).
- ``ensemble_relaxation.csv`` per (xi, mcs) and tau bin: mean and std of the relaxation-time
  histogram (modes per decade / 2N), with bending off when computed, and of IPR and PR per bin.

Layout and reading (one call, pandas or numpy): docs/outputs.md, "Reading a CSV"; integer
columns (mcs, seed, ok, n_nodes, n_top, n_bottom, n_members, n_failed) are written as
integers, ok as 0/1 (1 computed, 0 failed).
std is the standard deviation over members (ddof = 0; 0 for a single member), NaN-aware for the
per-bin IPR (empty bins are NaN). Figures: ``ensemble_moduli.png``, ``ensemble_nonaffinity.png``,
``ensemble_relaxation.png``, ``ensemble_ipr.png``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs.common import ExperimentalUnits
from ..outputs.tables import format_csv
from ..util.atomic import atomic_write_text
from ..util.version import __version__
from .plan import AggregatePlan
from .resolve import aggregate_plan, units_of  # noqa: F401  (units_of: re-exported, workflows/_common.py)

FIT_NAMES = (
    "G0_over_G_aff",
    "G0_Pa",
    "omega_star",
    "omega_star_rad_per_s",
    "omega_star_rise",
    "omega_star_rise_rad_per_s",
    "omega_star_disagree",
    "G0_over_nu_omega_star",
    "G0_over_nu_omega_star_rise",
    "paper_G0_over_nu_omega_star",
    "E_f_for_paper_G0_Pa",
    "E_f_for_paper_omega_star_Pa",
    "k_for_paper_G0_N_per_m",
    "Gamma0",
    "delta",
    "tau_m",
    "tau_m_s",
    "plateau_variation",
    "n_floppy",
    "n_floppy_kappa0",
)


def member_fits(r, units: ExperimentalUnits, *, drag: float = 1.0, E_f_sim: float = 1.0) -> dict:
    """The fit numbers of one member; ``drag`` and ``E_f_sim`` the scene's zeta and fibre modulus
    (for the E_f-free ratio and the calibrated E_f: :func:`nonaffine.observables.verdicts.units_from_fit`)."""
    from ..observables.verdicts import units_from_fit

    u = units_from_fit(
        r.G0,
        r.omega_star,
        r.omega_star_rise,
        mcs=r.mcs,
        drag=drag,
        E_f_sim=E_f_sim,
        viscosity=units.viscosity,
        bead_radius=units.bead_radius,
    )
    return {
        "G0_over_G_aff": r.G0 / r.G_aff,
        "G0_Pa": r.G0 * units.modulus_unit,
        "omega_star": r.omega_star,
        "omega_star_rad_per_s": r.omega_star / units.time_unit,
        "omega_star_rise": r.omega_star_rise,
        "omega_star_rise_rad_per_s": r.omega_star_rise / units.time_unit,
        "omega_star_disagree": int(u.disagree),
        "G0_over_nu_omega_star": u.ratio_fit,
        "G0_over_nu_omega_star_rise": u.ratio_rise,
        "paper_G0_over_nu_omega_star": u.paper_ratio,
        "E_f_for_paper_G0_Pa": u.E_f_for_G0,
        "E_f_for_paper_omega_star_Pa": u.E_f_for_omega,
        "k_for_paper_G0_N_per_m": u.k_for_G0,
        "Gamma0": r.Gamma0,
        "delta": r.delta,
        "tau_m": r.tau_m,
        "tau_m_s": r.tau_m * units.time_unit,
        "plateau_variation": r.plateau_variation,
        "n_floppy": r.n_floppy,
        "n_floppy_kappa0": r.n_floppy_kappa0,
    }


def _plan_fits(r, plan: AggregatePlan) -> dict:
    return member_fits(r, plan.units, drag=plan.drag, E_f_sim=plan.fibre_modulus)


def _mean_std(a, axis=0):
    a = np.asarray(a, float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins stay NaN, on purpose
        return np.nanmean(a, axis=axis), np.nanstd(a, axis=axis)


def groups(results) -> dict:
    """{(xi, mcs): [MemberResult, ...]} in grid order."""
    out: dict[tuple[float, int], list[Any]] = {}
    for r in results:
        out.setdefault((float(r.xi), int(r.mcs)), []).append(r)
    return out


def _header(plan: AggregatePlan, what):
    return [
        f"nonaffine {__version__} ensemble {what} of {plan.source}",
        "mean and std (ddof 0) over the successful members of each (xi, mcs); xi and mcs are "
        "the peptide model's (ignored by other network sources)",
        "simulation units: l0 = 1, k = E_f l0 = 1, zeta = 1 unless the scene says otherwise; "
        "*_over_G_aff dimensionless; G_aff per member at its own configuration",
        f"drive balanced = {plan.balance}; network.rigid = {plan.rigid}; "
        f"bending_scale = {plan.bending_scale:g}"
        + (
            " (1: the physical ratio c/k of the network or mapping)"
            if plan.bending_scale == 1
            else " (a sensitivity study around the physical ratio c/k, which is 1)"
        ),
        *([plan.mapping_summary] if plan.mapping_summary else []),
        plan.units.describe(),
        *plan.provenance.lines(),
    ]


def write_aggregate(scene, results, out_dir) -> list[Path]:
    """:func:`write_aggregate_plan` of a scene (:func:`~nonaffine.pipeline.resolve.aggregate_plan`)."""
    return write_aggregate_plan(aggregate_plan(scene), results, out_dir)


#: the group curves' columns of ensemble_spectra.csv and ensemble_relaxation.csv, after xi and mcs
SPECTRA_COLUMNS = (
    "omega",
    "omega_rad_per_s",
    "G_storage_over_G_aff_mean",
    "G_storage_over_G_aff_std",
    "G_loss_over_G_aff_mean",
    "G_loss_over_G_aff_std",
    "nonaffinity_mean",
    "nonaffinity_std",
    "G_storage_Pa_mean",
    "G_storage_Pa_std",
)
RELAXATION_COLUMNS = (
    "tau",
    "tau_s",
    "relaxation_mean",
    "relaxation_std",
    "relaxation_kappa0_mean",
    "relaxation_kappa0_std",
    "ipr_mean",
    "ipr_std",
    "participation_mean",
    "participation_std",
)


def _append_block(cols: dict, xi, mcs, curve: dict, names) -> None:
    """One group's block of a long table: xi and mcs repeated, then the curve's columns ``names``
    (all of the length of the first)."""
    n = curve[names[0]].size
    for k, v in {"xi": np.full(n, xi), "mcs": np.full(n, mcs), **{k: curve[k] for k in names}}.items():
        cols.setdefault(k, []).append(v)


def write_aggregate_plan(plan: AggregatePlan, results, out_dir) -> list[Path]:
    """Write the tables and figures of the ensemble; returns the files written."""
    from ..outputs import figures as plotting

    out_dir = Path(out_dir)
    units = plan.units
    files = []
    cols: dict[str, list[Any]] = {
        k: []
        for k in (
            "xi",
            "mcs",
            "seed",
            "ok",
            "n_nodes",
            "n_top",
            "n_bottom",
            *FIT_NAMES,
            "floppy_force_fraction",
            "error_estimate",
            "seconds",
        )
    }
    for r in results:
        f = _plan_fits(r, plan) if r.ok else dict.fromkeys(FIT_NAMES, np.nan)
        row = {
            "xi": r.xi,
            "mcs": r.mcs,
            "seed": r.seed,
            "ok": int(r.ok),
            "n_nodes": r.n_nodes,
            "n_top": r.n_top,
            "n_bottom": r.n_bottom,
            **f,
            "floppy_force_fraction": r.floppy_force_fraction,
            "error_estimate": r.error_estimate,
            "seconds": r.seconds,
        }
        for k in cols:
            cols[k].append(row[k])
    files.append(out_dir / "ensemble_members.csv")
    atomic_write_text(
        files[-1],
        format_csv(
            cols,
            _header(plan, "members")
            + [
                "ok: 1 computed, 0 failed (see the member file's message); omega_star in 1/time, tau_m "
                "in time (simulation), *_rad_per_s and *_s experimental; tau_m from the common bins"
            ],
        ),
    )

    # column name -> one value (fit_cols) or one array per (xi, mcs) (spec_cols, relax_cols)
    fit_cols: dict[str, list[Any]] = {}
    spec_cols: dict[str, list[Any]] = {}
    relax_cols: dict[str, list[Any]] = {}
    curves = []
    for (xi, mcs), members in groups(results).items():
        ok = [r for r in members if r.ok]
        fits = {k: np.array([_plan_fits(r, plan)[k] for r in ok], float) for k in FIT_NAMES}
        row = {"xi": xi, "mcs": mcs, "n_members": len(ok), "n_failed": len(members) - len(ok)}
        for k in FIT_NAMES:
            m, s = _mean_std(fits[k]) if ok else (np.nan, np.nan)
            row[f"{k}_mean"], row[f"{k}_std"] = m, s
        row["n_omega_star_disagree"] = int(np.nansum(fits["omega_star_disagree"])) if ok else 0
        row["n_with_tau_m"] = int(np.isfinite(fits["tau_m"]).sum()) if ok else 0
        row["tau_m_of_mean_density"] = _tau_m_of_mean(ok) if ok else np.nan
        for k, v in row.items():
            fit_cols.setdefault(k, []).append(v)
        if not ok:
            continue
        curve = {**group_curves(ok, units), "n_failed": len(members) - len(ok)}
        curves.append(((xi, mcs), curve))
        _append_block(spec_cols, xi, mcs, curve, SPECTRA_COLUMNS)
        _append_block(relax_cols, xi, mcs, curve, RELAXATION_COLUMNS)
    files.append(out_dir / "ensemble_fits.csv")
    atomic_write_text(
        files[-1],
        format_csv(
            fit_cols,
            _header(plan, "fit numbers")
            + [
                "G0, Gamma0: G', Gamma at the lowest swept frequency; delta, omega_star: power-law fit of "
                "the rise (observables.fit_spectrum); tau_m: interior maximum of the relaxation-time density "
                "(observables.main_peak), NaN where a member's density has none (no interior peak)",
                "omega_star_rise: where G' = 1.5 G0 (verdicts.omega_at_rise); omega_star_disagree (mean: the "
                "share of members) and n_omega_star_disagree: the two w* differ by more than a factor 2",
                "G0_over_nu_omega_star = G0 [Pa] / (nu w* [rad/s]) = 3 pi G0 / (zeta w*) (simulation), free of "
                "E_f and nu; paper_*: the paper's 700 Pa / (nu 240 rad/s) at t = 4^6, 400 / (nu 90) at 4^9 "
                "(NaN at other t); E_f_for_paper_*_Pa: the E_f that reproduces the paper's plateau or w* "
                "(fit crossing); k_for_paper_G0_N_per_m = E_f 2a (one contact / one layer of a fibre)",
                "n_with_tau_m: members with an interior peak; tau_m_of_mean_density: main_peak of the group's "
                "mean density (NaN where none); n_floppy, n_floppy_kappa0: floppy modes (translations "
                "included) with bending and at kappa = 0 (NaN where not counted: kappa0 off; sparse members count "
                "them by inertia, spectral_density.count_floppy)",
            ],
        ),
    )
    if curves:
        cat = lambda d: {k: np.concatenate(v) for k, v in d.items()}  # noqa: E731
        files.append(out_dir / "ensemble_spectra.csv")
        atomic_write_text(
            files[-1],
            format_csv(
                cat(spec_cols),
                _header(plan, "spectra")
                + ["omega in 1/time (simulation), omega_rad_per_s experimental; G_storage_Pa = G' E_f"],
            ),
        )
        files.append(out_dir / "ensemble_relaxation.csv")
        atomic_write_text(
            files[-1],
            format_csv(
                cat(relax_cols),
                _header(plan, "relaxation times")
                + [
                    "tau: bin centre (simulation time), tau_s in s; relaxation: modes per decade of tau / 2N "
                    "(2N all modes, floppy included); kappa0: bending off (NaN if not computed); "
                    "ipr, participation: mean over the modes in the bin"
                ],
            ),
        )
        for name, fn in (
            ("ensemble_moduli.png", plotting.plot_ensemble_moduli),
            ("ensemble_nonaffinity.png", plotting.plot_ensemble_nonaffinity),
            ("ensemble_relaxation.png", plotting.plot_ensemble_relaxation),
            ("ensemble_ipr.png", plotting.plot_ensemble_ipr),
        ):
            files.append(out_dir / name)
            fn(files[-1], curves, units)
    return files


def _tau_m_of_mean(ok) -> float:
    """The fast interior peak of the mean relaxation-time density of ``ok`` (NaN where none)."""
    from ..observables.moduli import Histogram, main_peak

    edges = ok[0].tau_edges_e
    mean = np.nanmean(np.array([r.relaxation_b for r in ok], float), axis=0)
    t = main_peak(Histogram(edges, np.sqrt(edges[1:] * edges[:-1]), mean, ""))
    return float("nan") if t is None else t


def group_curves(ok, units) -> dict:
    """Mean and std over the members ``ok`` of every curve, with experimental-unit axes."""
    r0 = ok[0]
    G1 = np.array([r.G_storage_w / r.G_aff for r in ok])
    G2 = np.array([r.G_loss_w / r.G_aff for r in ok])
    Gam = np.array([r.nonaffinity_w for r in ok])
    GPa = np.array([r.G_storage_w for r in ok]) * units.modulus_unit
    rel = np.array([r.relaxation_b for r in ok])
    rel0 = np.array(
        [r.relaxation_kappa0_b if r.relaxation_kappa0_b is not None else np.full(rel.shape[1], np.nan) for r in ok]
    )
    ipr = np.array([r.ipr_b for r in ok])
    pr = np.array([r.participation_b for r in ok])
    edges = r0.tau_edges_e
    tau = np.sqrt(edges[1:] * edges[:-1])
    c = {
        "omega": r0.omega_w,
        "omega_rad_per_s": r0.omega_w / units.time_unit,
        "tau": tau,
        "tau_s": tau * units.time_unit,
        "n_members": len(ok),
    }
    for name, a in (
        ("G_storage_over_G_aff", G1),
        ("G_loss_over_G_aff", G2),
        ("nonaffinity", Gam),
        ("G_storage_Pa", GPa),
        ("relaxation", rel),
        ("relaxation_kappa0", rel0),
        ("ipr", ipr),
        ("participation", pr),
    ):
        c[f"{name}_mean"], c[f"{name}_std"] = _mean_std(a)
        c[f"{name}_members"] = a  # (n_members, n_points), for quantile bands in the figures
    return c
