"""The matrix-free mobility (mobility_fft.py) and the scalable route (solvers/hydro_krylov.py)."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError, SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.mobility import friction_for, rpy_mobility
from nonaffine.physics.mobility_fft import LatticeMobility, lattice_indices
from nonaffine.physics.problem import ScalarFriction
from nonaffine.solvers import hydro_krylov, modal, pencil

W = np.logspace(-8, 2, 21)


def lattice(nx=10, ny=10, p=0.8, kappa=1e-3, seed=2):
    net = diluted_triangular(nx, ny, p, kappa=kappa, seed=seed, intact_boundary=True)
    return net, assemble_hessian(net), shear_drive(net, balance=True)


def moduli_error(g_ref, g):
    G0, G1 = 1.0 / g_ref, 1.0 / g
    return float(
        np.max(np.maximum(np.abs(G1.real - G0.real) / np.abs(G0.real), np.abs(G1.imag - G0.imag) / np.abs(G0.imag)))
    )


def balanced(rng, n, d=2):
    F = rng.standard_normal((n, 3)).reshape(-1, d, 3)
    return (F - F.mean(axis=0)).reshape(n, 3)


# ------------------------------------------------------------------ the FFT product


@pytest.mark.parametrize("nx,ny,p", [(8, 8, 0.7), (9, 7, 0.6), (12, 10, 1.0)])
def test_fft_product_equals_the_dense_mobility(nx, ny, p):
    """Same regularised image sum: equal to round-off once the images are converged (K = 64),
    and within the truncation error (the minimum image of offsets at exactly L / 2) at the default K."""
    net, _, _ = lattice(nx, ny, p)
    F = balanced(np.random.default_rng(nx), net.n_dof)
    for K, tol in ((64, 1e-12), (None, 1e-9)):
        M = rpy_mobility(net.r_nc, 0.5, 0.3, box_x=net.box_x, image_cutoff=K)
        LM = LatticeMobility(net.r_nc, 0.5, 0.3, net.box_x, image_cutoff=K)
        ref = M @ F
        assert np.abs(LM(F) - ref).max() <= tol * np.abs(ref).max()
        assert np.abs(LM(F[:, 0]) - ref[:, 0]).max() <= tol * np.abs(ref).max()


def test_lattice_detection_and_the_dense_fallback():
    net, _, _ = lattice(8, 8, 0.7)
    i, j, a1, a2, r0 = lattice_indices(net.r_nc, net.box_x)
    back = r0 + i[:, None] * a1 + j[:, None] * a2  # the sites, up to periods L in x
    periods = (back[:, 0] - net.r_nc[:, 0]) / net.box_x
    assert np.allclose(periods, np.round(periods), atol=1e-9) and np.allclose(back[:, 1], net.r_nc[:, 1])
    assert len(set(zip(i.tolist(), j.tolist()))) == net.n_nodes  # one node per site
    assert a1[0] == pytest.approx(1.0) and a2[1] == pytest.approx(np.sqrt(3) / 2)
    rng = np.random.default_rng(0)
    off = net.r_nc + 1e-3 * rng.standard_normal(net.r_nc.shape)
    assert lattice_indices(off, net.box_x) is None
    with pytest.raises(InputError):
        LatticeMobility(off, 0.5, 1.0, net.box_x)
    fr = friction_for(off, drag=1.0, hydrodynamics="rpy", box_x=net.box_x)
    assert not fr.matrix_free
    F = balanced(rng, net.n_dof)
    assert np.array_equal(fr.mobility_operator(net.n_dof)(F), fr.mobility(net.n_dof) @ F)
    poly = friction_for(
        net.r_nc, drag=1.0, hydrodynamics="rpy", box_x=net.box_x, radius_n=0.4 + 0.2 * rng.random(net.n_nodes)
    )
    assert not poly.matrix_free  # unequal radii: not a convolution
    assert friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", box_x=net.box_x).matrix_free


# ------------------------------------------------------------------ the route


def test_free_draining_equals_modal():
    net, H, dr = lattice(12, 12, 0.8)
    U, info, basis = hydro_krylov.solve_arrays(H, dr.f_d, W, mobility=ScalarFriction(2.0), rtol=1e-8, read_d=dr.r_d)
    Um, _ = modal.solve_arrays(H, dr.f_d, W, drag=2.0)[:2]
    err = moduli_error(Um @ dr.r_d, U @ dr.r_d)
    assert err <= 1e-8 and err <= info.error_estimate
    assert info.solver == "hydro-krylov" and info.extra["friction"] == "free-draining"


@pytest.mark.parametrize("p,kappa,rtol", [(0.8, 1e-3, 1e-6), (0.6, 1e-3, 1e-6), (0.6, 1e-2, 1e-8), (1.0, 0.0, 1e-6)])
def test_rpy_against_the_dense_pencil(p, kappa, rtol):
    """Above (p = 0.8, 1.0) and below (0.6, held by bending) the central-force threshold: G', G''
    within rtol of the dense pencil at every w, and the estimate never below the true error;
    U node by node including the rigid drift."""
    net, H, dr = lattice(12, 12, p, kappa)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=0.5, box_x=net.box_x)
    assert fr.matrix_free
    U, info, _ = hydro_krylov.solve_arrays(H, dr.f_d, W, mobility=fr, rtol=rtol, read_d=dr.r_d)
    Up, _, _ = pencil.solve_arrays(H, dr.f_d, W, mobility=fr, dimension=2)
    err = moduli_error(Up @ dr.r_d, U @ dr.r_d)
    print(f"p = {p}, kappa = {kappa}: error {err:.1e}, estimate {info.error_estimate:.1e}, dim {info.extra['dim']}")
    assert err <= rtol
    assert err <= info.error_estimate
    assert info.extra["residual"] < 1e-2
    drift = (U.reshape(len(W), -1, 2).mean(axis=1), Up.reshape(len(W), -1, 2).mean(axis=1))
    assert np.abs(drift[0] - drift[1]).max() <= 1e-4 * np.abs(Up).max()


@pytest.mark.parametrize("a", [0.05, 0.02])
def test_small_beads_keep_the_basis_m_orthonormal(a, monkeypatch):
    """Small beads (a = 0.05 at spacing 1, the screening workflow's case): the FFT product is
    exact only to ~1e-11, and a basis that carried M W as updates (MG - Y C) lost W^T M W = I
    block by block, grew past 2N vectors and overflowed (SolverError, estimate 6e176). Now: the
    basis stays M-orthonormal against a fresh product, and G', G'' agree with the dense pencil
    within rtol, the estimate above the error."""
    net = diluted_triangular(10, 10, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
    H, dr = assemble_hessian(net), shear_drive(net, balance=True)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", bead_radius=a, box_x=net.box_x)
    seen = {}
    add = hydro_krylov._Space.add

    def spy(self, G):
        out = add(self, G)
        seen["space"] = self
        return out

    monkeypatch.setattr(hydro_krylov._Space, "add", spy)
    W_ = np.logspace(-8, 2, 41)  # the workflow's SCREEN_OMEGA
    U, info, _ = hydro_krylov.solve_arrays(H, dr.f_d, W_, mobility=fr, rtol=1e-6, read_d=dr.r_d)
    sp_ = seen["space"]
    MW = sp_.apply_m(sp_.W)
    assert sp_.dim <= H.shape[0]
    assert np.abs(sp_.W.T @ MW - np.eye(sp_.dim)).max() < 1e-8
    Up, _, _ = pencil.solve_arrays(H, dr.f_d, W_, mobility=fr, dimension=2)
    err = moduli_error(Up @ dr.r_d, U @ dr.r_d)
    assert err <= 1e-6 and err <= info.error_estimate


def test_refuses_what_it_cannot_do():
    net, H, dr = lattice(8, 8, 0.8)
    fr = friction_for(net.r_nc, drag=1.0, hydrodynamics="rpy", box_x=net.box_x)
    f = dr.f_d.copy()
    f[1] += 1.0
    with pytest.raises(InputError, match="balanced"):
        hydro_krylov.solve_arrays(H, f, W, mobility=fr)
    Hs = H + sp.identity(H.shape[0]) * 1e-3  # pinned: not translation invariant
    with pytest.raises(SolverError, match="translation"):
        hydro_krylov.solve_arrays(Hs, dr.f_d, W, mobility=fr)
    with pytest.raises(SolverError, match="did not reach"):
        hydro_krylov.solve_arrays(H, dr.f_d, W, mobility=fr, rtol=1e-8, max_dim=6)
    with pytest.warns(RuntimeWarning, match="did not reach"):
        hydro_krylov.solve_arrays(H, dr.f_d, W, mobility=fr, rtol=1e-8, max_dim=6, strict=False)
    with pytest.raises(InputError):
        hydro_krylov.solve_arrays(H, dr.f_d, -W, mobility=fr)


def test_hydrodynamics_workflow_smoke(tmp_path):
    """The workflow runs, writes its CSVs and figures, and its static limit is hydrodynamics-free:
    G'(w -> 0) is the same with and without RPY (the static response does not see the friction)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent.parent / "workflows" / "hydrodynamics.py"
    spec = importlib.util.spec_from_file_location("hydro_workflow", path)
    wf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(wf)
    assert wf.main(["--smoke", "--out", str(tmp_path)]) == 0
    for name in (
        "hydrodynamics.csv",
        "hydrodynamics_summary.csv",
        "hydrodynamics_moduli.png",
        "hydrodynamics_exponent.png",
        "hydrodynamics_screening.csv",
        "hydrodynamics_screening.png",
    ):
        assert (tmp_path / name).stat().st_size > 0
    rows = [r.split(",") for r in (tmp_path / "hydrodynamics.csv").read_text().splitlines()[2:]]
    first = {(r[0], r[1]): float(r[4]) for r in rows if float(r[3]) == wf.OMEGA[0]}
    for net in {k[0] for k in first}:
        assert first[(net, "rpy")] == pytest.approx(first[(net, "free-draining")], rel=1e-4)
    # the screening study: smaller beads (at the same mesh) move G'' less from free-draining
    lines = (tmp_path / "hydrodynamics_screening.csv").read_text().splitlines()[1:]
    head, rows = lines[0].split(","), [dict(zip(lines[0].split(","), map(float, r.split(",")))) for r in lines[1:]]
    assert "dev" in head and "ex_min" in head
    for p in (0.6, 0.8):
        dev = {r["a"]: r["dev"] for r in rows if r["p"] == p and r["side"] == wf.SCREEN["smoke"]["side"]}
        assert 0 < dev[0.05] < dev[0.5]
