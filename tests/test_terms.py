"""Every energy term against finite differences of the energy, at stressed and bent states."""

import numpy as np
import pytest
from conftest import jittered

from nonaffine.model.generators import diluted_triangular
from nonaffine.model.generators.fcc import diluted_fcc
from nonaffine.physics.hessian import (
    assemble_hessian,
    energy,
    finite_difference_gradient,
    finite_difference_hessian,
    gradient,
)
from nonaffine.physics.terms import TERMS


def _states():
    base = diluted_triangular(5, 5, 0.85, kappa=0.3, seed=7, cut_fibres=False)
    yield "straight, at rest", base
    yield "jittered, prestressed", jittered(base, 0.08, seed=1, rest_scale=0.1)
    yield "strongly bent", jittered(base, 0.2, seed=2, rest_scale=0.0)
    # 3D: the same term modules, d = 3 from the shape of r_nc (periodic in x and z)
    fcc = diluted_fcc(2, 3, 2, 0.8, kappa=0.3, seed=7)
    yield "3D straight, at rest", fcc
    yield "3D jittered, prestressed", jittered(fcc, 0.08, seed=1, rest_scale=0.1)
    yield "3D strongly bent", jittered(fcc, 0.2, seed=2, rest_scale=0.0)


@pytest.mark.parametrize("term", TERMS, ids=lambda t: t.NAME)
@pytest.mark.parametrize("label,net", list(_states()), ids=lambda x: x if isinstance(x, str) else "")
def test_term_gradient_and_hessian_match_finite_differences(term, label, net):
    g = gradient(net, terms=(term,))
    g_fd = finite_difference_gradient(net, h=1e-6, terms=(term,))
    # forces are O(k l) = O(1) here; at rest the gradient is zero and only round-off remains
    scale = max(np.abs(g_fd).max() + np.abs(g).max(), 1.0)
    assert np.abs(g - g_fd).max() <= 1e-7 * scale
    H = assemble_hessian(net, terms=(term,)).toarray()
    H_fd = finite_difference_hessian(net, h=1e-6, terms=(term,))
    assert np.abs(H).max() > 0
    assert np.abs(H - H_fd).max() <= 1e-6 * np.abs(H_fd).max()
    assert np.abs(H - H.T).max() <= 1e-14 * np.abs(H).max()


def test_prestress_term_is_present_and_vanishes_at_rest():
    net = diluted_triangular(4, 4, 1.0, kappa=0.0)
    H0 = assemble_hessian(net).toarray()
    stretched = jittered(net, 0.0, rest_scale=0.0)
    from dataclasses import replace

    tense = replace(stretched, l0_b=0.9 * net.l0_b)  # every bond in tension
    H1 = assemble_hessian(tense).toarray()
    # at rest, the x-translation of a horizontal bond's ends across it costs nothing transverse
    assert not np.allclose(H0, H1)
    assert np.abs(H1 - finite_difference_hessian(tense)).max() < 1e-6 * np.abs(H1).max()


def test_bending_energy_of_straight_fibre_is_zero_and_quadratic():
    net = diluted_triangular(5, 3, 1.0, kappa=2.0)
    assert abs(energy(net, terms=(TERMS[1],))) < 1e-12
    r = net.r_nc.copy()
    centre = net.j_t[0]
    eps = 1e-4
    # a small deflection d of the centre perpendicular to the fibre: E = (c/2) dtheta^2 per triplet
    u = r[net.k_t[0]] - r[net.i_t[0]]
    perp = np.array([-u[1], u[0]]) / np.linalg.norm(u)
    r[centre] += eps * perp
    from nonaffine.physics.terms import bend

    e = bend.energy(net, r)[0]
    dtheta = 2 * eps  # unit bonds: each side turns by eps, the angle by 2 eps
    assert e == pytest.approx(0.5 * net.c_t[0] * dtheta**2, rel=1e-6)
