"""Figure 2 of Rizzi, Auer, Head (arXiv:1512.06738): spectra of peptide gels at two ages.

(a) G'/G_aff and G''/G_aff against w (rad/s) at t = 4^6 and 4^9 MCS (xi = 10, theta = 0.525), with
the uniform-strip control (a perfect triangular strip of the same height: G* = mu x coth x);
(b) Gamma(w); (c) the relaxation-time distribution with and without bending (kappa = 0);
(d) localisation against tau (IPR, and PR = 1/(N IPR), high for delocalised modes).
Figures: the median over the seeds and the 16-84 % quantile band of the members (the CSVs keep mean and std).

    python workflows/fig2_spectra.py --quick      # 40 x 40, 6 seeds (about a minute here)
    python workflows/fig2_spectra.py              # the paper's 256 x 256, 25 seeds
    python workflows/fig2_spectra.py --seeds 25 --mapping fibre --crosslink welded --bundle decoupled
                                                  # 256 x 256, 25 seeds: docs/comparison.md 'At the paper's size'

The Monte Carlo kernel is ``--kernel``: rejection-free by default (folder suffix ``_rf``),
``--kernel metropolis`` for Metropolis (docs/comparison.md's quick run names it; its members
were grown with it).

Writes into --out (default workflows/out): fig2_spectra.png, fig2_slopes.png (local exponent of
G', gels beside the uniform strip) and the CSVs behind them,
fig2_spectra.csv, fig2_relaxation.csv, fig2_strip_control.csv, fig2_summary.csv, in
experimental units (E_f = 1e9 Pa, a = 10 nm, nu = 1e-3 Pa s) and normalised by G_aff.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import nonaffine as na

sys.path.insert(0, str(Path(__file__).parent))
import _common as C  # noqa: E402

SIZES = {
    "smoke": dict(size=24, seeds=3, n_omega=31),
    "quick": dict(size=40, seeds=6, n_omega=41),
    "full": dict(size=256, seeds=25, n_omega=61),
}
TIMES = (4**6, 4**9)
XI = 10.0


def main(argv=None) -> int:
    args = C.parser(__doc__.splitlines()[0]).parse_args(argv)
    cfg, tag = C.sized(args, SIZES[C.mode_of(args)])
    text = C.peptide_scene(cfg["size"], [XI], TIMES, cfg["seeds"], kappa0=True, n_omega=cfg["n_omega"])
    scene, res = C.run(args, f"fig2_{C.mode_of(args)}{tag}", text)
    curves = C.curves_by_group(res.results)
    if not curves:
        print("fig2: no member succeeded", file=sys.stderr)
        return 1
    out = Path(args.out)
    omega = next(iter(curves.values()))["omega"]
    L = cfg["size"]
    strip = C.uniform_strip_control(8, L, omega)
    files = [
        _write_csvs(out, curves, strip, res.results, L),
        _plot(out / "fig2_spectra.png", curves, strip),
        _plot_slopes(out / "fig2_slopes.png", curves, strip),
        _write_verdicts(out, res.results, scene, L),
    ]
    for f in files:
        print(f)
    return 0


def _nanmean(v) -> float:
    v = np.asarray(v, float)
    return float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else float("nan")


def _summary_rows(curves, results):
    rows = {
        k: []
        for k in (
            "xi",
            "mcs",
            "n_members",
            "n_failed",
            "G0_over_G_aff",
            "G0_over_G_aff_std",
            "omega_star_rad_per_s",
            "delta",
            "Gamma0",
            "tau_m_s",
            "n_with_tau_m",
            "slow_fraction",
            "slow_fraction_kappa0",
            "fast_fraction",
            "fast_fraction_kappa0",
            "participation_slow",
            "participation_fast",
        )
    }
    for (xi, mcs), c in curves.items():
        ok = [r for r in results if r.ok and (r.xi, r.mcs) == (xi, mcs)]
        n_all = sum(1 for r in results if (r.xi, r.mcs) == (xi, mcs))
        tau = c["tau"]
        dlog = np.diff(np.log10(ok[0].tau_edges_e))
        slow, fast = tau > C.TAU_SPLIT, tau <= C.TAU_SPLIT
        frac = lambda h, sel: float(np.nansum(h[sel] * dlog[sel]))  # noqa: E731
        pr = c["participation_mean"]
        cnt = np.array([r.relaxation_b for r in ok]).mean(axis=0) * dlog
        wmean = lambda sel: float(  # noqa: E731
            np.nansum(pr[sel] * cnt[sel]) / max(np.nansum(cnt[sel] * np.isfinite(pr[sel])), 1e-300)
        )
        vals = {
            "xi": xi,
            "mcs": mcs,
            "n_members": len(ok),
            "n_failed": n_all - len(ok),
            "G0_over_G_aff": np.mean([r.G0 / r.G_aff for r in ok]),
            "G0_over_G_aff_std": np.std([r.G0 / r.G_aff for r in ok]),
            "omega_star_rad_per_s": np.nanmean([r.omega_star for r in ok]) / C.UNITS.time_unit,
            "delta": np.nanmean([r.delta for r in ok]),
            "Gamma0": np.mean([r.Gamma0 for r in ok]),
            "tau_m_s": _nanmean([r.tau_m for r in ok]) * C.UNITS.time_unit,
            "n_with_tau_m": int(np.isfinite([r.tau_m for r in ok]).sum()),
            "slow_fraction": frac(c["relaxation_mean"], slow),
            "slow_fraction_kappa0": frac(c["relaxation_kappa0_mean"], slow),
            "fast_fraction": frac(c["relaxation_mean"], fast),
            "fast_fraction_kappa0": frac(c["relaxation_kappa0_mean"], fast),
            "participation_slow": wmean(slow),
            "participation_fast": wmean(fast),
        }
        for k in rows:
            rows[k].append(vals[k])
    return rows


def _write_csvs(out, curves, strip, results, L):
    head = [
        C.units_line(),
        "moduli normalised by each member's G_aff; error columns: std over seeds",
        f"peptide gel: theta = 0.525, xi = {XI:g}, L = {L}, rigid part, balanced drive",
    ]
    cols = {
        k: []
        for k in (
            "xi",
            "mcs",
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
    }
    rel = {
        k: []
        for k in (
            "xi",
            "mcs",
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
    }
    for (xi, mcs), c in curves.items():
        for d, n in ((cols, c["omega"].size), (rel, c["tau"].size)):
            d["xi"].append(np.full(n, xi))
            d["mcs"].append(np.full(n, mcs))
            for k in d:
                if k not in ("xi", "mcs"):
                    d[k].append(c[k])
    cat = lambda d: {k: np.concatenate(v) for k, v in d.items()}  # noqa: E731
    C.write_csv(
        out / "fig2_spectra.csv",
        cat(cols),
        head + ["omega in 1/time (simulation, zeta/k) and rad/s; G_storage_Pa = G' E_f"],
    )
    C.write_csv(
        out / "fig2_relaxation.csv",
        cat(rel),
        head
        + [
            "tau: bin centre (simulation), tau_s in s; relaxation: modes per decade / 2N, kappa0 with "
            "bending off; ipr = sum |h_i|^4 (1: one node), participation = 1/(N ipr) (high: delocalised)"
        ],
    )
    C.write_csv(
        out / "fig2_strip_control.csv",
        {
            "omega": strip["omega"],
            "omega_rad_per_s": strip["omega"] / C.UNITS.time_unit,
            **{
                k: strip[k]
                for k in (
                    "G_storage_over_G_aff",
                    "G_loss_over_G_aff",
                    "continuum_G_storage_over_G_aff",
                    "continuum_G_loss_over_G_aff",
                )
            },
        },
        [
            C.units_line(),
            f"uniform control: perfect triangular strip 8 x {L} (uniform in x), k = 1, no bending, "
            f"no disorder, same boundary drive; height h = {strip['height']:.4g}",
            "continuum: G* = mu x coth x, x = (h/2) sqrt(i w zeta (2/sqrt 3) / mu), mu = G_aff",
        ],
    )
    return C.write_csv(
        out / "fig2_summary.csv",
        _summary_rows(curves, results),
        head
        + [
            f"slow: tau > {C.TAU_SPLIT:g} (simulation) = {C.TAU_SPLIT * C.UNITS.time_unit:.3g} s; fractions "
            "of all 2N modes; participation_*: mode-weighted mean PR in the slow / fast range",
            "omega_star, delta: mean over members of fit_spectrum; tau_m: interior maximum of the density "
            "(observables.main_peak, common bins), mean over the n_with_tau_m members that have one "
            "(NaN: no member has an interior peak)",
        ],
    )


def _binned_taus(r, kappa0=False):
    """Pseudo relaxation times of one member from its stored histogram (:func:`_common.binned_taus`)."""
    return C.binned_taus(r.tau_edges_e, r.relaxation_kappa0_b if kappa0 else r.relaxation_b, r.n_dof)


def verdict_rows(results, scene):
    """The issue-13 verdicts (na.analysis: bimodal_verdict, softening_verdict, criteria fixed before the
    runs) on the members: bimodality pooled over the members of each age (and per member), softening
    paired by seed, G0 / (nu w*) both ways beside the paper's. Returns rows of (claim, age, holds, value, detail)."""
    groups, member_fits = na.analysis.groups, na.analysis.member_fits
    bimodal_verdict, softening_verdict = na.analysis.bimodal_verdict, na.analysis.softening_verdict

    rows = []
    g = groups(results)
    for (xi, mcs), members in g.items():
        ok = [r for r in members if r.ok]
        if not ok or ok[0].relaxation_kappa0_b is None:
            continue
        tau = np.concatenate([_binned_taus(r) for r in ok])
        tau0 = np.concatenate([_binned_taus(r, True) for r in ok])
        v = bimodal_verdict(tau, tau0, n_modes=int(sum(r.n_dof for r in ok)))
        each = [bimodal_verdict(_binned_taus(r), _binned_taus(r, True), n_modes=r.n_dof).holds for r in ok]
        rows.append(
            (
                "bimodal, slow peak gone at kappa = 0 (pooled)",
                mcs,
                int(v.holds),
                v.slow_weight,
                f"{v.reason}; significance {v.significance:.1f}; fast peak interior: {v.fast_interior}; "
                f"{len(ok)} members pooled; holds in {sum(each)} of {len(ok)} members alone",
            )
        )
        fits = [member_fits(r, C.UNITS, drag=scene.physics.drag, E_f_sim=scene.network.fibre_modulus) for r in ok]
        for key, what in (("G0_over_nu_omega_star", "fit crossing"), ("G0_over_nu_omega_star_rise", "G' = 1.5 G0")):
            v = np.array([f[key] for f in fits], float)
            v = v[np.isfinite(v) & (v > 0)]
            if v.size:
                gm, se = np.exp(np.log(v).mean()), np.log(v).std(ddof=1) / np.sqrt(v.size) if v.size > 1 else np.nan
                rows.append(
                    (
                        f"G0 / (nu w*), w* = {what}",
                        mcs,
                        -1,
                        float(gm),
                        f"geometric mean of {v.size} members, x/ {np.exp(1.96 * se):.3g} (95 %); median "
                        f"{np.median(v):.4g}; paper {fits[0]['paper_G0_over_nu_omega_star']:.4g}",
                    )
                )
        nd = int(np.nansum([f["omega_star_disagree"] for f in fits]))
        rows.append(("w* two ways differ > 2x", mcs, -1, nd, f"{nd} of {len(ok)} members"))
        for key in (
            "G0_over_G_aff",
            "G0_Pa",
            "omega_star_rad_per_s",
            "delta",
            "Gamma0",
            "E_f_for_paper_G0_Pa",
            "E_f_for_paper_omega_star_Pa",
        ):
            v = np.array([f[key] for f in fits], float)
            v = v[np.isfinite(v)]
            if v.size:
                q = np.percentile(v, [16, 50, 84])
                rows.append((key, mcs, -1, float(q[1]), f"median of {v.size}; 16-84 %: {q[0]:.4g} .. {q[2]:.4g}"))
    ages = sorted({m for (_, m) in g})
    if len(ages) >= 2:
        early, late = ages[0], ages[-1]
        seeds = sorted({r.seed for r in results})
        by = {(r.seed, r.mcs): r for r in results if r.ok}
        for key, lab in (("G_aff", "G0/G_aff"), ("one", "G0")):
            val = lambda s, t: (  # noqa: E731
                by[(s, t)].G0 / (by[(s, t)].G_aff if key == "G_aff" else 1.0) if (s, t) in by else np.nan
            )
            sv = softening_verdict([val(s, early) for s in seeds], [val(s, late) for s in seeds])
            rows.append(
                (
                    f"softens with age ({lab}({late}) / {lab}({early}))",
                    late,
                    int(sv.softens),
                    sv.ratio,
                    f"{sv.verdict}: ratio {sv.ratio:.3g}, 95 % interval [{sv.low:.3g}, {sv.high:.3g}], "
                    f"n = {sv.n} paired seeds",
                )
            )
    return rows


