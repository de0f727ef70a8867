"""Cost of one hydrodynamic sweep (route hydro-krylov) against the free-draining krylov sweep.

On diluted triangular lattices (p = 0.8, bending 1e-3 of stretching, balanced shear drive,
periodic RPY with a = 0.5, zeta = 1), 61 frequencies 1e-8..1e2, rtol 1e-6, from 1,000 to
34,000 nodes: wall time of the hydro-krylov sweep (FFT mobility products, nonaffine.physics.mobility_fft)
and of the free-draining krylov sweep of the same network, their ratio, the subspace dimension,
the mobility products, and (up to ``--dense`` nodes) the dense pencil route's time and the
largest relative error of G', G'' of hydro-krylov against it beside its estimate.

Timings: one BLAS thread on a shared machine; the ratio is what counts. A size stops the table
when the previous size's hydro sweep took more than ``--budget`` seconds extrapolated (x 2.5).

    python benchmarks/bench_hydro_scaling.py --quick        # 1,024 and 2,025 nodes (dense check)
    python benchmarks/bench_hydro_scaling.py                # up to 33,856 nodes
    python benchmarks/bench_hydro_scaling.py --peptide      # the default peptide gel against the pencil
    python benchmarks/bench_hydro_scaling.py --agreement    # the routes' error against the pencil, and estimates
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from nonaffine.model.generators import diluted_triangular  # noqa: E402
from nonaffine.physics.drive import shear_drive  # noqa: E402
from nonaffine.physics.hessian import assemble_hessian  # noqa: E402
from nonaffine.physics.mobility import friction_for  # noqa: E402
from nonaffine.solvers import hydro_krylov, pencil  # noqa: E402


def free_draining_sweep(H, f_d, omega_w, zeta, rtol, read_d):
    """The free-draining krylov sweep (one-place adapter: its signature is being changed)."""
    from nonaffine.solvers import krylov

    try:
        out = krylov.solve_arrays(H, f_d, omega_w, drag=zeta, rtol=rtol, read_d=read_d)
    except TypeError:
        out = krylov.solve_arrays(H, f_d, omega_w, drag=zeta, rtol=rtol)
    return out[0], out[1]


def moduli_error(g_ref, g):
    G0, G1 = 1.0 / g_ref, 1.0 / g
    return float(
        np.max(np.maximum(np.abs(G1.real - G0.real) / np.abs(G0.real), np.abs(G1.imag - G0.imag) / np.abs(G0.imag)))
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="lattice sides nx = ny")
    ap.add_argument("--dense", type=int, default=2100, help="nodes up to which the dense pencil runs")
    ap.add_argument("--budget", type=float, default=600.0, help="seconds per sweep at most")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--peptide", action="store_true", help="only the default scene's peptide gel")
    ap.add_argument(
        "--agreement",
        action="store_true",
        help="SOLVERS['hydro-krylov'] against SOLVERS['pencil']: error and estimate (tests/test_hydro_route.py)",
    )
    args = ap.parse_args(argv)
    if args.peptide:
        return peptide(args.rtol)
    if args.agreement:
        return agreement()
    sizes = args.sizes or ([32, 45] if args.quick else [32, 45, 64, 91, 128, 184])
    omega_w = np.logspace(-8, 2, 61)
    print(
        "| nodes | free-draining krylov | hydro-krylov | ratio | dim | M products (inner) | build FFT table "
        "| dense pencil | error vs pencil | estimate |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    last = 0.0
    for nx in sizes:
        if last * 2.5 > args.budget:
            print(f"| {nx * nx:,} | (stopped: the last sweep took {last:.0f} s) |")
            break
        net = diluted_triangular(nx, nx, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
        H = assemble_hessian(net)
        dr = shear_drive(net, balance=True)
        t = time.perf_counter()
        _, info_fd = free_draining_sweep(H, dr.f_d, omega_w, 1.0, args.rtol, dr.r_d)
        t_fd = time.perf_counter() - t
        fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=net.box_x)
        t = time.perf_counter()
        fr.mobility_operator(net.n_dof)
        t_tab = time.perf_counter() - t
        t = time.perf_counter()
        U, info, _ = hydro_krylov.solve_arrays(H, dr.f_d, omega_w, mobility=fr, rtol=args.rtol, read_d=dr.r_d)
        t_hk = time.perf_counter() - t
        last = t_hk
        dense, err = "-", "-"
        if net.n_nodes <= args.dense:
            t = time.perf_counter()
            Up, _, _ = pencil.solve_arrays(H, dr.f_d, omega_w, mobility=fr, dimension=2)
            dense = f"{time.perf_counter() - t:.1f} s"
            err = f"{moduli_error(Up @ dr.r_d, U @ dr.r_d):.1e}"
        x = info.extra
        print(
            f"| {net.n_nodes:,} | {t_fd:.2f} s | {t_hk:.1f} s | {t_hk / t_fd:.0f} | {x['dim']} | "
            f"{x['products']} ({x['inner_products']}) | {t_tab:.2f} s | {dense} | {err} | "
            f"{info.error_estimate:.1e} |",
            flush=True,
        )


def agreement():
    """The table of docs/hydrodynamics.md: hydro-krylov's largest relative error of G', G'' over
    31 frequencies 1e-8..1e2 against the dense pencil, beside its estimate (the cases of
    tests/test_hydro_route.py)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from extreme_networks import NETWORKS

    from nonaffine.physics.problem import ResponseProblem
    from nonaffine.solvers import SOLVERS

    omega_w = np.logspace(-8, 2, 31)
    cases = [
        (
            f"{nx} x {nx} p = 0.8, bending {kappa:g}",
            lambda nx=nx, kappa=kappa: diluted_triangular(nx, nx, 0.8, kappa=kappa, seed=1, intact_boundary=True),
            rtol,
        )
        for nx in (8, 12, 18)
        for kappa in (1e-2, 1e-6)
        for rtol in (1e-6, 1e-8)
    ]
    cases += [(name, make, 1e-6) for name, make in NETWORKS.items()]
    print("| network | rtol | max rel. error of G', G'' vs pencil | estimate | n_floppy (pencil / hydro-krylov) |")
    print("|---|---|---|---|---|")
    for name, make, rtol in cases:
        net = make()
        H, dr = assemble_hessian(net), shear_drive(net, balance=True)
        fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=net.box_x)
        P = ResponseProblem(H=H, f_d=dr.f_d, r_d=dr.r_d, friction=fr)
        ref = SOLVERS["pencil"](P, omega_w, rtol=1e-8)
        res = SOLVERS["hydro-krylov"](P, omega_w, rtol=rtol)
        err = moduli_error(ref.U_wd @ dr.r_d, res.U_wd @ dr.r_d)
        print(
            f"| {name} | {rtol:g} | {err:.1e} | {res.info.error_estimate:.1e} | "
            f"{ref.info.n_floppy} / {res.info.n_floppy} |",
            flush=True,
        )


def peptide(rtol):
    """hydro-krylov against the dense pencil on the default peptide gel of `nonaffine run`."""
    from nonaffine.pipeline.run import build_network_with_report
    from nonaffine.pipeline.scene import load_scene

    net, _ = build_network_with_report(load_scene())
    H, dr = assemble_hessian(net), shear_drive(net, balance=True)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=net.box_x)
    omega_w = np.logspace(-8, 2, 61)
    t = time.perf_counter()
    Up, _, _ = pencil.solve_arrays(H, dr.f_d, omega_w, mobility=fr, dimension=2)
    t_p = time.perf_counter() - t
    t = time.perf_counter()
    U, info, _ = hydro_krylov.solve_arrays(H, dr.f_d, omega_w, mobility=fr, rtol=rtol, read_d=dr.r_d)
    t_k = time.perf_counter() - t
    print(
        f"peptide gel, {net.n_nodes} nodes (matrix-free: {fr.matrix_free}): error "
        f"{moduli_error(Up @ dr.r_d, U @ dr.r_d):.1e}, estimate {info.error_estimate:.1e}, dim "
        f"{info.extra['dim']}; pencil {t_p:.1f} s, hydro-krylov {t_k:.1f} s"
    )


if __name__ == "__main__":
    main()
