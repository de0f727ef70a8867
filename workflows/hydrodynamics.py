"""Hydrodynamic interactions (issue 12, part 4): G', G'', Gamma with and without RPY hydrodynamics.

    python workflows/hydrodynamics.py --quick      # default peptide gel + 24 x 24 lattices + screening (~1-2 min)
    python workflows/hydrodynamics.py              # 64 x 64 lattices, screening on 48 x 48 and up to 96 x 96
    python workflows/hydrodynamics.py --smoke      # 10 x 10 lattices only, for the test suite
    python workflows/hydrodynamics.py --paper      # only the paper-size lattice, 33,856 nodes (7.5 min on the shared machine)

Networks: the default peptide gel of ``nonaffine run`` (its embedded scene: 40 x 40 lattice, rigid
part), and diluted triangular lattices with bending 1e-3 of stretching at p = 0.6 (below the
central-force rigidity threshold p ~ 0.66, held by bending) and p = 0.8 (above). Each is solved
free-draining (friction zeta I) and with periodic RPY hydrodynamics at the same zeta (a = 0.5,
eta = zeta / (6 pi a)) under the balanced shear drive: the dense pencil route up to 1,500 nodes,
the hydro-krylov route (matrix-free FFT mobility) above. Gamma is computed after removing the
rigid drift (hydrodynamics moves a balanced network's centre; free-draining does not).

Writes into --out: hydrodynamics.csv (every curve), hydrodynamics_moduli.png (G', G'', Gamma),
hydrodynamics_exponent.png (local exponent d ln G'' / d ln w, and G''_rpy / G''_fd), and
hydrodynamics_summary.csv (per network: the smallest local exponent of G'' and where, the range
of w with exponent below 0.9, and the slowest relaxation rates with and without hydrodynamics);
the screening study (:func:`screening`: bead radius a at fixed mesh and the size at fixed a)
hydrodynamics_screening.csv and .png. ``--paper`` (:func:`paper`): hydrodynamics_paper.csv,
_summary.txt and .png (committed as docs/data/hydrodynamics_paper.csv).
Simulation units (zeta = 1, k = 1, lattice spacing 1).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import nonaffine as na

N = na.numerics  # the routes are named here, not chosen: pencil / hydro-krylov / krylov on loose arrays
diluted_triangular = na.generate.triangular
assemble_hessian, shear_drive = N.assemble_hessian, N.shear_drive
moduli, nonaffinity = na.analysis.moduli, na.analysis.nonaffinity

DENSE_NODES = 1500
OMEGA = np.logspace(-8, 2, 81)
SUBLINEAR = 0.9


def networks(mode):
    out = []
    if mode != "smoke":
        net = na.build_network(na.load_scene())
        out.append(("peptide gel (default scene)", net))
    side = {"smoke": 10, "quick": 24, "full": 64}[mode]
    for p in (0.6, 0.8):
        out.append(
            (
                f"triangular {side}x{side} p={p}",
                diluted_triangular(side, side, p, kappa=1e-3, seed=1, intact_boundary=True),
            )
        )
    return out


def solve(net, H, drive, friction):
    """(U_wd, rates of the slowest modes or None, route)."""
    if net.n_nodes <= DENSE_NODES:
        U, info, basis = N.solve_pencil(H, drive.f_d, OMEGA, mobility=friction, dimension=2, rtol=1e-6)
        rates = np.sort(basis.rate_a[~basis.floppy_a])[:3]
        return U, rates, "pencil"
    U, info, basis = N.solve_hydro_krylov(H, drive.f_d, OMEGA, mobility=friction, rtol=1e-6, read_d=drive.r_d)
    rates = np.sort(basis.rate_a[~basis.floppy_a])[:3]
    return U, rates, "hydro-krylov"


PAPER_SIDE = 184  # 184 x 184 = 33,856 nodes, the paper's size (L = 256 gels: about 34,000 nodes)
PAPER_OMEGA = np.logspace(-8, 2, 25)


def paper(out) -> int:
    """One paper-size network with and without hydrodynamics (hydro-krylov; free-draining krylov).

    A diluted triangular lattice 184 x 184 (33,856 nodes) at p = 0.8, bending 1e-3 of stretching,
    seed 1, balanced shear drive, a = 0.5; 25 frequencies 1e-8..1e2. Writes hydrodynamics_paper.csv
    (G', G'', Gamma, local exponent of G'', per friction) and hydrodynamics_paper_summary.txt.
    """
    net = diluted_triangular(PAPER_SIDE, PAPER_SIDE, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
    H, drive = assemble_hessian(net), shear_drive(net, balance=True)
    rows, lines = [], []
    for label in ("free-draining", "rpy"):
        t0 = time.perf_counter()
        if label == "rpy":
            fr = N.friction(net, drag=1.0, hydrodynamics="rpy", bead_radius=0.5)
            U, info, _ = N.solve_hydro_krylov(H, drive.f_d, PAPER_OMEGA, mobility=fr, rtol=1e-6, read_d=drive.r_d)
        else:
            U, info = N.solve_krylov(H, drive.f_d, PAPER_OMEGA, drag=1.0, rtol=1e-6, read_d=drive.r_d)[:2]
        sec = time.perf_counter() - t0
        G1, G2 = moduli(drive, U)
        gam = nonaffinity(drift_free(U)).mean_w
        ex = local_exponent(PAPER_OMEGA, G2)
        for k, w in enumerate(PAPER_OMEGA):
            rows.append(f"{label},{info.solver},{w:.6e},{G1[k]:.8e},{G2[k]:.8e},{gam[k]:.6e},{ex[k]:.5f}")
        i = int(np.argmin(ex))
        lines.append(
            f"{label}: route {info.solver}, {sec:.0f} s, error estimate {info.error_estimate:.1e}, "
            f"min exponent of G'' {ex.min():.3f} at w = {PAPER_OMEGA[i]:.2e}"
        )
        print(lines[-1], flush=True)
    (out / "hydrodynamics_paper.csv").write_text(
        f"# diluted triangular {PAPER_SIDE}x{PAPER_SIDE} ({net.n_nodes} nodes), p = 0.8, bending 1e-3, seed 1, "
        "balanced shear drive, a = 0.5, zeta = 1\n"
        "friction,route,omega,G_storage,G_loss,Gamma,exponent_G_loss\n" + "\n".join(rows) + "\n"
    )
    (out / "hydrodynamics_paper_summary.txt").write_text("\n".join(lines) + "\n")
    paper_figure(out / "hydrodynamics_paper.csv", out / "hydrodynamics_paper.png")
    return 0


def paper_figure(csv, png):
    """G', G'', G''/w, Gamma and the local exponent of G'' of the paper-size run, from its CSV."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = [r.split(",") for r in Path(csv).read_text().splitlines()[2:] if r]
    title = Path(csv).read_text().splitlines()[0].lstrip("# ")
    fig, ax = plt.subplots(1, 4, figsize=(17, 4))
    for label, ls in (("free-draining", "--"), ("rpy", "-")):
        r = np.array([[float(x) for x in row[2:]] for row in lines if row[0] == label])
        w, G1, G2, gam, ex = r.T
        ax[0].loglog(w, G1, ls, color="C0", label=f"G' {label}")
        ax[0].loglog(w, G2, ls, color="C1", label=f"G'' {label}")
        ax[1].loglog(w, G2 / w, ls, color="k", label=f"G''/w {label}")
        ax[2].semilogx(w, gam, ls, color="k", label=f"Gamma {label}")
        ax[3].semilogx(w, ex, ls, color="k", marker=".", label=f"{label}")
    ax[3].axhline(1.0, color="0.5", lw=0.5)
    for a, y in zip(ax, ("G', G''", "G'' / w", "Gamma (drift removed)", "d ln G'' / d ln w")):
        a.set_xlabel("w (zeta = k = 1)")
        a.set_ylabel(y)
        a.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


SCREEN_OMEGA = np.logspace(-8, 2, 41)
SCREEN = {
    "smoke": dict(side=10, radii=(0.05, 0.5), sides=(8, 10)),
    "quick": dict(side=24, radii=(0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5), sides=(12, 24, 48)),
    "full": dict(side=48, radii=(0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5), sides=(12, 24, 48, 96)),
}


def screening(out, mode):
    """The screening explanation measured: bead radius a at fixed mesh, and the network size at fixed a.

    RPY with eta = zeta / (6 pi a) depends on the bead centres only through r / a (M_ij =
    (3 a / (4 zeta r)) [...]), and the Hessian of these lattices does not depend on the spacing
    l, so varying a at fixed l is varying the mesh at fixed a: a / l is the one parameter of the
    bead scale. The size (strip height L_y = side * sqrt(3) / 2 spacings) is the other: a planar
    network in a 3D fluid has no Brinkman screening, and the sheet's hydrodynamic length is
    l_h = l^2 / (3 pi a) (where the fluid's mobility of a sheet mode, 1 / (2 eta q), equals the
    free-draining 1 / (zeta / l^2)); a mode of wavelength L is collective when L >> l_h.
    Diluted triangular lattices (bending 1e-3, seed 1) at p = 0.6 and 0.8, hydro-krylov at rtol 1e-6
    for RPY, krylov for free-draining. Writes hydrodynamics_screening.csv and hydrodynamics_screening.png.
    """
    cfg = SCREEN[mode]
    rows, data = [], []
    cases = [(p, cfg["side"], a) for p in (0.6, 0.8) for a in cfg["radii"]]
    cases += [(p, side, 0.5) for p in (0.6, 0.8) for side in cfg["sides"] if side != cfg["side"]]
    fd_cache = {}
    for p, side, a in cases:
        net = diluted_triangular(side, side, p, kappa=1e-3, seed=1, intact_boundary=True)
        H, drive = assemble_hessian(net), shear_drive(net, balance=True)
        if (p, side) not in fd_cache:  # free-draining by the same Galerkin route (its Ritz values too)
            U, _, _ = N.solve_hydro_krylov(
                H, drive.f_d, SCREEN_OMEGA, mobility=N.friction(net, drag=1.0), rtol=1e-6, read_d=drive.r_d
            )
            fd_cache[p, side] = moduli(drive, U)[1]
        G2f = fd_cache[p, side]
        fr = N.friction(net, drag=1.0, hydrodynamics="rpy", bead_radius=a)
        U, info, _ = N.solve_hydro_krylov(H, drive.f_d, SCREEN_OMEGA, mobility=fr, rtol=1e-6, read_d=drive.r_d)
        G2 = moduli(drive, U)[1]
        ratio = G2 / G2f
        ex, exf = local_exponent(SCREEN_OMEGA, G2), local_exponent(SCREEN_OMEGA, G2f)
        ly = side * np.sqrt(3) / 2
        row = dict(
            p=p,
            side=side,
            nodes=net.n_nodes,
            a=a,
            Ly=ly,
            l_h=1.0 / (3 * np.pi * a),
            dev=float(np.max(np.abs(np.log(ratio)))),
            ratio_min=float(ratio.min()),
            ratio_max=float(ratio.max()),
            ex_min=float(ex.min()),
            ex_min_fd=float(exf.min()),
            at=float(SCREEN_OMEGA[int(np.argmin(ex))]),
            visc_ratio=float(G2[0] / G2[-1] * SCREEN_OMEGA[-1] / SCREEN_OMEGA[0]),
            visc_ratio_fd=float(G2f[0] / G2f[-1] * SCREEN_OMEGA[-1] / SCREEN_OMEGA[0]),
            est=info.error_estimate,
        )
        data.append((row, ratio, ex, exf))
        rows.append(",".join(f"{row[k]:.6g}" for k in row))
        print(
            f"screening p={p} {side}x{side} a={a}: |ln G''_rpy/G''_fd| <= {row['dev']:.3f}, min exponent "
            f"{row['ex_min']:.3f} (free-draining {row['ex_min_fd']:.3f})",
            flush=True,
        )
    (out / "hydrodynamics_screening.csv").write_text(
        "# G'' with RPY (bead radius a, lattice spacing 1) against free-draining at the same zeta; dev = max_w "
        "|ln(G''_rpy / G''_fd)|; ex_min = smallest d ln G'' / d ln w (RPY), ex_min_fd free-draining; "
        "l_h = 1 / (3 pi a); Ly the strip height\n" + ",".join(data[0][0]) + "\n" + "\n".join(rows) + "\n"
    )
    screening_figure(out, data, cfg)
    return data


def screening_figure(out, data, cfg):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 5, figsize=(22, 4.2))
    cmap = plt.get_cmap("viridis")
    for row, ratio, ex, exf in data:
        if row["p"] == 0.8 and row["side"] == cfg["side"]:
            c = cmap(np.log(row["a"] / 0.01) / np.log(50))
            ax[0].semilogx(SCREEN_OMEGA, ratio, color=c, label=f"a = {row['a']:g}")
            ax[1].semilogx(SCREEN_OMEGA, ex, color=c, label=f"a = {row['a']:g}")
    ex_fd = [d[3] for d in data if d[0]["p"] == 0.8 and d[0]["side"] == cfg["side"]][0]
    ax[1].semilogx(SCREEN_OMEGA, ex_fd, "k--", label="free-draining")
    ax[0].set_ylabel("G''_rpy / G''_free-draining")
    ax[1].set_ylabel("d ln G'' / d ln w")
    for a in ax[:2]:
        a.set_xlabel("w (zeta = k = 1)")
        a.set_title(f"p = 0.8, {cfg['side']} x {cfg['side']}", fontsize=9)
        a.legend(fontsize=7)
    for p, m, col in ((0.6, "o", "C0"), (0.8, "s", "C1")):
        A = [d[0] for d in data if d[0]["p"] == p and d[0]["side"] == cfg["side"]]
        S = [d[0] for d in data if d[0]["p"] == p and d[0]["a"] == 0.5]
        S.sort(key=lambda r: r["side"])
        x = np.array([r["a"] for r in A])
        ax[2].semilogx(x, [r["ex_min"] for r in A], m + "-", color=col, label=f"p = {p} RPY")
        ax[2].axhline(A[0]["ex_min_fd"], ls="--", color=col, lw=0.8, label=f"p = {p} free-draining")
        ax[3].loglog(
            [r["Ly"] / r["l_h"] for r in A],
            [r["dev"] for r in A],
            m + "-",
            color=col,
            label=f"p = {p}, a varied ({cfg['side']} x {cfg['side']})",
        )
        ax[3].loglog(
            [r["Ly"] / r["l_h"] for r in S],
            [r["dev"] for r in S],
            m + ":",
            mfc="none",
            color=col,
            label=f"p = {p}, size varied (a = 0.5)",
        )
        ax[4].semilogx(
            [r["visc_ratio"] for r in A + S],
            [r["ex_min"] for r in A + S],
            m,
            color=col,
            label=f"p = {p} RPY (a and size varied)",
        )
        ax[4].semilogx(
            [r["visc_ratio_fd"] for r in [A[0]] + S],
            [r["ex_min_fd"] for r in [A[0]] + S],
            m,
            mfc="none",
            color=col,
            label=f"p = {p} free-draining (size varied)",
        )
    ax[4].set_xlabel("eta_0 / eta_inf = (G''/w at w -> 0) / (G''/w at w -> inf)")
    ax[4].set_ylabel("smallest local exponent of G''")
    ax[2].set_xlabel("a / l (bead radius / lattice spacing)")
    ax[2].set_ylabel("smallest local exponent of G''")
    ax[3].set_xlabel("L_y / l_h = 3 pi a L_y / l^2")
    ax[3].set_ylabel("max_w |ln(G''_rpy / G''_fd)|")
    for a in ax[2:]:
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "hydrodynamics_screening.png", dpi=110)
    plt.close(fig)


