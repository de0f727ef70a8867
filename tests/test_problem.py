"""The response problem is one validated, immutable value (nonaffine.physics.problem)."""

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.problem import ResponseProblem, ScalarFriction, boundary_problem


def small_problem(**kw):
    H = sp.identity(6, format="csr")
    args = dict(H=H, f_d=np.ones(6), r_d=None, friction=ScalarFriction(2.0))
    args.update(kw)
    return ResponseProblem(**args)


def test_boundary_problem_carries_the_network_drive_and_dimension():
    net = diluted_triangular(8, 8, 1.0, kappa=1e-2, seed=1)
    drive = shear_drive(net)
    p = boundary_problem(net, drive, drag=3.0)
    assert p.n_dof == net.n_dof and p.dimension == 2 and p.n_nodes == net.n_nodes
    assert p.drag == 3.0 and p.floppy_tol is None and p.protocol == "boundary"
    np.testing.assert_array_equal(p.f_d, drive.f_d)
    np.testing.assert_array_equal(p.read_d, drive.r_d)
    with pytest.raises(ValueError):
        p.f_d[0] = 5.0  # frozen arrays


def test_read_out_defaults_to_the_drive():
    p = small_problem()
    np.testing.assert_array_equal(p.read_d, p.f_d)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(H=sp.identity(6, format="csr")[:, :5]), "square"),
        (dict(f_d=np.ones(5)), "f_d has shape"),
        (dict(r_d=np.full(6, np.nan)), "r_d has non-finite"),
        (dict(dimension=4), "dimension must be 2 or 3"),
        (dict(dimension=3, H=sp.identity(8, format="csr"), f_d=np.ones(8)), "multiple of d"),
        (dict(floppy_tol=1.0), "floppy tolerance"),
        (dict(floppy_tol=-1e-3), "floppy tolerance"),
        (dict(protocol="sideways"), "unknown protocol"),
    ],
)
def test_invalid_problems_are_refused(kw, match):
    with pytest.raises(InputError, match=match):
        small_problem(**kw)


@pytest.mark.parametrize("zeta", [0.0, -1.0, np.inf, np.nan])
def test_friction_must_be_positive_and_finite(zeta):
    with pytest.raises(InputError, match="drag"):
        ScalarFriction(zeta)


def test_scalar_friction_matrix_and_apply_agree():
    Z = ScalarFriction(1.5)
    X = np.arange(12.0).reshape(6, 2)
    np.testing.assert_allclose(Z.matrix(6) @ X, Z.apply(X))
