"""Bulk rheology near the rigidity threshold: the exponent Delta of G* ~ (i w)^Delta.

Diluted periodic triangular lattices with central forces (kappa = 0) at p = 0.66, in the
affine-solvent protocol (docs/bulk.md). For G* ~ (i w)^Delta the phase angle is Delta pi / 2,
so each member's Delta is the mean of (2 / pi) arg G*(w) over its scaling window, the
frequencies where 3 G(0) < |G*| < G_A / 3 (between the static plateau and the affine limit),
and its slope d ln|G*| / d ln w over the same window is reported beside it. Members without
a static modulus (G(0) <= 1e-8 G_A: the finite lattice is not rigid, G'' ~ w at low w) have
no lower plateau and are counted, not used. Yucht, Sheinman and Broedersz (Soft Matter 2013)
report Delta = 0.41, effective-medium theory 1/2.

    python workflows/bulk_rheology.py --quick --out OUT   # L = 32, 64, 4 seeds each

Writes OUT/bulk_delta.csv (one row per member) and prints the summary per size. The
simulation units are those of the lattice (spacing 1, mu = 1, zeta = 1); no experimental units.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from nonaffine.bulk import compute_bulk_spectra
from nonaffine.generators.triangular import diluted_triangular
from nonaffine.io.atomic import atomic_write_text
from nonaffine.outputs import format_csv

SIZES = {"smoke": ((16,), 2), "quick": ((32, 64), 4), "full": ((32, 64, 128), 8)}
P = 0.66
OMEGA = np.logspace(-9, 2, 45)
RIGID = 1e-8  # G(0) / G_A below this: not rigid (no static plateau)


def member(L: int, seed: int):
    net = diluted_triangular(L, L, P, kappa=0.0, seed=seed, periodic=True, prune=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        s, _ = compute_bulk_spectra(net, OMEGA, solver="auto", rtol=1e-6)
    G = s.G_storage_w + 1j * s.G_loss_w
    phase = 2 * np.angle(G) / np.pi
    slope = np.gradient(np.log(np.abs(G)), np.log(OMEGA))
    rigid = s.G_static > RIGID * s.G_aff
    win = (np.abs(G) > 3 * s.G_static) & (np.abs(G) < s.G_aff / 3) if rigid else np.zeros(G.size, bool)
    nan = float("nan")
    return dict(L=L, seed=seed, n_nodes=net.n_nodes, G_static_over_G_A=s.G_static / s.G_aff,
                rigid=float(rigid), n_window=float(win.sum()),
                delta_phase=float(phase[win].mean()) if win.sum() >= 2 else nan,
                delta_slope=float(slope[win].mean()) if win.sum() >= 2 else nan,
                max_error=float(s.error_w.max()))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="L = 32, 64, 4 seeds (minutes here)")
    g.add_argument("--smoke", action="store_true", help="L = 16, 2 seeds (the test suite)")
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder")
    args = p.parse_args(argv)
    mode = "smoke" if args.smoke else "quick" if args.quick else "full"
    sizes, n_seeds = SIZES[mode]
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    rows = [member(L, seed) for L in sizes for seed in range(1, n_seeds + 1)]
    cols = {k: np.array([r[k] for r in rows], float) for k in rows[0]}
    comments = [f"bulk (affine-solvent) protocol, diluted periodic triangular lattice p = {P}, "
                "kappa = 0, mu = 1, zeta = 1 (simulation units)",
                "delta_phase: mean (2/pi) arg G* over 3 G(0) < |G*| < G_A/3; delta_slope: "
                "mean d ln|G*| / d ln w there; rigid = 0: no static plateau (not used)",
                f"command: python workflows/bulk_rheology.py --{mode}"]
    atomic_write_text(out / "bulk_delta.csv", format_csv(cols, comments))
    for L in sizes:
        d = cols["delta_phase"][(cols["L"] == L) & np.isfinite(cols["delta_phase"])]
        n_all = int((cols["L"] == L).sum())
        if d.size:
            err = d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else float("nan")
            print(f"L = {L}: Delta = {d.mean():.3f} +- {err:.3f} (standard error, {d.size} of "
                  f"{n_all} members rigid)")
        else:
            print(f"L = {L}: no rigid member of {n_all}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
