"""File names LAMMPS would read as syntax (issue 9, item 6): blanks, ``#`` (comment), ``$`` and
``${...}`` (variables), quotes, ``&`` (continuation). Every name reaches LAMMPS as a plain link in
a private folder (:class:`nonaffine.interop.lammps.paths.SafeDir`), through the in-process module
(``--np 1``) and through ``mpiexec -n 2 lmp`` (the decks), for read_data, write_data,
dynamical_matrix, the coefficient include file and the potentials folder."""

import shutil

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import jittered

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.interop.lammps.deck import run_deck
from nonaffine.interop.lammps.paths import SafeDir, deck_path, is_verbatim, potentials_dir
from nonaffine.interop.lammps.session import LammpsRunError, box_holding_nodes
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian, gradient

pytestmark = pytest.mark.lammps

ODD = ["odd dir #1 $pot 'q' \"dq\" &x", "${data} $(1+1)", 'tri"""ple # $x']


@pytest.fixture(scope="module")
def net():
    return jittered(diluted_triangular(7, 6, 0.85, kappa=0.2, seed=3), 0.05, seed=1, rest_scale=0.1)


def _place(tmp_path, name, net):
    d = tmp_path / name
    d.mkdir()
    data = d / f"net {name[:3]} #$.data"
    write_lammps_data(box_holding_nodes(net), data)
    return d, data


@pytest.mark.parametrize("name", ODD)
@pytest.mark.parametrize("np_", ["1", "2"])
def test_hessian_lammps_with_odd_names(tmp_path, net, name, np_):
    d, data = _place(tmp_path, name, net)
    out = d / f"H {name}.npz"
    assert main(["hessian", str(data), "--source", "lammps", "--np", np_, "--out", str(out)]) == 0
    H_ref = assemble_hessian(read_lammps_data(data))
    assert abs(sp.load_npz(out) - H_ref).max() <= 1e-6 * abs(H_ref).max()
    assert sorted(p.name for p in d.iterdir()) == sorted([data.name, out.name])


@pytest.mark.parametrize("name", ODD)
def test_hessian_colored_with_odd_names(tmp_path, net, name):
    d, data = _place(tmp_path, name, net)
    out = d / f"Hc {name}.npz"
    assert main(["hessian", str(data), "--source", "lammps-colored", "--out", str(out)]) == 0
    H_ref = assemble_hessian(read_lammps_data(data))
    assert abs(sp.load_npz(out) - H_ref).max() <= 1e-6 * abs(H_ref).max()


def _coeff_commands(data) -> str:
    """The data file's Bond and Angle Coeffs sections as bond_coeff / angle_coeff commands."""
    out, kind = [], None
    for line in data.read_text().splitlines():
        w = line.split("#")[0].split()
        if w[:1] and w[0][0].isalpha():
            kind = {"Bond Coeffs": "bond_coeff", "Angle Coeffs": "angle_coeff"}.get(" ".join(w))
            continue
        if kind and w:
            out.append(" ".join([kind, *w]))
    assert any(ln.startswith("bond_coeff") for ln in out)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("name", ODD)
@pytest.mark.parametrize("np_", ["1", "2"])
@pytest.mark.parametrize("writer", ["lammps", "nonaffine"])
def test_relax_with_odd_names_and_an_odd_coefficient_file(tmp_path, net, name, np_, writer):
    """LAMMPS reads the data file and includes the coefficients from odd names, and (writer
    lammps) its own write_data writes to one."""
    d, data = _place(tmp_path, name, net)
    coeffs = d / f"coeffs {name}.lmp"
    src = read_lammps_data(data)
    coeffs.write_text(_coeff_commands(data))
    out = d / f"relaxed {name}.data"
    assert main(["relax", str(data), "--coeffs", str(coeffs), "--out", str(out), "--np", np_, "--writer", writer]) == 0
    relaxed = src.with_positions(read_lammps_data(out).r_nc)
    assert np.abs(gradient(src)).max() > 1e-2
    assert np.abs(gradient(relaxed)).max() < (1e-8 if writer == "nonaffine" else 1e-3)
    assert sorted(p.name for p in d.iterdir()) == sorted([data.name, coeffs.name, out.name])


def test_potentials_folder_with_an_odd_name(tmp_path, net, monkeypatch):
    root = tmp_path / "lammps dir #$ 'x'"
    shutil.copytree(potentials_dir(), root / "potentials")
    shutil.copytree(deck_path("dynmat.lmp").parent, root / "inputs")
    monkeypatch.setenv("NONAFFINE_LAMMPS_DIR", str(root))
    assert potentials_dir() == (root / "potentials").resolve()
    data = tmp_path / "net.data"
    write_lammps_data(box_holding_nodes(net), data)
    H_ref = assemble_hessian(read_lammps_data(data))
    for np_ in ("1", "2"):  # in-process session, then the dynmat deck under mpiexec
        out = tmp_path / f"H{np_}.npz"
        assert main(["hessian", str(data), "--source", "lammps", "--np", np_, "--out", str(out)]) == 0
        assert abs(sp.load_npz(out) - H_ref).max() <= 1e-6 * abs(H_ref).max()


def test_a_plain_string_that_is_lammps_syntax_is_refused(tmp_path, net):
    data = tmp_path / "n.data"
    write_lammps_data(box_holding_nodes(net), data)
    with pytest.raises(LammpsRunError, match="LAMMPS syntax"):
        run_deck(deck_path("minimize.lmp"), {"data": data, "out": str(tmp_path / "a $b.data")})
    assert not list(tmp_path.glob("a*"))


def test_is_verbatim():
    assert is_verbatim("/tmp/a-b_c.d/e+f=g,h@i%j~k:l")
    for bad in ("a b", "a#b", "a$b", "a'b", 'a"b', "a&b", "a\tb", "a\nb", "", "a;b", "a*b"):
        assert not is_verbatim(bad), bad


def test_safe_dir_links_and_delivers(tmp_path):
    src = tmp_path / "in put #1.data"
    src.write_text("x")
    with SafeDir() as s:
        link = s.input(src, "input.data")
        assert is_verbatim(link) and link.read_text() == "x"
        w = s.output("w.bin")
        w.write_bytes(b"abc")
        dest = tmp_path / "out $x.bin"
        SafeDir.deliver(w, dest)
        assert dest.read_bytes() == b"abc" and not w.exists()
        where = s.path
    assert not where.exists()
