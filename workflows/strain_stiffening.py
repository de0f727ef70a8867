"""Strain stiffening of sub-isostatic triangular lattices: the critical strain gamma_c, the
exponent f of K ~ (gamma - gamma_c)^f, the collapse with kappa, and the dynamic signature at
gamma_c (the excess viscosity and the longest relaxation time against strain).

Fully periodic triangular lattices L x L (spacing 1, mu = 1, k = mu / l0, bending c = kappa / l0,
zeta = 1: simulation units), plain diluted (bond probability p) or phantomised then diluted
(``--lattice phantom``; docs/prestrain.md "Phantom lattices"), pruned to the largest component;
z is counted after pruning, both ways (na.generate.connectivity). Each member is one seed's
quasi-static simple-shear sweep (na.prestrain, the in-process Newton minimiser, no spectra) on a
log grid of strains; per member:

- gamma_c: the strain of the largest d ln K / d ln gamma (na.critical_strain; the inflection of
  K(gamma) on log axes, the rule for networks with bending that docs/prestrain.md states);
- states flagged by the jump rule (snap-throughs, refined down to MIN_STEP) are left out, and so
  are the inserted states (not on the grid);
- f: the least-squares slope of ln K against ln(gamma - gamma_c) over the ok states with
  FIT_LOW <= (gamma - gamma_c) / gamma_c <= FIT_HIGH (above gamma_c, past the bending crossover);
- the strains where the excess viscosity (zeta/V)|u*|^2 (Shivers, Sharma and MacKintosh,
  arXiv:2203.04891) and the longest relaxation time tau_max = zeta / lambda_min peak.

Per kappa: mean and std over the members. The collapse: K(gamma_c) against kappa gives f / phi
(K(gamma_c) ~ kappa^(f/phi) in the scaling form K = mu |dgamma|^f G(kappa / |dgamma|^phi) of
Sharma et al., Nat. Phys. 12, 584 (2016), arXiv:1506.07792), and the figure plots
K / |dgamma|^f against kappa / |dgamma|^phi with the measured f and phi.

    python workflows/strain_stiffening.py --quick --out OUT   # L = 16, 3 seeds, kappa 1e-4, 1e-5 (< 2 min)
    python workflows/strain_stiffening.py --out OUT           # L = 64, 10 seeds, kappa 1e-4, 1e-5, 1e-6
    python workflows/strain_stiffening.py --size 32 --seeds 4 --out OUT   # a reduced set
    python workflows/strain_stiffening.py --gels 3 --out OUT              # the peptide gels only

Writes OUT/stiffening_members.csv (one row per member), OUT/stiffening_curves.csv (per kappa and
strain: mean and std of sigma, K, the excess viscosity, tau_max), OUT/stiffening_summary.csv
(per kappa), the figures OUT/strain_stiffening.png and OUT/strain_dynamics.png; prints the
summary. Every member is cached in OUT/cache/ (JSON) when done, so an interrupted run resumes.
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

MODES = {  # L, seeds, kappas, number of strains on the log grid STRAIN_MIN..STRAIN_MAX
    "smoke": (10, 2, (1e-4,), 10),
    "quick": (16, 3, (1e-4, 1e-5), 16),
    "full": (64, 10, (1e-4, 1e-5, 1e-6), 30),
}
P = {"plain": 0.6, "phantom": 0.9}  # z_crosslinks ~ 3.6 (plain) and ~ 3.25 (phantom) after pruning
STRAIN_MIN, STRAIN_MAX = 1e-2, 1.0
FIT_LOW, FIT_HIGH = 0.1, 3.0  # the window of the f fit, in (gamma - gamma_c) / gamma_c
MIN_STEP = 2e-3  # the jump refinement's smallest step (na.prestrain min_step): snap-throughs of
# small lattices are refined to this, then accepted and flagged (their states are left out)
LITERATURE = {  # name: (value, source and definition)
    "f": (0.8, "Sharma et al. 2016 (arXiv:1506.07792), as the issue quotes it: K ~ |gamma - gamma_c|^f above gamma_c"),
}


def _cached(out: Path, key: str, compute):
    path = out / "cache" / f"{key}.json"
    if path.exists():
        return json.loads(path.read_text())
    row = compute()
    path.parent.mkdir(exist_ok=True)
    atomic_write_text(path, json.dumps(row))
    return row


def member(lattice: str, L: int, p: float, kappa: float, seed: int, strains) -> dict:
    """One lattice's static sweep (the columns the analysis needs)."""
    t0 = time.perf_counter()
    net = na.generate.triangular(
        L, L, p, kappa=kappa, seed=seed, periodic=True, prune=True, phantom=lattice == "phantom"
    )
    z = na.generate.connectivity(net)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        t = na.prestrain(net, strains, seed=seed, min_step=MIN_STEP).to_pandas()
    return dict(
        lattice=lattice,
        L=L,
        p=p,
        kappa=kappa,
        seed=seed,
        n_nodes=net.n_nodes,
        z_nodes=z["z_nodes"],
        z_crosslinks=z["z_crosslinks"],
        seconds=time.perf_counter() - t0,
        **{c: t[c].tolist() for c in ("strain", "shear_stress", "differential_modulus", "excess_viscosity")},
        lowest_eigenvalue=t["lowest_eigenvalue"].tolist(),
        status=t["status"].tolist(),
    )


