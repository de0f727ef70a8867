"""The relaxation-time distribution by KPM (slow modes exact) against the exact histogram.

    OPENBLAS_NUM_THREADS=2 python benchmarks/bench_density_exact.py [--nx 100] [--modes 200]

The network is the diluted triangular lattice of the other benchmarks (p = 0.7, kappa = 1e-3 mu,
pruned, intact boundary rows); nx = 100 gives 19,978 dof, the largest size whose dense
eigenvalues (3.2 GB, about 14 minutes on two cores) fit in a run here. Prints the times and the
total-variation distance 1/2 sum |P_kpm - P_exact| dlog10(tau) on the same bins.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import scipy.linalg as sla


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=100)
    ap.add_argument("--modes", type=int, default=200)
    args = ap.parse_args(argv)

    from nonaffine.model.generators import diluted_triangular
    from nonaffine.observables import moduli as obs
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.solvers import partial, spectral_density

    net = diluted_triangular(args.nx, args.nx, 0.7, kappa=1e-3, seed=1, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    t = time.perf_counter()
    pm = partial.slowest_modes(H, args.modes)
    t_modes = time.perf_counter() - t
    t = time.perf_counter()
    dens = spectral_density.relaxation_time_density(H, 1.0, slow=pm)
    t_density = time.perf_counter() - t
    t = time.perf_counter()
    lam = sla.eigvalsh(H.toarray(), driver="evr")
    t_exact = time.perf_counter() - t
    exact = obs.relaxation_time_distribution(obs.relaxation_times(lam, 1.0), edges=dens.histogram.edges)
    width = np.diff(np.log10(exact.edges))
    tv = float(0.5 * np.sum(np.abs(exact.values - dens.histogram.values) * width))
    print(
        json.dumps(
            dict(
                dof=H.shape[0],
                modes=args.modes,
                t_modes=round(t_modes, 1),
                t_density=round(t_density, 1),
                t_exact=round(t_exact, 1),
                tv=tv,
                floppy_dense=int((np.abs(lam) <= 1e-10 * lam[-1]).sum()),
                floppy_partial=pm.n_floppy,
            )
        )
    )


if __name__ == "__main__":
    main()
