"""The command line: outputs, frequency order, scenes, and one-line errors for bad input."""

import subprocess
import sys

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import format_lammps_data, write_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.outputs.hdf5 import read_results_h5

SPECTRA_COLUMNS = "omega,G_storage,G_loss,nonaffinity,G_storage_over_G_aff,G_loss_over_G_aff"


@pytest.fixture
def data_file(tmp_path):
    net = diluted_triangular(10, 8, 0.8, kappa=1e-2, seed=2, prune=True, intact_boundary=True)
    path = tmp_path / "net.data"
    write_lammps_data(net, path)
    return path


def read_csv(path):
    lines = path.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    header = next(ln for ln in lines if not ln.startswith("#"))
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=len(comments) + 1, ndmin=2)
    return comments, header.split(","), data


def test_spectra_keeps_frequency_order_and_columns(data_file, tmp_path):
    out = tmp_path / "s.csv"
    omega = [1.0, 1e-3, 10.0, 1e-5]
    assert main(["spectra", str(data_file), "--omega", ",".join(map(str, omega)), "--out", str(out), "-q"]) == 0
    comments, header, data = read_csv(out)
    assert ",".join(header).startswith(SPECTRA_COLUMNS)
    assert any("units" in c for c in comments)
    np.testing.assert_array_equal(data[:, 0], omega)
    # the direct solver on the same file gives the same numbers
    out2 = tmp_path / "d.csv"
    assert (
        main(
            [
                "spectra",
                str(data_file),
                "--omega",
                ",".join(map(str, omega)),
                "--solver",
                "direct",
                "--out",
                str(out2),
                "-q",
            ]
        )
        == 0
    )
    np.testing.assert_allclose(read_csv(out2)[2][:, 1:3], data[:, 1:3], rtol=1e-8)


def test_modes_writes_every_mode(data_file, tmp_path):
    out = tmp_path / "m.csv"
    assert main(["modes", str(data_file), "--drag", "2.0", "--out", str(out), "-q"]) == 0
    _, header, data = read_csv(out)
    assert header[:4] == ["eigenvalue", "tau", "ipr", "participation"]
    n_nodes = int(data_file.read_text().split("\n")[2].split()[0])
    assert data.shape[0] == 2 * n_nodes
    ok = data[:, 0] > 0
    np.testing.assert_allclose(data[ok, 1], 2.0 / data[ok, 0])
    assert np.all((data[:, 2] >= 1 / n_nodes - 1e-12) & (data[:, 2] <= 1 + 1e-12))


def test_modes_slowest_and_distribution_agree_with_the_dense_route(tmp_path):
    net = diluted_triangular(16, 16, 0.8, kappa=1e-2, seed=2, prune=True, intact_boundary=True)
    data = tmp_path / "net.data"
    write_lammps_data(net, data)
    full, slow = tmp_path / "full.csv", tmp_path / "slow.csv"
    dist_full, dist_slow = tmp_path / "df.csv", tmp_path / "ds.csv"
    assert main(["modes", str(data), "--distribution", str(dist_full), "--out", str(full), "-q"]) == 0
    assert (
        main(["modes", str(data), "--slowest", "20", "--distribution", str(dist_slow), "--out", str(slow), "-q"]) == 0
    )
    f, s = read_csv(full)[2], read_csv(slow)[2]
    nf = int(s[:, 4].sum())
    assert nf == int(f[:, 4].sum()) and s.shape[0] == nf + 20
    np.testing.assert_allclose(s[nf:, 0], f[nf : nf + 20, 0], rtol=1e-9)  # eigenvalues
    for path in (dist_full, dist_slow):
        comments, header, d = read_csv(path)
        assert header == ["tau_lo", "tau_hi", "tau", "fraction_per_decade"]
        width = np.log10(d[:, 1] / d[:, 0])
        assert abs(np.sum(d[:, 3] * width) - 1) < 0.02  # every non-floppy mode in some bin
    assert main(["modes", str(data), "--slowest", "0", "--out", str(slow)]) == 2