def gels(out: Path, seeds: int) -> None:
    """The contact mapping's periodic peptide gels (L = 24, coverage 0.525, xi = 10, t = 4^6) under
    the same static sweep (12 strains 1e-2 .. 1; the snapshot at t): K(0), the lowest K / K(0), K(1) / K(0) per seed
    -> OUT/stiffening_gels.csv."""
    strains = np.logspace(-2, 0, 12)
    cols: dict[str, list] = {}
    for seed in range(1, seeds + 1):
        net = na.generate.peptide(24, 0.525, 10.0, 4096, seed=seed, periodic=True, prune=True)
        z = na.generate.connectivity(net)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            t = na.prestrain(net, strains, seed=seed, min_step=MIN_STEP).to_pandas()
        ok = t[t["status"] == "ok"]
        K0, i = float(ok["differential_modulus"].iloc[0]), int(np.argmin(ok["differential_modulus"].to_numpy()))
        row = dict(
            seed=seed,
            n_nodes=net.n_nodes,
            z_crosslinks=z["z_crosslinks"],
            z_nodes=z["z_nodes"],
            K_0=K0,
            K_min_over_K_0=float(ok["differential_modulus"].iloc[i]) / K0,
            strain_of_K_min=float(ok["strain"].iloc[i]),
            K_1_over_K_0=float(t["differential_modulus"].iloc[-1]) / K0,
            states=len(t),
            flagged=int((t["status"] != "ok").sum()),
        )
        for k, v in row.items():
            cols.setdefault(k, []).append(v)
        print(f"gel seed {seed}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()), flush=True)
    head = [
        "nonaffine strain_stiffening --gels: contact-mapped periodic peptide gels L = 24, coverage 0.525, xi = 10, "
        "t = 4096 MCS, pruned; static newton sweeps, 12 strains 1e-2..1; K(1) the last state's K"
    ]
    atomic_write_text(out / "stiffening_gels.csv", format_csv(cols, head))


def on_grid(row: dict, grid: np.ndarray) -> dict:
    """The member's ok values at the requested strains (NaN elsewhere; inserted states dropped)."""
    out = {k: np.full(grid.size, np.nan) for k in ("sigma", "K", "eta", "tau")}
    for g, s, k, e, lam, st in zip(
        row["strain"],
        row["shear_stress"],
        row["differential_modulus"],
        row["excess_viscosity"],
        row["lowest_eigenvalue"],
        row["status"],
    ):
        hit = np.flatnonzero(np.isclose(grid, g, rtol=1e-12, atol=0))
        if hit.size and st == "ok":
            i = hit[0]
            out["sigma"][i], out["K"][i], out["eta"][i] = s, k, e
            out["tau"][i] = 1.0 / lam if lam > 0 else np.nan  # zeta = 1
    return out


def exponent_f(grid, K, gamma_c) -> tuple[float, int]:
    """(f, points): the slope of ln K on ln(gamma - gamma_c) in the FIT window (NaN below 3 points)."""
    if not np.isfinite(gamma_c):
        return float("nan"), 0
    x = (grid - gamma_c) / gamma_c
    use = (x >= FIT_LOW) & (x <= FIT_HIGH) & np.isfinite(K) & (K > 0)
    if use.sum() < 3:
        return float("nan"), int(use.sum())
    return float(np.polyfit(np.log(grid[use] - gamma_c), np.log(K[use]), 1)[0]), int(use.sum())


def _peak(grid, y) -> float:
    ok = np.isfinite(y)
    return float(grid[ok][np.argmax(y[ok])]) if ok.any() else float("nan")


def analyse(rows, grid):
    members, curves, summary = {}, {}, {}
    for row in rows:
        v = on_grid(row, grid)
        gc = na.critical_strain(grid, v["K"])
        f, n_fit = exponent_f(grid, v["K"], gc)
        i_c = int(np.argmin(np.abs(grid - gc))) if np.isfinite(gc) else None
        rec = dict(
            kappa=row["kappa"],
            seed=row["seed"],
            L=row["L"],
            p=row["p"],
            n_nodes=row["n_nodes"],
            z_nodes=row["z_nodes"],
            z_crosslinks=row["z_crosslinks"],
            complete=int(all(s.split(";")[0] == "ok" for s in row["status"])),
            gamma_c=gc,
            K_at_gamma_c=v["K"][i_c] if i_c is not None else np.nan,
            f=f,
            n_fit=n_fit,
            gamma_eta_peak=_peak(grid, v["eta"]),
            gamma_tau_peak=_peak(grid, v["tau"]),
            seconds=row["seconds"],
        )
        for k, x in rec.items():
            members.setdefault(k, []).append(x)
        curves.setdefault(row["kappa"], []).append(v)
    m = {k: np.asarray(x, float) for k, x in members.items()}
    table: dict[str, list] = {}
    for kappa, vs in curves.items():
        sel = m["kappa"] == kappa
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            for q in ("sigma", "K", "eta", "tau"):
                a = np.array([v[q] for v in vs])
                table.setdefault(f"{q}_mean", []).append(np.nanmean(a, axis=0))
                table.setdefault(f"{q}_std", []).append(np.nanstd(a, axis=0))
                if q in ("eta", "tau"):  # one near-floppy state dominates a mean: the median too
                    table.setdefault(f"{q}_median", []).append(np.nanmedian(a, axis=0))
                if q == "K":
                    table.setdefault("n_members", []).append(np.isfinite(a).sum(axis=0))
            table.setdefault("kappa", []).append(np.full(grid.size, kappa))
            table.setdefault("strain", []).append(grid)
            s = {"n_members": int(sel.sum())}
            for k in ("z_crosslinks", "z_nodes", "gamma_c", "f", "K_at_gamma_c", "gamma_eta_peak", "gamma_tau_peak"):
                s[f"{k}_mean"], s[f"{k}_std"] = float(np.nanmean(m[k][sel])), float(np.nanstd(m[k][sel]))
            s["n_with_gamma_c"] = int(np.isfinite(m["gamma_c"][sel]).sum())
        summary[kappa] = s
    curves_t = {k: np.concatenate(v) for k, v in table.items()}
    kap = np.array(sorted(summary))
    Kc = np.array([summary[k]["K_at_gamma_c_mean"] for k in kap])
    ok = np.isfinite(Kc) & (Kc > 0)
    f_over_phi = float(np.polyfit(np.log(kap[ok]), np.log(Kc[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")
    members_K = {  # kappa -> (K of each member on the grid, each member's gamma_c)
        kappa: (np.array([v["K"] for v in vs]), m["gamma_c"][m["kappa"] == kappa]) for kappa, vs in curves.items()
    }
    return m, curves_t, summary, f_over_phi, members_K


def figures(out: Path, grid, curves, summary, f_over_phi, lattice, members_K):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kappas = sorted(summary)
    fs = np.array([summary[k]["f_mean"] for k in kappas])
    f_all = float(np.mean(fs[np.isfinite(fs)])) if np.isfinite(fs).any() else float("nan")
    phi = f_all / f_over_phi if np.isfinite(f_over_phi) and f_over_phi > 0 else float("nan")
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.4), gridspec_kw={"wspace": 0.32})
    for i, kappa in enumerate(kappas):
        sel = curves["kappa"] == kappa
        g, K = curves["strain"][sel], curves["K_mean"][sel]
        keep = (g > 0) & np.isfinite(K) & (K > 0)
        col = f"C{i}"
        K_members, gc_members = members_K[kappa]
        for k_m in K_members:  # every member, thin; the mean, with markers
            mk = (grid > 0) & np.isfinite(k_m) & (k_m > 0)
            a.plot(grid[mk], k_m[mk], "-", color=col, lw=0.5, alpha=0.5)
        a.plot(g[keep], K[keep], "o-", ms=3, color=col, label=rf"$\kappa$ = {kappa:g} (mean, members thin)")
        gc = summary[kappa]["gamma_c_mean"]
        if np.isfinite(gc):
            a.axvline(gc, color=col, ls="--", lw=0.8)
        x, s = na.stiffening_slope(g, K)
        b.semilogx(x, s, "o-", ms=3, color=col)
        for k_m, gc_m in zip(K_members, gc_members):  # each member about its own gamma_c
            if not (np.isfinite(gc_m) and np.isfinite(phi)):
                continue
            dg = grid - gc_m
            use = (np.abs(dg) > 0) & np.isfinite(k_m) & (k_m > 0) & (grid > 0)
            for sign in (1, -1):
                u = use & (np.sign(dg) == sign)
                c.loglog(
                    kappa / np.abs(dg[u]) ** phi,
                    k_m[u] / np.abs(dg[u]) ** f_all,
                    "o",
                    ms=3,
                    color=col,
                    mfc=col if sign > 0 else "none",
                    alpha=0.7,
                )
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel(r"strain $\gamma$")
    a.set_ylabel(r"$K$ (simulation units, $\mu$ = 1)")
    a.set_title(f"{lattice} lattices; dashed: mean $\\gamma_c$")
    a.legend(frameon=False, fontsize=8)
    b.set_xlabel(r"strain $\gamma$")
    b.set_ylabel(r"$d\ln K/d\ln\gamma$ of the mean")
    b.set_title(r"$\gamma_c$: the maximum")
    c.set_xlabel(rf"$\kappa / |\gamma-\gamma_c|^{{\phi}}$, $\phi$ = {phi:.2f}")
    c.set_ylabel(rf"$K / |\gamma-\gamma_c|^{{f}}$, f = {f_all:.2f}")
    c.set_title(r"collapse, each member about its $\gamma_c$ (open: below)")
    fig.savefig(out / "strain_stiffening.png", dpi=130, bbox_inches="tight")
    plt.close(fig)

    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.2), gridspec_kw={"wspace": 0.3})
    for i, kappa in enumerate(kappas):
        sel = curves["kappa"] == kappa
        gc = summary[kappa]["gamma_c_mean"]
        g = curves["strain"][sel]
        x = g / gc if np.isfinite(gc) else g
        for ax, q in ((a, "eta"), (b, "tau")):
            y = curves[f"{q}_median"][sel]
            keep = (g > 0) & np.isfinite(y) & (y > 0)
            lab = rf"$\kappa$ = {kappa:g}" + ("" if np.isfinite(gc) else r" (no $\gamma_c$: against $\gamma$)")
            ax.loglog(x[keep], y[keep], "o-", ms=3, color=f"C{i}", label=lab)
    for ax, lab in (
        (a, r"excess viscosity $(\zeta/V)|u^*|^2$ (median)"),
        (b, r"longest relaxation time $\zeta/\lambda_{min}$ (median)"),
    ):
        ax.axvline(1.0, color="grey", ls="--", lw=0.8)
        ax.set_xlabel(r"$\gamma / \langle\gamma_c\rangle$")
        ax.set_ylabel(lab)
        ax.legend(frameon=False, fontsize=8)
    fig.savefig(out / "strain_dynamics.png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="L = 16, 3 seeds, kappa 1e-4, 1e-5 (under 2 minutes)")
    g.add_argument("--smoke", action="store_true", help="L = 10, 2 seeds, one kappa (the test suite)")
    ap.add_argument("--size", type=int, help="L (overrides the mode's)")
    ap.add_argument("--seeds", type=int, help="seeds per kappa (overrides the mode's)")
    ap.add_argument("--kappa", type=float, nargs="+", help="bending rigidities (override the mode's)")
    ap.add_argument("--strains", type=int, help="points of the log strain grid 1e-2 .. 1 (override)")
    ap.add_argument("--lattice", choices=tuple(P), default="plain", help="plain diluted or phantomised [plain]")
    ap.add_argument("--p", type=float, help="bond probability (default: plain 0.6, phantom 0.9)")
    ap.add_argument("--workers", type=int, default=1, help="member processes in parallel [1]")
    ap.add_argument("--gels", type=int, metavar="N", help="only the peptide gels, seeds 1..N (stiffening_gels.csv)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "out_stiffening"), help="output folder")
    ap.add_argument("--no-figures", action="store_true", help="CSV files only")
    a = ap.parse_args(argv)
    L, n_seeds, kappas, n_strains = MODES["smoke" if a.smoke else "quick" if a.quick else "full"]
    L, n_seeds = a.size or L, a.seeds or n_seeds
    kappas, n_strains = tuple(a.kappa or kappas), a.strains or n_strains
    p = a.p or P[a.lattice]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.gels:
        gels(out, a.gels)
        return 0
    grid = np.concatenate([[0.0], np.logspace(np.log10(STRAIN_MIN), np.log10(STRAIN_MAX), n_strains)])
    jobs = {
        f"{a.lattice}_L{L}_p{p:g}_k{kappa:g}_s{seed}_n{n_strains}": (a.lattice, L, p, kappa, seed, tuple(grid[1:]))
        for seed in range(1, n_seeds + 1)  # seed-major: an interrupted run has every kappa
        for kappa in kappas
    }
    if a.workers > 1:  # the uncached members in parallel processes, each cached as it finishes
        from concurrent.futures import ProcessPoolExecutor, as_completed

        todo = {k: v for k, v in jobs.items() if not (out / "cache" / f"{k}.json").exists()}
        with ProcessPoolExecutor(a.workers) as pool:
            futures = {pool.submit(member, *v): k for k, v in todo.items()}
            for fut in as_completed(futures):
                row = fut.result()
                _cached(out, futures[fut], lambda: row)
    rows = []
    for key, job in jobs.items():
        rows.append(_cached(out, key, lambda: member(*job)))
        print(f"{key}: {rows[-1]['seconds']:.1f} s", file=sys.stderr, flush=True)
    m, curves, summary, f_over_phi, members_K = analyse(rows, grid)
    head = [
        f"nonaffine strain_stiffening: {a.lattice} periodic triangular lattices L = {L}, p = {p:g}, mu = 1, "
        f"zeta = 1 (simulation units), {n_seeds} seeds per kappa, {n_strains} log-spaced strains "
        f"{STRAIN_MIN:g}..{STRAIN_MAX:g}; z counted after pruning (na.generate.connectivity)",
        "gamma_c: the largest d ln K / d ln gamma (na.critical_strain); f: slope of ln K on ln(gamma - gamma_c) "
        f"for {FIT_LOW:g} <= (gamma - gamma_c)/gamma_c <= {FIT_HIGH:g}; tau = zeta / lambda_min; "
        "eta: excess viscosity (zeta/V)|u*|^2",
    ]
    atomic_write_text(out / "stiffening_members.csv", format_csv(m, head))
    atomic_write_text(out / "stiffening_curves.csv", format_csv(curves, head))
    summ = {"kappa": np.array(sorted(summary))}
    for k in summary[summ["kappa"][0]]:
        summ[k] = np.array([summary[x][k] for x in summ["kappa"]])
    summ["f_over_phi"] = np.full(summ["kappa"].size, f_over_phi)
    lit = "; ".join(f"{k} = {v:g}: {s}" for k, (v, s) in LITERATURE.items())
    atomic_write_text(
        out / "stiffening_summary.csv",
        format_csv(summ, head + ["f_over_phi: slope of ln K(gamma_c) against ln kappa over the kappas", lit]),
    )
    if not a.no_figures:
        figures(out, grid, curves, summary, f_over_phi, a.lattice, members_K)
    for kappa in summ["kappa"]:
        s = summary[kappa]
        print(
            f"kappa {kappa:g}: z_crosslinks {s['z_crosslinks_mean']:.3f}, gamma_c {s['gamma_c_mean']:.4g} "
            f"+- {s['gamma_c_std']:.2g} ({s['n_with_gamma_c']}/{s['n_members']}), f {s['f_mean']:.3f} "
            f"+- {s['f_std']:.2g}, eta peak at {s['gamma_eta_peak_mean']:.4g}, tau peak at {s['gamma_tau_peak_mean']:.4g}"
        )
    print(f"f / phi from K(gamma_c) ~ kappa^(f/phi): {f_over_phi:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