def _write_verdicts(out, results, scene, L):
    import csv
    import io

    buf = io.StringIO()
    buf.write(
        f"# issue 13 verdicts (src/nonaffine/observables/verdicts.py), peptide gels, xi = {XI:g}, L = {L}, "
        f"mapping: {scene.network.mapping_summary() or 'contact'}\n"
        "# holds: 1 yes, 0 no, -1 a number, not a claim; value: the slow weight, the ratio or the median\n"
    )
    w = csv.writer(buf)
    w.writerow(["claim", "mcs", "holds", "value", "detail"])
    for row in verdict_rows(results, scene):
        w.writerow([row[0], row[1], row[2], f"{row[3]:.6g}", row[4]])
    path = Path(out) / "fig2_verdicts.csv"
    na.files.atomic_write_text(path, buf.getvalue())
    for line in buf.getvalue().splitlines()[3:]:
        print(line, file=sys.stderr)
    return path


def _plot(path, curves, strip):
    band = na.figures.band

    fig, ax = C.figure(2, 2, figsize=(10, 8))
    (a, b), (c, d) = ax
    for i, ((xi, mcs), cv) in enumerate(curves.items()):
        nf = cv.get("n_failed", 0)
        col = f"C{i}"
        lab = f"{C.age_label(mcs)} (n = {cv['n_members']}" + (f" of {cv['n_members'] + nf})" if nf else ")")
        w = cv["omega_rad_per_s"]
        band(a, w, cv, "G_storage_over_G_aff", col, ms=3, label=f"$G'$, {lab}")
        band(a, w, cv, "G_loss_over_G_aff", col, fmt="s--", ms=3, mfc="none", fill=False, label="$G''$")
        band(b, w, cv, "nonaffinity", col, log=False, ms=3, label=lab)
        t = cv["tau_s"]
        band(c, t, cv, "relaxation", col, fmt="-", label=lab)
        if np.isfinite(cv["relaxation_kappa0_mean"]).any():
            band(c, t, cv, "relaxation_kappa0", col, fmt=":", lw=1.5, fill=False, label=rf"$\kappa = 0$, {lab}")
        band(d, t, cv, "ipr", col, ms=3, label=f"IPR, {lab}")
        band(d, t, cv, "participation", col, fmt="^--", ms=3, fill=False, label=r"PR $= 1/(N\,\mathrm{IPR})$")
    ws = strip["omega"] / C.UNITS.time_unit
    a.loglog(ws, strip["G_storage_over_G_aff"], "k-", lw=1, label="uniform strip $G'$ (control)")
    a.loglog(ws, strip["continuum_G_storage_over_G_aff"], "k:", lw=1, label=r"$\mu\, x \coth x$")
    a.axhline(1.0, color="grey", lw=0.6, label=r"$G_\mathrm{aff}$")
    a.set(xscale="log", yscale="log", xlabel=r"$\omega$ (rad/s)", ylabel=r"$G/G_\mathrm{aff}$")
    C.panel(a, "a", r"storage and loss moduli ($\xi$ = %g)" % XI)
    b.set(xscale="log", ylim=(0, 1.02), xlabel=r"$\omega$ (rad/s)", ylabel=r"non-affinity $\Gamma$")
    C.panel(b, "b", "non-affinity")
    c.set(
        xscale="log",
        yscale="log",
        xlabel=r"relaxation time $\tau$ (s)",
        ylabel=r"$P(\log_{10}\tau)$: modes per decade / $2N$",
    )
    C.panel(c, "c", r"relaxation-time density (dotted: bending off, $\kappa = 0$)")
    d.set(xscale="log", yscale="log", xlabel=r"relaxation time $\tau$ (s)", ylabel="IPR, PR")
    C.panel(d, "d", "localisation of modes")
    for x in (a, b, c, d):
        x.legend(frameon=False, fontsize=6)
    fig.suptitle("peptide gels, median over seeds; bands: 16-84 % of members", fontsize=9)
    return C.save(fig, path)


