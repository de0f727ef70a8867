"""Mode localisation across the spectrum at the paper's size (Fig. 2d of Rizzi, Auer, Head):
participation ratio and bending share of eigenmodes in windows from the slow tail to the band edge.

At L = 256 only the slowest modes have eigenvectors in the ensemble (KPM gives the rest of the
distribution), so "slow modes delocalised, fast ones localised" cannot be read from it. Here the
eigenpairs of H are computed in windows across the spectrum by shift-invert Lanczos (ARPACK,
``scipy.sparse.linalg.eigsh(sigma=...)``, the LU of H - sigma I with partial pivoting), placed
from the fast peak tau_m of the member's own KPM density:

- the slowest modes (sigma < 0; floppy ones, the two translations, dropped by the floppy rule of
  docs/conventions.md applied to them, ``na.numerics.floppy_threshold``);
- ``N_SLOW`` windows geometrically between the slowest window and tau = 20 tau_m (the slow tail);
- lambda_m / 5 (between tail and peak), lambda_m / 2, lambda_m, 2 lambda_m (within a factor 2 of
  tau_m, lambda_m = zeta / tau_m), sqrt(lambda_m lambda_max), and the band edge (largest lambda).

Each mode gets tau = zeta / lambda, PR = 1 / (N IPR) (docs/conventions.md "Modes"), the bending
share h^T H_bend h / h^T H h (``na.analysis.bending_share``) and its residual. The same network's
kappa = 0 control (bending off) is counted too: floppy modes exactly by inertia and the KPM density
of the rest (``na.numerics.count_floppy``, ``na.numerics.relaxation_time_density``).

Verdict criterion, fixed before the runs: per member, R = median PR of the sampled modes with
tau > 10 tau_m over the median PR of those with tau_m / 2 <= tau <= 2 tau_m. "Slow modes
delocalised, fast ones localised" is **reproduced** when R > 1 in every member and the 95 %
t-interval of the geometric mean of R over the members lies above 1; **not reproduced** when that
interval lies at or below 1; **inconclusive** otherwise. The medians weigh each window's modes as
sampled (not by the density).

    python workflows/mode_localisation.py --quick --out OUT     # L = 40, 2 members, checked against dense eigh
    python workflows/mode_localisation.py --out OUT             # long: L = 256, seeds 1-3, t = 4^6 and 4^9 (about 5 CPU-min per member here)

The full run is the Fig. 2 scene (xi = 10, theta = 0.525, rigid part; fibre mapping, welded
crosslinks, decoupled bundles, as docs/comparison.md "At the paper's size") with the rejection-free
Monte Carlo kernel. Members are stored in OUT/members_L<size> (resumable; ``--stored`` writes the
outputs of the stored ones without computing more). Writes OUT/mode_localisation_L<size>_modes.csv
(every mode), ..._windows.csv (medians per member and window), ..._members.csv (per member: tau_m,
medians, R, the kappa = 0 counts),
..._verdict.csv and mode_localisation_L<size>.png. Units: tau in zeta/k and in s
(E_f = 1e9 Pa, a = 10 nm, nu = 1e-3 Pa s: zeta/k = 9.42e-12 s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import nonaffine as na

sys.path.insert(0, str(Path(__file__).parent))
import _common as C  # noqa: E402

XI = 10.0
MODES = {
    "quick": dict(size=40, times=(4**6,), seeds=(1, 2), per_window=16, slowest=24, n_slow=3),
    "full": dict(size=256, times=(4**6, 4**9), seeds=(1, 2, 3), per_window=60, slowest=100, n_slow=4),
}
TAU_EDGES = np.logspace(-2, 8, 101)  # the ensemble's bins (workflows/_common.py peptide_scene)
SLOW, NEAR = 10.0, 2.0  # the criterion: tau > SLOW tau_m against tau_m / NEAR <= tau <= NEAR tau_m


def scene_of(size: int, times, seeds):
    text = C.peptide_scene(size, [XI], times, len(seeds), kappa0=True)
    text, _ = C.scene_text(
        SimpleNamespace(kernel="rejection-free", mapping="fibre", crosslink="welded", bundle="decoupled"),
        "mode_localisation",
        text,
    )
    return na.load_scene(text, source="mode_localisation.toml")


def _eigsh(H, k, sigma=None, which="LM"):
    import scipy.sparse.linalg as spla

    v0 = np.random.default_rng(7).standard_normal(H.shape[0])
    if sigma is None:
        return spla.eigsh(H, k=k, which=which, v0=v0, tol=1e-12)
    return spla.eigsh(H, k=k, sigma=sigma, which="LM", v0=v0, tol=1e-12)


def windows(lam_max: float, lam_slow: float, tau_m: float, n_slow: int, drag: float = 1.0) -> list[tuple]:
    """(name, shift) of the interior windows, from the slowest window's top eigenvalue
    ``lam_slow`` and the fast peak tau_m."""
    lam_m = drag / tau_m
    out = []
    lo, hi = 3 * lam_slow, lam_m / (2 * SLOW)
    if hi > lo:
        out += [(f"slow tail {i}", s) for i, s in enumerate(np.geomspace(lo, hi, n_slow))]
    out += [
        ("lambda_m/5", lam_m / 5),
        ("lambda_m/2", lam_m / 2),
        ("lambda_m", lam_m),
        ("2 lambda_m", lam_m * 2),
        ("sqrt(lambda_m lambda_max)", np.sqrt(lam_m * lam_max)),
    ]
    return [(n, float(s)) for n, s in out if s < lam_max]


def analyse_member(net, cfg, *, drag: float = 1.0) -> dict:
    """Every window's modes of ``net`` and its kappa = 0 control (module docstring)."""
    A, N = na.analysis, na.numerics

    t0 = time.process_time()
    H_s = N.assemble_hessian(net, terms=("stretch",)).tocsr()
    H = (H_s + N.assemble_hessian(net, terms=("bend",))).tocsr()
    n = H.shape[0]
    lam_max = N.largest_eigenvalue(H)
    # the slowest window, floppy ones by the project's rule
    k0 = min(cfg["slowest"] + 4, n - 2)
    lam0, h0 = _eigsh(H, k0, sigma=-1e-7 * lam_max)
    order = np.argsort(lam0)
    lam0, h0 = lam0[order], h0[:, order]
    tol = N.floppy_threshold(lam0, lam_max, n)
    flop = np.abs(lam0) <= tol * lam_max
    dens = N.relaxation_time_density(
        H, drag, slow_lambda_a=np.where(flop, 0.0, lam0), slow_floppy_a=flop, lambda_max=lam_max, edges=TAU_EDGES
    )
    tau_m = A.main_peak(dens.histogram)
    if tau_m is None:
        raise RuntimeError("no interior fast peak in the member's density")
    parts = [("slowest", np.nan, lam0[~flop], h0[:, ~flop])]
    for name, s in windows(lam_max, float(lam0[~flop].max()), tau_m, cfg["n_slow"], drag):
        lam, h = _eigsh(H, cfg["per_window"], sigma=s)
        parts.append((name, s, lam, h))
    lam, h = _eigsh(H, cfg["per_window"], which="LA")
    parts.append(("band edge", np.nan, lam, h))
    rows = {k: [] for k in ("window", "shift", "lam", "pr", "ipr", "bend", "res")}
    seen_lam, seen_h = np.empty(0), np.empty((n, 0))
    for name, shift, lam, h in parts:
        if seen_lam.size:  # a mode two windows share counts once
            close = np.abs(lam[:, None] - seen_lam[None, :]) <= 1e-9 * lam_max
            ov = np.abs(h.T @ seen_h) > 0.5
            keep = ~(close & ov).any(axis=1)
            lam, h = lam[keep], h[:, keep]
        ipr = A.inverse_participation(h, net.dimension)
        res = np.linalg.norm(H @ h - h * lam[None, :], axis=0) / lam_max
        rows["window"] += [name] * lam.size
        rows["shift"].append(np.full(lam.size, shift))
        rows["lam"].append(lam)
        rows["pr"].append(A.participation_ratio(ipr, net.n_nodes))
        rows["ipr"].append(ipr)
        rows["bend"].append(A.bending_share(net, h))
        rows["res"].append(res)
        seen_lam, seen_h = np.concatenate([seen_lam, lam]), np.column_stack([seen_h, h])
    out = {k: (np.array(v) if k == "window" else np.concatenate(v)) for k, v in rows.items()}
    out["tau"] = A.relaxation_times(out["lam"], drag)
    t_windows = time.process_time() - t0
    # the kappa = 0 control of the same network: floppy modes counted and removed, and (to show
    # what the removal does) the KPM density without it
    t1 = time.process_time()
    fc = N.count_floppy(H_s)
    t_count = time.process_time() - t1
    d0 = N.relaxation_time_density(H_s, drag, edges=TAU_EDGES, floppy=fc)
    raw0 = N.relaxation_time_density(H_s, drag, edges=TAU_EDGES)
    out.update(
        tau_m=float(tau_m),
        lam_max=lam_max,
        n_dof=n,
        n_nodes=net.n_nodes,
        n_floppy=int(flop.sum()),
        floppy_tol=tol,
        n_floppy0=fc.n_floppy,
        floppy_tol0=fc.floppy_tol,
        density_b=dens.counts_b / n / np.diff(np.log10(TAU_EDGES)),
        density0_b=d0.counts_b / n / np.diff(np.log10(TAU_EDGES)),
        density0_raw_b=raw0.counts_b / n / np.diff(np.log10(TAU_EDGES)),
        ladder0=np.array(fc.ladder, float),
        cpu_count0=t_count,
        cpu_windows=t_windows,
        cpu_seconds=time.process_time() - t0,
    )
    return out


