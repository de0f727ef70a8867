"""Every Hessian route is right for any atom IDs (issue 9, item 1).

Two data files whose atom IDs are not 1..N: a pruned network written by ``nonaffine generate
triangular --prune`` (gaps), and a prestressed network with random IDs (gaps) whose Atoms and
Bonds lines come in shuffled order. Through ``hessian --source lammps|lammps-colored|ase|
phonopy``, ``relax`` and ``crossval`` each gives the analytic matrix and spectra to 1e-6. A
LAMMPS dynamical matrix made outside nonaffine (the deck) is refused by ``spectra --hessian``
unless the IDs are 1..N; the renumbering the message advises works.
"""

import subprocess

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import jittered

from nonaffine.api import compute_spectra
from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import read_lammps_data, write_lammps_data
from nonaffine.interop.lammps.deck import run_deck
from nonaffine.interop.lammps.library import find_executable
from nonaffine.interop.lammps.paths import deck_path
from nonaffine.interop.lammps.session import LammpsRunError, box_holding_nodes
from nonaffine.interop.routes import hessian_from_route
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian, gradient

pytestmark = pytest.mark.lammps

OMEGA = np.logspace(-5, 1, 9)


def _atom_ids_in_file(path) -> list[int]:
    ids, on = [], False
    for line in path.read_text().splitlines():
        w = line.split("#")[0].split()
        if w[:1] and w[0][0].isalpha():
            on = w == ["Atoms"]
            continue
        if on and w:
            ids.append(int(w[0]))
    return ids


def _shuffle_section(text: str, name: str, rng) -> str:
    """``text`` with the lines of section ``name`` in random order."""
    head, rest = text.split(f"\n{name}", 1)
    title, rest = rest.split("\n\n", 1)
    body, sep, tail = rest.partition("\n\n")
    lines = body.splitlines()
    rng.shuffle(lines)
    return f"{head}\n{name}{title}\n\n" + "\n".join(lines) + sep + tail


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ids")
    pruned = d / "pruned.data"
    assert (
        main(
            [
                "generate",
                "triangular",
                "--nx",
                "10",
                "--ny",
                "10",
                "--p",
                "0.55",
                "--kappa",
                "0.01",
                "--seed",
                "2",
                "--prune",
                "--out",
                str(pruned),
            ]
        )
        == 0
    )
    net = jittered(diluted_triangular(8, 7, 0.8, kappa=0.2, seed=4), 0.05, seed=2, rest_scale=0.1)
    rng = np.random.default_rng(7)
    from dataclasses import replace

    ids = np.sort(rng.choice(np.arange(1, 5 * net.n_nodes), net.n_nodes, replace=False))
    net = replace(box_holding_nodes(net), atom_id_n=ids)
    permuted = d / "permuted.data"
    write_lammps_data(net, permuted)
    text = permuted.read_text()
    for sec in ("Atoms", "Bonds", "Angles"):
        text = _shuffle_section(text, sec, rng)
    permuted.write_text(text)
    # the permuted network without prestress (rest lengths = lengths): a stable minimum, whose
    # Hessian file spectra --hessian takes (a prestressed one has a negative eigenvalue: refused)
    stable = d / "stable.data"
    write_lammps_data(replace(net, l0_b=net.bond_lengths()), stable)
    text = stable.read_text()
    for sec in ("Atoms", "Bonds", "Angles"):
        text = _shuffle_section(text, sec, rng)
    stable.write_text(text)
    return {"dir": d, "pruned": pruned, "permuted": permuted, "stable": stable}


@pytest.mark.parametrize("which", ["pruned", "permuted"])
def test_the_files_have_gaps_and_the_permuted_one_is_out_of_order(files, which):
    ids = _atom_ids_in_file(files[which])
    assert sorted(ids) != list(range(1, len(ids) + 1))  # gaps: not 1..N
    if which == "permuted":
        assert ids != sorted(ids)
    net = read_lammps_data(files[which])
    assert np.array_equal(net.atom_id_n, sorted(ids))


def _close(H, H_ref, tol=1e-6):
    return abs(sp.csr_matrix(H) - H_ref).max() <= tol * abs(H_ref).max()


