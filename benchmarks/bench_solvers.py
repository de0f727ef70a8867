"""Modal against direct: time and agreement for a frequency sweep, as ratios in one run.

    python benchmarks/bench_solvers.py [--sizes 12,20,28,36] [--n-omega 41]

Prints, per network size, the wall time of the dense eigen-decomposition + mode sum (modal) and
of one sparse LU per frequency (direct), the time of one sparse factorisation measured in the
same run (the unit), and the largest relative difference of G' and G'' between the two.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from nonaffine.api import compute_spectra
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian


def one_factorisation(H, omega=1e-2):
    A = (sp.csc_matrix(H, dtype=complex) + 1j * omega * sp.identity(H.shape[0], format="csc")).tocsc()
    t = time.perf_counter()
    spla.splu(A, permc_spec="COLAMD")
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="12,20,28,36")
    ap.add_argument("--n-omega", type=int, default=41)
    args = ap.parse_args()
    omega = np.logspace(-6, 2, args.n_omega)
    print(
        f"{'nodes':>6} {'dof':>6} {'t_LU [s]':>9} {'modal [s]':>10} {'direct [s]':>10} "
        f"{'modal/LU':>9} {'direct/LU':>9} {'max rel diff':>12}"
    )
    for n in (int(x) for x in args.sizes.split(",")):
        net = diluted_triangular(n, n, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
        H = assemble_hessian(net)
        t_lu = one_factorisation(H)
        t = time.perf_counter()
        m, _ = compute_spectra(net, omega, solver="modal", hessian=H)
        t_m = time.perf_counter() - t
        t = time.perf_counter()
        d, _ = compute_spectra(net, omega, solver="direct", hessian=H)
        t_d = time.perf_counter() - t
        diff = max(np.max(np.abs(m.G_storage_w / d.G_storage_w - 1)), np.max(np.abs(m.G_loss_w / d.G_loss_w - 1)))
        print(
            f"{net.n_nodes:6d} {net.n_dof:6d} {t_lu:9.4f} {t_m:10.3f} {t_d:10.3f} {t_m / t_lu:9.1f} "
            f"{t_d / t_lu:9.1f} {diff:12.2e}"
        )


if __name__ == "__main__":
    main()