def test_generate_triangular_round_trips(tmp_path):
    out = tmp_path / "t.data"
    assert (
        main(
            [
                "generate",
                "triangular",
                "--nx",
                "6",
                "--ny",
                "5",
                "--p",
                "0.9",
                "--seed",
                "3",
                "--kappa",
                "0.01",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    from nonaffine.interop.io.lammps_data import read_lammps_data

    net = read_lammps_data(out)
    ref = diluted_triangular(6, 5, 0.9, kappa=0.01, seed=3)
    np.testing.assert_array_equal(net.r_nc, ref.r_nc)
    assert net.n_bonds == ref.n_bonds and net.n_triplets == ref.n_triplets


def test_run_default_writes_everything(tmp_path):
    out = tmp_path / "out"
    assert main(["run", "-o", str(out), "-q"]) == 0
    for name in (
        "spectra.csv",
        "modes.csv",
        "results.h5",
        "moduli.png",
        "nonaffinity.png",
        "relaxation_times.png",
        "ipr_vs_tau.png",
        "network.png",
    ):
        assert (out / name).stat().st_size > 0, name
    res = read_results_h5(out / "results.h5")
    assert "[network]" in res["attrs"]["scene"]
    assert res["attrs"]["solver"] == "modal"
    assert "peptide" in res["attrs"]["scene"] and "rigid part" in res["attrs"]["rigid_part"]
    assert res["spectra"]["attrs"]["info_floppy_force_fraction"] < 1e-8  # rigid part, balanced drive
    G = res["spectra"]["G_storage_over_G_aff"]
    fit = res["fit"]["attrs"]
    assert G[0] < 0.5 and G[-1] > 5 * G[0]  # non-affine plateau, then the rise
    assert fit["plateau_variation"] < 0.05 and fit["Gamma0"] > 0
    assert np.isfinite(fit["omega_star"]) and 0.3 < fit["delta"] < 1.2
    assert not list(out.glob(".*tmp"))


def test_scene_computes_only_what_outputs_need(tmp_path, monkeypatch):
    from nonaffine.pipeline.run import run_scene
    from nonaffine.pipeline.scene import parse_scene
    from nonaffine.solvers import modal

    def forbidden(*a, **k):
        raise AssertionError("eigen-decomposition was not needed")

    monkeypatch.setattr(modal, "decompose", forbidden)
    scene = parse_scene("""
        [network]
        nx = 8
        ny = 8
        [solver]
        name = "direct"
        [frequencies]
        n = 5
        [outputs]
        modes = false
        results = false
        figures = ["moduli", "nonaffinity"]
    """)
    res = run_scene(scene, tmp_path)
    assert res.modes is None and (tmp_path / "spectra.csv").exists()
    assert not (tmp_path / "modes.csv").exists()


def test_scene_slowest_modes_never_decomposes_densely_and_matches_it(tmp_path, monkeypatch):
    """[solver] slowest_modes = K: the K slowest modes by shift-invert Krylov, the distribution
    by KPM with them exact; against the dense run of the same scene."""
    from nonaffine.pipeline.run import run_scene
    from nonaffine.pipeline.scene import parse_scene
    from nonaffine.solvers import modal

    text = """
        [network]
        nx = 20
        ny = 20
        p = 0.8
        prune = true
        intact_boundary = true
        [solver]
        name = "krylov"
        [frequencies]
        n = 9
        [outputs]
        figures = ["relaxation", "ipr"]
    """
    dense = run_scene(parse_scene(text), tmp_path / "dense")
    monkeypatch.setattr(modal, "decompose", lambda *a, **k: (_ for _ in ()).throw(AssertionError("dense")))
    slow = run_scene(
        parse_scene(text.replace('name = "krylov"', 'name = "krylov"\n        slowest_modes = 30')), tmp_path / "slow"
    )
    nf = dense.modes.n_floppy
    assert slow.modes.n_floppy == nf and slow.modes.lambda_a.size == nf + 30
    np.testing.assert_allclose(slow.modes.lambda_a[nf:], dense.modes.lambda_a[nf : nf + 30], rtol=1e-9)
    for name in ("modes.csv", "results.h5", "relaxation_times.png", "ipr_vs_tau.png"):
        assert (tmp_path / "slow" / name).exists()
    d_dense = read_results_h5(tmp_path / "dense" / "results.h5")["relaxation_time_distribution"]
    d_slow = read_results_h5(tmp_path / "slow" / "results.h5")["relaxation_time_distribution"]
    np.testing.assert_allclose(d_slow["edges"], d_dense["edges"], rtol=1e-6)  # same bins
    width = np.diff(np.log10(d_dense["edges"]))
    assert 0.5 * np.sum(np.abs(d_dense["values"] - d_slow["values"]) * width) < 0.05  # KPM


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "nonaffine.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and "nonaffine" in r.stdout


# ------------------------------------------------------------------------------- bad input
GOOD = format_lammps_data(diluted_triangular(5, 4, 1.0, kappa=0.1))


def _break(kind):
    lines = GOOD.splitlines()
    atoms = lines.index("Atoms # angle") + 2
    if kind == "empty":
        return ""
    if kind == "truncated":
        return "\n".join(lines[: atoms + 5]) + "\n"
    if kind == "count":
        return GOOD.replace("20 atoms", "21 atoms")
    if kind == "missing atom":
        b = lines.index("Bonds") + 2
        f = lines[b].split()
        lines[b] = " ".join(f[:3] + ["999"])
        return "\n".join(lines) + "\n"
    if kind == "nan":
        f = lines[atoms].split()
        lines[atoms] = " ".join(f[:3] + ["nan"] + f[4:])
        return "\n".join(lines) + "\n"
    if kind == "non-numeric":
        f = lines[atoms].split()
        lines[atoms] = " ".join(f[:4] + ["abc"] + f[5:])
        return "\n".join(lines) + "\n"
    if kind == "style":
        return GOOD.replace("Bond Coeffs # harmonic", "Bond Coeffs # morse")
    if kind == "no coeffs":
        start = lines.index("Bond Coeffs # harmonic")
        end = lines.index("Angle Coeffs # cosine")
        return "\n".join(lines[:start] + lines[end:]) + "\n"
    if kind == "zero length":
        f0 = lines[atoms].split()
        f1 = lines[atoms + 1].split()
        lines[atoms + 1] = " ".join(f1[:3] + f0[3:6])
        return "\n".join(lines) + "\n"
    raise KeyError(kind)


BAD_FILES = ["empty", "truncated", "count", "missing atom", "nan", "non-numeric", "style", "no coeffs", "zero length"]


def _assert_one_line_error(capsys, code, *needles):
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("nonaffine: error:")
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.mark.parametrize("kind", BAD_FILES)
def test_malformed_data_file_is_one_line_error(kind, tmp_path, capsys):
    bad = tmp_path / "bad.data"
    bad.write_text(_break(kind))
    out = tmp_path / "s.csv"
    code = main(["spectra", str(bad), "--omega", "1", "--out", str(out)])
    _assert_one_line_error(capsys, code, "bad.data")
    assert not out.exists() and not list(tmp_path.glob(".*tmp"))


def test_no_distinct_boundary(tmp_path, capsys):
    flat = GOOD.replace("ylo yhi", "ylo yhi")  # move every node to y = 0 but keep lengths non-zero
    lines = flat.splitlines()
    start = lines.index("Atoms # angle") + 2
    for i in range(start, start + 20):
        f = lines[i].split()
        f[4] = "0.0"
        f[3] = str(float(f[0]) * 0.37)
        lines[i] = " ".join(f)
    bad = tmp_path / "flat.data"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "s.csv"
    code = main(["spectra", str(bad), "--omega", "1", "--out", str(out)])
    _assert_one_line_error(capsys, code, "boundary")
    assert not out.exists()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--drag", "0"], "drag"),
        (["--drag", "-1"], "drag"),
        (["--omega", "1,-2"], "frequenc"),
        (["--omega", "0"], "frequenc"),
        (["--omega", "a,b"], "omega"),
        (["--omega-range", "1", "0.1", "5"], "omega-range"),
        (["--solver", "magic"], "solver"),
        (["--drag", "fast"], "drag"),
    ],
)
def test_bad_options(args, needle, data_file, tmp_path, capsys):
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data_file), *args, "--out", str(out)])
    _assert_one_line_error(capsys, code, needle)
    assert not out.exists()