def member_summary(m: dict) -> dict:
    tau, pr, bend, tau_m = m["tau"], m["pr"], m["bend"], m["tau_m"]
    s = tau > SLOW * tau_m
    f = (tau >= tau_m / NEAR) & (tau <= NEAR * tau_m)
    dlog = np.diff(np.log10(TAU_EDGES))
    centres = np.sqrt(TAU_EDGES[1:] * TAU_EDGES[:-1])
    tail = centres > SLOW
    return dict(
        n_slow=int(s.sum()),
        n_near=int(f.sum()),
        pr_slow=float(np.median(pr[s])) if s.any() else np.nan,
        pr_near=float(np.median(pr[f])) if f.any() else np.nan,
        bend_slow=float(np.nanmedian(bend[s])) if s.any() else np.nan,
        bend_near=float(np.nanmedian(bend[f])) if f.any() else np.nan,
        ratio=(float(np.median(pr[s]) / np.median(pr[f])) if s.any() and f.any() else np.nan),
        slow_fraction=float(np.sum(m["density_b"][tail] * dlog[tail])),
        slow_fraction_kappa0=float(np.sum(m["density0_b"][tail] * dlog[tail])),
        floppy_fraction_kappa0=m["n_floppy0"] / m["n_dof"],
    )


def verdict(ratios) -> dict:
    from scipy import stats

    r = np.asarray(ratios, float)
    r = r[np.isfinite(r) & (r > 0)]
    if r.size < 2:
        return dict(
            n=int(r.size),
            gmean=float(np.exp(np.log(r).mean())) if r.size else np.nan,
            low=np.nan,
            high=np.nan,
            verdict="inconclusive (fewer than 2 members)",
        )
    lg = np.log(r)
    half = stats.t.ppf(0.975, r.size - 1) * lg.std(ddof=1) / np.sqrt(r.size)
    lo, hi = np.exp(lg.mean() - half), np.exp(lg.mean() + half)
    v = "reproduced" if (lo > 1 and (r > 1).all()) else "not reproduced" if hi <= 1 else "inconclusive"
    return dict(n=int(r.size), gmean=float(np.exp(lg.mean())), low=float(lo), high=float(hi), verdict=v)


