"""Reading LAMMPS dynamical matrices: binary, text and gzip; z dropped; mass weighting undone;
wrong sizes and truncated files rejected with one clear message."""

import gzip
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.errors import InputError
from nonaffine.interop.io.lammps_dynmat import (
    DynmatError,
    detect_format,
    load_hessian_file,
    read_dynmat,
    write_dynmat,
)
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian


@pytest.fixture(scope="module")
def net():
    n = diluted_triangular(8, 6, 0.85, kappa=0.2, seed=2)
    masses = 1.0 + np.random.default_rng(1).random(n.n_nodes)
    return replace(n, mass_n=masses)


def _text(D_dd):
    vals = D_dd.reshape(-1)
    return "".join(f"{v:4.8f}" + ("\n" if (k + 1) % 3 == 0 else " ") for k, v in enumerate(vals))


def test_binary_round_trip_with_masses(net, tmp_path):
    H = assemble_hessian(net)
    write_dynmat(H, tmp_path / "d.bin", masses=net.mass_n)
    assert detect_format(tmp_path / "d.bin") == "binary"
    got = read_dynmat(tmp_path / "d.bin", net.n_nodes, masses=net.mass_n, block_atoms=7)
    assert abs(got - H).max() <= 1e-14 * abs(H).max()
    assert abs(load_hessian_file(tmp_path / "d.bin", net) - H).max() <= 1e-14 * abs(H).max()


def test_text_and_gzip(net, tmp_path):
    H = assemble_hessian(net)
    write_dynmat(H, tmp_path / "d.bin")
    D = np.fromfile(tmp_path / "d.bin").reshape(3 * net.n_nodes, -1)
    (tmp_path / "d.txt").write_text(_text(D))
    with gzip.open(tmp_path / "d.gz", "wt") as fh:
        fh.write(_text(D))
    for name, fmt in (("d.txt", "text"), ("d.gz", "gzip")):
        assert detect_format(tmp_path / name) == fmt
        got = read_dynmat(tmp_path / name, net.n_nodes)
        assert abs(got - H).max() <= 1e-8  # %4.8f: 5e-9 absolute


def test_wrong_size_and_truncated(net, tmp_path):
    H = assemble_hessian(net)
    write_dynmat(H, tmp_path / "d.bin")
    data = (tmp_path / "d.bin").read_bytes()
    with pytest.raises(
        DynmatError,
        match=rf"holds a {3 * net.n_nodes} x {3 * net.n_nodes} "
        rf"matrix \({net.n_nodes} atoms\) but the network has "
        rf"{net.n_nodes + 1} nodes",
    ):
        read_dynmat(tmp_path / "d.bin", net.n_nodes + 1)
    (tmp_path / "t.bin").write_bytes(data[: -8 * 10])
    with pytest.raises(DynmatError, match="is truncated"):
        read_dynmat(tmp_path / "t.bin", net.n_nodes)
    (tmp_path / "odd.bin").write_bytes(data[:-3])
    with pytest.raises(DynmatError, match="not a whole number of float64"):
        read_dynmat(tmp_path / "odd.bin", net.n_nodes)
    (tmp_path / "empty.bin").write_bytes(b"")
    with pytest.raises(DynmatError, match="empty"):
        load_hessian_file(tmp_path / "empty.bin", net)
    D = np.fromfile(tmp_path / "d.bin").reshape(3 * net.n_nodes, -1)
    (tmp_path / "t.txt").write_text(_text(D)[:-200])
    with pytest.raises(DynmatError, match="is truncated"):
        read_dynmat(tmp_path / "t.txt", net.n_nodes)
    with pytest.raises(DynmatError, match="no such"):
        load_hessian_file(tmp_path / "missing.bin", net)
    for e in (DynmatError,):
        assert issubclass(e, InputError)


def test_npz(net, tmp_path):
    H = assemble_hessian(net)
    sp.save_npz(tmp_path / "h.npz", H)
    assert abs(load_hessian_file(tmp_path / "h.npz", net) - H).max() <= 1e-15 * abs(H).max()
    sp.save_npz(tmp_path / "small.npz", H[:-2, :-2])
    with pytest.raises(DynmatError, match=f"network needs {net.n_dof} x {net.n_dof}"):
        load_hessian_file(tmp_path / "small.npz", net)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DynmatError, match="not a scipy.sparse .npz"):
        load_hessian_file(tmp_path / "junk.npz", net)


@pytest.mark.lammps
def test_lammps_dynmat_with_masses_equals_analytic(net):
    """LAMMPS weights by the data file's masses; reading with the network's undoes it."""
    from nonaffine.interop.lammps.dynmat import dynmat_hessian

    H_ref = assemble_hessian(net)
    H, info = dynmat_hessian(net)
    assert info.file_bytes == 72 * net.n_nodes**2 and info.n_force_calls == 6 * net.n_nodes
    assert abs(H - H_ref).max() <= 1e-8 * abs(H_ref).max()


@pytest.mark.lammps
def test_dense_size_limit(net):
    from nonaffine.interop.lammps.dynmat import dynmat_hessian

    with pytest.raises(InputError, match="use the lammps-colored route"):
        dynmat_hessian(net, max_bytes=1000)
