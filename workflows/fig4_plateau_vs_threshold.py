"""Figure 4 of Rizzi, Auer, Head (arXiv:1512.06738): G0 against w* for several xi, with the
fitted exponent (the paper finds G0 ~ (w*)^(2/3), independent of xi).

    python workflows/fig4_plateau_vs_threshold.py --quick    # the fig3 --quick grid (shared; the same
                                                             # --kernel as fig3's run finds its folder)
    python workflows/fig4_plateau_vs_threshold.py            # 256 x 256, 25 seeds (not run here)

The exponent is the least-squares slope of ln G0 against ln w*: over the (xi, t) means (as
the paper's figure) and over all members. Writes fig4_plateau_vs_threshold.png and
fig4_plateau_vs_threshold.csv (+ fig4_fit.csv) into --out, in experimental units, G0 / G_aff.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import _common as C  # noqa: E402
from fig3_ageing import ageing_table  # noqa: E402


def _span(n) -> str:
    lo, hi = int(np.min(n)), int(np.max(n))
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def main(argv=None) -> int:
    p = C.parser(__doc__.splitlines()[0])
    p.add_argument("--xi0", type=float, default=5.0, help="reference anisotropy of t_xi, as in fig3 (default 5)")
    args = p.parse_args(argv)
    cols, results, cfg = ageing_table(args)
    ok = [r for r in results if r.ok and np.isfinite(r.omega_star) and r.G0 > 0]
    w_m = np.array([r.omega_star for r in ok]) / C.UNITS.time_unit
    g_m = np.array([r.G0 / r.G_aff for r in ok])
    slope_groups, a_groups = C.loglog_slope(cols["omega_star_rad_per_s_mean"], cols["G0_over_G_aff_mean"])
    slope_members, a_members = C.loglog_slope(w_m, g_m)
    out = Path(args.out)
    head = [
        C.units_line(),
        f"peptide gels, theta = 0.525, L = {cfg['size']}, rigid part, balanced drive",
        f"fit G0/G_aff = A (w*)^b: over (xi, t) means b = {slope_groups:.3f}; over members "
        f"b = {slope_members:.3f} ({len(ok)} members); the paper: b = 2/3",
    ]
    csv = C.write_csv(
        out / "fig4_plateau_vs_threshold.csv",
        {
            "xi": cols["xi"],
            "mcs": cols["mcs"],
            "n_members": cols["n_members"],
            "omega_star_rad_per_s_mean": cols["omega_star_rad_per_s_mean"],
            "omega_star_rad_per_s_std": cols["omega_star_rad_per_s_std"],
            "G0_over_G_aff_mean": cols["G0_over_G_aff_mean"],
            "G0_over_G_aff_std": cols["G0_over_G_aff_std"],
        },
        head,
    )
    C.write_csv(
        out / "fig4_fit.csv",
        {
            "exponent_groups": [slope_groups],
            "log_prefactor_groups": [a_groups],
            "exponent_members": [slope_members],
            "log_prefactor_members": [a_members],
            "n_members": [len(ok)],
            "n_groups": [np.isfinite(cols["G0_over_G_aff_mean"]).sum()],
        },
        head + ["ln(G0/G_aff) = log_prefactor + exponent ln(w* / (rad/s))"],
    )
    fig, ax = C.figure(1, 1, figsize=(5.6, 4.4))
    for i, xi in enumerate(np.unique(cols["xi"])):
        sel = cols["xi"] == xi
        part = {k: v[sel] for k, v in cols.items()}
        xm, xe = C.asym_err(part, "omega_star_rad_per_s")
        ym, ye = C.asym_err(part, "G0_over_G_aff")
        ax.errorbar(
            xm,
            ym,
            xerr=xe,
            yerr=ye,
            fmt="o",
            ms=5,
            capsize=2,
            color=f"C{i}",
            label=rf"$\xi$ = {xi:g} (n = {_span(part['n_members'])} per point)",
        )
        mem = np.array([r.xi == xi for r in ok])
        if mem.any():
            ax.plot(w_m[mem], g_m[mem], ".", color=f"C{i}", alpha=0.3, ms=4)
    if np.isfinite(slope_groups):
        ws = np.logspace(np.log10(np.nanmin(w_m)), np.log10(np.nanmax(w_m)), 20)
        ax.plot(
            ws,
            np.exp(a_groups) * ws**slope_groups,
            "k-",
            lw=1,
            label=f"fit to the group means: exponent {slope_groups:.2f}",
        )
        ax.plot(
            ws,
            np.exp(a_groups) * ws[0] ** (slope_groups - 2 / 3) * ws ** (2 / 3),
            "k:",
            lw=1,
            label="exponent 2/3 (paper)",
        )
    ax.set(
        xscale="log",
        yscale="log",
        xlabel=r"$\omega^*$ (rad/s)",
        ylabel=r"$G_0/G_\mathrm{aff}$",
        title="plateau against threshold\n" r"(circles: median per ($\xi$, $t$), bars 16-84 %; dots: members)",
    )
    ax.legend(frameon=False, fontsize=7)
    png = C.save(fig, out / "fig4_plateau_vs_threshold.png")
    print(csv)
    print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
