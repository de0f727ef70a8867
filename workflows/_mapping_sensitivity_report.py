"""The outputs of workflows/mapping_sensitivity.py: the preregistered outcomes per grid point and age
(docs/preregistration.md, sections 4-6), the verdict table and the figure.

Not a workflow of its own: ``write_outputs`` is called by mapping_sensitivity.py after each grid
point is complete, on the points done so far (a grid with fewer than 8 points is a reduced grid,
named so in every file and every verdict, the study-level words then not given).
"""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

import numpy as np

import nonaffine as na

sys.path.insert(0, str(Path(__file__).parent))
import _common as C  # noqa: E402

A = na.analysis
PAPER_RATIO = 0.57  # the paper's softening factor G0(4^9) / G0(4^6) (section 5)
MAGNITUDE = (PAPER_RATIO / 2, PAPER_RATIO * 2)  # within a factor 2 of it
BOOT, BOOT_SEED = 10_000, 25
GRID_SCALES = (0.03, 0.1, 0.3, 1.0)
NO_VERDICT = "too few seeds"  # softening_verdict's word for fewer than 10 paired seeds
MIN_SIGNIFICANCE = 5.0  # below: a verdict that holds is read as unresolved (verdicts.py)
COLUMNS = (
    "crosslink",
    "brace_scale",
    "bundle",
    "t",
    "n_seeds",
    "G0_ratio",
    "G0_ratio_lo",
    "G0_ratio_hi",
    "slow_fraction",
    "slow_fraction_kappa0_pure",
    "slow_fraction_kappa0_braces",
    "bimodal_members",
    "delta_median",
    "G0_over_nu_wstar_fit",
    "G0_over_nu_wstar_rise",
)


def grid_label(points, order) -> str:
    """ "full grid (8 points)" or, as section 8 names it, "reduced grid: decoupled x {1, 0.1}"."""
    if len(points) == len(order):
        return f"full grid ({len(order)} points)"
    parts = []
    for b in dict.fromkeys(b for b, _ in order):
        s = [f"{x:g}" for bb, x in order if bb == b and (bb, x) in points]
        if s:
            parts.append(f"{b} x {{{', '.join(s)}}}")
    return "reduced grid: " + "; ".join(parts)


def paired_bootstrap(log_ratio) -> tuple[float, float]:
    """95 % percentile interval of exp(mean ln ratio) over resampled seeds (section 4)."""
    r = np.asarray(log_ratio, float)
    if r.size < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(BOOT_SEED)  # one generator per point: its interval does not hang on the order
    means = r[rng.integers(0, r.size, size=(BOOT, r.size))].mean(axis=1)
    lo, hi = np.exp(np.percentile(means, [2.5, 97.5]))
    return float(lo), float(hi)


def _gmean(v) -> float:
    v = np.asarray(v, float)
    v = v[np.isfinite(v) & (v > 0)]
    return float(np.exp(np.log(v).mean())) if v.size else float("nan")


def _slow(hist_b, edges) -> float:
    """Fraction of all 2N modes with tau > TAU_SPLIT (bin centres), from a mean histogram."""
    centres, dlog = np.sqrt(edges[1:] * edges[:-1]), np.diff(np.log10(edges))
    sel = centres > C.TAU_SPLIT
    return float(np.nansum(np.asarray(hist_b)[sel] * dlog[sel]))


def _bimodal(members, which: int, edges):
    """(pooled verdict, members alone where it holds) with control ``which`` (1 braces, 2 pure)."""
    tau = [C.binned_taus(edges, m[0]["relaxation_b"], int(m[0]["n_dof"])) for m in members]
    tau0 = [C.binned_taus(edges, m[which]["relaxation_b"], int(m[0]["n_dof"])) for m in members]
    n = [int(m[0]["n_dof"]) for m in members]
    v = A.bimodal_verdict(np.concatenate(tau), np.concatenate(tau0), n_modes=sum(n))
    each = sum(A.bimodal_verdict(a, b, n_modes=k).holds for a, b, k in zip(tau, tau0, n))
    return v, int(each)


