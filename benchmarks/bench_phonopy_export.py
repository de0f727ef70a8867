"""Size and load time of the phonopy export (issue 14): the compact pair against the old yaml.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_phonopy_export.py [--nx 40] [--with-yaml]

Exports the analytic Hessian of the README's network (``nonaffine generate triangular --nx 40
--ny 40 --p 0.7 --kappa 1e-3 --seed 2 --prune --intact-boundary``: 1,598 nodes at the default
``--nx 40``) with :func:`nonaffine.interop.io.phonopy_io.export_phonopy`
(``phonopy_disp.yaml`` + gzip ``force_constants.hdf5``) and times ``phonopy.load`` on the pair,
the way docs/interop.md says to load it. The baseline, measured in the same run, is reading the
same force constants with h5py alone (``f["force_constants"][:]``), the least any reader of the
file must do; the ratio load / baseline is what to compare between machines. ``--with-yaml``
also writes and loads the self-contained ``phonopy_params.yaml`` (dense text; minutes at the
default size). Every load is checked against the Hessian (max relative difference printed).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=40, help="lattice size (default 40: 1,598 nodes)")
    ap.add_argument("--with-yaml", action="store_true", help="also the dense phonopy_params.yaml")
    args = ap.parse_args(argv)

    import h5py
    import phonopy

    from nonaffine.interop.io.phonopy_io import (
        export_force_constants,
        export_phonopy,
        force_constants_to_hessian,
    )
    from nonaffine.model.generators import diluted_triangular
    from nonaffine.physics.hessian import assemble_hessian

    net = diluted_triangular(args.nx, args.nx, 0.7, kappa=1e-3, seed=2, prune=True, intact_boundary=True)
    H = assemble_hessian(net)
    scale = abs(H).max()
    print(
        f"network: {net.n_nodes} nodes, {net.n_bonds} bonds; dense fc (N, N, 3, 3) "
        f"= {72 * net.n_nodes**2 / 1e6:.0f} MB in memory"
    )
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (yp, fp), t_write = timed(lambda: export_phonopy(net, H, d))
        fc, t_base = timed(lambda: h5py.File(fp, "r")["force_constants"][:])
        ph, t_load = timed(
            lambda: phonopy.load(yp, force_constants_filename=fp, is_symmetry=False, is_nac=False, log_level=0)
        )
        err = abs(force_constants_to_hessian(ph.force_constants) - H).max() / scale
        print(f"{'files':<46} {'size MB':>9} {'write s':>8} {'load s':>8} {'rel. err':>9}")
        print(
            f"{'phonopy_disp.yaml + force_constants.hdf5':<46} "
            f"{(yp.stat().st_size + fp.stat().st_size) / 1e6:9.2f} {t_write:8.2f} {t_load:8.2f} {err:9.1e}"
        )
        print(f"  (yaml {yp.stat().st_size / 1e6:.2f} MB, hdf5 {fp.stat().st_size / 1e6:.2f} MB)")
        print(f"baseline h5py read of force_constants: {t_base:.2f} s; load / baseline = {t_load / t_base:.1f}")
        if args.with_yaml:
            p, t_w = timed(lambda: export_force_constants(net, H, d / "phonopy_params.yaml"))
            ph2, t_l = timed(lambda: phonopy.load(p, produce_fc=False, is_symmetry=False, is_nac=False, log_level=0))
            err2 = abs(force_constants_to_hessian(ph2.force_constants) - H).max() / scale
            print(
                f"{'phonopy_params.yaml (dense text, old)':<46} {p.stat().st_size / 1e6:9.2f} "
                f"{t_w:8.2f} {t_l:8.2f} {err2:9.1e}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
