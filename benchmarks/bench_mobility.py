"""Mobility products for hydrodynamics: the dense RPY matrix against the free-space Stokes FMM.

Measures, on diluted triangular lattices (beads in the plane z = 0 of a 3D fluid):

1. Image treatment: the change of the periodic RPY mobility on zero-net-force vectors, and of
   the pencil route's G'' at a few frequencies, with the image cutoff K (mobility.py).
2. Dense: assembling M (numba pair loop; free space and periodic) and one product M F; the
   matrix-free FFT product of the periodic M (mobility_fft.py) and its error against the dense one.
3. FMM (fmm3dpy, if installed): one Stokeslet product at eps = 1e-6 up to 34,000 nodes, and its
   error against the dense Oseen product where the dense matrix fits.
4. The pencil route's sweep (RPY, periodic) against the free-draining modal route.

Timings are single-threaded BLAS and noisy on a shared machine; the ratios are what count.

    python benchmarks/bench_mobility.py --quick     # ~1 minute
    python benchmarks/bench_mobility.py             # up to 34,000 nodes (FMM), 4,000 dense
    python benchmarks/bench_mobility.py --part pencil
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
from nonaffine.physics.mobility import RPYFriction, rpy_mobility, translation_basis  # noqa: E402
from nonaffine.physics.mobility_fft import LatticeMobility  # noqa: E402
from nonaffine.solvers import pencil  # noqa: E402


def oseen_dense(r_nc, eta):
    """The Oseen (Stokeslet) matrix of points in z = 0, in-plane block, zero self term."""
    N = len(r_nc)
    d = r_nc[:, None, :] - r_nc[None, :, :]
    r = np.sqrt((d * d).sum(-1))
    np.fill_diagonal(r, 1.0)
    G = np.eye(2)[None, None] / r[..., None, None] + d[..., :, None] * d[..., None, :] / r[..., None, None] ** 3
    G /= 8 * np.pi * eta
    G[np.arange(N), np.arange(N)] = 0.0
    return G.transpose(0, 2, 1, 3).reshape(2 * N, 2 * N)


def fmm_product(r_nc, F_nc, eta, eps):
    import fmm3dpy

    src = np.zeros((3, len(r_nc)))
    src[:2] = r_nc.T
    sig = np.zeros((3, len(r_nc)))
    sig[:2] = F_nc.T
    out = fmm3dpy.stfmm3d(eps=eps, sources=src, stoklet=sig, ifppreg=1)
    # fmm3dpy's Stokeslet is (delta / r + r r / r^3) / (8 pi) (checked against oseen_dense)
    return out.pot.reshape(3, -1)[:2].T / eta


def images(quick):
    print("\n1. periodic images: change with the cutoff K (relative, on zero-net-force vectors)")
    net = diluted_triangular(12 if quick else 20, 12 if quick else 20, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
    H, dr = assemble_hessian(net), shear_drive(net, balance=True)
    T = translation_basis(net.n_nodes, 2)
    w = np.array([1e-4, 1e-2, 1.0])
    prev = None
    print(f"   {net.n_nodes} nodes, L = {net.box_x:g}, a = 0.5")
    print("   K     |dM| (from K/2)   |dG''| / |G''| at w = 1e-4, 1e-2, 1")
    for K in (2, 4, 8, 16, 32):
        fr = RPYFriction(
            r_nc=net.r_nc,
            radius_n=np.full(net.n_nodes, 0.5),
            drag=1.0,
            bead_radius=0.5,
            box_x=net.box_x,
            image_cutoff=K,
        )
        M = fr.mobility(net.n_dof)
        PMP = M - T @ (T.T @ M) - (M @ T) @ T.T + T @ (T.T @ M @ T) @ T.T
        U, _, _ = pencil.solve_arrays(H, dr.f_d, w, mobility=fr)
        g = -(U @ dr.r_d).imag
        if prev is not None:
            dM = np.abs(PMP - prev[0]).max() / np.abs(PMP).max()
            dg = np.abs(g - prev[1]) / np.abs(g)
            print(f"   {K:<5d} {dM:.1e}           " + "  ".join(f"{x:.1e}" for x in dg))
        prev = (PMP, g)
    default = RPYFriction(r_nc=net.r_nc, radius_n=np.full(net.n_nodes, 0.5), drag=1.0, bead_radius=0.5, box_x=net.box_x)
    print(f"   default K = {default.images}, its image_change (bound) = {default.image_change:.1e}")


def products(quick):
    print("\n2./3. one mobility product, dense (numba-assembled RPY) against the free-space Stokes FMM")
    try:
        import fmm3dpy  # noqa: F401

        have_fmm = True
    except ImportError:
        have_fmm = False
        print("   fmm3dpy not installed: dense only (pip install 'nonaffine[hydro]')")
    eta, eps = 1.0, 1e-6
    sides = (16, 32, 45) if quick else (16, 32, 45, 64, 128, 184)
    dense_max = 2100 if quick else 4100
    rng = np.random.default_rng(0)
    rpy_mobility(np.zeros((2, 2)) + [[0, 0], [1, 0]], 0.5, 1.0)  # compile the numba loop
    print(
        "   nodes   assemble free  assemble periodic  dense M F    FFT table  FFT M F (periodic)  FFT error"
        "   FMM M F    FMM rel. error"
    )
    for side in sides:
        net = diluted_triangular(side, side, 1.0)
        N = net.n_nodes
        F = rng.standard_normal((N, 2))
        cols = [f"{N:<7d}"]
        v_dense = None
        if N <= dense_max:
            t = time.perf_counter()
            M = rpy_mobility(net.r_nc, 0.5, eta)
            cols.append(f"{time.perf_counter() - t:9.2f} s")
            t = time.perf_counter()
            Mp = rpy_mobility(net.r_nc, 0.5, eta, box_x=net.box_x)
            cols.append(f"{time.perf_counter() - t:12.2f} s")
            t = time.perf_counter()
            M @ F.reshape(-1)
            cols.append(f"{time.perf_counter() - t:10.4f} s")
            del M
            v_dense = (oseen_dense(net.r_nc, eta) @ F.reshape(-1)).reshape(N, 2)
        else:
            Mp = None
            gb = 8 * (2 * N) ** 2 / 1e9
            cols += [f"({gb:.0f} GB)".rjust(11), "-".rjust(14), "-".rjust(12)]
        Fb = (F - F.mean(axis=0)).reshape(-1)  # zero net force: where the periodic M is defined
        t = time.perf_counter()
        lm = LatticeMobility(net.r_nc, 0.5, eta, net.box_x)
        cols.append(f"{time.perf_counter() - t:8.2f} s")
        t = time.perf_counter()
        v_fft = lm(Fb)
        cols.append(f"{time.perf_counter() - t:12.4f} s")
        if Mp is not None:
            ref = Mp @ Fb
            cols.append(f"{np.abs(v_fft - ref).max() / np.abs(ref).max():12.1e}")
            del Mp
        else:
            cols.append("-".rjust(12))
        if have_fmm:
            t = time.perf_counter()
            v = fmm_product(net.r_nc, F, eta, eps)
            cols.append(f"{time.perf_counter() - t:9.4f} s")
            if v_dense is not None:
                cols.append(f"{np.abs(v - v_dense).max() / np.abs(v_dense).max():12.1e}")
        print("   " + "  ".join(cols))


def pencil_cost(quick):
    print("\n4. one sweep (61 frequencies): the RPY pencil route against the free-draining modal route")
    from nonaffine.solvers import modal

    w = np.logspace(-6, 4, 61)
    rpy_mobility(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.5, 1.0, box_x=3.0)  # compile the numba loop
    print("   nodes   modal (free-draining)   RPY: assemble M   pencil sweep   ratio (M + pencil) / modal")
    for side in (10, 20) if quick else (10, 20, 32, 45):
        net = diluted_triangular(side, side, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
        H, dr = assemble_hessian(net), shear_drive(net, balance=True)
        t = time.perf_counter()
        modal.solve_arrays(H, dr.f_d, w, drag=1.0)
        t_modal = time.perf_counter() - t
        fr = RPYFriction(r_nc=net.r_nc, radius_n=np.full(net.n_nodes, 0.5), drag=1.0, bead_radius=0.5, box_x=net.box_x)
        t = time.perf_counter()
        fr.mobility(net.n_dof)
        t_m = time.perf_counter() - t
        t = time.perf_counter()
        pencil.solve_arrays(H, dr.f_d, w, mobility=fr)
        t_p = time.perf_counter() - t
        print(f"   {net.n_nodes:<7d} {t_modal:10.2f} s {t_m:17.2f} s {t_p:12.2f} s {(t_m + t_p) / t_modal:14.1f}")


PARTS = {"images": images, "products": products, "pencil": pencil_cost}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--part", choices=["all", *PARTS], default="all")
    args = ap.parse_args()
    for name, part in PARTS.items():
        if args.part in ("all", name):
            part(args.quick)


if __name__ == "__main__":
    main()