def point_outcomes(members: dict, seeds, times, edges) -> dict:
    """Every outcome of one grid point: {"softening", "softening_G0", "bootstrap", t: {...}}."""
    ok = {k: v for k, v in members.items() if all(int(x.get("ok", 1)) for x in v)}
    g = lambda s, t, aff: (  # noqa: E731
        ok[(s, t)][0]["G0"] / (ok[(s, t)][0]["G_aff"] if aff else 1.0) if (s, t) in ok else np.nan
    )
    early, late = times[0], times[-1]
    e, lt = np.array([g(s, early, True) for s in seeds]), np.array([g(s, late, True) for s in seeds])
    pair = np.isfinite(e) & np.isfinite(lt) & (e > 0) & (lt > 0)
    res = {
        "softening": A.softening_verdict(e, lt),
        "softening_G0": A.softening_verdict([g(s, early, False) for s in seeds], [g(s, late, False) for s in seeds]),
        "bootstrap": paired_bootstrap(np.log(lt[pair] / e[pair])),
    }
    for t in times:
        ms = [ok[(s, t)] for s in seeds if (s, t) in ok]
        mean = lambda i: np.mean([m[i]["relaxation_b"] for m in ms], axis=0)  # noqa: E731
        pure, pure_each = _bimodal(ms, 2, edges)
        braces, braces_each = _bimodal(ms, 1, edges)
        res[t] = dict(
            n_seeds=len(ms),
            n_failed=len(seeds) - len(ms),
            slow_fraction=_slow(mean(0), edges),
            slow_fraction_kappa0_pure=_slow(mean(2), edges),
            slow_fraction_kappa0_braces=_slow(mean(1), edges),
            bimodal_pure=pure,
            bimodal_members=pure_each,
            bimodal_braces=braces,
            bimodal_members_braces=braces_each,
            delta_median=float(np.nanmedian([m[0]["delta"] for m in ms])),
            G0_over_nu_wstar_fit=_gmean([m[0]["ratio_fit"] for m in ms]),
            G0_over_nu_wstar_rise=_gmean([m[0]["ratio_rise"] for m in ms]),
            floppy_pure=float(np.mean([m[2]["n_floppy"] / m[2]["n_dof"] for m in ms])),
            floppy_braces=float(np.mean([m[1]["n_floppy"] / m[1]["n_dof"] for m in ms])),
        )
    return res