def local_exponent(w, y):
    return np.gradient(np.log(np.abs(y)), np.log(w))


def drift_free(U_wd, d=2):
    U = U_wd.reshape(U_wd.shape[0], -1, d)
    return (U - U.mean(axis=1, keepdims=True)).reshape(U_wd.shape)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true")
    g.add_argument("--smoke", action="store_true")
    g.add_argument("--paper", action="store_true", help="only the paper-size lattice (33,856 nodes)")
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder (default: %(default)s)")
    args = p.parse_args(argv)
    mode = "smoke" if args.smoke else "quick" if args.quick else "full"
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        p.exit(2, f"nonaffine: error: --out {out} is not a folder\n")
    out.mkdir(exist_ok=True)
    if args.paper:
        return paper(out)
    rows, summary, curves = [], [], []
    for name, net in networks(mode):
        t0 = time.perf_counter()
        H = assemble_hessian(net)
        drive = shear_drive(net, balance=True)
        res = {}
        for label, fr in (
            ("free-draining", N.friction(net, drag=1.0)),
            ("rpy", N.friction(net, drag=1.0, hydrodynamics="rpy", bead_radius=0.5)),
        ):
            U, rates, route = solve(net, H, drive, fr)
            G1, G2 = moduli(drive, U)
            gam = nonaffinity(drift_free(U)).mean_w
            res[label] = (G1, G2, gam, local_exponent(OMEGA, G2), rates, route)
            for k, w in enumerate(OMEGA):
                rows.append(
                    f"{name},{label},{route},{w:.6e},{G1[k]:.8e},{G2[k]:.8e},{gam[k]:.6e},{res[label][3][k]:.5f}"
                )
        curves.append((name, net.n_nodes, res))
        for label, (G1, G2, gam, ex, rates, route) in res.items():
            i = int(np.argmin(ex))
            sub = OMEGA[ex < SUBLINEAR]
            span = f"{sub.min():.1e}..{sub.max():.1e}" if sub.size else "-"
            summary.append(
                f"{name},{net.n_nodes},{label},{ex.min():.3f},{OMEGA[i]:.2e},{span},"
                f"{rates[0]:.3e},{G2[0] / OMEGA[0]:.4e}"
            )
        r = res["rpy"][1] / res["free-draining"][1]
        print(
            f"{name} ({net.n_nodes} nodes, {time.perf_counter() - t0:.0f} s): min exponent of G'' "
            f"free-draining {res['free-draining'][3].min():.3f}, rpy {res['rpy'][3].min():.3f}; "
            f"G''_rpy / G''_fd from {r.min():.3f} to {r.max():.3f}",
            flush=True,
        )
    (out / "hydrodynamics.csv").write_text(
        "# G', G'' (simulation units, zeta = 1), Gamma (mean over nodes, drift removed), local exponent of G''\n"
        "network,friction,route,omega,G_storage,G_loss,Gamma,exponent_G_loss\n" + "\n".join(rows) + "\n"
    )
    (out / "hydrodynamics_summary.csv").write_text(
        "network,nodes,friction,min_exponent_G_loss,at_omega,omega_range_exponent_below_0.9,"
        "slowest_rate,G_loss_over_omega_at_omega_min\n" + "\n".join(summary) + "\n"
    )
    figures(out, curves)
    screening(out, mode)
    return 0