def _spectra_agree(net, H):
    ref, _ = compute_spectra(net, OMEGA, solver="direct")
    got, _ = compute_spectra(net, OMEGA, solver="direct", hessian=sp.csr_matrix(H))
    for a in ("G_storage_w", "G_loss_w"):
        r, g = getattr(ref, a), getattr(got, a)
        assert np.abs(g - r).max() <= 1e-6 * np.abs(r).max(), a


ROUTES = [("lammps", "1"), ("lammps", "2"), ("lammps-colored", "1"), ("ase", "1"), ("phonopy", "1")]


@pytest.mark.parametrize("which", ["pruned", "permuted"])
@pytest.mark.parametrize("source,np_", ROUTES)
def test_hessian_route_equals_analytic_for_any_ids(files, which, source, np_, tmp_path):
    """Before the fix the lammps route had relative error 0.75 on the pruned file, exit 0."""
    if source in ("ase", "phonopy"):
        pytest.importorskip(source)
    out = tmp_path / "H.npz"
    assert main(["hessian", str(files[which]), "--source", source, "--out", str(out), "--np", np_]) == 0
    net = read_lammps_data(files[which])
    H, H_ref = sp.load_npz(out), assemble_hessian(net)
    assert _close(H, H_ref), abs(H - H_ref).max() / abs(H_ref).max()
    _spectra_agree(net, H)


@pytest.mark.parametrize("which", ["pruned", "permuted"])
def test_crossval_passes_for_any_ids(files, which, capsys):
    pytest.importorskip("ase")
    pytest.importorskip("phonopy")
    assert main(["crossval", str(files[which])]) == 0
    out = capsys.readouterr().out
    for route in ("lammps", "lammps-colored", "ase", "phonopy"):
        (row,) = [ln for ln in out.splitlines() if ln.split()[:1] == [route]]
        assert row.split()[1] == "ok", out
    assert "all routes agree" in out


@pytest.mark.parametrize("np_,writer", [("1", "nonaffine"), ("2", "nonaffine"), ("1", "lammps"), ("2", "lammps")])
def test_relax_maps_positions_back_to_the_right_atoms(files, tmp_path, np_, writer):
    """The relaxed positions belong to the atoms they are written for: with the input's
    coefficients the relaxed network is force-free atom by atom, and the IDs are the input's."""
    src = files["permuted"]
    out = tmp_path / "relaxed.data"
    assert main(["relax", str(src), "--out", str(out), "--np", np_, "--writer", writer]) == 0
    before, relaxed = read_lammps_data(src), read_lammps_data(out)
    assert np.array_equal(relaxed.atom_id_n, before.atom_id_n)
    assert np.abs(gradient(before)).max() > 1e-2  # prestressed: relaxing moves atoms
    after = before.with_positions(relaxed.r_nc)
    assert np.abs(gradient(after)).max() < 1e-8
    assert np.array_equal(relaxed.i_b, before.i_b) or writer == "lammps"


def test_crossval_fails_when_nothing_was_compared(files, capsys):
    from nonaffine.interop.routes import crossval

    assert main(["crossval", str(files["pruned"]), "--routes", "analytic"]) == 1
    assert "nothing was compared" in capsys.readouterr().out
    assert main(["crossval", str(files["pruned"]), "--routes", "analytic,lammps,ase,phonopy", "--max-nodes", "5"]) == 1
    out = capsys.readouterr().out
    assert "nothing was compared" in out and "skipped" in out
    net = read_lammps_data(files["pruned"])
    assert crossval(net, routes=("analytic",)).n_compared == 0
    assert crossval(net, routes=("analytic", "lammps-colored")).n_compared == 1


def _deck_dynmat(data, out, nprocs=1, **extra):
    run_deck(deck_path("dynmat.lmp"), {"data": data, "out": out, "minimize": "no", **extra}, nprocs=nprocs)


def test_the_dynmat_deck_refuses_ids_other_than_1_to_n(files, tmp_path):
    with pytest.raises(LammpsRunError, match=r"atom IDs are not 1\.\.98.*renumber yes"):
        _deck_dynmat(files["pruned"], tmp_path / "dynmat.bin")
    assert not (tmp_path / "dynmat.bin").exists()