def _csv_text(names, rows, comments) -> str:
    """The layout of every nonaffine CSV (names, ``#`` comments, rows), with text columns."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for c in comments:
        buf.write(f"# {c}\n")
    for r in rows:
        w.writerow([f"{x:.6g}" if isinstance(x, float) else x for x in r])
    return buf.getvalue()


def _holds(v) -> str:
    if not v.holds:
        return "does not hold"
    return "holds" if v.significance >= MIN_SIGNIFICANCE else "holds, unresolved (significance < 5)"


def select_l256(out: dict) -> tuple:
    """The L = 256 point of section 6 from the points run: (point, rule)."""
    key = lambda p: (p[1], p[0] == "decoupled")  # noqa: E731  largest brace_scale, decoupled first
    ages = lambda p: [t for t in out[p] if isinstance(t, int) and out[p][t]["bimodal_pure"].holds]  # noqa: E731
    ts = {t for p in out for t in out[p] if isinstance(t, int)}
    both = [p for p in out if len(ages(p)) == len(ts)]
    if both:
        return max(both, key=key), "rule 1 (bimodal, pure control, at both ages)"
    one = [p for p in out if ages(p)]
    if one:
        return max(one, key=key), "rule 2 (bimodal, pure control, at one age)"
    verdict = lambda p: out[p]["softening"].verdict if p in out else NO_VERDICT  # noqa: E731
    # "too few seeds" is no verdict (section 2): it differs from none, and none differs from it
    ref = lambda p: verdict((p[0], 1.0))  # noqa: E731
    flip = [p for p in out if NO_VERDICT not in (verdict(p), ref(p)) and verdict(p) != ref(p)]
    if flip:
        return max(flip, key=key), "rule 3 (softening verdict differs from brace_scale = 1)"
    return ("decoupled", 0.03), "rule 4 (no earlier rule selects)"


def study_words(out: dict, order, label: str) -> list[tuple[str, str]]:
    """Section 5's study-level words (full grid only) and the descriptive OLS slopes."""
    rows = []
    soft = [p for p in out if out[p]["softening"].verdict == "softens"]
    mag = [p for p in soft if MAGNITUDE[0] <= out[p]["softening"].ratio <= MAGNITUDE[1]]
    if len(out) < len(order):
        rows.append(("softening, study", f"not given ({label})"))
        rows.append(("bimodality, study", f"not given ({label})"))
    else:
        n = len(soft)
        per_law = any(all((b, s) in soft for bb, s in order if bb == b) for b in ("coupled", "decoupled"))
        word = "reproduced" if n == len(order) else "partly" if (n >= 4 or per_law) else "not reproduced"
        none = sum(out[p]["softening"].verdict == NO_VERDICT for p in out)
        rows.append(("softening, study", f"{word}: {n} of {len(order)} points soften ({none} without a verdict)"))
        both = [p for p in out if all(out[p][t]["bimodal_pure"].holds for t in out[p] if isinstance(t, int))]
        strong = [
            p
            for p in both
            if all(out[p][t]["bimodal_pure"].significance >= MIN_SIGNIFICANCE for t in out[p] if isinstance(t, int))
        ]
        some = [p for p in out if any(out[p][t]["bimodal_pure"].holds for t in out[p] if isinstance(t, int))]
        word = (
            "reproduced at L = 128 at both ages with significance >= 5 (the words need L = 256 too)"
            if strong
            else "partly"
            if some
            else "not reproduced"
        )
        rows.append(("bimodality, study (pure control)", word))
    rows.append(("softening magnitude", f"within a factor 2 of {PAPER_RATIO} at {len(mag)} of {len(out)} points run"))
    for b in ("decoupled", "coupled"):
        pts = [(bb, s) for bb, s in order if bb == b]
        if all(p in out for p in pts):
            x = np.log([s for _, s in pts])
            y = np.log([out[p]["softening"].ratio for p in pts])
            rows.append((f"OLS slope of ln R on ln brace_scale, {b} (descriptive)", f"{np.polyfit(x, y, 1)[0]:.4g}"))
        else:
            rows.append((f"OLS slope of ln R on ln brace_scale, {b} (descriptive)", f"not given ({label})"))
    return rows


def write_outputs(out_dir, tag, mode, seeds, bad, done, times, edges, order) -> list[Path]:
    out_dir = Path(out_dir)
    out = {p: point_outcomes(m, seeds, times, edges) for p, m in done.items()}
    label = grid_label(set(out), order)
    head = [
        C.units_line(),
        f"{label} | docs/preregistration.md (issue 25); peptide gel theta = 0.525, xi = 10, L = {mode['size']}, "
        "rejection-free kernel; fibre mapping, welded crosslinks, one rigid node set per snapshot (brace_scale 1, "
        "decoupled); balanced drive",
        f"seeds {seeds} (a seed counts when both snapshots have a rigid spanning part; not counting: {bad or 'none'})",
    ]
    rows = []
    for p in order:
        if p not in out:
            continue
        o = out[p]
        lo, hi = o["bootstrap"]
        for t in times:
            a = o[t]
            rows.append(
                ["welded", float(p[1]), p[0], int(t), a["n_seeds"], o["softening"].ratio, lo, hi]
                + [a[k] for k in COLUMNS[8:11]]
                + [a["bimodal_members"]]
                + [a[k] for k in COLUMNS[12:]]
            )
    main = out_dir / f"mapping_sensitivity{tag}.csv"
    na.files.atomic_write_text(
        main,
        _csv_text(
            COLUMNS,
            rows,
            head
            + [
                "G0_ratio: R = exp(mean over seeds of ln (G0/G_aff)(4^9) / (G0/G_aff)(4^6)), paired by seed, the same on "
                "both rows of a point; _lo, _hi: paired bootstrap 95 % percentile interval (10,000 resamples, numpy "
                "default_rng(25)); the verdict's t interval: the _verdicts file",
                "slow_fraction: modes with tau > 10 zeta/k over all 2N, from the members' mean histogram; _kappa0_pure: "
                "bending and braces off (floppy modes counted exactly, in no band); _kappa0_braces: bending off, braces "
                "kept at their brace_scale (today's control)",
                "bimodal_members: members alone where bimodal_verdict holds with the pure control; delta_median: median "
                "fit exponent; G0_over_nu_wstar_*: geometric mean over members of G0 / (nu w*), w* by the fit crossing / "
                "by G' = 1.5 G0 (E_f-free)",
            ],
        ),
    )
    return [
        main,
        _write_verdicts(out_dir / f"mapping_sensitivity{tag}_verdicts.csv", out, order, times, head, label),
    ] + [_plot(out_dir / f"mapping_sensitivity{tag}.png", out, order, times, label, mode["size"])]


