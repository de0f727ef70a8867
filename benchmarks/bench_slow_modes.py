"""The member analysis's slow-mode and KPM kernels against a baseline timed in the same run
(issue 24, item 2).

    OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/bench_slow_modes.py --cache DIR [--mcs 4096]
        [--rounds 3] [--kernels reference,semi] [--kpm]

The network is the Fig. 2 member's (benchmarks/bench_member.py, the fibre mapping, welded
crosslinks, decoupled bundles, the rejection-free kernel) from the cache that
``bench_member.py --cache DIR`` writes, then its rigid part. Each round times, in CPU seconds
of this process (single threaded):

- ``unit``: one factorisation of H - sigma I (:func:`nonaffine.solvers.factorization.factorize_spd`,
  the shift of :func:`~nonaffine.solvers.partial.slowest_modes`): the baseline every other row
  is divided by, so that a loaded machine inflates numerator and denominator alike;
- ``slowest_modes(H, 300)`` with each kernel of ``--kernels``
  (:data:`nonaffine.solvers.partial.KERNELS`; ``reference``: the full block Gram-Schmidt of
  every group), with the rigid part's floppy space, as the analysis calls it;
- with ``--kpm``: the two KPM densities of the member (bending on, with the slow modes exact;
  kappa = 0 with the floppy modes counted by inertia), as the analysis calls them.

Printed: the median over the rounds of each row (s and units), and how the kernels' results
differ from the reference's (eigenvalues relative, the largest subspace angle of the K slowest,
floppy count, basis size, residual).
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_member import member_scene_of  # noqa: E402

from nonaffine.physics.hessian import assemble_hessian  # noqa: E402
from nonaffine.physics.rigidity import rigid_part  # noqa: E402
from nonaffine.pipeline.resolve import analysis_request  # noqa: E402
from nonaffine.solvers import factorization as fz  # noqa: E402
from nonaffine.solvers import partial  # noqa: E402
from nonaffine.solvers import spectral_density as sd  # noqa: E402
from nonaffine.solvers.policy import Needs  # noqa: E402


def cpu(f, *a, **kw):
    c = time.process_time()
    out = f(*a, **kw)
    return time.process_time() - c, out


def compare(ref, new) -> str:
    """How ``new`` (PartialModes) differs from ``ref``."""
    rel = np.abs(new.lambda_raw_a - ref.lambda_raw_a)[~ref.floppy_a] / np.abs(ref.lambda_raw_a[~ref.floppy_a])
    A, B = ref.h_da, new.h_da
    angle = np.linalg.norm(B - A @ (A.T @ B), 2)  # sin of the largest principal angle
    return (
        f"floppy {new.n_floppy} (ref {ref.n_floppy}), eigenvalues within {rel.max():.1e} relative, "
        f"largest subspace angle {angle:.1e}, basis {new.basis_dim} (ref "
        f"{ref.basis_dim}), residual {new.residual:.1e} (ref {ref.residual:.1e}), orthonormal to "
        f"{np.abs(new.h_da.T @ new.h_da - np.eye(new.h_da.shape[1])).max():.1e}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mcs", type=int, default=4096)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--k", type=int, default=300)
    ap.add_argument("--kernels", default=",".join(partial.KERNELS))
    ap.add_argument("--kpm", action="store_true")
    a = ap.parse_args(argv)
    opts = argparse.Namespace(
        kernel="rejection-free", mapping="fibre", crosslink="welded", bundle="decoupled", dangling=None
    )
    sc, name = member_scene_of(a.size, a.seed, a.mcs, opts)
    raw = pickle.loads((a.cache / f"{name}_L{a.size}_s{a.seed}_t{a.mcs}.pkl").read_bytes())
    net, rep = rigid_part(raw, floppy_tol=sc.solver.floppy_tol)
    kw = analysis_request(sc, needs=Needs(spectra=True, modes="auto", vectors=True, kappa0=True)).kwargs()
    H = assemble_hessian(net, bending_scale=kw.get("bending_scale", 1.0))
    H0 = assemble_hessian(net, bending_scale=0.0)
    space = rep.floppy_space
    lam_max = space.lambda_max
    print(
        f"# {name} t={a.mcs}: {net.n_nodes} nodes, {H.shape[0]} dof, {H.nnz} entries; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, load "
        f"{os.getloadavg()[0]:.1f}"
    )
    kernels = a.kernels.split(",")
    rows: dict[str, list[float]] = {}
    results = {}
    Hs = sp.csc_matrix(H) + partial.DEFAULT_SHIFT_REL * lam_max * sp.identity(H.shape[0], format="csc")
    for r in range(a.rounds):
        t, _ = cpu(fz.factorize_spd, Hs)
        rows.setdefault("unit: one factorisation of H - sigma I", []).append(t)
        for kern in kernels:
            t, pm = cpu(partial.slowest_modes, H, a.k, floppy_tol=kw.get("floppy_tol"), floppy=space, kernel=kern)
            rows.setdefault(f"slowest_modes(H, {a.k}), kernel {kern}", []).append(t)
            results[kern] = pm
        if a.kpm:
            slow = results[kernels[0]]
            t, _ = cpu(sd.relaxation_time_density, H, 1.0, slow=slow)
            rows.setdefault("KPM density, bending on", []).append(t)
            t, fc = cpu(sd.count_floppy, H0, floppy_tol=kw.get("floppy_tol"))
            rows.setdefault("kappa = 0: floppy count by inertia", []).append(t)
            t, _ = cpu(sd.relaxation_time_density, H0, 1.0, floppy=fc)
            rows.setdefault("kappa = 0: KPM density", []).append(t)
        print(f"# round {r + 1} done, load {os.getloadavg()[0]:.1f}", flush=True)
    unit = float(np.median(rows["unit: one factorisation of H - sigma I"]))
    w = max(len(k) for k in rows)
    print(f"{'kernel (median of ' + str(a.rounds) + ' rounds)':<{w}}  {'CPU s':>7}  {'units':>7}  rounds")
    for k, v in rows.items():
        med = float(np.median(v))
        print(f"{k:<{w}}  {med:7.2f}  {med / unit:7.2f}  {' '.join(f'{x:.2f}' for x in v)}")
    ref = results.get("reference")
    for kern, pm in results.items():
        if ref is not None and kern != "reference":
            print(f"# {kern} against reference: {compare(ref, pm)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
