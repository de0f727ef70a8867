"""Issue 21 section 3: every column of spectra.csv within rtol on every route.

- The 24 x 24 p = 0.7 lattice with bending 1e-3 at w = 1e-2..10 (where krylov's Gamma was off
  by 5.8e-3 against direct): auto, krylov, direct and modal agree on G', G'' (relative to |G*|),
  Gamma and the weighted non-affinity (absolute: they are fractions in [0, 1]) to rtol, and on
  n_excluded_nodes exactly; krylov's own estimate covers what it reports.
- A tiny network against a 40-digit mpmath solve of (H + i w zeta) U = f: the modal sum's G',
  G'', Gamma and counts.
- RPY: G'(w -> 0) equals the free-draining static G'(0) on a lattice and on the default peptide
  gel, once the rigid translation (which hydrodynamics gives the balanced network's centre) is
  kept out of the read-out; the read-out as it stands sees it where n_top != n_bottom.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import nonaffine as na
from nonaffine.api import numerics as N
from nonaffine.model.generators import diluted_triangular
from nonaffine.observables import moduli as obs
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian

RTOL = 1e-6
COLUMNS = ("nonaffinity", "nonaffinity_weighted")


@pytest.fixture(scope="module")
def lattice_runs():
    net = diluted_triangular(24, 24, 0.7, kappa=1e-3, seed=1)
    w = np.geomspace(1e-2, 10, 13)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        runs = {s: na.spectra(net, w, solver=s, rtol=RTOL) for s in ("auto", "krylov", "direct", "modal")}
    return net, w, runs


@pytest.mark.parametrize("route", ["auto", "krylov", "modal"])
def test_every_column_of_every_route_agrees_with_direct(lattice_runs, route):
    _, _, runs = lattice_runs
    ref, got = runs["direct"], runs[route]
    mag = np.abs(ref.G_storage_w + 1j * ref.G_loss_w)
    assert np.abs(got.G_storage_w - ref.G_storage_w).max() <= RTOL * mag.min()
    assert np.abs(got.G_loss_w - ref.G_loss_w).max() <= RTOL * mag.min()
    for col in ("nonaffinity_w", "nonaffinity_weighted_w"):
        assert np.abs(getattr(got, col) - getattr(ref, col)).max() <= RTOL, col
    np.testing.assert_array_equal(got.n_excluded_w, ref.n_excluded_w)
    assert ref.n_excluded_w.max() > 0  # the count is exercised: deep nodes at high w


def test_krylov_estimate_covers_gamma(lattice_runs):
    _, _, runs = lattice_runs
    k, d = runs["krylov"], runs["direct"]
    field = k.info.extra["field_error_w"]
    assert field is not None and field.max() <= RTOL and k.info.error_estimate <= RTOL
    assert (np.abs(k.nonaffinity_w - d.nonaffinity_w) <= np.maximum(field, 1e-15)).all()


def test_krylov_without_gamma_is_still_the_cheap_route(lattice_runs):
    net, w, _ = lattice_runs
    s = na.spectra(net, w, solver="krylov", rtol=RTOL, nonaffinity=False)
    assert s.nonaffinity_w is None and s.info.extra["field_exact_solves"] == 0
    assert s.info.extra["field_error_w"] is None


def _mp_solve(H, f, wz, dps=40):
    """U = (H + i wz)^-1 f in mpmath at ``dps`` digits (complex, dense)."""
    import mpmath as mp

    mp.mp.dps = dps
    n = H.shape[0]
    A = mp.matrix(n, n)
    for i, j in zip(*np.nonzero(H)):
        A[i, j] = mp.mpf(float(H[i, j]))
    for i in range(n):
        A[i, i] += mp.mpc(0, wz)
    x = mp.lu_solve(A, mp.matrix([mp.mpf(float(v)) for v in f]))
    return np.array([complex(x[i]) for i in range(n)])


def test_modal_sum_against_mpmath_on_a_tiny_network():
    net = diluted_triangular(4, 5, 1.0, kappa=1e-2, seed=1)
    H = assemble_hessian(net).toarray()
    drive = shear_drive(net, 1.0, balance=True)
    w = np.array([1e-3, 0.3, 3.0, 40.0])
    m = na.spectra(net, w, solver="modal", balance=True, keep_displacements=True)
    U = np.array([_mp_solve(H, drive.f_d, wi) for wi in w])  # zeta = 1
    G1, G2 = obs.moduli(drive, obs.complex_strain(drive, U))
    ref = obs.nonaffinity(U, 2)
    mag = np.abs(G1 + 1j * G2)
    np.testing.assert_allclose(m.G_storage_w, G1, atol=1e-12 * mag.min(), rtol=0)
    np.testing.assert_allclose(m.G_loss_w, G2, atol=1e-12 * mag.min(), rtol=0)
    np.testing.assert_allclose(m.nonaffinity_w, ref.mean_w, atol=1e-12, rtol=0)
    np.testing.assert_allclose(m.nonaffinity_weighted_w, ref.weighted_w, atol=1e-12, rtol=0)
    np.testing.assert_array_equal(m.n_excluded_w, ref.n_excluded_w)


# ---------------------------------------------------------------------------------------- RPY
def _static_modulus(H, drive):
    """sigma / (r . H^+ f): the static G'(0), translations removed (dense lstsq)."""
    u0 = np.linalg.lstsq(H.toarray(), drive.f_d, rcond=None)[0]
    u0 = u0.reshape(-1, 2)
    u0 = (u0 - u0.mean(axis=0)).ravel()
    return drive.sigma / (drive.r_d @ u0)


