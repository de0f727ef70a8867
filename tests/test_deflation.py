"""The rigid translations are taken out exactly (solvers/deflation.py).

The paper's strain read-out is not blind to a translation when the top and bottom counts differ,
and a solve's round-off on the translations grows as 1 / (w zeta): on a fibre-mapped peptide gel
with a balanced drive, G'' at w = 1e-9 was off by ~3e-4 (modal and direct) while direct's
residual said 1e-11. The reference here never meets the translations: the dense solve of
(H + c T T^T + i w zeta) U = P f, whose matrix is non-singular and whose solution is the exact
response (P f has no part on T, and T is an eigenvector of H + c T T^T).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.peptide import map_snapshot, run_peptide_mc
from nonaffine.observables import moduli as obs
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian
from nonaffine.physics.problem import ResponseProblem, ScalarFriction, boundary_problem
from nonaffine.physics.rigidity import rigid_part
from nonaffine.solvers import SOLVERS
from nonaffine.solvers.deflation import exact_translations, translations

OMEGA = np.array([1e-10, 1e-9, 1e-8, 1e-6, 1e-3, 1.0, 1e2])


@pytest.fixture(scope="module")
def gel():
    """A welded fibre gel whose rigid part has unequal top and bottom counts."""
    snap = run_peptide_mc(40, 0.525, 10.0, [4096], 1)[-1]
    net = rigid_part(map_snapshot(snap, "fibre", crosslink="welded"))[0]
    assert net.top_n.size != net.bottom_n.size, "the fixture must have unequal boundary counts"
    return net


def _reference(net, drive, H, omega_w, drag=1.0):
    n = H.shape[0]
    T = translations(n, net.dimension)
    A = H.toarray() + float(abs(H).sum(axis=1).max()) * T @ T.T
    f = drive.f_d - (drive.f_d @ T) @ T.T
    return np.array([sla.solve(A + 1j * w * drag * np.eye(n), f) for w in omega_w])


def _moduli(drive, U):
    return obs.moduli(drive, obs.complex_strain(drive, U))


@pytest.mark.parametrize("solver", ["modal", "direct", "krylov"])
def test_every_route_meets_rtol_on_a_gel_whose_read_out_sees_translations(gel, solver):
    drive = shear_drive(gel, 1.0, balance=True)
    H = assemble_hessian(gel)
    T = translations(H.shape[0], 2)
    assert np.abs(drive.r_d @ T).max() > 1e-3 * np.linalg.norm(drive.r_d)  # r . t != 0
    g1, g2 = _moduli(drive, _reference(gel, drive, H, OMEGA))
    assert (g2 / g1).min() < 1e-5  # G'' far below G': the hard case
    problem = boundary_problem(gel, drive, H=H)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no route may warn that it missed rtol
        res = SOLVERS[solver](problem, OMEGA, rtol=1e-8)
    a1, a2 = _moduli(drive, res.U_wd)
    err = max(np.abs(a1 / g1 - 1).max(), np.abs(a2 / g2 - 1).max())
    assert err < 1e-8
    assert res.info.error_estimate >= err or solver == "direct"  # direct reports its residual
    # the same route without the deflation is what the test guards against
    old = SOLVERS[solver].__wrapped__(problem, OMEGA, rtol=1e-2)
    b1, b2 = _moduli(drive, old.U_wd)
    assert np.abs(b2 / g2 - 1).max() > 1e-6


def test_translations_are_removed_only_where_they_are_exact_null_vectors():
    net = diluted_triangular(10, 8, 0.8, kappa=1e-3, seed=2, prune=True)
    drive = shear_drive(net, 1.0, balance=True)
    H = assemble_hessian(net)
    p = boundary_problem(net, drive, H=H)
    assert exact_translations(p) is not None
    # a net force: the drift is part of the answer, nothing is removed
    f = drive.f_d.copy()
    f[2 * net.top_n[0]] += 0.5
    assert exact_translations(ResponseProblem(H=H, f_d=f, r_d=drive.r_d, friction=ScalarFriction(1.0))) is None
    # a Hessian that is not translation invariant (finite differences): solved as given
    noisy = H + sp.diags(1e-9 * np.random.default_rng(0).random(H.shape[0]))
    assert exact_translations(boundary_problem(net, drive, H=noisy)) is None


def test_removing_translations_leaves_exact_responses_unchanged():
    """Where the response has no drift beyond round-off, U is returned bit for bit."""
    net = diluted_triangular(16, 14, 0.62, kappa=1e-3, seed=3, prune=True, intact_boundary=True)
    drive = shear_drive(net, 1.0)
    problem = boundary_problem(net, drive)
    omega = np.logspace(-7, 3, 21)
    for name in ("modal", "direct"):
        new = SOLVERS[name](problem, omega, rtol=1e-6)
        old = SOLVERS[name].__wrapped__(problem, omega, rtol=1e-6)
        assert np.abs(obs.nonaffinity(new.U_wd).mean_w - obs.nonaffinity(old.U_wd).mean_w).max() < 1e-12