def _npz_save(path: Path, m: dict) -> None:
    with na.files.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **{k: np.asarray(v) for k, v in m.items()})


def _npz_load(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}


def compute(cfg, out: Path, *, dense_check: bool = False, stored: bool = False) -> dict:
    sc = scene_of(cfg["size"], cfg["times"], cfg["seeds"])
    store = out / f"members_L{cfg['size']}"
    store.mkdir(parents=True, exist_ok=True)
    done = {}
    for t in cfg["times"]:
        for seed in cfg["seeds"]:
            key = f"t{t}_s{seed}"
            p = store / f"{key}.npz"
            if p.exists():
                done[(t, seed)] = _npz_load(p)
                continue
            if stored:
                continue
            t0 = time.process_time()
            net = na.build_network(na.member_scene(sc, XI, t, seed))
            t_net = time.process_time() - t0
            m = analyse_member(net, cfg)
            m["cpu_network"] = t_net
            if dense_check:
                m.update(_dense_reference(net, m))
            _npz_save(p, m)
            done[(t, seed)] = m
            print(
                f"member {key}: {m['n_dof']} dof, {m['lam'].size} modes, tau_m = {m['tau_m']:.3g}, "
                f"{t_net:.0f} + {m['cpu_seconds']:.0f} CPU s",
                file=sys.stderr,
                flush=True,
            )
    return done