def figures(out, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(curves)
    fig, ax = plt.subplots(3, n, figsize=(4.2 * n, 9), squeeze=False, sharex=True)
    for c, (name, nodes, res) in enumerate(curves):
        for label, (G1, G2, gam, ex, _, route) in res.items():
            ls = "-" if label == "rpy" else "--"
            ax[0, c].loglog(OMEGA, G1, ls, label=f"G' {label}")
            ax[0, c].loglog(OMEGA, G2, ls, label=f"G'' {label}")
            ax[1, c].loglog(OMEGA, G2 / OMEGA, ls, label=f"G''/w {label}")
            ax[2, c].semilogx(OMEGA, gam, ls, label=f"Gamma {label} ({route})")
        ax[0, c].set_title(f"{name}\n{nodes} nodes", fontsize=9)
        for r in range(3):
            ax[r, c].legend(fontsize=7)
        ax[2, c].set_xlabel("w (zeta = 1)")
    ax[0, 0].set_ylabel("G', G''")
    ax[1, 0].set_ylabel("G'' / w (dynamic viscosity)")
    ax[2, 0].set_ylabel("Gamma")
    fig.tight_layout()
    fig.savefig(out / "hydrodynamics_moduli.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for name, nodes, res in curves:
        (line,) = ax[0].semilogx(OMEGA, res["rpy"][3], "-", label=f"{name} rpy")
        ax[0].semilogx(OMEGA, res["free-draining"][3], "--", color=line.get_color(), label=f"{name} free-draining")
        ax[1].semilogx(OMEGA, res["rpy"][1] / res["free-draining"][1], color=line.get_color(), label=name)
    ax[0].axhline(1.0, color="k", lw=0.5)
    ax[0].set_ylabel("d ln G'' / d ln w")
    ax[1].set_ylabel("G''_rpy / G''_free-draining")
    for a in ax:
        a.set_xlabel("w (zeta = 1)")
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "hydrodynamics_exponent.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