def _write_verdicts(path, out, order, times, head, label) -> Path:
    rows = []
    for p in order:
        if p not in out:
            continue
        o = out[p]
        b, s = p
        for key, what in (("softening", "G0/G_aff"), ("softening_G0", "G0 alone (secondary)")):
            v = o[key]
            words = ""
            if key == "softening":
                mag = v.verdict == "softens" and MAGNITUDE[0] <= v.ratio <= MAGNITUDE[1]
                words = f"; direction: {'yes' if v.verdict == 'softens' else 'no'}, magnitude: {'yes' if mag else 'no'}"
                words += f"; paired bootstrap [{o['bootstrap'][0]:.4g}, {o['bootstrap'][1]:.4g}]"
            rows.append(
                [b, s, times[-1], f"softens with age, {what}", int(v.verdict == "softens"), v.ratio, v.low, v.high]
                + [f"{v.verdict} ({label}): 95 % t interval of the mean ln ratio, n = {v.n} paired seeds{words}"]
            )
        for t in times:
            a = o[t]
            for key, each, what in (
                ("bimodal_pure", "bimodal_members", "pure kappa = 0 control (primary)"),
                ("bimodal_braces", "bimodal_members_braces", "today's control, braces kept"),
            ):
                v = a[key]
                rows.append(
                    [b, s, t, f"bimodal, slow peak gone at kappa = 0, {what}, pooled", int(v.holds), v.slow_weight]
                    + [np.nan, np.nan]
                    + [
                        f"{_holds(v)} ({label}): {v.reason}; significance {v.significance:.1f}; "
                        f"{a['n_seeds']} members pooled; holds in {a[each]} of {a['n_seeds']} members alone"
                    ]
                )
            for key, what in (("floppy_pure", "pure control"), ("floppy_braces", "today's control")):
                rows.append(
                    [
                        b,
                        s,
                        t,
                        f"floppy fraction, {what}",
                        -1,
                        a[key],
                        np.nan,
                        np.nan,
                        "mean over members of n_floppy / 2N",
                    ]
                )
            rows.append(
                [b, s, t, "failed members", -1, float(a["n_failed"]), np.nan, np.nan, "counting seeds without a result"]
            )
    pick, rule = select_l256(out)
    study = study_words(out, order, label) + [
        ("L = 256 point, section 6", f"{pick[0]} x {pick[1]:g} by {rule}, applied to the points run ({label})")
    ]
    rows += [["", np.nan, "", claim, -1, np.nan, np.nan, np.nan, text] for claim, text in study]
    na.files.atomic_write_text(
        path,
        _csv_text(
            ("bundle", "brace_scale", "t", "claim", "holds", "value", "low", "high", "detail"),
            rows,
            head
            + [
                "holds: 1 yes, 0 no, -1 a number, not a claim; value: the ratio R, the slow weight or the number; low, "
                "high: the 95 % t interval that decides (verdicts.softening_verdict)",
                "bimodal: verdicts.bimodal_verdict on the members' 0.1-decade histograms pooled (as workflows/"
                "fig2_spectra.py); holding with significance below 5 is read as unresolved",
                f"softening words per point: direction when the verdict is 'softens', magnitude when also "
                f"{MAGNITUDE[0]:.3g} <= R <= {MAGNITUDE[1]:.3g} (the paper's {PAPER_RATIO} within a factor 2)",
            ],
        ),
    )
    return path