def _dense_reference(net, m) -> dict:
    """Quick mode: every window mode against dense eigh (eigenvalue, PR, bending share), and the
    kappa = 0 floppy count against the dense one."""
    A = na.analysis
    H = na.numerics.assemble_hessian(net)
    b = na.numerics.decompose(H, vectors=True)
    pr = A.participation_ratio(A.inverse_participation(b.h_da, net.dimension), net.n_nodes)
    lam = b.lambda_a  # ascending
    j = np.abs(m["lam"][:, None] - lam[None, :]).argmin(axis=1)
    spacing = np.diff(lam)
    gap = np.minimum(spacing[np.clip(j - 1, 0, spacing.size - 1)], spacing[np.clip(j, 0, spacing.size - 1)])
    me = A.mode_energies(net)
    return dict(
        dense_lam=b.lambda_a[j],
        dense_pr=pr[j],
        dense_bend=A.bending_share(net, b.h_da[:, j]),
        dense_gap=gap,
        dense_n_floppy0=me.n_floppy0,
    )


def write_outputs(done: dict, out: Path, size: int) -> list[Path]:
    U = C.UNITS
    cols = {
        k: []
        for k in (
            "mcs",
            "seed",
            "window",
            "tau",
            "tau_s",
            "tau_over_tau_m",
            "participation",
            "ipr",
            "bending_share",
            "residual",
        )
    }
    mem = {
        k: []
        for k in (
            "mcs",
            "seed",
            "n_nodes",
            "n_dof",
            "tau_m",
            "tau_m_s",
            "n_modes",
            "n_slow",
            "n_near",
            "pr_slow",
            "pr_near",
            "ratio",
            "bend_slow",
            "bend_near",
            "n_floppy",
            "n_floppy_kappa0",
            "floppy_fraction_kappa0",
            "slow_fraction",
            "slow_fraction_kappa0",
            "cpu_seconds",
        )
    }
    win_names = []
    for (t, seed), m in sorted(done.items()):
        nm = m["lam"].size
        for w in m["window"]:
            if w not in win_names:
                win_names.append(str(w))
        cols["mcs"].append(np.full(nm, t))
        cols["seed"].append(np.full(nm, seed))
        cols["window"].append(np.array([win_names.index(str(w)) for w in m["window"]]))
        cols["tau"].append(m["tau"])
        cols["tau_s"].append(m["tau"] * U.time_unit)
        cols["tau_over_tau_m"].append(m["tau"] / m["tau_m"])
        cols["participation"].append(m["pr"])
        cols["ipr"].append(m["ipr"])
        cols["bending_share"].append(m["bend"])
        cols["residual"].append(m["res"])
        s = member_summary(m)
        vals = dict(
            mcs=t,
            seed=seed,
            n_nodes=m["n_nodes"],
            n_dof=m["n_dof"],
            tau_m=m["tau_m"],
            tau_m_s=m["tau_m"] * U.time_unit,
            n_modes=nm,
            n_floppy=m["n_floppy"],
            n_floppy_kappa0=m["n_floppy0"],
            cpu_seconds=m["cpu_seconds"] + m.get("cpu_network", 0.0),
            **s,
        )
        for k in mem:
            mem[k].append(vals[k])
    head = [
        C.units_line(),
        f"peptide gel, fibre mapping (welded, decoupled), xi = {XI:g}, theta = 0.525, L = {size}, "
        "rigid part; eigenpairs in windows (workflows/mode_localisation.py)",
    ]
    files = [
        C.write_csv(
            out / f"mode_localisation_L{size}_modes.csv",
            {k: np.concatenate(v) for k, v in cols.items()},
            head
            + [
                "window: " + ", ".join(f"{i} = {w}" for i, w in enumerate(win_names)),
                "tau = zeta / lambda (simulation, zeta/k), tau_s in s; participation = 1/(N ipr) (high: delocalised); "
                "bending_share = h^T H_bend h / h^T H h; residual = |H h - lambda h| / lambda_max",
            ],
        )
    ]
    files.append(_write_windows(out / f"mode_localisation_L{size}_windows.csv", done, win_names, head))
    files.append(
        C.write_csv(
            out / f"mode_localisation_L{size}_members.csv",
            mem,
            head
            + [
                f"tau_m: fast interior peak of the member's density (KPM, slowest modes exact, the ensemble's bins); "
                f"slow: sampled modes with tau > {SLOW:g} tau_m, near: tau_m/{NEAR:g} <= tau <= {NEAR:g} tau_m; "
                "pr_*, bend_*: medians; ratio = pr_slow / pr_near",
                "n_floppy_kappa0: floppy modes with bending off (inertia count, spectral_density.count_floppy); "
                "slow_fraction(_kappa0): modes with tau > 10 zeta/k over all 2N, with bending / at kappa = 0 (non-floppy "
                "modes only, KPM with the floppy delta removed)",
            ],
        )
    )
    vrows = {k: [] for k in ("mcs", "n", "gmean_ratio", "low95", "high95", "verdict_code")}
    lines = []
    for t in sorted({t for t, _ in done}) + [0]:
        r = [member_summary(m)["ratio"] for (tt, _), m in done.items() if t in (0, tt)]
        v = verdict(r)
        code = {"reproduced": 1, "not reproduced": 0}.get(v["verdict"], -1)
        for k, x in zip(vrows, (t, v["n"], v["gmean"], v["low"], v["high"], code)):
            vrows[k].append(x)
        lines.append(f"mcs {t or 'all'}: {v['verdict']}")
    files.append(
        C.write_csv(
            out / f"mode_localisation_L{size}_verdict.csv",
            vrows,
            head
            + [
                "criterion (fixed before the runs): R = median PR (tau > 10 tau_m) / median PR (tau within x2 of tau_m) per "
                "member; reproduced (1) if R > 1 in every member and the 95 % t-interval of the geometric mean of R lies above "
                "1, not reproduced (0) if it lies at or below 1, else inconclusive (-1); mcs = 0: all members pooled",
                "; ".join(lines),
            ],
        )
    )
    files.append(_plot(out / f"mode_localisation_L{size}.png", done, size))
    return files


