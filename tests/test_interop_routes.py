"""hessian_from_route and crossval: every route agrees with analytic on stress-free and
prestressed networks with bending, and on a data file written by LAMMPS's write_data."""

import numpy as np
import pytest
from conftest import jittered

from nonaffine.errors import InputError
from nonaffine.interop.io.lammps_data import read_lammps_data
from nonaffine.interop.routes import (
    ROUTES,
    TOLERANCE,
    Crossval,
    CrossvalRow,
    crossval,
    format_table,
    hessian_from_route,
    relative_error,
    symmetry_error,
)
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian

NETWORKS = {
    "stress-free": lambda: diluted_triangular(9, 7, 0.85, kappa=0.3, seed=11),
    "prestressed": lambda: jittered(diluted_triangular(9, 7, 0.85, kappa=0.3, seed=11), 0.06, seed=5, rest_scale=0.1),
}


def test_analytic_route_is_assemble_hessian():
    net = NETWORKS["prestressed"]()
    H, info = hessian_from_route(net, "analytic")
    assert abs(H - assemble_hessian(net)).max() == 0
    assert info.route == "analytic" and info.n_force_calls is None and info.seconds >= 0


def test_unknown_route_and_size_limit():
    net = NETWORKS["stress-free"]()
    with pytest.raises(InputError, match="unknown Hessian route 'magic'"):
        hessian_from_route(net, "magic")
    with pytest.raises(InputError, match="limited to 10 nodes"):
        hessian_from_route(net, "lammps", max_nodes=10)


@pytest.mark.lammps
@pytest.mark.parametrize("kind", sorted(NETWORKS))
def test_every_route_agrees_with_analytic(kind):
    net = NETWORKS[kind]()
    cv = crossval(net)
    assert [r.route for r in cv.rows] == list(ROUTES)
    assert cv.passed, cv.format()
    for r in cv.rows:
        assert r.status == "ok" and r.rel_error <= TOLERANCE[r.route], cv.format()
        assert r.sym_error <= 1e-8 and r.seconds is not None and r.peak_bytes is not None
    assert cv.row("lammps-colored").n_force_calls < cv.row("lammps").n_force_calls


@pytest.mark.lammps
def test_crossval_on_a_lammps_write_data_file(tmp_path):
    """LAMMPS reads its own file (its coefficients, Pair Coeffs, image flags), our reader the
    same file: the routes check the reader too."""
    from nonaffine.interop.lammps.session import box_holding_nodes, network_session

    net = NETWORKS["prestressed"]()
    with network_session(net) as s:
        s.write_data(tmp_path / "lmp.data")
    data = tmp_path / "lmp.data"
    assert "Pair Coeffs" in data.read_text()
    net2 = read_lammps_data(data)
    cv = crossval(net2, data=data, routes=("analytic", "lammps", "lammps-colored"))
    assert cv.passed, cv.format()
    assert box_holding_nodes(net2).n_nodes == net.n_nodes


@pytest.mark.lammps
def test_lammps_route_through_the_deck_under_mpiexec():
    net = NETWORKS["prestressed"]()
    H, info = hessian_from_route(net, "lammps", nprocs=2)
    assert info.detail.runner == "deck" and info.detail.nprocs == 2
    assert relative_error(H, assemble_hessian(net)) <= 1e-6


@pytest.mark.lammps
def test_network_without_triplets():
    from dataclasses import replace

    net = diluted_triangular(8, 6, 0.9, seed=1)
    net = replace(net, i_t=[], j_t=[], k_t=[], c_t=[])
    cv = crossval(net, routes=("analytic", "lammps", "lammps-colored"))
    assert cv.passed, cv.format()


def test_a_wrong_route_fails_the_crossval():
    rows = (
        CrossvalRow("analytic", "ok", rel_error=0.0, sym_error=0.0, tolerance=1e-12),
        CrossvalRow("lammps", "FAIL", rel_error=1e-3, sym_error=0.0, tolerance=1e-6),
        CrossvalRow("ase", "skipped", tolerance=1e-6, note="ase is not installed"),
    )
    cv = Crossval(rows=rows, n_nodes=3)
    assert not cv.passed
    text = format_table(cv)
    assert "FAIL" in text and "1.00e-03" in text and "ase: ase is not installed" in text
    assert Crossval(rows=rows[::2], n_nodes=3).passed


def test_error_measures():
    H = assemble_hessian(NETWORKS["prestressed"]())
    assert relative_error(H, H) == 0 and symmetry_error(H) < 1e-15
    assert relative_error(2 * H, H) == pytest.approx(1.0)


@pytest.mark.lammps
def test_route_missing_lammps_is_skipped_in_crossval(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "lammps" else real(name, *a))
    cv = crossval(NETWORKS["stress-free"](), routes=("analytic", "lammps-colored"))
    assert cv.row("lammps-colored").status == "skipped" and cv.passed
    assert "lammps is not installed" in cv.row("lammps-colored").note
    assert np.isfinite(cv.row("analytic").rel_error)


def test_missing_extras_are_named_together(monkeypatch):
    """Issue 23 item 3: one line names every package the skipped routes need, not one at a time."""
    import importlib.util

    from nonaffine.interop import routes
    from nonaffine.model.generators import diluted_triangular

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda m, *a: None if m in ("ase", "phonopy") else real(m, *a))
    assert routes.route_available("ase") == "ase is not installed (pip install 'nonaffine[ase]')"
    cv = routes.crossval(diluted_triangular(4, 4, 1.0, kappa=0.1), routes=("analytic", "ase", "phonopy"))
    assert [r.status for r in cv.rows[1:]] == ["skipped", "skipped"]
    assert cv.format().splitlines()[-1] == "to run the skipped routes: pip install 'nonaffine[ase,phonopy]'"