def local_slope(w, G):
    """d ln G / d ln w at the midpoints of the sweep: (w_mid, slope)."""
    lw, lg = np.log(w), np.log(np.maximum(G, 1e-300))
    return np.sqrt(w[1:] * w[:-1]), np.diff(lg) / np.diff(lw)


def _plot_slopes(path, curves, strip):
    """The control beside the gels: local exponent of G' for the peptide ensembles (mean curve)
    and for the uniform strip, which shows 1/2 at intermediate w without any disorder."""
    fig, ax = C.figure(1, 1, figsize=(5.6, 4.2))
    for i, ((xi, mcs), cv) in enumerate(curves.items()):
        wm, sl = local_slope(cv["omega_rad_per_s"], cv["G_storage_over_G_aff_mean"])
        ax.semilogx(
            wm,
            sl,
            "o-",
            ms=3,
            color=f"C{i}",
            label=f"peptide gel, {C.age_label(mcs)} (mean curve, n = {cv['n_members']})",
        )
    wm, sl = local_slope(strip["omega"] / C.UNITS.time_unit, strip["G_storage_over_G_aff"])
    ax.semilogx(wm, sl, "k-", label="uniform strip (no disorder)")
    wm, sl = local_slope(strip["omega"] / C.UNITS.time_unit, strip["continuum_G_storage_over_G_aff"])
    ax.semilogx(wm, sl, "k:", label=r"$\mu\, x \coth x$ (continuum)")
    ax.axhline(0.5, color="grey", lw=0.6)
    ax.set(
        xlabel=r"$\omega$ (rad/s)",
        ylabel=r"$d \ln G' / d \ln \omega$",
        ylim=(-0.1, 1.2),
        title=r"local exponent of $G'$ (grey: 1/2)",
    )
    ax.legend(frameon=False, fontsize=7)
    return C.save(fig, path)


if __name__ == "__main__":
    sys.exit(main())
