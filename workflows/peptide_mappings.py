"""Contact against fibre mapping of the same peptide snapshots: the verdicts of issue 13.

For each seed one Monte Carlo run (xi = 10, theta = 0.525) gives snapshots at t = 4^6 and 4^9;
each snapshot is mapped by the contact mapping (pruned, rigid part) and by the fibre mapping
(hinged and welded crosslinks, rigid part), and every network gets

- G'(w) with the balanced drive (G0, w* two ways, G0 / (nu w*): ``na.analysis.units_comparison``),
- all modes with their bending share and the kappa = 0 control (``na.analysis.mode_energies``).

Then per mapping and age the pooled relaxation times of the members go to
``na.analysis.bimodal_verdict``, and G0 at the two ages of each seed to
``na.analysis.softening_verdict``. Writes ``members.csv`` and ``verdicts.csv`` (and
prints the verdicts) under ``--out``.

    python workflows/peptide_mappings.py --quick --out OUT    # L = 40, 10 seeds: 9 min here (load 15)

Not the paper's size: the paper has L = 256 and 25 seeds (issue 13, item 4, not run here).
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np

import nonaffine as na

A = na.analysis
atomic_write_text = na.files.atomic_write_text
TIMES = (4**6, 4**9)
MAPPINGS = {
    "contact": lambda s: na.generate.map_snapshot(s, "contact", prune=True),
    "fibre-hinged": lambda s: na.generate.map_snapshot(s, "fibre", crosslink="hinged"),
    "fibre-welded": lambda s: na.generate.map_snapshot(s, "fibre", crosslink="welded"),
    # not in the default set: layers that slide freely, c = n E_f / 12 (the lower bound)
    "fibre-welded-decoupled": lambda s: na.generate.map_snapshot(s, "fibre", crosslink="welded", bundle="decoupled"),
}
DEFAULT_MAPPINGS = ("contact", "fibre-hinged", "fibre-welded")
OMEGA = np.logspace(-9, 2, 45)
BANDS = ((0, 1), (1, 10), (10, 100), (100, np.inf))


def member(snap, name):
    t0 = time.perf_counter()
    row = dict(mapping=name, seed=snap.seed, mcs=snap.mcs, ok=0, reason="")
    try:
        net = na.rigid_part(MAPPINGS[name](snap))
    except na.NonaffineError as exc:
        row["reason"] = str(exc).split(":")[0][:60]
        return row, None
    # direct sparse solves: exact to round-off at every frequency (the modal route's error
    # estimate on these ill-conditioned networks can exceed its rtol)
    sp = na.spectra(net, OMEGA, balance=True, solver="direct")
    u = A.units_comparison(sp.omega_w, sp.G_storage_w, mcs=snap.mcs)
    me = A.mode_energies(net)
    row.update(
        ok=1,
        nodes=net.n_nodes,
        dof=net.n_dof,
        G_aff=sp.G_aff,
        G0=u.G0_sim,
        G0_over_Gaff=u.G0_sim / sp.G_aff,
        w_star_fit=u.omega_star_fit,
        w_star_rise=u.omega_star_rise,
        w_star_disagree=int(u.disagree),
        ratio_fit=u.ratio_fit,
        ratio_rise=u.ratio_rise,
        E_f_for_G0_Pa=u.E_f_for_G0,
        E_f_for_w_star_Pa=u.E_f_for_omega,
        n_floppy=me.n_floppy,
        n_floppy_kappa0=me.n_floppy0,
        mean_degree=2 * net.n_bonds / net.n_nodes,
        solve_error=sp.info.error_estimate,
        floppy_force_fraction=getattr(sp.info, "floppy_force_fraction", np.nan),
    )
    for lo, hi in BANDS:
        n, share = me.band_share(lo, hi)
        row[f"modes_tau_{lo:g}_{hi:g}"] = n
        row[f"bending_share_tau_{lo:g}_{hi:g}"] = share
    row["seconds"] = time.perf_counter() - t0
    return row, me


SUMMARY = (
    "nodes",
    "mean_degree",
    "G0_over_Gaff",
    "w_star_fit",
    "w_star_rise",
    "ratio_fit",
    "ratio_rise",
    "E_f_for_G0_Pa",
    "E_f_for_w_star_Pa",
    "n_floppy_kappa0_share",
    "bending_share_tau_0_1",
    "bending_share_tau_1_10",
    "bending_share_tau_10_100",
    "bending_share_tau_100_inf",
    "slow_mode_share",
)


def summarise(rows) -> str:
    """Medians over the successful members of each (mapping, age), as CSV text."""
    out = ["mapping,mcs,n_ok,n_failed,w_star_disagree," + ",".join(f"median_{k}" for k in SUMMARY)]
    for name in dict.fromkeys(r["mapping"] for r in rows):
        for t in TIMES:
            rs = [r for r in rows if r["mapping"] == name and int(r["mcs"]) == t]
            ok = [r for r in rs if int(r["ok"])]
            vals = []
            for k in SUMMARY:
                if k == "n_floppy_kappa0_share":
                    v = [float(r["n_floppy_kappa0"]) / float(r["dof"]) for r in ok]
                elif k == "slow_mode_share":  # modes with tau >= 10 among all modes
                    v = [(float(r["modes_tau_10_100"]) + float(r["modes_tau_100_inf"])) / float(r["dof"]) for r in ok]
                else:
                    v = [float(r[k]) if r[k] not in ("", None) else np.nan for r in ok]
                v = np.asarray(v, float)
                v = v[np.isfinite(v)]
                vals.append(f"{np.median(v):.4g}" if v.size else "nan")
            dis = sum(int(float(r["w_star_disagree"])) for r in ok)
            out.append(f"{name},{t},{len(ok)},{len(rs) - len(ok)},{dis}," + ",".join(vals))
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="L = 40, 10 seeds")
    p.add_argument("--size", type=int, help="lattice side (default 40 with --quick, else 64)")
    p.add_argument("--seeds", type=int, help="seeds 1..S (default 10)")
    p.add_argument("--out", default="peptide_mappings_out", help="output folder (default: %(default)s)")
    p.add_argument(
        "--mappings",
        default=",".join(DEFAULT_MAPPINGS),
        help=f"comma-separated subset of {', '.join(MAPPINGS)} (default: %(default)s)",
    )
    p.add_argument("--summarise", metavar="MEMBERS_CSV", help="only print the medians of an existing members.csv")
    args = p.parse_args(argv)
    if args.summarise:
        with open(args.summarise) as fh:
            rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
        print(summarise(rows))
        return 0
    names = [m for m in args.mappings.split(",") if m]
    bad = [m for m in names if m not in MAPPINGS]
    if bad or not names:
        p.exit(
            2,
            f"nonaffine: error: --mappings: unknown {', '.join(bad) or '(none given)'} "
            f"(known: {', '.join(MAPPINGS)})\n",
        )
    size = args.size or (40 if args.quick else 64)
    seeds = range(1, (args.seeds or 10) + 1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, modes = [], {}
    for seed in seeds:
        snaps = na.generate.peptide_snapshots(size, 0.525, 10.0, list(TIMES), seed=seed, kernel="rejection-free")
        for snap in snaps:
            for name in names:
                row, me = member(snap, name)
                rows.append(row)
                if me is not None:
                    modes[(name, snap.mcs, seed)] = me
                print(
                    f"seed {seed} t {snap.mcs} {name}: "
                    + (
                        f"{row['nodes']} nodes, G0/Gaff {row['G0_over_Gaff']:.3g}, {row['seconds']:.1f} s"
                        if row["ok"]
                        else f"failed ({row['reason']})"
                    ),
                    file=sys.stderr,
                    flush=True,
                )
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    buf.write(
        f"# peptide mappings, L = {size}, xi = 10, theta = 0.525, seeds {seeds.start}..{seeds.stop - 1}\n"
        "# simulation units: lattice spacing 1, k = E_f = 1 per layer, zeta = 1; ratio = G0 / (nu w*)\n"
        "# (E_f-free, docs/conventions.md Units); E_f_for_* in Pa reproduce the paper's 700 Pa / 240 rad/s\n"
    )
    w = csv.DictWriter(buf, fieldnames=keys, restval="")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out / "members.csv", buf.getvalue())
    vrows = []
    for name in names:
        for t in TIMES:
            ms = [m for (n, tt, _), m in modes.items() if n == name and tt == t]
            if not ms:
                continue
            tau = np.concatenate([m.tau_a for m in ms])
            tau0 = np.concatenate([m.tau0_a for m in ms])
            v = A.bimodal_verdict(tau, tau0)
            vrows.append(
                (name, f"bimodal t={t}", v.holds, f"{v.reason}; significance {v.significance:.1f}; {len(ms)} members")
            )
        g0 = {(r["seed"], r["mcs"]): r.get("G0_over_Gaff", np.nan) for r in rows if r["mapping"] == name}
        early = [g0.get((s, TIMES[0]), np.nan) for s in seeds]
        late = [g0.get((s, TIMES[1]), np.nan) for s in seeds]
        sv = A.softening_verdict(early, late)
        vrows.append(
            (
                name,
                "softens with age (G0/G_aff)",
                sv.softens,
                f"{sv.verdict}: ratio {sv.ratio:.3g}, 95 % interval [{sv.low:.3g}, {sv.high:.3g}], n = {sv.n}",
            )
        )
    text = "mapping,claim,holds,detail\n" + "".join(f'{a},{b},{int(c)},"{d}"\n' for a, b, c, d in vrows)
    atomic_write_text(out / "verdicts.csv", text)
    summary = summarise([{k: ("" if v is None else v) for k, v in r.items()} | {"ok": r["ok"]} for r in rows])
    atomic_write_text(out / "summary.csv", summary)
    print(text)
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
