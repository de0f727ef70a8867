"""Strained states in process (docs/conventions.md "Prestrain"): the fully periodic 3D
generators, the minimiser along a strain path, and the exact checks of sigma and K."""

import numpy as np
import pytest

from nonaffine.errors import InputError, NetworkError
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.model.generators.mikado3d import mikado3d
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.physics import bulk, prestrain
from nonaffine.physics.hessian import energy, gradient
from nonaffine.physics.minimise import minimise

TRI = np.array([[1.0, 0.0], [0.5, np.sqrt(3) / 2], [-0.5, np.sqrt(3) / 2]])
FCC = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]]) / np.sqrt(2)


def exact(dirs, gamma, volume_per_node):
    """sigma, K and sigma_yy of a perfect lattice (k = l0 = 1) under F = [[1, gamma], [0, 1]]:
    sums over the bond directions of one node (each bond counted once)."""
    dx = dirs[:, 0] + gamma * dirs[:, 1]
    dy = dirs[:, 1]
    l = np.sqrt(dx**2 + dy**2 + (dirs[:, 2] ** 2 if dirs.shape[1] == 3 else 0))
    dl = dx * dy / l
    d2l = (dy**2 - dl**2) / l
    sig = np.sum((l - 1) * dl) / volume_per_node
    K = np.sum(dl**2 + (l - 1) * d2l) / volume_per_node
    return sig, K, np.sum((l - 1) * dy**2 / l) / volume_per_node


def central(path, centres, h):
    """K and the central difference of sigma at each centre of a path with states at c +- h."""
    by = {round(s.strain, 12): s for s in path.states}
    out = []
    for c in centres:
        lo, mid, hi = (by[round(c + e, 12)] for e in (-h, 0.0, h))
        assert {lo.status, mid.status, hi.status} == {"ok"}, (lo.status, mid.status, hi.status)
        out.append((mid.differential_modulus, (hi.shear_stress - lo.shear_stress) / (2 * h), mid))
    return out


def around(centres, h):
    return sorted({g for c in centres for g in (c - h, c, c + h)})


# ------------------------------------------------------------------ fully periodic generators
def test_periodic_fcc_is_a_perfect_bulk_lattice():
    net = diluted_fcc(2, 4, 3, periodic=True)
    assert net.fully_periodic and net.box_y == pytest.approx(4 / np.sqrt(2)) and net.tilt_xy == 0
    assert net.top_n.size == net.bottom_n.size == 0
    assert np.allclose(net.bond_lengths(), 1.0)
    assert np.all(np.bincount(np.r_[net.i_b, net.j_b]) == 12)
    bulk.check_spans(net)
    aff = bulk.affine_response(net)
    assert np.abs(aff.xi_d).max() < 1e-14  # every node a centre of inversion: no non-affinity
    h = 1e-4
    e = [energy(bulk.sheared(net, s * h)) for s in (-1, 0, 1)]
    fd = (e[0] + e[2] - 2 * e[1]) / (h * h * net.volume)
    assert aff.G_A == pytest.approx(1 / np.sqrt(2), rel=1e-13)  # k / sqrt(2), the boundary G_aff
    assert fd == pytest.approx(aff.G_A, rel=1e-7)
    st = bulk.static_modulus(net)
    assert st.G_static == pytest.approx(aff.G_A, rel=1e-12)
    for ny in (3, 2):
        with pytest.raises(InputError, match="even number"):
            diluted_fcc(2, ny, 2, periodic=True)
    with pytest.raises(InputError, match="intact_boundary"):
        diluted_fcc(2, 4, 2, periodic=True, intact_boundary=True)


def test_slab_generators_unchanged_by_the_periodic_option():
    a, b = diluted_fcc(2, 3, 2, 0.8, seed=4), diluted_fcc(2, 3, 2, 0.8, seed=4, periodic=False)
    assert a == b and not a.fully_periodic and a.top_n.size


