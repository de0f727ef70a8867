"""Cost of a prestrain sweep with spectra at every state against the spectra alone, and newton
against lammps per state (docs/prestrain.md, "Cost").

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_prestrain.py                # L = 32, 64, 128
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_prestrain.py 32 64 --states 40 --save rows.json

Per size L: the fully periodic diluted triangular lattice L x L (p = 0.8 unless --p, kappa 1e-4,
seed 1, pruned), ``--states`` strains log-spaced 1e-3 .. ``--max-strain``, 41 frequencies
1e-6 .. 1e2. Everything in this one process, after the imports and a warm-up (no start-up is
counted on either side):

- sweep: ``na.prestrain(net, strains, omega=W, out=DIR)`` (newton; minimisation, K and u* per
  state, the spectra at every state, the files);
- spectra: every state file DIR/states/state_NNN.data read back (``na.read_network(periodic=True)``)
  and ``na.spectra(state, W, protocol="affine-solvent")``, the same call as the sweep's: the
  response alone;
- newton and lammps: the static sweep (no spectra) with each minimiser, seconds per state.

The goal (issue 20): sweep <= 2 x spectra, i.e. the minimisation costs less than the response.
Prints a markdown table (seconds; ratio sweep / spectra; per state newton and lammps).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import nonaffine as na

W = np.logspace(-6, 2, 41)


def _timed(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


def bench(L: int, n_states: int, max_strain: float, p: float, lammps: bool) -> dict:
    net = na.generate.triangular(L, L, p, kappa=1e-4, seed=1, periodic=True, prune=True)
    strains = np.logspace(-3, np.log10(max_strain), n_states)
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = Path(tmp) / "sweep"
        res, t_sweep = _timed(lambda: na.prestrain(net, strains, omega=W, out=out, figures=False))
        files = sorted((out / "states").glob("state_*.data"))

        def spectra_of_files():
            for f in files:
                na.spectra(na.read_network(f, periodic=True), W, protocol="affine-solvent")

        _, t_spectra = _timed(spectra_of_files)
        static, t_newton = _timed(lambda: na.prestrain(net, strains))
        row = dict(
            L=L,
            n_nodes=net.n_nodes,
            n_dof=2 * net.n_nodes,
            states=len(res.states),
            flagged=sum(s.status != "ok" for s in res.states),
            sweep_s=t_sweep,
            spectra_s=t_spectra,
            ratio=t_sweep / t_spectra,
            newton_static_s=t_newton,
            newton_per_state_s=t_newton / len(static.states),
            newton_iterations=int(sum(s.iterations for s in static.states)),
        )
        if lammps:
            lam, t_lammps = _timed(lambda: na.prestrain(net, strains, minimiser="lammps"))
            row.update(
                lammps_static_s=t_lammps, lammps_per_state_s=t_lammps / len(lam.states), lammps_states=len(lam.states)
            )
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sizes", nargs="*", type=int, default=[32, 64, 128])
    ap.add_argument("--states", type=int, default=40, help="requested strains [40]")
    ap.add_argument("--max-strain", type=float, default=0.3, help="the last strain [0.3]")
    ap.add_argument("--p", type=float, default=0.8, help="bond probability [0.8]")
    ap.add_argument("--no-lammps", action="store_true", help="newton only")
    ap.add_argument("--save", help="also write the rows as JSON")
    a = ap.parse_args(argv)
    warm = na.generate.triangular(8, 8, a.p, kappa=1e-4, seed=1, periodic=True, prune=True)
    na.prestrain(warm, [0.01], omega=W[:3])  # imports and first calls, not counted
    if not a.no_lammps:
        na.prestrain(warm, [0.01], minimiser="lammps")
    rows = []
    print(
        "| L | dof | states (flagged) | sweep with spectra, s | 40 spectra from files, s | ratio | newton s/state | lammps s/state |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for L in a.sizes:
        r = bench(L, a.states, a.max_strain, a.p, not a.no_lammps)
        rows.append(r)
        print(
            f"| {L} | {r['n_dof']} | {r['states']} ({r['flagged']}) | {r['sweep_s']:.1f} | {r['spectra_s']:.1f} | "
            f"{r['ratio']:.2f} | {r['newton_per_state_s']:.3f} | {r.get('lammps_per_state_s', float('nan')):.3f} |",
            flush=True,
        )
        if a.save:
            Path(a.save).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
