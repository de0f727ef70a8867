"""The one analysis (analysis.py), the one route policy (solvers/policy.py) and the one solver
signature: routes, refusals, what a run computes, and the friction chosen by the scene."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError, SceneError, SolverError
from nonaffine.model.generators import diluted_triangular
from nonaffine.outputs.hdf5 import read_results_h5
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.mobility import PerNodeFriction, RPYFriction
from nonaffine.physics.problem import ResponseProblem, ScalarFriction, boundary_problem
from nonaffine.pipeline.analysis import PENCIL_NOTE, analyse
from nonaffine.pipeline.scene import parse_scene
from nonaffine.solvers import SOLVERS, Response, modal, policy
from nonaffine.solvers.policy import Needs, choose_route
from nonaffine.util import threads

W = np.logspace(-6, 2, 9)


@pytest.fixture(scope="module")
def net():
    return diluted_triangular(8, 8, 0.85, kappa=1e-2, seed=4, prune=True, intact_boundary=True)


def problem_of(net, friction=None, balance=True):
    return boundary_problem(net, shear_drive(net, balance=balance), friction=friction)


def big_problem(n_nodes, friction):
    n = 2 * n_nodes
    return ResponseProblem(H=sp.identity(n, format="csc"), f_d=np.ones(n), r_d=None, friction=friction)


# --------------------------------------------------------------------------- the one signature


@pytest.mark.parametrize("name", ["modal", "direct", "krylov", "pencil"])
def test_every_route_takes_the_problem_and_agrees_with_modal(net, name):
    P = problem_of(net)
    ref = SOLVERS["modal"](P, W, rtol=1e-8)
    res = SOLVERS[name](P, W, rtol=1e-8)
    assert isinstance(res, Response) and res.U_wd.shape == (W.size, net.n_dof)
    assert res.info.solver == name
    g_ref, g = ref.U_wd @ P.read_d, res.U_wd @ P.read_d
    np.testing.assert_allclose(g, g_ref, rtol=1e-6)
    assert (res.basis is not None) == (name in ("modal", "pencil"))


@pytest.mark.parametrize("name", ["modal", "direct", "krylov"])
def test_scalar_routes_refuse_a_friction_operator(net, name):
    P = problem_of(net, PerNodeFriction(zeta_n=np.full(net.n_nodes, 2.0), drag=2.0))
    with pytest.raises(SolverError, match=f"route {name} supports only scalar friction"):
        SOLVERS[name](P, W, rtol=1e-6)


def test_the_modal_basis_is_reused(net):
    P = problem_of(net)
    first = SOLVERS["modal"](P, W, rtol=1e-6)
    again = SOLVERS["modal"](P, W[:3], rtol=1e-6, basis=first.basis)
    assert again.basis is first.basis
    np.testing.assert_allclose(again.U_wd, first.U_wd[:3], rtol=1e-12, atol=1e-300)


def test_solver_entries_run_in_their_blas_stage(net, monkeypatch):
    seen = []
    real = threads.blas_threads

    def spy(stage):
        seen.append(stage)
        return real(stage)

    monkeypatch.setattr(threads, "blas_threads", spy)
    P = problem_of(net)
    modal.decompose(P.H)
    assert seen == ["dense"]
    SOLVERS["direct"](P, W[:2], rtol=1e-6)
    SOLVERS["krylov"](P, W, rtol=1e-6)
    assert seen[1:] == ["sparse", "sparse"]


# --------------------------------------------------------------------------- the policy


def test_policy_routes_by_size_and_need():
    scalar = ScalarFriction(1.0)
    small, mid, large = (big_problem(n, scalar) for n in (1000, 2500, 12000))
    assert choose_route(small, 1e-6).solver == "modal" and choose_route(small, 1e-6).dense
    assert choose_route(mid, 1e-6).solver == "krylov" and not choose_route(mid, 1e-6).dense
    assert choose_route(mid, 1e-12).solver == "direct"
    # "free" modes: only where the modal route decomposes anyway
    assert choose_route(small, 1e-6, Needs(modes="free")).modes == "dense"
    assert choose_route(mid, 1e-6, Needs(modes="free")).modes == "none"
    # the ensemble's rule: dense up to ENSEMBLE_DENSE_MAX_DOF, slowest K (<= n/4) above
    auto = choose_route(large, 1e-6, Needs(modes="auto", vectors=True))
    assert auto.modes == "slowest" and auto.slowest == policy.ENSEMBLE_SLOW_MODES and not auto.dense
    assert choose_route(mid, 1e-6, Needs(modes="auto", vectors=True)).modes == "dense"
    with pytest.raises(SolverError, match="20000 dof"):
        choose_route(big_problem(10001, scalar), 1e-6, Needs(modes="all"))
    assert policy.floppy_method(policy.RIGIDITY_DENSE_MAX_DOF) == "dense"
    assert policy.floppy_method(policy.RIGIDITY_DENSE_MAX_DOF + 1) == "shift-invert"
    assert policy.dense_bytes(1000, "eigh") == 3 * 8e6


def test_policy_sends_non_scalar_friction_to_the_pencil_and_refuses_above_its_limit():
    n = policy.PENCIL_MAX_DOF // 2
    fr = PerNodeFriction(zeta_n=np.ones(n), drag=1.0)
    r = choose_route(big_problem(n, fr), 1e-6, Needs(modes="all"))
    assert r.solver == "pencil" and r.modes == "pencil" and r.memory_bytes == policy.dense_bytes(2 * n, "pencil")
    with pytest.raises(InputError, match="route direct supports only scalar friction"):
        choose_route(big_problem(n, fr), 1e-6, solver="direct")
    big = PerNodeFriction(zeta_n=np.ones(n + 1), drag=1.0)
    with pytest.raises(InputError, match=r"limit 12000 dof.*hydro-krylov"):  # modes: only the pencil has them
        choose_route(big_problem(n + 1, big), 1e-6, Needs(modes="all"))
    assert choose_route(big_problem(n + 1, big), 1e-6).solver == "hydro-krylov"  # spectra: the scalable route


# --------------------------------------------------------------------------- analyse


def test_analyse_with_a_uniform_friction_operator_equals_the_scalar_route(net):
    """A per-node friction with every zeta equal is zeta I: the pencil route must give the
    modal numbers (a wiring check of friction -> policy -> pencil -> observables)."""
    a0 = analyse(net, W, needs=Needs(modes="all", vectors=True), drag=2.0, balance=True)
    fr = PerNodeFriction(zeta_n=np.full(net.n_nodes, 2.0), drag=2.0)
    a1 = analyse(net, W, needs=Needs(modes="all", vectors=True), drag=2.0, balance=True, friction=fr)
    assert a0.route.solver == "modal" and a1.route.solver == "pencil" and a1.modes.note == PENCIL_NOTE
    np.testing.assert_allclose(a1.spectra.G_storage_w, a0.spectra.G_storage_w, rtol=1e-8)
    np.testing.assert_allclose(a1.spectra.G_loss_w, a0.spectra.G_loss_w, rtol=1e-8)
    # the pencil drops the d translations (balanced drive); the other eigenvalues are H's
    lam0 = np.sort(a0.modes.lambda_a[~a0.modes.floppy_a])
    lam1 = np.sort(a1.modes.lambda_a[~a1.modes.floppy_a])
    np.testing.assert_allclose(lam1, lam0, rtol=1e-8)


def test_analyse_computes_only_what_is_needed(net, monkeypatch):
    calls = []
    real = modal.decompose
    monkeypatch.setattr(modal, "decompose", lambda *a, **k: calls.append(k) or real(*a, **k))
    a = analyse(net, W, needs=Needs(spectra=True), solver="krylov")
    assert calls == [] and a.modes is None and a.basis is None
    a = analyse(net, W, needs=Needs(spectra=True, modes="free"), solver="direct")
    assert calls == [] and a.modes is None
    a = analyse(net, None, needs=Needs(spectra=False, modes="all", vectors=False), distribution=True)
    assert calls == [{"floppy_tol": None, "vectors": False}] and a.modes.ipr_a is None
    assert a.modes_complete and a.distribution is not None


RUN = """
[network]
nx = 10
ny = 8
p = 0.85
prune = true
seed = 4
[drive]
balance = true
[physics]
{physics}
[solver]
name = "{solver}"
[frequencies]
n = 5
[outputs]
modes = {modes}
results = true
figures = []
"""


def test_results_alone_forces_no_decomposition_and_says_so(tmp_path, monkeypatch):
    from nonaffine.pipeline.run import run_scene

    monkeypatch.setattr(modal, "decompose", lambda *a, **k: pytest.fail("a dense decomposition was made"))
    run_scene(parse_scene(RUN.format(physics="", solver="direct", modes="false")), tmp_path / "a")
    h5 = read_results_h5(tmp_path / "a" / "results.h5")
    assert "modes" not in h5 and "not computed" in h5["attrs"]["modes"]


def test_scene_hydrodynamics_selects_the_pencil(tmp_path):
    from nonaffine.pipeline.run import run_scene

    res = run_scene(
        parse_scene(RUN.format(physics='hydrodynamics = "rpy"\nbead_radius = 0.3', solver="auto", modes="true")),
        tmp_path / "rpy",
    )
    assert res.spectra.info.solver == "pencil" and res.spectra.info.extra["friction"] == "rpy"
    head = (tmp_path / "rpy" / "modes.csv").read_text()
    assert "pencil (H, Z), eigenvalue = zeta / tau" in head
    h5 = read_results_h5(tmp_path / "rpy" / "results.h5")
    assert h5["attrs"]["modes"] == "all modes"
    with pytest.raises(SceneError, match="balanced drive"):
        parse_scene(
            RUN.format(physics='hydrodynamics = "rpy"', solver="auto", modes="true").replace(
                "balance = true", "balance = false"
            )
        )
    with pytest.raises(SceneError, match="supports only scalar friction"):
        parse_scene(RUN.format(physics='hydrodynamics = "rpy"', solver="direct", modes="false"))
    with pytest.raises(InputError, match="route direct supports only scalar friction"):
        analyse(diluted_triangular(6, 6, 0.9, seed=1), W, hydrodynamics="rpy", balance=True, solver="direct")


def test_rpy_friction_of_the_scene_is_the_mobility_one(net):
    a = analyse(net, W[:3], needs=Needs(spectra=True), hydrodynamics="rpy", bead_radius=0.3, drag=1.5, balance=True)
    fr = a.problem.friction
    assert isinstance(fr, RPYFriction) and fr.bead_radius == 0.3 and fr.drag == 1.5 and fr.box_x == net.box_x
    with pytest.raises(InputError, match="balanced drive"):
        analyse(net, W[:3], hydrodynamics="rpy", balance=False)
