"""The 3D validation numbers quoted in the report of the 3D work (tests/test_3d.py asserts them).

    OPENBLAS_NUM_THREADS=1 python benchmarks/measure_3d.py

Prints: the perfect FCC slab's |G'(w -> 0) / G_aff - 1| and max Gamma; on a diluted FCC network
(rigid part) the largest relative deviation of direct and krylov from modal over 24 decades;
the analytic Hessian against finite differences (prestressed); mikado3d statistics.
"""

import time

import numpy as np

from nonaffine.api import compute_spectra
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.model.generators.mikado3d import mikado3d
from nonaffine.physics.hessian import assemble_hessian, finite_difference_hessian
from nonaffine.physics.rigidity import rigid_part


def main():
    net = diluted_fcc(3, 6, 3, 1.0)
    s, _ = compute_spectra(net, np.logspace(-8, 3, 12), solver="modal")
    print(
        f"perfect FCC 3x6x3 ({net.n_dof} dof): |G'(1e-8)/G_aff - 1| = "
        f"{abs(s.G_storage_w[0] / s.G_aff - 1):.1e}, G_aff = {s.G_aff:.15g}, "
        f"max Gamma = {s.nonaffinity_w.max():.1e}"
    )
    net, rep = rigid_part(diluted_fcc(4, 16, 4, 0.6, kappa=1e-3, seed=2, intact_boundary=True, prune=True))
    om = np.logspace(-12, 12, 49)
    t = time.perf_counter()
    m, _ = compute_spectra(net, om, solver="modal")
    print(f"diluted FCC 4x16x4 p=0.6 kappa=1e-3, rigid part {net.n_dof} dof; modal {time.perf_counter() - t:.1f} s")
    for solver in ("direct", "krylov"):
        t = time.perf_counter()
        x, _ = compute_spectra(net, om, solver=solver, rtol=1e-8)
        dev = max(np.max(np.abs(x.G_storage_w / m.G_storage_w - 1)), np.max(np.abs(x.G_loss_w / m.G_loss_w - 1)))
        print(
            f"  {solver}: max rel. deviation of G', G'' from modal over 1e-12..1e12 = {dev:.1e} "
            f"({time.perf_counter() - t:.1f} s)"
        )
    from dataclasses import replace

    rng = np.random.default_rng(1)
    small = diluted_fcc(2, 3, 2, 0.8, kappa=0.3, seed=7)
    small = replace(
        small,
        r_nc=small.r_nc + 0.08 * rng.standard_normal(small.r_nc.shape),
        l0_b=small.l0_b * (1 + 0.1 * rng.standard_normal(small.n_bonds)),
    )
    H = assemble_hessian(small).toarray()
    print(
        f"prestressed 3D Hessian vs finite differences: "
        f"{np.abs(H - finite_difference_hessian(small)).max() / np.abs(H).max():.1e} relative"
    )
    from nonaffine.physics.hessian import gradient

    for rho in (0.5, 1.0, 2.0):
        k = mikado3d((8.0, 8.0, 8.0), 3.0, rho, kappa=1e-2, seed=3, capture=0.15, prune=True)
        m = k.meta
        print(
            f"mikado3d box 8^3 L=3 delta=0.15 rho={rho} kappa=1e-2: {m['n_rods']} rods, "
            f"{m['crosslinks_per_rod']:.2f} crosslinks/rod (isotropic estimate "
            f"{0.5 * np.pi * rho * 9 * 0.15:.2f}; {m['n_contacts']} contacts, "
            f"{m['dropped_contacts']} dropped, {m['n_node_crosslinks']} shared nodes, "
            f"{m['n_bond_crosslinks']} crosslink bonds; {m['triangle_contacts']} contacts closed triangles), "
            f"projection moved rods by <= {m['projection_max_move']:.3f}, "
            f"largest component {k.n_nodes} nodes, max |gradient| {np.abs(gradient(k)).max():.1e}"
        )


if __name__ == "__main__":
    main()
