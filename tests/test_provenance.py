"""Complete provenance (issue 23 item 2): every option that changes a number is in every CSV header
the tool writes and in results.h5 (``/provenance``, the same keys and values), built in one place
(nonaffine.outputs.provenance); ``nonaffine info FILE`` prints it and refuses other files.

Each table row changes ONE option of a command and names the provenance key that must change with
it: the test fails if a header stays the same (two RPY runs with bead radius 0.3 and 0.5 had
identical headers before).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest

from nonaffine.cli import main
from nonaffine.outputs.provenance import KEYS, provenance_of, read_provenance


@pytest.fixture(scope="module")
def nets(tmp_path_factory):
    d = tmp_path_factory.mktemp("nets")
    strip, per = d / "strip.data", d / "per.data"
    assert main(["-q", "generate", "triangular", "--nx", "6", "--ny", "6", "--p", "0.9", "-o", str(strip)]) == 0
    assert (
        main(["-q", "generate", "triangular", "--nx", "6", "--ny", "6", "--p", "1", "--periodic", "-o", str(per)]) == 0
    )
    return {"strip": strip, "per": per}


def _prov(path) -> dict:
    return read_provenance(path)[1]


def _changed(base: dict, other: dict) -> set:
    return {k for k in set(base) | set(other) if base.get(k) != other.get(k)}


def _h5_provenance(path) -> dict:
    with h5py.File(path, "r") as h5:
        return {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in h5["provenance"].attrs.items()}


# --------------------------------------------------------------------------- spectra, modes
W = ["--omega-range", "1e-3", "1", "3"]
SPECTRA_BASE = ["--balance", *W]
SPECTRA_CASES = [  # (base options, changed options, the key that must change)
    (SPECTRA_BASE, ["--drag", "2", *SPECTRA_BASE], "drag"),
    (SPECTRA_BASE, ["--rtol", "1e-4", *SPECTRA_BASE], "rtol"),
    (SPECTRA_BASE, ["--solver", "direct", *SPECTRA_BASE], "solver"),
    (SPECTRA_BASE, ["--floppy-tol", "1e-10", *SPECTRA_BASE], "floppy_tol"),
    (SPECTRA_BASE, ["--f0", "2", *SPECTRA_BASE], "f0"),
    (SPECTRA_BASE, W, "balance"),
    (SPECTRA_BASE, ["--hydrodynamics", "rpy", *SPECTRA_BASE], "friction"),
    (
        ["--hydrodynamics", "rpy", "--bead-radius", "0.3", *SPECTRA_BASE],
        ["--hydrodynamics", "rpy", "--bead-radius", "0.5", *SPECTRA_BASE],
        "bead_radius",
    ),
    (
        ["--hydrodynamics", "rpy", "--bead-radius", "0.3", *SPECTRA_BASE],
        ["--hydrodynamics", "rpy", "--bead-radius", "0.3", "--drag", "3", *SPECTRA_BASE],
        "viscosity",
    ),
    (SPECTRA_BASE, ["--experimental-units", *SPECTRA_BASE], "experimental_units"),
    (SPECTRA_BASE, ["--prune", *SPECTRA_BASE], "prune"),
    (SPECTRA_BASE, ["--boundary-tol", "0.01", *SPECTRA_BASE], "boundary"),
    (SPECTRA_BASE, ["--dimension", "2", *SPECTRA_BASE], "dimension"),
    (SPECTRA_BASE, ["--bond-coeff", "1 1.0 1.0", "--angle-coeff", "1 0.001", *SPECTRA_BASE], "coefficients"),
    (
        ["--protocol", "affine-solvent", *W],
        ["--protocol", "affine-solvent", "--solvent-viscosity", "0.1", *W],
        "solvent_viscosity",
    ),
    (SPECTRA_BASE, ["--protocol", "affine-solvent", *W], "protocol"),
]
MODES_CASES = [
    ([], ["--drag", "2"], "drag"),
    ([], ["--floppy-tol", "1e-10"], "floppy_tol"),
    ([], ["--no-vectors"], "vectors"),
    ([], ["--slowest", "5"], "modes"),
    ([], ["--hydrodynamics", "rpy"], "friction"),
    (
        ["--hydrodynamics", "rpy", "--bead-radius", "0.3"],
        ["--hydrodynamics", "rpy", "--bead-radius", "0.5"],
        "bead_radius",
    ),
    ([], ["--protocol", "affine-solvent"], "protocol"),
]


def _cli(tmp_path, nets, command, opts, name):
    out = tmp_path / name
    net = nets["per"] if "affine-solvent" in opts else nets["strip"]
    assert main(["-q", command, str(net), *opts, "-o", str(out)]) == 0
    return out


@pytest.mark.parametrize(
    "base, changed, key", SPECTRA_CASES, ids=[c[2] + "-" + "_".join(c[1][:2]) for c in SPECTRA_CASES]
)
def test_each_spectra_option_changes_the_header(tmp_path, nets, base, changed, key):
    a = _cli(tmp_path, nets, "spectra", base, "a.csv")
    b = _cli(tmp_path, nets, "spectra", changed, "b.csv")
    pa, pb = _prov(a), _prov(b)
    assert key in _changed(pa, pb), (key, pa, pb)
    head = [line for line in a.read_text().splitlines() if line.startswith("#")]
    assert head != [line for line in b.read_text().splitlines() if line.startswith("#")]


@pytest.mark.parametrize("base, changed, key", MODES_CASES, ids=[c[2] + "-" + "_".join(c[1][:1]) for c in MODES_CASES])
def test_each_modes_option_changes_the_header(tmp_path, nets, base, changed, key):
    pa = _prov(_cli(tmp_path, nets, "modes", base, "a.csv"))
    pb = _prov(_cli(tmp_path, nets, "modes", changed, "b.csv"))
    assert key in _changed(pa, pb), (key, pa, pb)


def test_the_two_rpy_radii_of_the_issue_have_different_headers(tmp_path, nets):
    a = _cli(tmp_path, nets, "spectra", ["--hydrodynamics", "rpy", "--bead-radius", "0.3", *SPECTRA_BASE], "a.csv")
    b = _cli(tmp_path, nets, "spectra", ["--hydrodynamics", "rpy", "--bead-radius", "0.5", *SPECTRA_BASE], "b.csv")
    pa, pb = _prov(a), _prov(b)
    assert pa["friction"] == pb["friction"] == "rpy"
    assert (pa["bead_radius"], pb["bead_radius"]) == ("0.3", "0.5")
    assert float(pa["viscosity"]) == pytest.approx(1 / (6 * 3.141592653589793 * 0.3))


def test_rpy_modes_are_called_the_pencil_s_only(tmp_path, nets):
    """The header said both "the modes are those of H" and "modes of the pencil (H, Z)"."""
    text = _cli(tmp_path, nets, "modes", ["--hydrodynamics", "rpy"], "m.csv").read_text()
    assert "pencil (H, Z)" in text
    assert "those of H," not in text and "modes are those of H" not in text
    free = _cli(tmp_path, nets, "modes", [], "f.csv").read_text()
    assert "the modes are those of H" in free and "pencil" not in free


def test_the_distribution_csv_carries_the_provenance(tmp_path, nets):
    dist = tmp_path / "d.csv"
    _cli(tmp_path, nets, "modes", ["--drag", "2", "--distribution", str(dist)], "m.csv")
    assert _prov(dist) == _prov(tmp_path / "m.csv")
    assert _prov(dist)["drag"] == "2.0"


# ------------------------------------------------------------------------------------ run
RUN_BASE = {
    "network": {"source": '"triangular"', "nx": "6", "ny": "6", "p": "0.9"},
    "frequencies": {"min": "1e-3", "max": "1.0", "n": "3"},
    "drive": {"balance": "true"},
    "outputs": {"figures": "[]"},
}
RUN_CASES = [  # (table, key, value) -> the provenance key that must change
    (("physics", "drag", "2.0"), "drag"),
    (("physics", "bending_scale", "0.5"), "bending_scale"),
    (("physics", "hydrodynamics", '"rpy"'), "friction"),
    (("solver", "rtol", "1e-4"), "rtol"),
    (("solver", "name", '"direct"'), "solver"),
    (("solver", "floppy_tol", "1e-10"), "floppy_tol"),
    (("drive", "f0", "2.0"), "f0"),
    (("drive", "balance", "false"), "balance"),
    (("units", "experimental", "true"), "experimental_units"),
    (("network", "seed", "7"), "scene_sha256"),
]


def _scene_text(tables: dict) -> str:
    return "".join(f"[{t}]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items()) for t, keys in tables.items())


def _with(tables, table, key, value) -> dict:
    out = {t: dict(k) for t, k in tables.items()}
    out.setdefault(table, {})[key] = value
    return out


def _run(tmp_path, tables, name) -> Path:
    scene = tmp_path / f"{name}.toml"
    scene.write_text(_scene_text(tables))
    out = tmp_path / name
    assert main(["-q", "run", str(scene), "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def run_base(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("run"), RUN_BASE, "base")


@pytest.mark.parametrize("change, key", RUN_CASES, ids=[c[1] for c in RUN_CASES])
def test_each_run_option_changes_every_header_and_results_h5(tmp_path, run_base, change, key):
    out = _run(tmp_path, _with(RUN_BASE, *change), "changed")
    for f in ("spectra.csv", "modes.csv"):
        assert key in _changed(_prov(run_base / f), _prov(out / f)), (f, key)
    assert key in _changed(_h5_provenance(run_base / "results.h5"), _h5_provenance(out / "results.h5"))


def test_rpy_bead_radius_of_a_run(tmp_path):
    rpy = _with(RUN_BASE, "physics", "hydrodynamics", '"rpy"')
    a = _run(tmp_path, _with(rpy, "physics", "bead_radius", "0.3"), "a")
    b = _run(tmp_path, _with(rpy, "physics", "bead_radius", "0.5"), "b")
    assert {"bead_radius", "viscosity"} <= _changed(_prov(a / "spectra.csv"), _prov(b / "spectra.csv"))


def test_affine_solvent_run_names_the_solvent_viscosity(tmp_path):
    bulk = {
        "network": {"source": '"triangular"', "nx": "6", "ny": "6", "p": "1.0"},
        "frequencies": {"min": "1e-3", "max": "1.0", "n": "3"},
        "drive": {"protocol": '"affine-solvent"'},
        "outputs": {"figures": "[]"},
    }
    a = _run(tmp_path, bulk, "a")
    b = _run(tmp_path, _with(bulk, "physics", "solvent_viscosity", "0.1"), "b")
    pa, pb = _prov(a / "spectra.csv"), _prov(b / "spectra.csv")
    assert pa["protocol"] == "affine-solvent" and "f0" not in pa and "balance" not in pa
    assert (pa["solvent_viscosity"], pb["solvent_viscosity"]) == ("0.0", "0.1")


def test_results_h5_carries_the_csv_provenance_key_for_key(run_base):
    h5 = _h5_provenance(run_base / "results.h5")
    assert h5 == _prov(run_base / "spectra.csv") == _prov(run_base / "modes.csv")
    assert {"protocol", "friction", "drag", "bending_scale", "floppy_tol", "solver", "route", "rtol"} <= set(h5)


# ------------------------------------------------------------------------------- ensemble
ENSEMBLE_CASES = [
    (("physics", "drag", "2.0"), "drag"),
    (("physics", "bending_scale", "0.5"), "bending_scale"),
    (("solver", "rtol", "1e-4"), "rtol"),
]


def _ensemble(tmp_path, tables, name) -> Path:
    tables = _with(tables, "ensemble", "seeds", "[1]")
    scene = tmp_path / f"{name}.toml"
    scene.write_text(_scene_text(tables))
    out = tmp_path / name
    assert main(["-q", "ensemble", str(scene), "--serial", "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def ensemble_base(tmp_path_factory):
    return _ensemble(tmp_path_factory.mktemp("ens"), RUN_BASE, "base")


@pytest.mark.parametrize("change, key", ENSEMBLE_CASES, ids=[c[1] for c in ENSEMBLE_CASES])
def test_each_ensemble_option_changes_every_table_header(tmp_path, ensemble_base, change, key):
    out = _ensemble(tmp_path, _with(RUN_BASE, *change), "changed")
    tables = sorted(p.name for p in ensemble_base.glob("ensemble_*.csv"))
    assert tables
    for name in tables:
        assert key in _changed(_prov(ensemble_base / name), _prov(out / name)), (name, key)


# ------------------------------------------------------------------------------ prestrain
PRESTRAIN_BASE = ["--strain", "0.01", "--omega-range", "1e-3", "1", "3", "--no-figures"]
PRESTRAIN_CASES = [
    (["--drag", "2"], "drag"),
    (["--solvent-viscosity", "0.1"], "solvent_viscosity"),
    (["--solver", "direct"], "solver"),
    (["--rtol", "1e-4"], "rtol"),
    (["--gtol", "1e-9"], "gtol"),
    (["--max-iter", "50"], "max_iter"),
    (["--predictor", "affine"], "predictor"),
    (["--perturbation", "1e-5"], "perturbation"),
    (["--seed", "3"], "seed"),
    (["--min-step", "1e-4"], "min_step"),
    (["--strain", "0.02"], "strains"),
]


def _prestrain(tmp_path, nets, opts, name) -> Path:
    out = tmp_path / name
    rc = main(["-q", "prestrain", str(nets["per"]), *PRESTRAIN_BASE, *opts, "-o", str(out)])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def prestrain_base(tmp_path_factory, nets):
    return _prestrain(tmp_path_factory.mktemp("pre"), nets, [], "base")


@pytest.mark.parametrize("opts, key", PRESTRAIN_CASES, ids=[c[1] for c in PRESTRAIN_CASES])
def test_each_prestrain_option_changes_every_header_and_results_h5(tmp_path, nets, prestrain_base, opts, key):
    out = _prestrain(tmp_path, nets, opts, "changed")
    for f in ("strain_sweep.csv", "spectra.csv"):
        assert key in _changed(_prov(prestrain_base / f), _prov(out / f)), (f, key)
    assert key in _changed(_h5_provenance(prestrain_base / "results.h5"), _h5_provenance(out / "results.h5"))


def test_prestrain_results_h5_carries_the_csv_provenance(prestrain_base):
    h5 = _h5_provenance(prestrain_base / "results.h5")
    assert h5 == _prov(prestrain_base / "strain_sweep.csv") == _prov(prestrain_base / "spectra.csv")
    assert h5["minimiser"] == "newton" and h5["states"].startswith("2 reached")


# ----------------------------------------------------------------------------------- info
def test_info_prints_the_provenance_of_a_csv_and_of_results_h5(run_base, capsys):
    assert main(["info", str(run_base / "spectra.csv")]) == 0
    csv_lines = capsys.readouterr().out.splitlines()
    assert csv_lines[0].startswith("nonaffine ") and "spectra of" in csv_lines[0]
    assert "friction = free-draining" in csv_lines and "drag = 1.0" in csv_lines
    assert main(["info", str(run_base / "results.h5")]) == 0
    h5_lines = capsys.readouterr().out.splitlines()
    assert h5_lines[0].startswith("nonaffine ") and "results.h5" in h5_lines[0]
    assert h5_lines[1:] == csv_lines[1:]  # the same keys and values, in the same order


@pytest.mark.parametrize(
    "content",
    [b"a,b\n1,2\n", b"# nonaffine 0.1.0 spectra of x\nomega\n1\n", b"\xff\xfe\x00binary", b""],
    ids=["plain-csv", "not-ours", "binary", "empty"],
)
def test_info_refuses_other_files_with_one_line(tmp_path, capsys, content):
    p = tmp_path / "x.csv"
    p.write_bytes(content)
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nonaffine: error: ") and str(p) in err[0]


def test_info_refuses_a_foreign_hdf5_file_and_a_missing_one(tmp_path, capsys):
    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as h5:
        h5["x"] = 1
    assert main(["info", str(p)]) == 2
    assert main(["info", str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("nonaffine: error: ") for line in err)


def test_info_of_an_older_header_says_it_has_no_provenance(tmp_path, capsys):
    p = tmp_path / "old.csv"
    p.write_text("omega,G_storage\n# nonaffine 0.1.0 spectra of net.data\n# units: ...\n1.0,2.0\n")
    assert main(["info", str(p)]) == 2
    assert "no provenance lines" in capsys.readouterr().err


# ------------------------------------------------------------------------------ the table
def test_the_builder_keeps_only_the_keys_that_apply():
    free = provenance_of(protocol="boundary", hydrodynamics="none", drag=1.0, bead_radius=0.3, solvent_viscosity=0.0)
    assert "bead_radius" not in free.as_dict() and "solvent_viscosity" not in free.as_dict()
    bulk = provenance_of(protocol="affine-solvent", f0=1.0, balance=False, solvent_viscosity=0.0)
    assert {"f0", "balance"}.isdisjoint(bulk.as_dict())
    assert [k for k, _ in provenance_of(rtol=1e-6, drag=2.0, source="x").items] == ["source", "drag", "rtol"]
    with pytest.raises(ValueError, match="not_a_key"):
        provenance_of(not_a_key=1)


def test_docs_outputs_lists_every_provenance_key():
    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    section = text.split("## Provenance", 1)[1].split("\n## ", 1)[0]
    assert [k for k in KEYS if f"`{k}`" not in section] == []


# --------------------------------------------------------------- a scene's [prestrain] sweep
SWEEP_SCENE = {
    "network": {"nx": "6", "ny": "6", "p": "1.0"},
    "drive": {"protocol": '"affine-solvent"'},
    "frequencies": {"omega": "[1e-3, 1e-1]"},
    "outputs": {"figures": "[]"},
    "prestrain": {"strains": "[0.01]"},
}
SWEEP_CASES = [
    (("prestrain", "gtol", "1e-9"), "gtol"),
    (("prestrain", "predictor", '"affine"'), "predictor"),
    (("physics", "drag", "2.0"), "drag"),
    (("solver", "rtol", "1e-4"), "rtol"),
]


@pytest.mark.parametrize("change, key", SWEEP_CASES, ids=[c[1] for c in SWEEP_CASES])
def test_a_scene_sweep_names_its_prestrain_options(tmp_path, change, key):
    a = _run(tmp_path, SWEEP_SCENE, "a")
    b = _run(tmp_path, _with(SWEEP_SCENE, *change), "b")
    for f in ("strain_sweep.csv", "spectra.csv"):
        assert key in _changed(_prov(a / f), _prov(b / f)), (f, key)
    assert _h5_provenance(a / "results.h5") == _prov(a / "strain_sweep.csv")


def test_a_sweep_ensemble_names_its_prestrain_options(tmp_path):
    a = _ensemble(tmp_path, SWEEP_SCENE, "a")
    b = _ensemble(tmp_path, _with(SWEEP_SCENE, "prestrain", "gtol", "1e-9"), "b")
    tables = sorted(p.name for p in a.glob("prestrain_*.csv"))
    assert tables
    for name in tables:
        pa, pb = _prov(a / name), _prov(b / name)
        assert "gtol" in _changed(pa, pb) and pa["minimiser"] == "newton" and "scene_sha256" in pa, name