def richardson_modulus(net, h=1e-4, gtol=1e-13):
    """d sigma / d gamma at 0 of the minimised sheared net, Richardson-extrapolated central
    differences (steps h and 2h) of sigma = (1/V) dE/dgamma."""

    def sigma(g):
        s = bulk.sheared(net, g)
        found = minimise(s, gtol=gtol)
        assert found.converged, found
        return bulk.affine_response(s.with_positions(found.r_nc)).stress_xy

    d1 = (sigma(h) - sigma(-h)) / (2 * h)
    d2 = (sigma(2 * h) - sigma(-2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


@pytest.mark.parametrize("kind", ["fcc", "mikado3d"])
def test_periodic_3d_static_modulus_against_the_minimised_energy(kind):
    if kind == "fcc":
        net = diluted_fcc(2, 4, 2, 0.75, kappa=1e-2, seed=1, periodic=True, prune=True)
    else:
        net = mikado3d((5, 5, 5), 2.4, 2.0, kappa=0.1, capture=0.25, periodic=True, prune=True, seed=1)
        assert net.meta["periodic"] and net.top_n.size == 0 and np.all(net.r_nc[:, 1] < net.box_y)
        assert np.abs(gradient(net)).max() < 1e-9  # generated at equilibrium
    bulk.check_spans(net)
    st = bulk.static_modulus(net)
    assert 0 < st.G_static < st.G_A
    # the mikado network's round-off floor of the gradient is higher (bending c / l^3 of short
    # segments): max |g| <= 1e-11 k l0 there
    gtol = 1e-13 if kind == "fcc" else 1e-11
    assert richardson_modulus(net, h=3e-5, gtol=gtol) == pytest.approx(st.G_static, rel=1e-6)
    if kind == "fcc":  # the energy itself: its second difference (E is small: no round-off issue)
        h = 1e-4
        e = [minimise(bulk.sheared(net, s * h), gtol=1e-13).energy for s in (-1, 0, 1)]
        assert (e[0] + e[2] - 2 * e[1]) / (h * h * net.volume) == pytest.approx(st.G_static, rel=1e-6)


# ------------------------------------------------------------------------- perfect lattices
@pytest.mark.parametrize("dim", [2, 3])
def test_perfect_lattice_sigma_and_K_are_exact_up_to_gamma_0p2(dim):
    if dim == 2:
        net, dirs, v = diluted_triangular(8, 8, periodic=True), TRI, np.sqrt(3) / 2
    else:
        net, dirs, v = diluted_fcc(2, 4, 2, periodic=True), FCC, 1 / np.sqrt(2)
    strains = np.linspace(0.02, 0.2, 10)
    path = prestrain.follow_strain_path(net, strains, perturbation=0.02, seed=1)
    assert path.complete and len(path.states) == 11
    for s, n in zip(path.states, path.networks):
        sig, K, syy = exact(dirs, s.strain, v)
        assert s.status == "ok"
        assert s.iterations > 0  # every state started from a random non-affine guess
        assert s.gradient_norm <= 1e-10
        assert abs(s.shear_stress - sig) <= 1e-10
        assert abs(s.differential_modulus - K) <= 1e-10
        assert abs(s.normal_stress - syy) <= 1e-10
        assert s.lowest_eigenvalue > 0 and s.n_floppy == dim  # the translations only
        assert n.tilt_xy == pytest.approx(s.strain * net.box_y, abs=1e-14)
    assert path.nonaffinity.max() < 1e-16


# ----------------------------------------------------------- diluted: K against d sigma / d gamma
@pytest.mark.parametrize("dim", [2, 3])
def test_diluted_network_K_equals_the_central_difference_of_sigma(dim):
    if dim == 2:
        net = diluted_triangular(12, 12, 0.7, kappa=1e-2, periodic=True, prune=True, seed=2)
    else:
        net = diluted_fcc(2, 4, 2, 0.75, kappa=1e-2, seed=1, periodic=True, prune=True)
    h = 1e-5
    path = prestrain.follow_strain_path(
        net, around([0.1, 0.2], h), gtol=1e-14, perturbation=1e-3, seed=2, predictor="tangent"
    )
    assert path.complete
    assert all(s.iterations > 0 for s in path.states)
    for K, fd, s in central(path, [0.1, 0.2], h):
        assert abs(K - fd) <= 1e-6 * abs(K), (s.strain, K, fd)
        assert s.modulus_error <= 1e-8 * abs(K)


def test_stress_tensor_is_symmetric_and_its_xy_is_the_bulk_stress():
    net = diluted_triangular(12, 12, 0.7, kappa=1e-2, periodic=True, prune=True, seed=2)
    path = prestrain.follow_strain_path(net, [0.15])
    s, n = path.states[-1], path.networks[-1]
    t = prestrain.stress_tensor(n)
    assert t[0, 1] == pytest.approx(t[1, 0], rel=1e-12)
    assert t[0, 1] == pytest.approx(s.shear_stress, rel=1e-14) and t[1, 1] == s.normal_stress


@pytest.fixture(scope="module")
def critical():
    """A 16 x 16 lattice below isostaticity (z = 3.65) at kappa = 1e-6: K rises 100-fold
    between gamma = 0.045 and 0.062 and a snap-through lies between 0.05 and 0.06."""
    net = diluted_triangular(16, 16, 0.6, kappa=1e-6, periodic=True, prune=True, seed=3)
    h = 2e-6
    strains = sorted([0.04, 0.05, 0.06, 0.065, *around([0.045, 0.062], h)])
    path = prestrain.follow_strain_path(net, strains, gtol=1e-14, predictor="tangent", min_step=1e-3)
    return net, path, h


def test_K_near_the_critical_strain_at_kappa_1e_6(critical):
    net, path, h = critical
    assert path.complete
    for K, fd, s in central(path, [0.045, 0.062], h):
        assert s.born / K > 100  # the plain G_A - Xi . u* / V would lose over 2 digits
        assert s.modulus_error <= 1e-7 * K  # the relaxed energy's bound, indefinite blocks counted
        assert abs(K - fd) <= 1e-6 * K, (s.strain, K, fd)
        # the estimate bounds the plain form's disagreement (both are the same K)
        assert abs(s.modulus_naive - K) <= s.modulus_error + 1e-10 * s.born


def test_a_snap_through_is_refined_and_flagged(critical):
    net, path, h = critical
    status = {round(s.strain, 6): s.status for s in path.states}
    jumps = [g for g, st in status.items() if "jump" in st]
    assert len(jumps) == 1 and 0.05 < jumps[0] < 0.06, status
    inserted = [g for g, st in status.items() if "inserted" in st]
    assert any(0.05 < g < jumps[0] for g in inserted)
    strains = path.column("strain")
    assert np.all(np.diff(strains) > 0)
    s = path.column("shear_stress")
    i = int(np.flatnonzero(np.isclose(strains, jumps[0]))[0])
    assert s[i] < s[i - 1]  # the stress drops across the snap


# ---------------------------------------------------------------------- failures are values
def test_failures_are_values_and_refusals_are_typed():
    net = diluted_triangular(8, 8, 0.8, kappa=1e-3, periodic=True, prune=True, seed=1)
    path = prestrain.follow_strain_path(net, [0.1, 0.2], max_iter=1, perturbation=0.05)
    assert not path.complete and len(path.states) == 1
    s = path.states[0]
    assert s.status == "not-converged" and np.isnan(s.differential_modulus) and s.iterations == 1
    assert np.isfinite(s.shear_stress)
    assert list(prestrain.strain_list([0.1, 0.2])) == [0.0, 0.1, 0.2]
    assert list(prestrain.strain_list([0.0, 0.3])) == [0.0, 0.3]
    for bad in ([0.2, 0.1], [0.1, 0.1], [np.nan], [np.inf], [-0.1], []):
        with pytest.raises(InputError):
            prestrain.strain_list(bad)
    with pytest.raises(NetworkError, match="periodic"):
        prestrain.follow_strain_path(diluted_triangular(8, 8), [0.1])
    with pytest.raises(InputError, match="predictor"):
        prestrain.follow_strain_path(net, [0.1], predictor="euler")
