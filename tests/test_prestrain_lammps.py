"""The lammps minimiser of the strain path (nonaffine.interop.lammps.prestrain) against the
in-process Newton path, the Hessian's K and the perfect lattice (docs/conventions.md
"Prestrain"). LAMMPS runs in process: these tests run, they do not skip."""

import numpy as np
import pytest

from nonaffine.errors import InputError, NetworkError
from nonaffine.interop.lammps.prestrain import LammpsMinimum, follow_strain_path_lammps
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.physics import bulk, prestrain
from nonaffine.physics.hessian import gradient

TRI = np.array([[1.0, 0.0], [0.5, np.sqrt(3) / 2], [-0.5, np.sqrt(3) / 2]])
FCC = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]]) / np.sqrt(2)
STRAINS = np.linspace(0.02, 0.2, 10)


def diluted(kind):
    if kind == "triangular":
        return diluted_triangular(12, 12, 0.8, kappa=1e-2, periodic=True, prune=True, seed=1)
    return diluted_fcc(2, 4, 2, 0.75, kappa=1e-2, seed=1, periodic=True, prune=True)


def exact(dirs, gamma, volume_per_node):
    """sigma and K of a perfect lattice (k = l0 = 1) under F = [[1, gamma], [0, 1]]: the sums
    (1/A) sum k (l - 1) dl/dgamma and (1/A) sum k ((dl/dgamma)^2 + (l - 1) d2l/dgamma2) over
    the bond directions of one node, A the volume per node."""
    dx = dirs[:, 0] + gamma * dirs[:, 1]
    dy = dirs[:, 1]
    l = np.sqrt(dx**2 + dy**2 + (dirs[:, 2] ** 2 if dirs.shape[1] == 3 else 0))
    dl = dx * dy / l
    d2l = (dy**2 - dl**2) / l
    return np.sum((l - 1) * dl) / volume_per_node, np.sum(dl**2 + (l - 1) * d2l) / volume_per_node


def check_lammps_state(state, minimum, net, gamma):
    """What every converged LAMMPS state must be: LAMMPS's box at the path's tilt, its forces
    within the rule, -pxy the analytic stress at its positions (sign and volume)."""
    assert isinstance(minimum, LammpsMinimum)
    assert state.status == "ok", (gamma, state.status, minimum.stop)
    assert state.iterations == minimum.iterations > 0  # every start was a random non-affine guess
    assert minimum.fnorm <= 1e-10 and state.gradient_norm == minimum.gradient_max <= minimum.fnorm
    assert np.abs(gradient(net)).max() <= 1e-10  # a minimum of nonaffine's energy too
    assert minimum.tilt == net.tilt_xy == pytest.approx(gamma * net.box_y, abs=1e-13)
    aff = bulk.affine_response(net)
    scale = max(abs(aff.stress_xy), 1e-3 * aff.G_A)
    assert abs(state.shear_stress - aff.stress_xy) <= 1e-12 * scale  # sigma = -pxy, V = Network.volume
    assert abs(state.normal_stress - prestrain.stress_tensor(net)[1, 1]) <= 1e-12 * scale
    assert state.energy_density == pytest.approx(state.energy / net.volume, rel=1e-15)


# ------------------------------------------------------------------ newton and lammps agree
@pytest.mark.parametrize("min_style", ["cg", "fire"])
@pytest.mark.parametrize("kind", ["triangular", "fcc"])
def test_newton_and_lammps_agree_in_sigma_at_every_state(kind, min_style):
    net = diluted(kind)
    newton = prestrain.follow_strain_path(net, STRAINS, perturbation=1e-3, seed=3)
    lmp = follow_strain_path_lammps(net, STRAINS, perturbation=1e-3, seed=3, min_style=min_style)
    assert newton.complete and lmp.complete and len(lmp.states) == len(newton.states) == 11
    assert [round(s.strain, 12) for s in lmp.states] == [round(s.strain, 12) for s in newton.states]
    sig_max = np.abs(newton.column("shear_stress")).max()
    assert sig_max > 1e-3  # a real stress to compare
    for a, b, m, n in zip(newton.states, lmp.states, lmp.minima, lmp.networks):
        check_lammps_state(b, m, n, a.strain)
        assert abs(a.shear_stress - b.shear_stress) <= 1e-8 * max(abs(a.shear_stress), 1e-3 * sig_max), a.strain
        assert abs(a.normal_stress - b.normal_stress) <= 1e-8 * sig_max
        assert b.energy == pytest.approx(a.energy, rel=1e-8, abs=1e-14)
        assert b.differential_modulus == pytest.approx(a.differential_modulus, rel=1e-8)
        assert b.n_floppy == a.n_floppy and b.lowest_eigenvalue == pytest.approx(a.lowest_eigenvalue, rel=1e-6)