def _write_windows(path, done, win_names, head):
    """One row per (member, window): the medians and 16-84 % quantiles of tau, PR, bending share."""
    U = C.UNITS
    cols = {
        k: []
        for k in (
            "mcs",
            "seed",
            "window",
            "n_modes",
            "tau_median",
            "tau_s_median",
            "tau_over_tau_m_median",
            "participation_q16",
            "participation_median",
            "participation_q84",
            "bending_share_q16",
            "bending_share_median",
            "bending_share_q84",
        )
    }
    for (t, seed), m in sorted(done.items()):
        for w in dict.fromkeys(str(x) for x in m["window"]):
            sel = np.array([str(x) == w for x in m["window"]])
            tau = np.median(m["tau"][sel])
            pr = np.percentile(m["pr"][sel], [16, 50, 84])
            b = np.nanpercentile(m["bend"][sel], [16, 50, 84])
            for k, v in zip(
                cols, (t, seed, win_names.index(w), sel.sum(), tau, tau * U.time_unit, tau / m["tau_m"], *pr, *b)
            ):
                cols[k].append(v)
    return C.write_csv(
        path,
        cols,
        head
        + [
            "window: " + ", ".join(f"{i} = {w}" for i, w in enumerate(win_names)),
            "per (member, window): medians and 16/84 % quantiles over its modes; tau in zeta/k, tau_s in s; "
            "participation = 1/(N ipr); bending_share = h^T H_bend h / h^T H h (every mode: ..._modes.csv)",
        ],
    )


