"""Both protocols side by side: the paper's boundary drive on a strip and the affine solvent
(Lees-Edwards, docs/bulk.md) on the periodic version of the same material.

Two materials, each as a strip (cut across y, top and bottom rows driven, balanced force) and
as a fully periodic cell (nothing cut; bulk protocol):

- the default peptide gel (the network of `nonaffine run`'s embedded scene: L = 40,
  theta = 0.525, xi = 10, t = 4096 MCS, seed 1, E_f = 1, the Metropolis kernel that scene
  names): strip = the spanning cluster cut to its rigid part (as `nonaffine run`), periodic =
  the same snapshot without the cut (rhombic cell, tilt L/2), cut to its rigid part that winds
  around y (``generate peptide --periodic --rigid --kernel metropolis``);
- a diluted triangular lattice, 40 x 40, p = 0.8, kappa = 1e-3 mu, seed 1: strip with intact
  boundary rows, periodic with ``periodic=True`` (other dilution, same statistics).

Per protocol: G' / G_aff (G_A, the Born term, in the bulk protocol), the local exponent
d ln G' / d ln w, and Gamma. Gamma is the paper's (mean over nodes of |U_y|^2 / |U|^2) under
both: for the bulk protocol of the total displacement per unit strain U_i = (y_i - <y>) x + dU_i
(the affine part measured from the nodes' mean height, as a balanced strip's is from its middle);
the Head-Levine-MacKintosh Gamma_bulk = <|dU|^2> / lbar^2 is in the CSV. Beside them, the
uniform strip (a perfect lattice under the same boundary drive): G' ~ w^(1/2) from geometry alone.

    python workflows/bulk_vs_boundary.py --out OUT      # about a minute here

Writes OUT/bulk_vs_boundary.csv (one row per frequency, columns per material and protocol),
OUT/bulk_vs_boundary_summary.csv (fits) and OUT/bulk_vs_boundary.png; prints the fits.
Simulation units (lattice spacing 1, k = 1 per contact, zeta = 1).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import uniform_strip_control  # noqa: E402

import nonaffine as na  # noqa: E402

atomic_write_text, format_csv = na.files.atomic_write_text, na.files.format_csv

OMEGA = np.logspace(-9, 2, 56)
PROBES = (1e-5, 1e-4, 1e-3, 1e-2)  # frequencies where the local exponents are tabulated


def materials(smoke: bool = False):
    """{name: (strip, periodic, label)}."""
    gen = na.generate
    L, mcs = 40, 4096  # the default gel (smoke too: smaller ones have no rigid spanning part)
    snap = gen.peptide_snapshots(L, 0.525, 10.0, [mcs], 1, kernel="metropolis")[-1]  # as the default scene
    strip = gen.map_snapshot(snap, rigid=True)
    per = gen.map_snapshot(snap, periodic=True, rigid=True)
    n = 16 if smoke else 40
    lat_s = gen.triangular(n, n, 0.8, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    lat_p = gen.triangular(n, n, 0.8, kappa=1e-3, seed=1, prune=True, periodic=True)
    return {
        "peptide": (strip, per, f"peptide gel L = {L}, t = {mcs} MCS"),
        "lattice": (lat_s, lat_p, f"diluted lattice {n} x {n}, p = 0.8, kappa = 1e-3"),
    }


def local_exponent(G_w):
    return np.gradient(np.log(np.abs(G_w)), np.log(OMEGA))


def both(strip, per) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        b = na.spectra(strip, OMEGA, balance=True, solver="auto", rtol=1e-6)
        s = na.spectra(per, OMEGA, protocol="affine-solvent", solver="auto", rtol=1e-6, keep_displacements=True)
    y = per.r_nc[:, 1]
    U = np.array(s.U_wd).reshape(OMEGA.size, per.n_nodes, 2)
    U[:, :, 0] += y - y.mean()  # total displacement per unit strain
    gamma_paper = na.analysis.nonaffinity(U.reshape(OMEGA.size, -1), 2).mean_w
    fb, fs = b.fit(), s.fit()
    return {
        "boundary": dict(
            G=b.G_storage_w / b.G_aff,
            Gl=b.G_loss_w / b.G_aff,
            Gamma=b.nonaffinity_w,
            exponent=local_exponent(b.G_storage_w),
            fit=fb,
            G_aff=b.G_aff,
            nodes=strip.n_nodes,
            solver=b.info.solver,
        ),
        "bulk": dict(
            G=s.G_storage_w / s.G_aff,
            Gl=s.G_loss_w / s.G_aff,
            Gamma=gamma_paper,
            Gamma_hlm=s.nonaffinity_bulk_w,
            exponent=local_exponent(s.G_storage_w),
            fit=fs,
            G_aff=s.G_aff,
            nodes=per.n_nodes,
            solver=s.info.solver,
            G_static=s.G_static,
        ),
    }


def plot(res, labels, control, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    style = {"boundary": ("C0", "boundary drive (strip)"), "bulk": ("C3", "affine solvent (periodic)")}
    for j, name in enumerate(res):
        for proto, (c, lab) in style.items():
            r = res[name][proto]
            f = r["fit"]
            ax[0, j].loglog(
                OMEGA, r["G"], "-", color=c, label=f"{lab}: G'/G_aff" if proto == "boundary" else f"{lab}: G'/G_A"
            )
            ax[0, j].loglog(OMEGA, r["Gl"], ":", color=c, lw=1)
            if np.isfinite(f.delta):
                w = np.geomspace(f.fit_omega_min, f.fit_omega_max, 8)
                k = np.interp(np.log(w[0]), np.log(OMEGA), np.log(r["G"]))
                ax[0, j].loglog(
                    w, np.exp(k) * (w / w[0]) ** f.delta * 1.8, "--", color=c, lw=1, label=f"fit delta = {f.delta:.2f}"
                )
            ax[1, j].semilogx(OMEGA, r["exponent"], "-", color=c, label=lab)
            ax[2, j].semilogx(OMEGA, r["Gamma"], "-", color=c, label=lab)
        ax[0, j].loglog(
            control["omega"],
            control["G_storage_over_G_aff"],
            "-",
            color="0.6",
            lw=1,
            label="uniform strip (no disorder)",
        )
        ax[1, j].semilogx(
            control["omega"],
            local_exponent(control["G_storage_over_G_aff"]),
            "-",
            color="0.6",
            lw=1,
            label="uniform strip",
        )
        ax[1, j].axhline(0.5, color="k", ls=":", lw=0.8)
        ax[0, j].set_title(f"({'ab'[j]}) {labels[name]}", fontsize=9)
        ax[0, j].set_ylabel("G' (solid), G'' (dotted) / G_aff (bulk: G_A)")
        ax[1, j].set_ylabel("local exponent d ln G' / d ln w")
        ax[1, j].set_ylim(-0.05, 1.1)
        ax[2, j].set_ylabel("Gamma = <|U_y|^2 / |U|^2>")
        ax[2, j].set_xlabel("omega zeta / k")
        ax[0, j].legend(fontsize=6.5, loc="upper left")
        ax[1, j].legend(fontsize=7, loc="upper left")
        ax[2, j].legend(fontsize=7, loc="lower left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder (default: %(default)s)")
    ap.add_argument("--smoke", action="store_true", help="16 x 16 versions (the test suite)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    mats = materials(args.smoke)
    res = {name: both(s, p) for name, (s, p, _) in mats.items()}
    labels = {name: lab for name, (_, _, lab) in mats.items()}
    control = uniform_strip_control(8, 16 if args.smoke else 40, OMEGA)
    command = f"command: python workflows/bulk_vs_boundary.py{' --smoke' if args.smoke else ''}"
    cols = {"omega": OMEGA}
    for name, r in res.items():
        for proto, v in r.items():
            cols[f"{name}_{proto}_G_storage_over_G_aff"] = v["G"]
            cols[f"{name}_{proto}_G_loss_over_G_aff"] = v["Gl"]
            cols[f"{name}_{proto}_local_exponent"] = v["exponent"]
            cols[f"{name}_{proto}_nonaffinity"] = v["Gamma"]
            if proto == "bulk":
                cols[f"{name}_bulk_nonaffinity_bulk"] = v["Gamma_hlm"]
    cols["uniform_strip_G_storage_over_G_aff"] = control["G_storage_over_G_aff"]
    comments = [
        "boundary: balanced boundary drive on the strip (G_aff the affine modulus); bulk: "
        "affine-solvent protocol on the periodic cell (G_aff read as G_A, the Born term)",
        "nonaffinity: <|U_y|^2/|U|^2> (bulk: total displacement (y - <y>) x + dU); nonaffinity_bulk: <|dU|^2>/lbar^2",
        command,
    ]
    atomic_write_text(out / "bulk_vs_boundary.csv", format_csv(cols, comments))
    summ = {
        k: []
        for k in (
            "material",
            "protocol",
            "nodes",
            "G_aff",
            "G0_over_G_aff",
            "delta",
            "fit_omega_min",
            "fit_omega_max",
            "omega_star",
            "Gamma0",
            *[f"exponent_at_{w:g}" for w in PROBES],
        )
    }
    for m, (name, r) in enumerate(res.items()):
        for q, (proto, v) in enumerate(r.items()):
            f = v["fit"]
            summ["material"].append(m)
            summ["protocol"].append(q)
            summ["nodes"].append(v["nodes"])
            summ["G_aff"].append(v["G_aff"])
            summ["G0_over_G_aff"].append(v["G"][0])
            for k in ("delta", "fit_omega_min", "fit_omega_max", "omega_star"):
                summ[k].append(getattr(f, k))
            summ["Gamma0"].append(v["Gamma"][0])
            for w in PROBES:
                summ[f"exponent_at_{w:g}"].append(float(np.interp(np.log(w), np.log(OMEGA), v["exponent"])))
            print(
                f"{name:8s} {proto:8s}: {v['nodes']} nodes ({v['solver']}), G_aff {v['G_aff']:.4g}, "
                f"G0/G_aff {v['G'][0]:.3g}, delta {f.delta:.3f} over {f.fit_omega_min:.2g}-"
                f"{f.fit_omega_max:.2g}, w* {f.omega_star:.2g}, Gamma0 {v['Gamma'][0]:.3f}, local exponent "
                + ", ".join(f"{e:.2f}" for e in (summ[f"exponent_at_{w:g}"][-1] for w in PROBES))
                + f" at w = {', '.join(f'{w:g}' for w in PROBES)}"
            )
    atomic_write_text(
        out / "bulk_vs_boundary_summary.csv",
        format_csv(
            {k: np.array(v, float) for k, v in summ.items()},
            comments
            + [
                "material 0 = peptide gel, 1 = diluted lattice; protocol 0 = boundary, 1 = bulk; "
                "delta: SpectrumFit (20-80 % rise window of ln G')"
            ],
        ),
    )
    if not args.smoke:
        plot(res, labels, control, out / "bulk_vs_boundary.png")
        print(f"figure: {out / 'bulk_vs_boundary.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