# ------------------------------------------------ K at LAMMPS's states against d(-pxy)/dgamma
@pytest.mark.parametrize("kind", ["triangular", "fcc"])
def test_K_at_lammps_states_equals_the_central_difference_of_minus_pxy(kind):
    net = diluted(kind)
    h, centres = 1e-5, (0.1, 0.2)
    strains = sorted({c + e for c in centres for e in (-h, 0.0, h)})
    path = follow_strain_path_lammps(net, strains, perturbation=1e-3, seed=2, predictor="tangent")
    assert path.complete
    by = {round(s.strain, 12): (s, m, n) for s, m, n in zip(path.states, path.minima, path.networks)}
    for c in centres:
        (lo, _, _), (mid, m, n), (hi, _, _) = (by[round(c + e, 12)] for e in (-h, 0.0, h))
        assert {lo.status, mid.status, hi.status} == {"ok"}  # no jump next to the centre
        check_lammps_state(mid, m, n, c)
        fd = (hi.shear_stress - lo.shear_stress) / (2 * h)  # LAMMPS's -pxy only
        K = mid.differential_modulus  # the analytic Hessian at LAMMPS's positions
        assert 0 < K < mid.born
        assert abs(K - fd) <= 1e-6 * abs(K), (c, K, fd)


# ------------------------------------------------------------------- the perfect lattice
@pytest.mark.parametrize("dim", [2, 3])
def test_perfect_lattice_sigma_from_lammps_is_the_analytic_sum(dim):
    """-pxy is read as a double (lammps.get_thermo), not printed: 1e-10 relative holds."""
    if dim == 2:
        net, dirs, v = diluted_triangular(8, 8, periodic=True), TRI, np.sqrt(3) / 2
    else:
        net, dirs, v = diluted_fcc(2, 4, 2, periodic=True), FCC, 1 / np.sqrt(2)
    path = follow_strain_path_lammps(net, STRAINS, perturbation=0.02, seed=1)
    assert path.complete and len(path.states) == 11
    for s, m, n in zip(path.states, path.minima, path.networks):
        check_lammps_state(s, m, n, s.strain)
        sig, K = exact(dirs, s.strain, v)
        if s.strain == 0:
            assert abs(s.shear_stress) <= 1e-12
            continue
        assert abs(s.shear_stress - sig) <= 1e-10 * abs(sig), (s.strain, s.shear_stress, sig)
        assert abs(s.differential_modulus - K) <= 1e-10 * abs(K)
    assert path.nonaffinity.max() < 1e-16  # the lattice stays affine


# ---------------------------------------------------------------- failures are values
def test_a_lammps_state_that_does_not_converge_ends_the_path():
    net = diluted_triangular(8, 8, 0.8, kappa=1e-3, periodic=True, prune=True, seed=1)
    path = follow_strain_path_lammps(net, [0.1, 0.2], maxiter=1, perturbation=0.05)
    assert not path.complete and len(path.states) == 1
    s, m = path.states[0], path.minima[0]
    assert s.status == "not-converged" and m.stop == "max iterations" and not m.converged
    assert np.isnan(s.differential_modulus) and s.iterations == 1 and m.fnorm > 1e-10
    assert np.isfinite(s.shear_stress)


def test_bad_lammps_minimiser_options_are_refused():
    net = diluted_triangular(6, 6, periodic=True)
    for bad in ({"min_style": "sd"}, {"line": "spin"}, {"ftol": -1.0}, {"etol": np.nan}, {"maxiter": 0}):
        with pytest.raises(InputError):
            follow_strain_path_lammps(net, [0.1], **bad)
    with pytest.raises(InputError):
        follow_strain_path_lammps(net, [0.2, 0.1])
    with pytest.raises(NetworkError, match="periodic"):
        follow_strain_path_lammps(diluted_triangular(6, 6), [0.1])


def test_a_data_file_with_its_own_tilt_follows_the_same_path(tmp_path):
    """The path from a cell with a reference tilt (tilt_0 + gamma L_y), LAMMPS reading the
    data file the network was read from."""
    from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data

    write_lammps_data(bulk.sheared(diluted("triangular"), 0.3), tmp_path / "tilted.data")
    net = read_lammps_data(tmp_path / "tilted.data", periodic=True)
    assert net.tilt_xy == pytest.approx(0.3 * net.box_y)
    newton = prestrain.follow_strain_path(net, [0.05, 0.1])
    lmp = follow_strain_path_lammps(net, [0.05, 0.1], data=tmp_path / "tilted.data", perturbation=1e-3)
    assert lmp.complete and len(lmp.states) == 3
    for a, b, m, n in zip(newton.states, lmp.states, lmp.minima, lmp.networks):
        assert m.tilt == n.tilt_xy == pytest.approx(net.tilt_xy + a.strain * net.box_y, abs=1e-13)
        assert abs(a.shear_stress - b.shear_stress) <= 1e-8 * abs(a.shear_stress)
        assert b.status == "ok" and b.iterations > 0
