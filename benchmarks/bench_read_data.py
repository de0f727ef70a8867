"""Speed of the LAMMPS data-file reader, as a ratio against a baseline measured in the same run.

    python benchmarks/bench_read_data.py [--size 200] [--repeat 5]

The test suite only checks that a 40,000-atom file reads back exactly (tests/test_lammps_data.py,
``test_reads_40k_atoms``); its time lives here. The baseline is the least any reader must do:
split the text into words and convert them all to float64 (``np.array(text.split(), float)``).
The ratio reader / baseline is what to compare between machines and commits; the best of
``--repeat`` runs is reported, because the machine is shared.
"""

from __future__ import annotations

import argparse
import io
import time

import numpy as np

from nonaffine.interop.io.lammps_data import format_lammps_data, read_lammps_data
from nonaffine.model.generators import diluted_triangular


def best_of(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=200, help="an L x L triangular lattice (default 200)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    net = diluted_triangular(args.size, args.size, 1.0, kappa=1e-3)
    text = format_lammps_data(net)
    words = [w for w in text.split() if w.replace(".", "", 1).replace("-", "", 1).replace("e", "", 1).isdigit()]
    numbers = " ".join(words)
    t_base = best_of(lambda: np.array(numbers.split(), float), args.repeat)
    t_read = best_of(lambda: read_lammps_data(io.StringIO(text)), args.repeat)
    print(f"{net.n_nodes} atoms, {net.n_bonds} bonds, {net.n_triplets} angles, {len(text) / 1e6:.1f} MB")
    print(f"baseline (split + float of every number): {t_base:.3f} s")
    print(f"read_lammps_data:                         {t_read:.3f} s  (ratio {t_read / t_base:.1f})")


if __name__ == "__main__":
    main()