def _plot(path, out, order, times, label, size) -> Path:
    fig, ax = C.figure(2, 3, figsize=(14, 7.5))
    ax = ax.ravel()
    marks = {times[0]: "o", times[-1]: "s"}
    for i, b in enumerate(("decoupled", "coupled")):
        pts = sorted((s for bb, s in order if bb == b and (bb, s) in out))
        if not pts:
            continue
        col = f"C{i}"
        o = [out[(b, s)] for s in pts]
        R = np.array([x["softening"].ratio for x in o])
        boot = np.array([x["bootstrap"] for x in o])
        tint = np.array([(x["softening"].low, x["softening"].high) for x in o])
        ax[0].errorbar(
            np.array(pts) * (1.04 if i else 0.97),
            R,
            yerr=np.abs(boot.T - R),
            fmt="o-",
            color=col,
            capsize=3,
            label=f"{b} (bootstrap 95 %)",
        )
        ax[0].errorbar(
            np.array(pts) * (1.08 if i else 0.93), R, yerr=np.abs(tint.T - R), fmt="none", color=col, alpha=0.5, lw=3
        )
        for t in times:
            lab = f"{b}, {C.age_label(t)}"
            y = lambda k: [x[t][k] for x in o]  # noqa: E731
            ax[1].plot(pts, y("slow_fraction"), marks[t] + "-", color=col, label=lab)
            ax[2].plot(pts, y("slow_fraction_kappa0_pure"), marks[t] + "--", color=col, label=f"{lab}, pure")
            ax[2].plot(
                pts,
                y("slow_fraction_kappa0_braces"),
                marks[t] + ":",
                color=col,
                mfc="none",
                label=f"{lab}, braces kept",
            )
            ax[3].plot(
                pts,
                [x[t]["bimodal_members"] / max(x[t]["n_seeds"], 1) for x in o],
                marks[t] + "-",
                color=col,
                label=lab,
            )
            ax[4].plot(pts, y("delta_median"), marks[t] + "-", color=col, label=lab)
            ax[5].plot(pts, y("G0_over_nu_wstar_fit"), marks[t] + "-", color=col, label=f"{lab}, fit crossing")
            ax[5].plot(
                pts, y("G0_over_nu_wstar_rise"), marks[t] + "--", color=col, mfc="none", label=f"{lab}, G' = 1.5 G0"
            )
    ax[0].axhline(1.0, color="k", lw=0.6)
    ax[0].axhline(PAPER_RATIO, color="grey", ls="--", lw=0.8, label=f"paper {PAPER_RATIO}")
    ax[0].axhspan(*MAGNITUDE, color="grey", alpha=0.12, label="within x2 of the paper")
    titles = (
        (r"softening $R = G_0(4^9)/G_0(4^6)$ (thick: t interval)", "R", True),
        (r"slow fraction ($\tau > 10\,\zeta/k$)", "fraction of 2N modes", False),
        (
            r"slow fraction at $\kappa = 0$: pure (--), braces kept (:)",
            "fraction of 2N modes",
            True,
        ),
        ("members bimodal alone (pure control)", "fraction of members", False),
        (r"median fit exponent $\delta$", r"$\delta$", False),
        (r"$G_0 / (\nu\, \omega^*)$, geometric mean", "E_f-free", True),
    )
    for i, (a, (title, ylab, logy)) in enumerate(zip(ax, titles)):
        a.set_xscale("log")
        a.set_xlim(0.02, 1.6)  # the whole grid, whatever has been run
        a.set_xticks(GRID_SCALES, [f"{x:g}" for x in GRID_SCALES])
        a.tick_params(axis="x", which="minor", bottom=False, labelbottom=False)
        if logy:
            a.set_yscale("log")
        a.set(xlabel="brace_scale", ylabel=ylab)
        C.panel(a, "abcdef"[i], title)
        a.legend(frameon=False, fontsize=6)
    ax[3].set_ylim(-0.05, 1.05)
    fig.suptitle(f"mapping sensitivity, L = {size}, welded crosslinks ({label})", fontsize=9)
    return C.save(fig, path)