@pytest.mark.parametrize(
    "text,field",
    [
        ("[network]\nnx = 'ten'\n", "network.nx"),
        ("[network]\nsizes = 3\n", "network.sizes"),
        ("[physic]\ndrag = 1\n", "physic"),
        ("[physics]\ndrag = -1.0\n", "physics.drag"),
        ("[frequencies]\nomega = [1.0, -1.0]\n", "frequencies.omega"),
        ("[outputs]\nfigures = ['nope']\n", "outputs.figures"),
        ("[solver]\nname = 'fastest'\n", "solver.name"),
        ("[network\n", "TOML"),
    ],
)
def test_bad_scene(text, field, tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    code = main(["run", str(scene), "-o", str(tmp_path / "out")])
    _assert_one_line_error(capsys, code, "bad.toml", field)
    assert not (tmp_path / "out").exists()


def test_missing_file(tmp_path, capsys):
    code = main(["spectra", str(tmp_path / "nope.data"), "--out", str(tmp_path / "s.csv")])
    _assert_one_line_error(capsys, code, "nope.data")


def test_named_boundary_nodes(tmp_path, capsys):
    net = diluted_triangular(6, 6, 1.0)
    path = tmp_path / "n.data"
    write_lammps_data(net, path)
    # the second and fifth rows as boundary: the strip between them responds like a 4-row strip
    out = tmp_path / "s.csv"
    top = ",".join(str(i) for i in range(25, 31))
    bottom = ",".join(str(i) for i in range(7, 13))
    assert (
        main(["spectra", str(path), "--omega", "1e-6", "--top", top, "--bottom", bottom, "--out", str(out), "-q"]) == 0
    )
    G = read_csv(out)[2][0, 1]
    assert G == pytest.approx(np.sqrt(3) / 4, rel=1e-6)  # static, affine: the lattice modulus
    code = main(["spectra", str(path), "--top", "999", "--bottom", bottom, "--out", str(out)])
    _assert_one_line_error(capsys, code, "999")


def test_scene_with_peptide_network(tmp_path):
    from nonaffine.pipeline.run import run_scene
    from nonaffine.pipeline.scene import parse_scene

    scene = parse_scene("""
        [network]
        source = "peptide"
        size = 20
        mcs = 64
        seed = 3
        [frequencies]
        n = 5
        [solver]
        accept_inaccurate = true  # the raw gel flows: its G' at w = 1e-6 is above rtol (9e-4)
        [outputs]
        figures = []
        modes = false
        results = false
    """)
    with pytest.warns(RuntimeWarning, match="flows"):  # the raw gel has driven floppy parts
        res = run_scene(scene, tmp_path)
    assert res.network.n_nodes > 20 and res.spectra.omega_w.size == 5
    assert np.all(np.isfinite(res.spectra.G_storage_w))


def test_spectra_rtol_and_krylov_route(data_file, tmp_path):
    omega = "1e-5,1e-3,1e-1,10"
    outs = {}
    for solver in ("direct", "krylov"):
        outs[solver] = tmp_path / f"{solver}.csv"
        assert (
            main(
                [
                    "spectra",
                    str(data_file),
                    "--omega",
                    omega,
                    "--solver",
                    solver,
                    "--rtol",
                    "1e-8",
                    "--out",
                    str(outs[solver]),
                    "-q",
                ]
            )
            == 0
        )
    comments, _, k = read_csv(outs["krylov"])
    assert any("solver = krylov" in c and "error_estimate" in c for c in comments)
    d = read_csv(outs["direct"])[2]
    np.testing.assert_allclose(k[:, 1:3], d[:, 1:3], rtol=1e-7)
