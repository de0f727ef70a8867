"""Figure 3 of Rizzi, Auer, Head (arXiv:1512.06738): ageing of peptide gels for several xi.

G0 = G'(w -> 0)/G_aff, w*, Gamma0 and tau_m against the simulation time t (MCS) and against the
rescaled time t_xi = t exp(-(xi - xi0)) (xi0 = --xi0, default 5): median over seeds, error bars
16-84 % of the members (the CSV has mean, std and these quantiles).

    python workflows/fig3_ageing.py --quick    # 32 x 32, xi 5, 7.5, 10, t = 4^5..4^8, 4 seeds
    python workflows/fig3_ageing.py            # 256 x 256, t = 4^6..4^9, 25 seeds
    python workflows/fig3_ageing.py --size 128 --seeds 5 --mapping fibre --crosslink welded --bundle decoupled
                                               # the grid at 128 x 128 (docs/comparison.md 'At the paper's size')

The Monte Carlo kernel is ``--kernel``: rejection-free by default (folder suffix ``_rf``),
``--kernel metropolis`` for Metropolis (docs/comparison.md's quick run names it).

Also writes fig3_verdicts.csv: paired last/first-age ratios per xi, the t_xi collapse test, the Fig. 4 exponent.

Writes fig3_ageing.png and fig3_ageing.csv into --out (default workflows/out), in experimental
units (E_f = 1e9 Pa, a = 10 nm, nu = 1e-3 Pa s); G0 normalised by G_aff. The ensemble is shared
with fig4_plateau_vs_threshold.py (same grid, same folder: computed once, resumable).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import nonaffine as na

sys.path.insert(0, str(Path(__file__).parent))
import _common as C  # noqa: E402

GRIDS = {
    "smoke": dict(size=24, seeds=2, xi=(5.0, 10.0), times=(4**5, 4**7), n_omega=31),
    "quick": dict(size=32, seeds=4, xi=(5.0, 7.5, 10.0), times=(4**5, 4**6, 4**7, 4**8), n_omega=36),
    "full": dict(size=256, seeds=25, xi=(5.0, 7.5, 10.0, 12.5), times=C.PAPER_TIMES, n_omega=61),
}
QUANTITIES = (
    ("G0_over_G_aff", r"$G_0/G_\mathrm{aff}$"),
    ("omega_star_rad_per_s", r"$\omega^*$ (rad/s)"),
    ("Gamma0", r"$\Gamma_0$"),
    ("tau_m_s", r"$\tau_m$ (s)"),
)
TITLES = {
    "G0_over_G_aff": "plateau",
    "omega_star_rad_per_s": "threshold",
    "Gamma0": "non-affinity at the plateau",
    "tau_m_s": "fast peak",
}


def ageing_table(args):
    """Run (or reuse) the ageing ensemble; returns (fits columns with t_xi, member results)."""
    cfg, tag = C.sized(args, GRIDS[C.mode_of(args)])
    text = C.peptide_scene(cfg["size"], cfg["xi"], cfg["times"], cfg["seeds"], n_omega=cfg["n_omega"])
    scene, res = C.run(args, f"ageing_{C.mode_of(args)}{tag}", text)
    FIT_NAMES, groups, member_fits = na.analysis.FIT_NAMES, na.analysis.groups, na.analysis.member_fits

    cols = {k: [] for k in ("xi", "mcs", "t_xi", "n_members", "n_failed")}
    for name in FIT_NAMES:
        cols[f"{name}_mean"], cols[f"{name}_std"] = [], []
        for q in ("q16", "q50", "q84"):
            cols[f"{name}_{q}"] = []
    cols["n_with_tau_m"] = []
    for (xi, mcs), members in groups(res.results).items():
        ok = [r for r in members if r.ok]
        cols["xi"].append(xi)
        cols["mcs"].append(mcs)
        cols["t_xi"].append(mcs * np.exp(-(xi - args.xi0)))
        cols["n_members"].append(len(ok))
        cols["n_failed"].append(len(members) - len(ok))
        for name in FIT_NAMES:
            v = np.array([member_fits(r, C.UNITS)[name] for r in ok], float)
            v = v[np.isfinite(v)]
            cols[f"{name}_mean"].append(v.mean() if v.size else np.nan)
            cols[f"{name}_std"].append(v.std() if v.size else np.nan)
            for q, x in zip(("q16", "q50", "q84"), C.quantiles(v)):
                cols[f"{name}_{q}"].append(x)
        cols["n_with_tau_m"].append(int(np.isfinite([r.tau_m for r in ok]).sum()))
    return {k: np.asarray(v, float) for k, v in cols.items()}, res.results, cfg


def main(argv=None) -> int:
    p = C.parser(__doc__.splitlines()[0])
    p.add_argument("--xi0", type=float, default=5.0, help="reference anisotropy of t_xi (default 5)")
    args = p.parse_args(argv)
    cols, results, cfg = ageing_table(args)
    out = Path(args.out)
    print(_write_verdicts(out, results, cfg, args.xi0))
    csv = C.write_csv(
        out / "fig3_ageing.csv",
        cols,
        [
            C.units_line(),
            f"peptide gels, theta = 0.525, L = {cfg['size']}, rigid part, balanced drive; "
            f"t_xi = mcs exp(-(xi - {args.xi0:g})); mean, std and 16/50/84 % quantiles (q16, q50, q84) over "
            "successful members with a value",
            "G0_over_G_aff, Gamma0 at the lowest frequency; omega_star in 1/time (simulation) and "
            "rad/s; tau_m in simulation time and s: interior maximum of the relaxation-time density "
            "(observables.main_peak), over the n_with_tau_m members that have one; G0_Pa = G0 E_f (2D modulus over slab 2a)",
        ],
    )
    fig, ax = C.figure(4, 2, figsize=(9, 11))
    letters = iter("abcdefgh")
    for row, (name, label) in enumerate(QUANTITIES):
        for colm, xname in enumerate(("mcs", "t_xi")):
            a = ax[row, colm]
            for i, xi in enumerate(np.unique(cols["xi"])):
                sel = cols["xi"] == xi
                mid, err = C.asym_err({k: v[sel] for k, v in cols.items()}, name)
                n = cols["n_with_tau_m" if name == "tau_m_s" else "n_members"][sel]
                lab = rf"$\xi$ = {xi:g}" + (
                    f" (n = {int(n.min())}-{int(n.max())} per point)"
                    if n.min() != n.max()
                    else f" (n = {int(n.min())})"
                )
                a.errorbar(
                    cols[xname][sel],
                    mid,
                    err,
                    fmt="o-" if colm else "o--",
                    mfc=None if colm else "none",
                    ms=4,
                    capsize=2,
                    color=f"C{i}",
                    label=lab,
                )
            empty = not np.isfinite(cols[f"{name}_q50"]).any()
            if empty:  # e.g. tau_m where no member's density has an interior peak
                a.text(
                    0.5,
                    0.5,
                    "no member has a value" + (": no interior peak" if name == "tau_m_s" else ""),
                    transform=a.transAxes,
                    ha="center",
                    fontsize=8,
                )
            a.set(
                xscale="log",
                yscale="log" if name != "Gamma0" and not empty else "linear",
                ylabel=label,
                xlabel=r"$t$ (MCS)" if colm == 0 else rf"$t_\xi = t\, e^{{-(\xi - {args.xi0:g})}}$",
            )
            C.panel(a, next(letters), f"{TITLES[name]} against {'t' if colm == 0 else 'the rescaled time'}")
            if not empty:
                a.legend(frameon=False, fontsize=7)
    fig.suptitle(
        "median over members; error bars: 16-84 % of members; tau_m only where a member's density has an interior peak",
        fontsize=9,
    )
    png = C.save(fig, out / "fig3_ageing.png")
    print(csv)
    print(png)
    return 0


def collapse_test(results, name: str, xi0: float) -> list:
    """Does ln(name) of the (xi, t) means fall on one curve of ln t_xi, and not of ln t?

    Per point the mean of ln(value) over its members and its standard error; three least-squares
    models weighted by 1/se^2: a common quadratic in ln t (the curves coincide unrescaled), a
    common quadratic in ln t_xi (the paper's collapse), and a line in ln t per xi (the noise
    reference). Returns rows (model, chi2, dof, p). The collapse is reproduced when the t_xi model
    fits (p > 0.05) and the unrescaled one does not (p < 0.05); when both fit, the data cannot
    tell them apart (too little ageing or too much scatter)."""
    from scipy import stats

    groups, member_fits = na.analysis.groups, na.analysis.member_fits

    X, T, Y, S = [], [], [], []
    for (xi, mcs), members in groups(results).items():
        v = np.array([member_fits(r, C.UNITS)[name] for r in members if r.ok], float)
        v = np.log(v[np.isfinite(v) & (v > 0)])
        if v.size >= 3:
            X.append(xi), T.append(mcs), Y.append(v.mean()), S.append(v.std(ddof=1) / np.sqrt(v.size))
    X, T, Y, S = (np.asarray(a, float) for a in (X, T, Y, S))
    keep = np.isfinite(S) & (S > 0)  # a point whose members all agree has no error to weigh by
    X, T, Y, S = X[keep], T[keep], Y[keep], S[keep]
    rows = []
    if Y.size < 5:
        return rows
    lt, lx = np.log(T), np.log(T) - (X - xi0)

    def chi2(A):
        Aw, yw = A / S[:, None], Y / S
        coef, *_ = np.linalg.lstsq(Aw, yw, rcond=None)
        c2 = float(((Aw @ coef - yw) ** 2).sum())
        dof = Y.size - A.shape[1]
        return c2, dof, float(stats.chi2.sf(c2, dof)) if dof > 0 else float("nan")

    rows.append(("one curve of ln t (no rescaling)", *chi2(np.c_[np.ones_like(lt), lt, lt**2])))
    rows.append(("one curve of ln t_xi (collapse)", *chi2(np.c_[np.ones_like(lx), lx, lx**2])))
    xs = np.unique(X)
    A = np.hstack([np.c_[(X == x).astype(float), (X == x) * lt] for x in xs])
    rows.append(("a line in ln t per xi (reference)", *chi2(A)))
    return rows


def _write_verdicts(out, results, cfg, xi0):
    """fig3_verdicts.csv: per xi the paired ratio last age / first age of G0/G_aff, w*, Gamma0 and
    tau_m (verdicts.softening_verdict: "softens" = the 95 % interval below 1, "stiffens" above;
    for Gamma0 the paper's claim is a rise, i.e. "stiffens" in that column's wording), and the
    collapse test of G0/G_aff, w* and Gamma0."""
    groups, member_fits, softening_verdict = na.analysis.groups, na.analysis.member_fits, na.analysis.softening_verdict

    lines = [
        f"# issue 13 verdicts on the ageing grid, L = {cfg['size']}, xi0 = {xi0:g}",
        "kind,quantity,xi_or_model,value,low,high,n_or_dof,p,detail",
    ]
    g = groups(results)
    ages = sorted({m for (_, m) in g})
    by = {(r.xi, r.seed, r.mcs): r for r in results if r.ok}
    for xi in sorted({x for (x, _) in g}):
        seeds = sorted({r.seed for r in results if r.xi == xi})
        for key in ("G0_over_G_aff", "omega_star", "Gamma0", "tau_m"):

            def val(s, t):
                r = by.get((xi, s, t))
                return np.nan if r is None else member_fits(r, C.UNITS)[key]

            # the interval also below the criterion's 10 seeds (from 3), labelled as such, never a verdict
            sv = softening_verdict([val(s, ages[0]) for s in seeds], [val(s, ages[-1]) for s in seeds], min_seeds=3)
            word = (
                sv.verdict
                if sv.n >= 10
                else f"no verdict: {sv.n} paired seeds < 10 (interval indicative: {sv.verdict})"
            )
            lines.append(
                f"ratio {ages[-1]}/{ages[0]},{key},{xi:g},{sv.ratio:.5g},{sv.low:.5g},{sv.high:.5g},"
                f"{sv.n},,{word} (paired seeds; 95 % t interval of the mean log ratio)"
            )
    for key in ("G0_over_G_aff", "omega_star", "Gamma0"):
        for model, c2, dof, p in collapse_test(results, key, xi0):
            lines.append(f"collapse,{key},{model},{c2:.5g},,,{dof},{p:.4g},chi2 of the (xi, t) means of ln {key}")
    ok = [r for r in results if r.ok and r.G0 > 0 and np.isfinite(r.omega_star) and r.omega_star > 0]
    if (
        len(ok) >= 4 and np.ptp([r.omega_star for r in ok]) > 0
    ):  # Fig. 4: ln(G0/G_aff) against ln w* over the members, OLS slope and its 95 % t interval
        from scipy import stats

        fit = stats.linregress(np.log([r.omega_star for r in ok]), np.log([r.G0 / r.G_aff for r in ok]))
        half = float(stats.t.ppf(0.975, len(ok) - 2)) * fit.stderr
        lines.append(
            f"exponent,G0_over_G_aff vs omega_star,members,{fit.slope:.5g},{fit.slope - half:.5g},"
            f"{fit.slope + half:.5g},{len(ok)},{fit.pvalue:.4g},OLS slope of ln G0/G_aff on ln w* over "
            "members (95 % t interval; members of one seed are not independent across ages); paper 2/3"
        )
    path = Path(out) / "fig3_verdicts.csv"
    na.files.atomic_write_text(path, "\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    sys.exit(main())
