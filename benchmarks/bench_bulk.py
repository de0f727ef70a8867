"""Cost of the bulk (affine-solvent) sweep against the boundary sweep on the same lattice.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_bulk.py [L]

Diluted triangular lattice L x L (default 64), p = 0.8, bending 1e-3, 41 frequencies
1e-8..1e2, krylov route: the boundary strip (intact boundary, balanced drive) and the fully
periodic lattice of the same seed. Prints both wall times, their ratio (measured in the same
run, so load cancels to first order) and the factorisations of each (the bulk sweep adds one
for u* = H^+ Xi).
"""

import sys
import time
import warnings

import numpy as np

from nonaffine.api import compute_spectra
from nonaffine.bulk import compute_bulk_spectra
from nonaffine.generators.triangular import diluted_triangular


def main(L: int = 64) -> None:
    w = np.logspace(-8, 2, 41)
    strip = diluted_triangular(L, L, 0.8, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    per = diluted_triangular(L, L, 0.8, kappa=1e-3, seed=1, prune=True, periodic=True)
    warnings.simplefilter("ignore", RuntimeWarning)
    t = time.perf_counter()
    a, _ = compute_spectra(strip, w, solver="krylov", balance=True)
    ta = time.perf_counter() - t
    t = time.perf_counter()
    b, _ = compute_bulk_spectra(per, w, solver="krylov")
    tb = time.perf_counter() - t
    print(f"L = {L}: boundary {ta:.2f} s ({a.info.n_factorizations} factorisations), bulk {tb:.2f} s "
          f"({b.info.n_factorizations} + 1 for u*; static part {b.timings['static']:.2f} s), "
          f"ratio {tb / ta:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 64)