def _rpy_low_w(net, w=(1e-12, 1e-11)):
    H = assemble_hessian(net)
    drive = shear_drive(net, balance=True)
    fr = N.friction(net, drag=1.0, hydrodynamics="rpy", bead_radius=0.5)
    U, _, _ = N.solve_pencil(H, drive.f_d, np.array(w), mobility=fr, dimension=2, rtol=1e-6)
    return H, drive, U


def _drift_free(U):
    U3 = U.reshape(U.shape[0], -1, 2)
    return (U3 - U3.mean(axis=1, keepdims=True)).reshape(U.shape)


def test_rpy_static_modulus_of_a_lattice_is_free_draining():
    net = diluted_triangular(12, 12, 0.8, kappa=1e-3, seed=1, intact_boundary=True)
    H, drive, U = _rpy_low_w(net)
    G1, _ = obs.moduli(drive, obs.complex_strain(drive, U))
    np.testing.assert_allclose(G1, _static_modulus(H, drive), rtol=1e-6)


@pytest.fixture(scope="module")
def peptide_rpy():
    net = na.build_network(na.load_scene())
    assert len(net.top_n) != len(net.bottom_n)  # the case: the read-out sees a translation
    return net, *_rpy_low_w(net)


def test_rpy_peptide_gel_translation_free_read_out_is_the_static_modulus(peptide_rpy):
    """The diagnosis: the 1.1 % is no slow mode (it stays at w = 1e-12, five decades below the
    slowest rate 6e-7) but the rigid translation hydrodynamics gives the balanced network's
    centre (mean U_x ~ -2e4, in phase, finite as w -> 0), read by r with n_top != n_bottom."""
    _, H, drive, U = peptide_rpy
    G0 = _static_modulus(H, drive)
    clean, _ = obs.moduli(drive, obs.complex_strain(drive, _drift_free(U)))
    np.testing.assert_allclose(clean, G0, rtol=1e-6)
    drift = np.abs(U.reshape(U.shape[0], -1, 2).mean(axis=1)[:, 0])
    assert (drift > 1e-3 * np.abs(U).max()).all()  # the translation is real, not round-off


def test_rpy_peptide_gel_reported_static_modulus_is_free_draining():
    """What the pipeline reports (na.spectra, the drift removed before the read-out) at w -> 0
    under RPY equals the free-draining G'(0) (issue 21 §3: it was 1.1 % below)."""
    net = na.build_network(na.load_scene())
    w = np.array([1e-12, 1e-11])
    rpy = na.spectra(net, w, balance=True, hydrodynamics="rpy", bead_radius=0.5, nonaffinity=False)
    free = na.spectra(net, w, balance=True, nonaffinity=False)
    np.testing.assert_allclose(rpy.G_storage_w, free.G_storage_w, rtol=1e-6)