def _plot(path, done, size):
    fig, axes = C.figure(1, 3, figsize=(14, 4.2))
    U = C.UNITS
    colours = {4**6: "tab:blue", 4**9: "tab:red", 4**7: "tab:green", 4**8: "tab:orange"}
    labelled = set()
    for (t, seed), m in sorted(done.items()):
        c = colours.get(int(t), "k")
        lab = None if t in labelled else C.age_label(t)
        labelled.add(t)
        ts = m["tau"] * U.time_unit
        axes[0].scatter(ts, m["pr"], s=4, color=c, alpha=0.5, label=lab)
        axes[1].scatter(ts, m["bend"], s=4, color=c, alpha=0.5, label=lab)
        for w in dict.fromkeys(m["window"]):  # each window's median, black-edged
            sel = m["window"] == w
            tw = np.median(ts[sel])
            axes[0].scatter(tw, np.median(m["pr"][sel]), s=28, color=c, edgecolor="k", zorder=3)
            axes[1].scatter(tw, np.nanmedian(m["bend"][sel]), s=28, color=c, edgecolor="k", zorder=3)
        centres = np.sqrt(TAU_EDGES[1:] * TAU_EDGES[:-1]) * U.time_unit
        axes[2].plot(centres, np.where(m["density_b"] > 0, m["density_b"], np.nan), color=c, lw=1, label=lab)
        axes[2].plot(
            centres,
            np.where(m["density0_b"] > 0, m["density0_b"], np.nan),
            color=c,
            lw=1,
            ls="--",
            label=None if lab is None else f"{lab}, kappa = 0 (non-floppy)",
        )
        if "density0_raw_b" in m:
            axes[2].plot(
                centres,
                np.where(m["density0_raw_b"] > 0, m["density0_raw_b"], np.nan),
                color=c,
                lw=0.6,
                ls=":",
                alpha=0.7,
                label=None if lab is None else f"{lab}, kappa = 0, KPM alone (floppy hump)",
            )
        for ax in axes:
            ax.axvline(m["tau_m"] * U.time_unit, color=c, lw=0.5, ls=":")
    lo, hi = [], []
    for m in done.values():
        lo.append(np.nanmin(m["tau"]) * U.time_unit)
        hi.append(np.nanmax(m["tau"][np.isfinite(m["tau"])]) * U.time_unit)
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlim(min(lo) / 2, max(hi) * 2)
        ax.set_xlabel("relaxation time tau (s)")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("participation ratio PR = 1/(N IPR)")
    axes[1].set_ylabel("bending share of mode energy")
    axes[1].set_ylim(-0.02, 1.02)
    axes[2].set_yscale("log")
    axes[2].set_ylabel("modes per decade of tau / 2N")
    C.panel(axes[0], "a", f"participation, L = {size} (large: window medians)")
    C.panel(axes[1], "b", "bending energy / total energy (dotted: tau_m)")
    C.panel(axes[2], "c", "density (KPM); kappa = 0: floppy modes removed / not")
    for ax in axes:
        ax.legend(fontsize=7, markerscale=3)
    return C.save(fig, path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="L = 40, 2 members, with the dense check")
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder (default: %(default)s)")
    p.add_argument("--seeds", type=int, nargs="+", help="seeds (default: the mode's)")
    p.add_argument("--times", type=int, nargs="+", help="ages in MCS (default: the mode's)")
    p.add_argument(
        "--stored",
        action="store_true",
        help="compute nothing: write the outputs of the members "
        "already in the store (the others are left out, and the CSVs say how many)",
    )
    args = p.parse_args(argv)
    try:
        na.files.check_output_dir(args.out)
    except na.InputError as exc:
        p.exit(2, f"nonaffine: error: {exc}\n")
    cfg = dict(MODES["quick" if args.quick else "full"])
    if args.seeds:
        cfg["seeds"] = tuple(args.seeds)
    if args.times:
        cfg["times"] = tuple(args.times)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    done = compute(cfg, out, dense_check=args.quick, stored=args.stored)
    if not done:
        print("mode_localisation: no member stored", file=sys.stderr)
        return 1
    for f in write_outputs(done, out, cfg["size"]):
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
