"""Bulk rheology of diluted triangular lattices: the exponent Delta of G* ~ (i w)^Delta near the
rigidity threshold, and the static modulus G(0) against p and kappa.

Both in the affine-solvent protocol (docs/bulk.md) on fully periodic diluted triangular lattices
L x L (spacing 1, mu = 1, zeta = 1: simulation units, no experimental units).

1. Delta (Yucht, Sheinman and Broedersz, Soft Matter 2013: Delta = 0.41; effective-medium
   theory 1/2). Central forces (kappa = 0) at p = 0.66. For G* ~ (i w)^Delta the phase angle is
   Delta pi / 2, so each member's Delta is the mean of (2 / pi) arg G*(w) over its scaling
   window, the frequencies where 3 G(0) < |G*| < G_A / 3 (between the static plateau and the
   affine limit; and the narrower 5 G(0) < |G*| < G_A / 5, empty unless G(0) < G_A / 25); its
   slope d ln|G*| / d ln w over the same window is reported beside it.
   Members without a static modulus (G(0) <= 1e-8 G_A: the finite lattice is not rigid,
   G'' ~ w at low w) have no lower plateau and are counted, not used; so are members whose
   estimated error of G* exceeds 5e-3 of |G*| (near the threshold the sparse u* = H^+ Xi can
   stall: bulk.py's pseudo-inverse correction, reported, not hidden). Per size: mean and
   standard error over the members used, and the largest solver bound (2/pi) max_error on a
   member's phase.
2. G(0) / mu against p for kappa = 0, 1e-4, (1e-3,) 1e-2 (Broedersz, Mao, Lubensky and
   MacKintosh, Nat. Phys. 2011: stretching-dominated G ~ mu above the central-force threshold
   p_cf ~ 0.651, bending-dominated G ~ kappa between the bending threshold p_b ~ 0.445 and
   p_cf, a critical crossover near p_cf), by the relaxed-energy route (na.static_modulus).

    python workflows/bulk_rheology.py --quick --out OUT   # L = 32, 64 (4 seeds); G(0) at L = 32
    python workflows/bulk_rheology.py --out OUT           # L = 32, 64, 128, 256 (8, 8, 8, 4 seeds) at
                                                          # p = 0.66, and p = 0.65 (L = 128, 256), 0.67; G(0) at L = 64

Writes OUT/bulk_delta.csv (one row per member), OUT/bulk_delta_summary.csv (per size),
OUT/bulk_static.csv (one row per lattice), OUT/bulk_static_summary.csv (median and 16-84 %
per p and kappa) and the figures OUT/bulk_delta.png, OUT/bulk_static.png; prints the summaries.
Every member is cached in OUT/cache/ (JSON) when it is done, so an interrupted run resumes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import nonaffine as na

atomic_write_text, format_csv = na.files.atomic_write_text, na.files.format_csv

# mode: (Delta sizes, seeds per size), (G(0) size, seeds, p values, kappa values)
P_GRID = (0.45, 0.5, 0.55, 0.6, 0.62, 0.64, 0.66, 0.68, 0.7, 0.75, 0.8, 0.9, 1.0)
P = 0.66
MODES = {  # (Delta groups (L, p, seeds), G(0): (L, seeds, p values, kappa values))
    "smoke": (((16, P, 2),), (12, 1, (0.7, 0.9), (0.0, 1e-2))),
    "quick": (((32, P, 4), (64, P, 4)), (32, 2, (0.5, 0.6, 0.64, 0.66, 0.7, 0.8, 0.9, 1.0), (0.0, 1e-4, 1e-2))),
    "full": (
        ((32, P, 8), (64, P, 8), (128, P, 8), (256, P, 4), (128, 0.65, 8), (256, 0.65, 8), (128, 0.67, 8)),
        (64, 4, P_GRID, (0.0, 1e-4, 1e-3, 1e-2)),
    ),
}
MARGINS = {"": 3.0, "_narrow": 5.0}  # Delta windows: margin G(0) < |G*| < G_A / margin
OMEGA = np.logspace(-9, 2, 45)
RIGID = 1e-8  # G(0) / G_A below this: not rigid (no static plateau)
RESOLVED = 5e-3  # a member's estimated error of G* (max over w, relative to |G*|) above this: not used
YUCHT, EMT = 0.41, 0.5
P_CF, P_B = 0.651, 0.445  # Broedersz et al. 2011, the central-force and bending thresholds


def _cached(out: Path, key: str, compute):
    """The member ``key`` from OUT/cache/key.json, or computed and stored there."""
    path = out / "cache" / f"{key}.json"
    if path.exists():
        return json.loads(path.read_text())
    row = compute()
    path.parent.mkdir(exist_ok=True)
    atomic_write_text(path, json.dumps(row))
    return row


def delta_member(L: int, p: float, seed: int) -> dict:
    """One lattice's bulk spectrum (cached as G'/G_A and G''/G_A; Delta is estimated from them)."""
    t0 = time.perf_counter()
    net = na.generate.triangular(L, L, p, kappa=0.0, seed=seed, periodic=True, prune=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        s = na.spectra(net, OMEGA, protocol="affine-solvent", solver="auto", rtol=1e-6)
    return dict(
        L=L,
        p=p,
        seed=seed,
        n_nodes=net.n_nodes,
        G_static_over_G_A=s.G_static / s.G_aff,
        max_error=float(s.error_w.max()),
        solver=s.info.solver,
        seconds=time.perf_counter() - t0,
        G_storage_over_G_A=(s.G_storage_w / s.G_aff).tolist(),
        G_loss_over_G_A=(s.G_loss_w / s.G_aff).tolist(),
    )


def delta_estimates(row: dict, margin: float) -> dict:
    """Delta of one member over its window margin G(0) < |G*| < G_A / margin: the mean phase
    (2/pi) arg G* and the mean slope d ln|G*| / d ln w (NaN unless rigid, >= 2 points)."""
    G = np.asarray(row["G_storage_over_G_A"]) + 1j * np.asarray(row["G_loss_over_G_A"])
    g0 = row["G_static_over_G_A"]
    rigid = g0 > RIGID
    resolved = row["max_error"] <= RESOLVED
    win = (np.abs(G) > margin * g0) & (np.abs(G) < 1 / margin) if rigid and resolved else np.zeros(G.size, bool)
    phase = 2 * np.angle(G) / np.pi
    slope = np.gradient(np.log(np.abs(G)), np.log(OMEGA))
    ok = win.sum() >= 2
    nan = float("nan")
    # an error e of G' and G'' relative to |G*| turns arg G* by at most about e: the phase's bound
    return dict(
        rigid=float(rigid),
        resolved=float(resolved),
        phase_bound=2 * row["max_error"] / np.pi,
        n_window=float(win.sum()),
        delta_phase=float(phase[win].mean()) if ok else nan,
        delta_slope=float(slope[win].mean()) if ok else nan,
    )


def static_member(L: int, p: float, kappa: float, seed: int) -> dict:
    net = na.generate.triangular(L, L, p, kappa=kappa, seed=seed, periodic=True, prune=True)
    st = na.static_modulus(net, solver="direct")
    return dict(
        L=L,
        p=p,
        kappa=kappa,
        seed=seed,
        n_nodes=net.n_nodes,
        G_static=st.G_static,
        G_static_error=st.error_abs,
        G_A=st.G_A,
    )


def delta_summary(cols) -> dict:
    """Per (L, p): members, rigid members, and mean +- standard error of each estimate."""
    keys = sorted({(L, p) for L, p in zip(cols["L"], cols["p"])}, key=lambda k: (k[1] != P, k[1], k[0]))
    out = {k: [] for k in ("L", "p", "n_members", "n_rigid", "n_used", "phase_bound_max")}

    def se(v):
        return v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 else np.nan

    for L, p in keys:
        m = (cols["L"] == L) & (cols["p"] == p)
        out["L"].append(L)
        out["p"].append(p)
        out["n_members"].append(m.sum())
        out["n_rigid"].append(cols["rigid"][m].sum())
        used = m & (cols["rigid"] > 0) & (cols["resolved"] > 0)
        out["n_used"].append(used.sum())
        out["phase_bound_max"].append(cols["phase_bound"][used].max() if used.any() else np.nan)
        for name in ("delta_phase", "delta_slope", "delta_phase_narrow", "delta_slope_narrow"):
            v = cols[name][m]
            v = v[np.isfinite(v)]
            out.setdefault(f"{name}_mean", []).append(v.mean() if v.size else np.nan)
            out.setdefault(f"{name}_stderr", []).append(se(v))
            out.setdefault(f"{name}_n", []).append(v.size)
    return {k: np.array(v, float) for k, v in out.items()}


def static_summary(rows) -> dict:
    keys = sorted({(r["kappa"], r["p"]) for r in rows})
    out = {k: [] for k in ("kappa", "p", "n", "G_q16", "G_q50", "G_q84", "G_over_G_A_q50")}
    for kappa, p in keys:
        g = np.array([r["G_static"] for r in rows if r["kappa"] == kappa and r["p"] == p])
        ga = np.array([r["G_A"] for r in rows if r["kappa"] == kappa and r["p"] == p])
        q = np.percentile(g, [16, 50, 84])
        out["kappa"].append(kappa)
        out["p"].append(p)
        out["n"].append(g.size)
        for name, v in zip(("G_q16", "G_q50", "G_q84"), q):
            out[name].append(v)
        out["G_over_G_A_q50"].append(float(np.median(g / ga)))
    return {k: np.array(v, float) for k, v in out.items()}


def _figure(nrows, ncols, **kw):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(nrows, ncols, constrained_layout=True, **kw)


def plot_delta(rows, summ, path: Path, mode: str) -> None:
    plt, fig, (a, c, b) = _figure(1, 3, figsize=(15, 4.2))
    main = [r for r in rows if r["p"] == P and r["G_static_over_G_A"] > RIGID]
    sizes = sorted({r["L"] for r in main})
    colours = dict(zip(sizes, ("C0", "C1", "C2", "C4", "C5")))
    for r in main:
        col = colours[r["L"]]
        a.loglog(OMEGA, r["G_storage_over_G_A"], "-", color=col, lw=0.8, alpha=0.7)
        a.loglog(OMEGA, r["G_loss_over_G_A"], "--", color=col, lw=0.8, alpha=0.7)
        G = np.asarray(r["G_storage_over_G_A"]) + 1j * np.asarray(r["G_loss_over_G_A"])
        c.semilogx(np.abs(G), 2 * np.angle(G) / np.pi, "-", color=col, lw=0.8, alpha=0.7)
    for L in sizes:
        a.plot([], [], "-", color=colours[L], label=f"L = {L}")
        c.plot([], [], "-", color=colours[L], label=f"L = {L}")
    a.plot([], [], "k-", label="G' / G_A")
    a.plot([], [], "k--", label="G'' / G_A")
    w = np.logspace(-5, -1, 5)
    a.loglog(w, 0.25 * (w / w[-1]) ** YUCHT, "k:", lw=1.5, label=f"w^{YUCHT} (Yucht et al.)")
    a.set_xlabel("omega zeta / mu")
    a.set_ylabel("modulus / G_A")
    a.set_ylim(1e-5, 2)
    a.set_title(f"(a) rigid members, p = {P}, kappa = 0, affine solvent", fontsize=9)
    a.legend(fontsize=7, loc="lower right")
    for v, ls, lab in ((YUCHT, "--", "Yucht et al. 0.41"), (EMT, ":", "effective medium 1/2")):
        c.axhline(v, color="k", ls=ls, lw=1, label=lab)
    for m, ls in ((3, "-"), (5, "--")):
        c.axvline(1 / m, color="0.5", ls=ls, lw=0.8)
    c.set_xlabel("|G*| / G_A")
    c.set_ylabel("phase (2/pi) arg G*")
    c.set_ylim(0, 1.05)
    c.set_title("(b) local phase against |G*|; windows end at G_A/3 (solid), G_A/5 (dashed)", fontsize=9)
    c.legend(fontsize=7, loc="upper right")
    m = (summ["p"] == P) & np.isfinite(summ["delta_phase_mean"])
    for name, fmt, dx, lab in (
        ("delta_phase", "o-", 1.0, "phase, 3 G(0) < |G*| < G_A/3"),
        ("delta_phase_narrow", "s-", 1.05, "phase, 5 G(0) < |G*| < G_A/5"),
        ("delta_slope", "^:", 0.95, "slope d ln|G*|/d ln w, 3 G(0)..G_A/3"),
    ):
        b.errorbar(
            summ["L"][m] * dx,
            summ[f"{name}_mean"][m],
            yerr=summ[f"{name}_stderr"][m],
            fmt=fmt,
            capsize=3,
            ms=4,
            mfc="none" if "slope" in name else None,
            label=lab,
        )
    others = (summ["p"] != P) & np.isfinite(summ["delta_phase_mean"])
    for L, p, d, e in zip(
        summ["L"][others], summ["p"][others], summ["delta_phase_mean"][others], summ["delta_phase_stderr"][others]
    ):
        b.errorbar([L * (1.1 if p > P else 0.9)], [d], yerr=[e], fmt="D", color="0.4", ms=4, capsize=3)
        b.annotate(f"p = {p:g}", (L * (1.1 if p > P else 0.9), d + e + 0.004), ha="center", fontsize=7)
    for L, n, k in zip(summ["L"][m], summ["n_used"][m], summ["n_members"][m]):
        b.annotate(f"{int(n)}/{int(k)}", (L, 0.29), ha="center", fontsize=7)
    b.axhline(YUCHT, color="C3", ls="--", label="Yucht et al. 2013: 0.41")
    b.axhline(EMT, color="k", ls=":", label="effective medium: 1/2")
    b.set_xscale("log")
    b.set_xticks(summ["L"][m])
    b.set_xticklabels([str(int(L)) for L in summ["L"][m]])
    b.minorticks_off()
    b.set_ylim(0.27, 0.56)
    b.set_xlabel("L (lattice L x L; members used / members)")
    b.set_ylabel("Delta (mean +- standard error)")
    b.set_title(f"(c) Delta at p = {P} against size ({mode} run); grey: p = 0.65, 0.67", fontsize=9)
    b.legend(fontsize=6.5, loc="upper right")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_static(summ, L: int, n_seeds: int, path: Path) -> None:
    plt, fig, (a, b) = _figure(1, 2, figsize=(10, 4))
    floor = 1e-9
    for i, kappa in enumerate(sorted(set(summ["kappa"]))):
        m = summ["kappa"] == kappa
        p = summ["p"][m]
        lo, mid, hi = (np.maximum(summ[k][m], floor) for k in ("G_q16", "G_q50", "G_q84"))
        lab = "kappa = 0 (central)" if kappa == 0 else f"kappa = {kappa:g} mu"
        a.semilogy(p, mid, "o-", color=f"C{i}", ms=3, label=lab)
        a.fill_between(p, lo, hi, color=f"C{i}", alpha=0.2)
        if kappa > 0:
            b.semilogy(p, mid / kappa, "o-", color=f"C{i}", ms=3, label=lab)
            b.fill_between(p, lo / kappa, hi / kappa, color=f"C{i}", alpha=0.2)
    for ax in (a, b):
        ax.axvline(P_CF, color="k", ls=":", lw=1)
        ax.axvline(P_B, color="k", ls="--", lw=1)
        ax.set_xlabel("bond probability p")
    a.text(P_CF + 0.005, 3e-8, "p_cf", fontsize=8)
    a.text(P_B + 0.005, 3e-8, "p_b", fontsize=8)
    a.text(0.8, 2e-3, "stretching-\ndominated\nG ~ mu", fontsize=8, ha="center")
    a.text(0.55, 2e-2, "bending-\ndominated\nG ~ kappa", fontsize=8, ha="center")
    a.set_ylim(floor / 2, 1)
    a.set_ylabel(f"G(0) / mu (median, 16-84 %; {floor:g} = floor)")
    a.set_title(f"(a) static modulus, periodic L = {L}, {n_seeds} seeds per point", fontsize=9)
    a.legend(fontsize=7, loc="lower right")
    b.set_ylabel("G(0) / kappa")
    b.set_title("(b) bending-dominated regime: G(0) / kappa collapses for p_b < p < p_cf", fontsize=9)
    b.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="L = 32, 64, 4 seeds; G(0) at L = 32 (minutes here)")
    g.add_argument("--smoke", action="store_true", help="L = 16, 2 seeds; two G(0) points (the test suite)")
    g.add_argument("--full", action="store_true", help="the default: L = 32, 64, 128; G(0) at L = 64")
    ap.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder (default: %(default)s)")
    ap.add_argument("--no-figures", action="store_true", help="CSV files only")
    args = ap.parse_args(argv)
    mode = "smoke" if args.smoke else "quick" if args.quick else "full"
    delta_groups, (L_s, n_s, p_grid, kappas) = MODES[mode]
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    command = f"command: python workflows/bulk_rheology.py --{mode}"

    rows = [
        _cached(out, f"delta_L{L}_p{p:g}_s{seed}", lambda L=L, p=p, seed=seed: delta_member(L, p, seed))
        for L, p, n in delta_groups
        for seed in range(1, n + 1)
    ]
    est = [
        {
            f"{k}{suffix}": v
            for suffix, margin in MARGINS.items()
            for k, v in delta_estimates(r, margin).items()
            if not (suffix and k in ("rigid", "resolved", "phase_bound"))
        }
        for r in rows
    ]
    scalar = ("L", "p", "seed", "n_nodes", "G_static_over_G_A", "max_error", "seconds")
    cols = {k: np.array([r[k] for r in rows], float) for k in scalar}
    cols.update({k: np.array([e[k] for e in est], float) for k in est[0]})
    comments = [
        "bulk (affine-solvent) protocol, diluted periodic triangular lattices L x L, "
        "kappa = 0, mu = 1, zeta = 1 (simulation units)",
        "delta_phase: mean (2/pi) arg G* over 3 G(0) < |G*| < G_A/3 (_narrow: 5 G(0) < |G*| < "
        "G_A/5); delta_slope: mean d ln|G*| / d ln w there; rigid = 0 (G(0) <= 1e-8 G_A): no "
        "static plateau, not used; resolved = 0 (max_error, the estimated error of G* relative "
        f"to |G*|, above {RESOLVED:g}): not used; phase_bound = (2/pi) max_error bounds the "
        "solver's part of delta_phase",
        command,
    ]
    atomic_write_text(out / "bulk_delta.csv", format_csv(cols, comments))
    summ = delta_summary(cols)
    atomic_write_text(
        out / "bulk_delta_summary.csv",
        format_csv(
            summ,
            comments
            + [
                "per (L, p): mean and standard error (std / sqrt(n)) over the members used (rigid and "
                "resolved); phase_bound_max: the largest solver bound on delta_phase among them",
                f"Yucht, Sheinman and Broedersz 2013: Delta = {YUCHT}; effective medium: {EMT}",
            ],
        ),
    )
    for i in range(summ["L"].size):
        g = {k: v[i] for k, v in summ.items()}
        print(
            f"L = {int(g['L'])}, p = {g['p']:g}: Delta = {g['delta_phase_mean']:.3f} +- "
            f"{g['delta_phase_stderr']:.3f} (phase; narrow window {g['delta_phase_narrow_mean']:.3f} +- "
            f"{g['delta_phase_narrow_stderr']:.3f}; slope {g['delta_slope_mean']:.3f} +- "
            f"{g['delta_slope_stderr']:.3f}; standard error, {int(g['n_used'])} of {int(g['n_members'])} "
            f"members used, {int(g['n_rigid'])} rigid; solver bound {g['phase_bound_max']:.1e})"
        )

    srows = [
        _cached(
            out,
            f"static_L{L_s}_p{p:g}_k{kappa:g}_s{seed}",
            lambda p=p, kappa=kappa, seed=seed: static_member(L_s, p, kappa, seed),
        )
        for kappa in kappas
        for p in p_grid
        for seed in range(1, n_s + 1)
    ]
    scols = {k: np.array([r[k] for r in srows], float) for k in srows[0]}
    scomm = [
        f"bulk protocol static modulus G(0) (bulk.static_modulus, relaxed-energy route), periodic "
        f"diluted triangular L = {L_s}, mu = 1, pruned to the largest component",
        command,
    ]
    atomic_write_text(out / "bulk_static.csv", format_csv(scols, scomm))
    ssum = static_summary(srows)
    atomic_write_text(
        out / "bulk_static_summary.csv",
        format_csv(ssum, scomm + ["per (kappa, p): n lattices, G(0) quantiles 16/50/84 % and the median of G(0)/G_A"]),
    )
    for kappa in kappas:
        m = ssum["kappa"] == kappa
        print(
            f"kappa = {kappa:g}: G(0) median "
            + ", ".join(f"p {p:g}: {g:.3g}" for p, g in zip(ssum["p"][m], ssum["G_q50"][m]))
        )
    if not args.no_figures and mode != "smoke":
        plot_delta(rows, summ, out / "bulk_delta.png", mode)
        plot_static(ssum, L_s, n_s, out / "bulk_static.png")
        print(f"figures: {out / 'bulk_delta.png'}, {out / 'bulk_static.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
