"""The in-process LAMMPS session: wheel loading, forces and energy against the analytic model,
minimisation, LAMMPS errors as one-line LammpsError, angle styles."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import jittered

from nonaffine.errors import DataFileError, LammpsError
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.interop.lammps import library
from nonaffine.interop.lammps.colored import colored_hessian
from nonaffine.interop.lammps.session import (
    LammpsRunError,
    LammpsSession,
    box_holding_nodes,
    data_file_styles,
    network_session,
)
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian, energy, gradient

pytestmark = pytest.mark.lammps


@pytest.fixture(scope="module")
def prestressed():
    base = diluted_triangular(10, 8, 0.85, kappa=0.3, seed=4)
    return jittered(base, 0.06, seed=2, rest_scale=0.1)


def test_mpi_library_is_loaded_from_the_mpich_wheel():
    path = library.load_mpi()
    assert path is not None and path.endswith("libmpi.so.12")


def test_forces_and_energy_equal_the_analytic_model(prestressed):
    with network_session(prestressed) as s:
        f = s.forces(prestressed.r_nc)
        e = s.energy()
        assert s.nprocs == 1 and s.rank == 0
    g = gradient(prestressed)
    assert np.abs(f + g).max() <= 1e-12 * np.abs(g).max()
    assert e == pytest.approx(energy(prestressed), rel=1e-12)


def test_minimize_reaches_a_force_free_state_and_writes_a_readable_file(prestressed, tmp_path):
    out = tmp_path / "relaxed.data"
    with network_session(prestressed) as s:
        e0 = s.energy()
        m = s.minimize(ftol=1e-10)
        s.write_data(out)
    assert m.energy < e0 and m.fnorm < 1e-8 and m.iterations > 0
    assert np.abs(gradient(prestressed, m.r_nc)).max() < 1e-9
    assert energy(prestressed, m.r_nc) == pytest.approx(m.energy, rel=1e-10)
    # write_data prints coefficients with %g (6 digits): the file is a slightly different
    # network, which our reader and LAMMPS read alike
    relaxed = read_lammps_data(out)
    assert relaxed.n_nodes == prestressed.n_nodes
    with LammpsSession(out) as s:
        assert energy(relaxed) == pytest.approx(s.energy(), rel=1e-10)
    assert not list(tmp_path.glob(".*tmp"))


def test_lammps_error_text_is_one_line(prestressed):
    with network_session(prestressed) as s:
        with pytest.raises(LammpsRunError) as exc:
            s.command("bogus_command 1 2")
    msg = str(exc.value)
    assert "Unknown command: bogus_command 1 2" in msg and "\n" not in msg
    assert "src/" not in msg and isinstance(exc.value, LammpsError)


def test_clean_lammps_message():
    raw = (
        "ERROR: Bond atoms missing at step 0\nFor more information see https://x "
        "(src/src/ntopo.cpp:61)\nLast input line: run 0"
    )
    assert library.clean_lammps_message(raw) == "Bond atoms missing at step 0 (last input line: run 0)"


def test_missing_and_unsupported_data_files(tmp_path):
    with pytest.raises(DataFileError, match="no such data file"):
        LammpsSession(tmp_path / "nope.data")
    bad = tmp_path / "bad.data"
    bad.write_text("x\n\n2 atoms\n\nBond Coeffs # fene\n\n1 30 1.5 1 1\n")
    with pytest.raises(DataFileError, match="bond style 'fene' is not supported"):
        data_file_styles(bad)


def test_missing_executable_is_a_clear_error():
    with pytest.raises(library.LammpsNotFoundError, match="not found: install it"):
        library.find_executable("lmp-that-does-not-exist")


def test_box_is_widened_for_nodes_outside_it(prestressed, tmp_path):
    assert (prestressed.r_nc[:, 1] < prestressed.box_lo[1]).any()  # the jitter left the box
    net = box_holding_nodes(prestressed)
    assert net.box_lo[1] <= net.r_nc[:, 1].min() and net.box_hi[1] >= net.r_nc[:, 1].max()
    write_lammps_data(net, tmp_path / "n.data")
    with LammpsSession(tmp_path / "n.data") as s:  # cutoff measured by potentials/fibre_cutoff.lmp
        assert s.n_atoms == net.n_nodes


def _harmonic_angle_file(net, path):
    """``net`` written with ``Angle Coeffs # harmonic`` (K = c / 2, theta0 = 180)."""
    write_lammps_data(net, path)
    text = path.read_text()
    head, rest = text.split("Angle Coeffs # cosine\n\n", 1)
    coeffs, tail = rest.split("\n\n", 1)
    lines = [f"{t} {float(c) / 2!r} 180.0" for t, c in (ln.split() for ln in coeffs.splitlines())]
    path.write_text(head + "Angle Coeffs # harmonic\n\n" + "\n".join(lines) + "\n\n" + tail)
    return path


def test_angle_style_harmonic_corrupts_straight_fibres_cosine_does_not(tmp_path):
    """Why potentials/ uses angle_style cosine: at 180 degrees LAMMPS's angle_harmonic clamps
    sin(theta) at 0.001, and finite-difference Hessians lose bending stiffness."""
    net = diluted_triangular(8, 6, 1.0, kappa=1.0, seed=0)  # straight fibres, stress-free
    H_ref = assemble_hessian(net)
    harm = _harmonic_angle_file(net, tmp_path / "harmonic.data")
    assert data_file_styles(harm)["angle_style"] == "harmonic"
    assert read_lammps_data(harm).c_t == pytest.approx(net.c_t)
    errors = {}
    for name, data in (("cosine", None), ("harmonic", harm)):
        with network_session(net, data=data) as s:
            H, _ = colored_hessian(s, net)
        errors[name] = abs(H - H_ref).max() / abs(H_ref).max()
    assert errors["cosine"] < 1e-8
    assert errors["harmonic"] > 1e-2


def test_non_consecutive_atom_ids(tmp_path):
    net = diluted_triangular(8, 6, 0.9, kappa=0.2, seed=5)
    net = replace(net, atom_id_n=3 * np.arange(net.n_nodes) + 7)
    with network_session(net) as s:
        # LAMMPS sees IDs 1..N in the network's node order (renumbered on the way in)
        assert np.array_equal(s.atom_id_n, np.arange(1, net.n_nodes + 1))
        assert np.allclose(s.positions(), net.r_nc, rtol=0, atol=1e-12)
        H, _ = colored_hessian(s, net)
    H_ref = assemble_hessian(net)
    assert abs(H - H_ref).max() <= 1e-8 * abs(H_ref).max()