def test_spectra_refuses_a_deck_matrix_for_ids_other_than_1_to_n(files, tmp_path, capsys):
    dm = tmp_path / "dynmat.bin"
    _deck_dynmat(files["pruned"], dm, renumber="yes")  # a matrix for the renumbered atoms
    out = tmp_path / "spectra.csv"
    assert main(["spectra", str(files["pruned"]), "--hessian", str(dm), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nonaffine: error: "), err
    assert "1..N" in err[0] and "renumber yes" in err[0] and "reset_atoms id" in err[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dynmat.bin"]


def _spectra_csv(path):
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    names = lines[0].split(",")
    vals = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {n: vals[:, k] for k, n in enumerate(names)}


def _spectra_match(data, dm, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    # the "stable" network has floppy parts the drive pushes (its estimate is above rtol: refused
    # without the opt-in); what is checked is that both Hessians give the same numbers
    opt = ["-q", "--accept-inaccurate"]
    assert main(["spectra", str(data), "--out", str(a), *opt]) == 0
    assert main(["spectra", str(data), "--hessian", str(dm), "--out", str(b), *opt]) == 0
    ra, rb = _spectra_csv(a), _spectra_csv(b)
    cols = [c for c in ra if c.startswith("G_")]
    assert cols
    for c in cols:
        assert np.abs(rb[c] - ra[c]).max() <= 1e-6 * np.abs(ra[c]).max(), c


def test_spectra_takes_a_deck_matrix_for_ids_1_to_n_in_any_order(files, tmp_path):
    net = read_lammps_data(files["stable"])
    from dataclasses import replace

    shuffled = tmp_path / "shuffled_1n.data"
    write_lammps_data(replace(net, atom_id_n=np.arange(1, net.n_nodes + 1)), shuffled)
    rng = np.random.default_rng(3)
    text = shuffled.read_text()
    for sec in ("Atoms", "Bonds", "Angles"):
        text = _shuffle_section(text, sec, rng)
    shuffled.write_text(text)
    assert _atom_ids_in_file(shuffled) != list(range(1, net.n_nodes + 1))
    dm = tmp_path / "dynmat.bin"
    _deck_dynmat(shuffled, dm)
    _spectra_match(shuffled, dm, tmp_path)


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("which", ["pruned", "permuted"])
def test_the_deck_renumbers_when_asked(files, tmp_path, which, nprocs):
    """-var renumber yes -var relaxed FILE: the matrix belongs to FILE's atoms (under mpiexec
    too, where reset_atoms id does not keep the old order)."""
    dm, ren = tmp_path / "dynmat.bin", tmp_path / "renumbered.data"
    _deck_dynmat(files[which], dm, nprocs=nprocs, renumber="yes", relaxed=ren)
    ids = _atom_ids_in_file(ren)
    assert sorted(ids) == list(range(1, len(ids) + 1))
    if which == "pruned":  # one rest length: write_data's 6 digits are exact
        _spectra_match(ren, dm, tmp_path)
    # the original network in FILE's atom order (minimize no: same positions) has the matrix
    net, r = read_lammps_data(files[which]), read_lammps_data(ren).r_nc
    d = r[:, None] - net.r_nc[None]
    d[..., 0] -= net.box_x * np.round(d[..., 0] / net.box_x)  # write_data wraps x
    order = np.linalg.norm(d, axis=2).argmin(axis=1)
    assert np.array_equal(np.sort(order), np.arange(net.n_nodes))
    dof = np.stack([2 * order, 2 * order + 1], 1).reshape(-1)
    H_ref = assemble_hessian(net)[dof][:, dof]
    from nonaffine.interop.io.lammps_dynmat import read_dynmat

    assert _close(read_dynmat(dm, net.n_nodes), H_ref)


def test_spectra_refuses_the_deck_matrix_of_a_prestressed_network(files, tmp_path, capsys):
    """A network away from its minimum (jittered, rest lengths off) has a negative eigenvalue:
    its dynamical matrix is no stable network's Hessian, so spectra --hessian refuses it."""
    ren, dm, out = tmp_path / "renumbered.data", tmp_path / "dynmat.bin", tmp_path / "s.csv"
    assert main(["renumber", str(files["permuted"]), "--out", str(ren)]) == 0
    _deck_dynmat(ren, dm)
    capsys.readouterr()
    assert main(["spectra", str(ren), "--hessian", str(dm), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not the Hessian of a stable network" in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("which", ["pruned", "stable"])
def test_nonaffine_renumber_then_the_deck_then_spectra(files, tmp_path, capsys, which):
    """The refusal's first advice: nonaffine renumber is exact (only the IDs change, in order),
    so the deck's matrix and spectra --hessian on the renumbered file agree with analytic."""
    ren = tmp_path / "renumbered.data"
    assert main(["renumber", str(files[which]), "--out", str(ren)]) == 0
    assert "renumbered 1.." in capsys.readouterr().out
    a, b = read_lammps_data(files[which]), read_lammps_data(ren)
    assert np.array_equal(b.atom_id_n, np.arange(1, a.n_nodes + 1))
    for f in ("r_nc", "i_b", "j_b", "k_b", "l0_b", "i_t", "j_t", "k_t", "c_t"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    dm = tmp_path / "dynmat.bin"
    _deck_dynmat(ren, dm)
    _spectra_match(ren, dm, tmp_path)


def test_renumber_refuses_to_overwrite_its_input(files, tmp_path, capsys):
    src = tmp_path / "n.data"
    src.write_text(files["pruned"].read_text())
    assert main(["renumber", str(src), "--out", str(src)]) == 2
    assert "is the same file as the input" in capsys.readouterr().err
    assert src.read_text() == files["pruned"].read_text()


def test_the_advised_renumbering_works(files, tmp_path):
    """What the refusal says: read_data, reset_atoms id, write_data; then deck and spectra on
    the renumbered file agree with the analytic route."""
    renum = tmp_path / "renumbered.data"
    deck = tmp_path / "renumber.lmp"
    deck.write_text(
        "include ${pot}/fibre_styles.lmp\nread_data ${data}\n"
        "include ${pot}/fibre_settings.lmp\nreset_atoms id\nwrite_data ${out}\n"
    )
    run_deck(deck, {"data": files["pruned"], "out": renum})
    ids = _atom_ids_in_file(renum)
    assert sorted(ids) == list(range(1, len(ids) + 1))
    dm = tmp_path / "dynmat.bin"
    _deck_dynmat(renum, dm)
    _spectra_match(renum, dm, tmp_path)


def test_lmp_executable_is_there():
    """The deck tests above need the wheel's lmp; fail loudly (not skip) if it is missing."""
    lmp = find_executable("lmp")
    proc = subprocess.run([lmp, "-h"], capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert "Large-scale Atomic/Molecular Massively Parallel Simulator" in proc.stdout


def test_huge_atom_ids_relax_with_a_hashed_atom_map(tmp_path):
    """IDs near 1e9: with ``atom_modify map array`` LAMMPS allocated a map of max-ID entries
    (measured 4.0 GB, 30 s for 30 atoms); ``map yes`` hashes them (0.1 GB, 1 s)."""
    from dataclasses import replace

    from nonaffine.interop.lammps.session import LammpsSession

    net = jittered(diluted_triangular(6, 5, 0.9, kappa=0.2, seed=1), 0.05, seed=1, rest_scale=0.1)
    net = replace(box_holding_nodes(net), atom_id_n=10**9 + 1000 * np.arange(net.n_nodes))
    data, out = tmp_path / "huge.data", tmp_path / "relaxed.data"
    write_lammps_data(net, data)
    with LammpsSession(data) as s:
        assert s.lmp.extract_global("map_style") == 2  # hash, not array
        assert np.array_equal(s.atom_id_n, net.atom_id_n)
    assert main(["relax", str(data), "--out", str(out)]) == 0
    relaxed = read_lammps_data(out)
    assert np.array_equal(relaxed.atom_id_n, net.atom_id_n)
    assert np.abs(gradient(relaxed)).max() < 1e-8 < np.abs(gradient(net)).max()
    H, _ = hessian_from_route(read_lammps_data(data), "lammps", data=data)
    assert _close(H, assemble_hessian(read_lammps_data(data)))
