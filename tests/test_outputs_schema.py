"""results.h5 against its documented schema (docs/outputs.md), and every CSV read in one call.

The schema test parses the dataset rows of docs/outputs.md's results.h5 table and checks, on
files written by ``nonaffine run``: every dataset written is listed, with the listed dtype and
``units`` attribute; every listed dataset is written by one of the runs (so the table lists
exactly the datasets written); no attribute or dataset holds a sentinel (NaN, -1 counts, empty
strings). The CSV tests read every table with the two calls docs/outputs.md documents.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")
pytestmark = pytest.mark.slow  # two `nonaffine run`s and a small ensemble

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "outputs.md"

SMALL = """
[network]
source = "triangular"
nx = 10
ny = 10
p = 0.8
seed = 3
prune = true
intact_boundary = true
[frequencies]
min = 1e-4
max = 1e2
n = 9
[outputs]
figures = []
per_node = true
[units]
experimental = true
"""

PEPTIDE = """
[network]
source = "peptide"
size = 40
mcs = 4096
seed = 1
prune = true
rigid = true
[drive]
balance = true
[frequencies]
n = 7
[solver]
name = "direct"
[outputs]
figures = []
modes = false
"""


BULK = """
[network]
source = "triangular"
nx = 8
ny = 8
p = 0.8
kappa = 0.01
seed = 2
[drive]
protocol = "affine-solvent"
[physics]
solvent_viscosity = 0.1
[frequencies]
n = 7
[outputs]
figures = []
"""


def schema_rows() -> list[dict]:
    """The dataset rows of the results.h5 table: path, dtype, units (alternatives), present."""
    rows = []
    for line in DOC.read_text().splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]  # "\|" is text
        if len(cells) == 6 and cells[1] == "dataset":
            path = cells[0].strip("`")
            rows.append(
                {
                    "path": path,
                    "dtype": cells[2],
                    "units": set(cells[3].split(" or ")),
                    "present": cells[4],
                    "regex": re.compile(
                        "^"
                        + re.sub(r"<[a-z]+>", "[^/]+", re.escape(path).replace(r"\<", "<").replace(r"\>", ">"))
                        + "$"
                    ),
                }
            )
    return rows


def _run(tmp_path: Path, text: str, name: str) -> Path:
    from nonaffine.cli import main

    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    out = tmp_path / name
    assert main(["run", str(scene), "-o", str(out), "-q"]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("schema")
    return {
        "small": _run(tmp, SMALL, "small"),
        "peptide": _run(tmp, PEPTIDE, "peptide"),
        "bulk": _run(tmp, BULK, "bulk"),
    }


def _datasets(path: Path) -> dict:
    out = {}
    with h5py.File(path, "r") as h5:
        h5.visititems(
            lambda n, o: (
                out.__setitem__("/" + n, (o.dtype, dict(o.attrs), o[()])) if isinstance(o, h5py.Dataset) else None
            )
        )
    return out


def _match(rows, path):
    hits = [r for r in rows if r["regex"].match(path)]
    return hits[0] if hits else None


def test_schema_table_parses():
    rows = schema_rows()
    assert len(rows) == DOC.read_text().count("| dataset |") and all(
        r["dtype"] in ("float64", "int64", "bool", "complex128") for r in rows
    )
    assert _match(rows, "/spectra/omega_rad_per_s") and _match(rows, "/timings/eigen")
    assert _match(rows, "/spectra/nonaffinity_weighted") and _match(rows, "/modes/floppy")  # rows with "\|"
    assert _match(rows, "/spectra/made_up") is None


def test_every_dataset_is_documented_with_its_dtype_and_units(runs):
    rows = schema_rows()
    for name, out in runs.items():
        for path, (dtype, attrs, _) in _datasets(out / "results.h5").items():
            row = _match(rows, path)
            assert row is not None, f"{name}: {path} is written but not in docs/outputs.md"
            assert "units" in attrs, f"{name}: {path} has no units attribute"
            assert attrs["units"] in row["units"], (path, attrs["units"], row["units"])
            assert np.dtype(dtype) == np.dtype(row["dtype"]), (path, dtype, row["dtype"])


def test_every_documented_dataset_is_written(runs):
    """The table lists exactly the datasets written: each row is met by one of the runs."""
    written = set()
    for out in runs.values():
        written |= set(_datasets(out / "results.h5"))
    for row in schema_rows():
        assert any(row["regex"].match(p) for p in written), f"{row['path']} documented but never written"


def _is_json_container(text) -> bool:
    import json

    try:
        return isinstance(json.loads(text), (dict, list))
    except ValueError:
        return False


def test_no_sentinels(runs):
    for name, out in runs.items():
        with h5py.File(out / "results.h5", "r") as h5:
            objs = [("/", h5)]
            h5.visititems(lambda n, o: objs.append((n, o)))
            for n, o in objs:
                for k, v in o.attrs.items():
                    if isinstance(v, (str, bytes)):
                        assert len(v) > 0, (name, n, k)
                        assert not _is_json_container(v), f"{n}@{k} is JSON text"
                    elif np.ndim(v) == 0 and np.issubdtype(np.asarray(v).dtype, np.number):
                        assert not np.isnan(v), (name, n, k)
                        if k.startswith(("n_", "info_n_")):
                            assert v >= 0, (name, n, k, v)
        for path, (dtype, _, data) in _datasets(out / "results.h5").items():
            if np.dtype(dtype).kind in "fc":
                assert not np.isnan(data).any(), f"{name}: NaN in {path}"
                if path != "/modes/tau":  # tau of a floppy mode is zeta / 0
                    assert np.isfinite(data).all(), f"{name}: inf in {path}"


def test_contents_and_types(runs):
    from nonaffine.outputs.hdf5 import read_results_h5

    r = read_results_h5(runs["small"] / "results.h5")
    s, m = r["spectra"], r["modes"]
    assert r["attrs"]["schema_version"] == 2
    assert m["floppy"].dtype == bool and s["n_excluded_nodes"].dtype == np.int64
    assert m["floppy"].sum() == m["attrs"]["n_floppy"]
    assert isinstance(s["attrs"]["balanced"], (bool, np.bool_))
    # experimental units: omega / (zeta / k) and G E_f with the defaults E_f = 1e9 Pa, nu = 1e-3 Pa s
    t_unit = 3 * np.pi * 1e-3 / 1e9
    np.testing.assert_allclose(s["omega_rad_per_s"], s["omega"] / t_unit, rtol=1e-14)
    np.testing.assert_allclose(s["G_storage_Pa"], s["G_storage"] * 1e9, rtol=1e-14)
    np.testing.assert_allclose(s["G_storage_over_G_aff"], s["G_storage"] / s["G_aff"], rtol=1e-14)
    meta = r["network"]["meta"]["attrs"]
    assert meta["generator"] == "triangular" and meta["nx"] == 10 and meta["seed"] == 3
    assert isinstance(r["attrs"]["tau_m"], (float, str))  # a number, or the words "no interior peak"
    ipr = r["ipr_vs_tau"]
    assert ipr["bin"].size == ipr["values"].size <= ipr["centres"].size
    p = read_results_h5(runs["peptide"] / "results.h5")
    assert "omega_rad_per_s" not in p["spectra"]  # experimental units off: left out, not NaN
    assert p["network"]["meta"]["site_n"].dtype == np.int64
    assert p["network"]["meta"]["rigid_part"]["attrs"]["n_nodes_in"] > p["network"]["attrs"]["n_nodes"]


def test_without_modes_the_file_says_so(runs, tmp_path):
    from nonaffine.outputs.hdf5 import provenance, read_results_h5, write_results_h5

    with h5py.File(runs["small"] / "results.h5", "r") as h5:
        scene = h5.attrs["scene"]
    write_results_h5(tmp_path / "r.h5", prov=provenance(scene, {"seed": None, "tau_m": "no interior peak"}))
    r = read_results_h5(tmp_path / "r.h5")
    assert "modes" not in r and "not computed" in r["attrs"]["modes"]
    assert "seed" not in r["attrs"] and "seed" in r["attrs"]["not_applicable"]


# ---------------------------------------------------------------- CSV: one documented call each


def _read_both(path: Path):
    a = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    pandas = pytest.importorskip("pandas")
    df = pandas.read_csv(path, comment="#")
    assert list(df.columns) == list(a.dtype.names), path
    assert len(df) == a.size > 0, path
    for n in df.columns:
        np.testing.assert_array_equal(df[n].to_numpy(float), a[n], err_msg=f"{path}: {n}")
    return a, df


def _own_parse(path: Path) -> dict:
    """Independent parse: names line, then skip '#' lines, split at commas."""
    lines = path.read_text().splitlines()
    names = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:] if not ln.startswith("#")]
    return {n: [r[i] for r in rows] for i, n in enumerate(names)}


def test_run_csvs_read_in_one_call(runs):
    out = runs["small"]
    a, df = _read_both(out / "spectra.csv")
    with h5py.File(out / "results.h5", "r") as h5:
        for n in ("omega", "G_storage", "G_loss", "nonaffinity", "omega_rad_per_s", "G_loss_Pa"):
            np.testing.assert_array_equal(a[n], h5["spectra"][n][()])  # repr floats: exact
        assert df["n_excluded_nodes"].dtype.kind == "i"
        np.testing.assert_array_equal(df["n_excluded_nodes"], h5["spectra/n_excluded_nodes"][()])
    m, dm = _read_both(out / "modes.csv")
    assert dm["floppy"].dtype.kind == "i" and set(np.unique(dm["floppy"])) <= {0, 1}
    assert set(_own_parse(out / "modes.csv")["floppy"]) <= {"0", "1"}  # written 0/1, never 1.0
    assert np.all(np.isinf(m["tau"][dm["floppy"].to_numpy() == 1]))
    text = (out / "spectra.csv").read_text().splitlines()
    assert not text[0].startswith("#") and text[1].startswith("# ")
    assert 'pandas.read_csv(path, comment="#")' in (out / "spectra.csv").read_text()


def test_distribution_csv_reads_in_one_call(tmp_path):
    from nonaffine.cli import main

    data = tmp_path / "net.data"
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
                "0.8",
                "--seed",
                "2",
                "--prune",
                "--intact-boundary",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    assert (
        main(["modes", str(data), "--distribution", str(tmp_path / "dist.csv"), "--out", str(tmp_path / "modes.csv")])
        == 0
    )
    a, _ = _read_both(tmp_path / "dist.csv")
    assert a.dtype.names[:4] == ("tau_lo", "tau_hi", "tau", "fraction_per_decade")
    widths = np.log10(a["tau_hi"] / a["tau_lo"])
    assert (a["fraction_per_decade"] * widths).sum() == pytest.approx(1, rel=1e-9)
    _read_both(tmp_path / "modes.csv")


def test_ensemble_csvs_read_in_one_call(tmp_path):
    from nonaffine.pipeline.ensemble import run_ensemble
    from nonaffine.pipeline.scene import parse_scene

    scene = parse_scene(SMALL.replace("per_node = true", "") + "[ensemble]\nseeds = [3, 4]\n")
    run_ensemble(scene, tmp_path, serial=True)
    members, dm = _read_both(tmp_path / "ensemble_members.csv")
    for col in ("seed", "ok", "n_nodes", "n_top", "n_bottom", "mcs"):
        assert dm[col].dtype.kind == "i", col
    assert sorted(dm["seed"]) == [3, 4] and set(dm["ok"]) == {1}
    fits, df = _read_both(tmp_path / "ensemble_fits.csv")
    assert df["n_members"].dtype.kind == "i" and list(df["n_members"]) == [2]
    spec, _ = _read_both(tmp_path / "ensemble_spectra.csv")
    assert spec.size == 9
    rel, _ = _read_both(tmp_path / "ensemble_relaxation.csv")
    assert rel.size > 0
