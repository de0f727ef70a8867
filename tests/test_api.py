"""The public Python API (``import nonaffine as na``, issue 22 item 3): the verbs give the numbers of
the functions they wrap, bit for bit; the tables carry the CSV files' column names; ``import
nonaffine`` loads nothing heavy; every public name resolves; the workflows use public names only."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import nonaffine as na
from nonaffine.api import EXPORTS
from nonaffine.outputs.tables import write_modes_csv, write_spectra_csv

ROOT = Path(__file__).resolve().parents[1]
W = np.logspace(-5, 1, 9)


@pytest.fixture(scope="module")
def strip():
    return na.generate.triangular(10, 10, 0.8, kappa=1e-3, seed=1, intact_boundary=True)


@pytest.fixture(scope="module")
def cell():
    return na.generate.triangular(10, 10, 0.85, kappa=1e-2, seed=3, periodic=True, prune=True)


def _same(a, b):
    """Every array field of two result values equal bit for bit (NaN where both are NaN)."""
    for name in (
        "omega_w",
        "G_storage_w",
        "G_loss_w",
        "gamma_w",
        "nonaffinity_w",
        "nonaffinity_weighted_w",
        "n_excluded_w",
        "G_storage_per_node_w",
        "G_loss_per_node_w",
        "nonaffinity_bulk_w",
        "error_w",
        "U_wd",
        "lambda_a",
        "tau_a",
        "ipr_a",
        "participation_a",
        "floppy_a",
    ):
        x, y = getattr(a, name, None), getattr(b, name, None)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"), name


# ---------------------------------------------------------------- the verbs give the wrapped numbers
@pytest.mark.parametrize("solver", ["modal", "direct", "krylov"])
def test_spectra_is_compute_spectra_bit_for_bit(strip, solver):
    a = na.spectra(strip, W, balance=True, solver=solver, per_node=True, keep_displacements=True)
    b, _ = na.compute_spectra(strip, W, balance=True, solver=solver, per_node=True, keep_displacements=True)
    assert a.info.solver == b.info.solver == solver
    _same(a, b)
    assert a.G_aff == b.G_aff and a.drive.sigma == b.drive.sigma


def test_bulk_spectra_is_compute_bulk_spectra_bit_for_bit(cell):
    a = na.spectra(cell, W, protocol="affine-solvent", solvent_viscosity=0.1)
    b, _ = na.compute_bulk_spectra(cell, W, solvent_viscosity=0.1)
    assert isinstance(a, na.BulkSpectra)
    _same(a, b)
    assert (a.G_static, a.G_aff) == (b.G_static, b.G_aff)
    assert na.static_modulus(cell, solver="modal").G_static == pytest.approx(a.G_static, rel=1e-9)


def test_the_protocol_refuses_what_it_cannot_mean(cell):
    with pytest.raises(na.InputError, match="boundary drive"):
        na.spectra(cell, W, protocol="affine-solvent", balance=True)


def test_modes_are_compute_modes_and_compute_slow_modes(strip):
    _same(na.modes(strip), na.compute_modes(strip))
    _same(na.modes(strip, vectors=False), na.compute_modes(strip, vectors=False))
    slow, _ = na.compute_slow_modes(strip, 6)
    m = na.modes(strip, slowest=6)
    _same(m, slow)
    assert (~m.floppy_a).sum() == 6


# ---------------------------------------------------------------- tables: the CSV files' columns
def _csv_header(path) -> list[str]:
    return Path(path).read_text().splitlines()[0].split(",")


def _read_csv(path):
    import pandas as pd

    return pd.read_csv(path, comment="#")


@pytest.mark.parametrize("case", ["plain", "per_node_units", "no_nonaffinity"])
def test_spectra_to_pandas_has_the_csv_columns_and_values(strip, tmp_path, case):
    pytest.importorskip("pandas")
    units = na.ExperimentalUnits() if case == "per_node_units" else None
    s = na.spectra(strip, W, balance=True, per_node=case == "per_node_units", nonaffinity=case != "no_nonaffinity")
    path = tmp_path / "spectra.csv"
    write_spectra_csv(path, s, "test", units)
    df = s.to_pandas(units)
    assert list(df.columns) == _csv_header(path)
    back = _read_csv(path)
    for c in df.columns:  # floats by repr in the file: the same numbers
        assert np.array_equal(back[c].to_numpy(), df[c].to_numpy(), equal_nan=True), c


def test_bulk_spectra_to_pandas_has_the_csv_columns(cell, tmp_path):
    pytest.importorskip("pandas")
    s = na.spectra(cell, W, protocol="affine-solvent")
    path = tmp_path / "spectra.csv"
    write_spectra_csv(path, s, "test")
    assert list(s.to_pandas().columns) == _csv_header(path)
    assert "nonaffinity_bulk" in _csv_header(path) and "nonaffinity" not in _csv_header(path)


@pytest.mark.parametrize("vectors", [True, False])
def test_modes_to_pandas_has_the_csv_columns_and_values(strip, tmp_path, vectors):
    pytest.importorskip("pandas")
    m = na.modes(strip, vectors=vectors)
    path = tmp_path / "modes.csv"
    write_modes_csv(path, m, "test")
    df = m.to_pandas()
    assert list(df.columns) == _csv_header(path)
    back = _read_csv(path)
    assert np.array_equal(back["tau"].to_numpy(), df["tau"].to_numpy())
    assert np.array_equal(back["floppy"].to_numpy().astype(bool), df["floppy"].to_numpy())
    assert len(df) == strip.n_dof


def test_a_table_without_pandas_says_how_to_install_it(strip, monkeypatch):
    s = na.spectra(strip, W[:2])
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError, match="pip install pandas"):
        s.to_pandas()


def test_to_xarray(strip):
    pytest.importorskip("xarray", reason="xarray is optional and not installed")
    s = na.spectra(strip, W, balance=True)
    ds = s.to_xarray()
    assert np.array_equal(ds["omega"].to_numpy(), W) and np.array_equal(ds["G_storage"].to_numpy(), s.G_storage_w)
    assert set(ds.data_vars) == set(s.to_pandas().columns) - {"omega"}
    m = na.modes(strip).to_xarray()
    assert np.array_equal(m["tau"].to_numpy(), na.modes(strip).tau_a)


# ---------------------------------------------------------------- the import is cheap, every name resolves
def _python(code: str) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    ).stdout.strip()


def test_import_nonaffine_loads_no_numpy_until_a_name_is_used():
    out = _python(
        "import sys; import nonaffine as na; "
        "print(sorted(m for m in sys.modules if m.startswith('nonaffine')), 'numpy' in sys.modules); "
        "na.__version__; print('numpy' in sys.modules); na.spectra; print('numpy' in sys.modules, "
        "'nonaffine.api.generate' in sys.modules)"
    )
    lines = out.splitlines()
    assert lines[0] == "['nonaffine', 'nonaffine.api'] False"
    assert lines[1] == "False"  # the version needs no numpy either
    assert lines[2] == "True False"  # a verb loads what it needs, and not the other verbs' modules


def test_every_public_name_resolves_and_is_documented():
    assert na.__all__ == ["__version__", *EXPORTS]
    assert len(set(na.__all__)) == len(na.__all__)
    for name in na.__all__:
        obj = getattr(na, name)
        assert obj is getattr(na, name)  # cached: the same object
        if hasattr(obj, "__all__") and name != "__version__":  # a namespace: every name of it too
            for sub in obj.__all__:
                assert getattr(obj, sub) is not None, f"na.{name}.{sub}"
    with pytest.raises(AttributeError):
        na.no_such_name  # noqa: B018
    assert "spectra" in dir(na) and "Network" in dir(na.api)


def test_the_exports_point_at_or_below_the_api_layer():
    """The lazy table imports by name (importlib), which the AST walk of test_layers.py cannot see:
    the same rule, checked on the table."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_layers import LAYERS, MODS, layer_of
    finally:
        sys.path.pop(0)
    api = [name for name, _ in LAYERS].index("api")
    for name, (module, _) in EXPORTS.items():
        assert module in MODS, (name, module)
        assert layer_of(module) <= api, (name, module)


def test_no_public_name_is_also_a_submodule():
    """A subpackage imported later becomes an attribute of the package and would hide the lazy name
    (``na.physics`` would be the internal layer, not a namespace): no public name may be one."""
    src = ROOT / "src" / "nonaffine"
    clash = [n for n in na.__all__ if (src / f"{n}.py").exists() or (src / n / "__init__.py").exists()]
    assert not clash, clash


def test_the_compatibility_names_stay_importable():
    from nonaffine.api import check_frequencies, compute_spectra  # noqa: F401

    assert "check_frequencies" not in na.__all__


# ---------------------------------------------------------------- networks in and out, generators
def test_write_then_read_network(strip, tmp_path):
    p = na.write_network(strip, tmp_path / "net.data")
    back = na.read_network(p)
    assert np.array_equal(back.r_nc, strip.r_nc) and np.array_equal(back.i_b, strip.i_b)
    assert np.array_equal(back.top_n, strip.top_n) and np.array_equal(back.c_t, strip.c_t)


def test_read_network_takes_a_potentials_file(strip, tmp_path):
    from nonaffine.interop.io.lammps_coeffs import read_coefficients
    from nonaffine.interop.io.lammps_data import read_lammps_data

    data = na.write_network(strip, tmp_path / "net.data")
    pot = tmp_path / "pot.lmp"
    pot.write_text("bond_style harmonic\nbond_coeff * 0.25 1.0\n")
    a = na.read_network(data, coeffs=pot)
    b = read_lammps_data(data, coeffs=read_coefficients(pot))
    assert np.array_equal(a.k_b, b.k_b) and not np.array_equal(a.k_b, strip.k_b)


def test_read_network_reads_a_periodic_cell(cell, tmp_path):
    p = na.write_network(cell, tmp_path / "cell.data")
    back = na.read_network(p, periodic=True)
    assert back.box_y == pytest.approx(cell.box_y) and back.n_bonds == cell.n_bonds


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(rigid=True, snapshots=[20]),
        dict(periodic=True, rigid=True),
        dict(mapping="fibre", crosslink="welded"),
    ],
)
def test_generate_peptide_is_the_generate_command(tmp_path, kw):
    """na.generate.peptide writes the files `nonaffine generate peptide` writes, byte for byte."""
    pytest.importorskip("numba")
    from nonaffine.pipeline.generate import generate_peptide

    fibre = {k: kw[k] for k in ("crosslink",) if k in kw}
    args = dict(
        seed=2,
        kernel="metropolis",
        mapping=kw.get("mapping", "contact"),
        rigid=kw.get("rigid", False),
        periodic=kw.get("periodic", False),
    )
    ref = generate_peptide(16, 0.7, 10.0, 50, kw.get("snapshots"), out=tmp_path / "ref.data", fibre=fibre, **args)
    nets = na.generate.peptide(
        16, 0.7, 10.0, 50, snapshots=kw.get("snapshots"), out=tmp_path / "api.data", **fibre, **args
    )
    nets = nets if isinstance(nets, list) else [nets]
    assert len(nets) == len(ref)
    for p, net in zip(ref, nets):
        mine = tmp_path / p.name.replace("ref", "api")
        assert mine.read_bytes() == p.read_bytes()
        assert isinstance(net, na.Network)


def test_generate_peptide_refuses_a_periodic_fibre_mapping_before_the_monte_carlo():
    with pytest.raises(na.InputError, match="contact mapping only"):
        na.generate.peptide(10**4, 0.5, 10.0, 10**9, mapping="fibre", periodic=True)


def test_generate_lattices_and_rods(tmp_path):
    from nonaffine.model.generators.fcc import diluted_fcc

    a = na.generate.fcc(3, 4, 3, 0.75, kappa=1e-3, seed=1, prune=True, out=tmp_path / "f.data")
    b = diluted_fcc(3, 4, 3, 0.75, kappa=1e-3, seed=1, prune=True)
    assert np.array_equal(a.r_nc, b.r_nc) and (tmp_path / "f.data").stat().st_size > 0
    rods = na.generate.mikado3d((10, 10, 10), 4.0, 0.5, seed=1)
    assert rods.dimension == 3 and rods.meta["n_rods"] > 0


# ---------------------------------------------------------------- scenes
TINY = """[network]
source = "triangular"
nx = 12
ny = 10
p = 0.8
prune = true
intact_boundary = true
[frequencies]
min = 1e-6
max = 1e2
n = 7
[outputs]
figures = []
"""


def test_load_scene_from_text_file_default_or_scene(tmp_path):
    p = tmp_path / "tiny.toml"
    p.write_text(TINY)
    a, b = na.load_scene(TINY, source="tiny"), na.load_scene(p)
    assert isinstance(a, na.Scene) and a.network == b.network and b.source == str(p)
    assert na.load_scene(str(p)).network == a.network
    assert na.load_scene(a) is a
    assert na.load_scene().source == "<embedded default scene>"
    with pytest.raises(na.SceneError):
        na.load_scene(tmp_path / "missing.toml")
    with pytest.raises(na.SceneError):
        na.load_scene("[network]\nsource = 3\n")


def test_run_writes_what_the_scene_asks_and_its_spectra_are_na_spectra(tmp_path):
    res = na.run(TINY, tmp_path / "out")
    net = na.build_network(TINY)
    assert np.array_equal(res.network.r_nc, net.r_nc)
    s = na.spectra(net, na.load_scene(TINY).frequencies.values())
    assert np.array_equal(res.spectra.G_storage_w, s.G_storage_w)
    assert (tmp_path / "out" / "spectra.csv").exists()


def test_member_scene_and_ensemble(tmp_path):
    sc = na.load_scene(TINY + "[ensemble]\nseeds = 2\n")
    assert na.member_scene(sc, 5.0, 64, 3).network.seed == 3
    run = na.ensemble(sc, tmp_path / "ens", serial=True)
    assert len(run.results) == 2 and all(r.ok for r in run.results)
    again = na.ensemble(sc, tmp_path / "ens", serial=True)  # resumes: nothing computed
    assert again.computed == [] and len(again.reused) == 2


# ---------------------------------------------------------------- the workflows use public names only
def _public_attribute_uses(tree: ast.AST, alias: str):
    """Every ``alias.X`` and ``alias.X.Y`` in the tree (X a top-level name, Y one of a namespace),
    also through a name bound to a namespace (``N = na.numerics``, ``A, N = na.analysis, na.numerics``)."""
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            t, v = node.targets[0], node.value
            pairs = zip(t.elts, v.elts) if isinstance(t, ast.Tuple) and isinstance(v, ast.Tuple) else [(t, v)]
            for name, value in pairs:
                if (
                    isinstance(name, ast.Name)
                    and isinstance(value, ast.Attribute)
                    and isinstance(value.value, ast.Name)
                    and value.value.id == alias
                ):
                    bound[name.id] = value.attr
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        if isinstance(node.value, ast.Name) and node.value.id == alias:
            yield node.lineno, node.attr, None
        elif isinstance(node.value, ast.Name) and node.value.id in bound:
            yield node.lineno, bound[node.value.id], node.attr
        elif (
            isinstance(node.value, ast.Attribute)
            and isinstance(node.value.value, ast.Name)
            and node.value.value.id == alias
        ):
            yield node.lineno, node.value.attr, node.attr


@pytest.mark.parametrize("path", sorted((ROOT / "workflows").glob("*.py")), ids=lambda p: p.name)
def test_workflows_use_public_names_only(path):
    """Beyond tests/test_layers.py (which checks the imports): every ``na.X`` a workflow uses is in
    ``nonaffine.__all__``, and every ``na.ns.Y`` in that namespace's ``__all__``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    aliases = {
        a.asname or a.name
        for n in ast.walk(tree)
        if isinstance(n, ast.Import)
        for a in n.names
        if a.name == "nonaffine"
    }
    bad = []
    for alias in aliases:
        for line, top, sub in _public_attribute_uses(tree, alias):
            if top not in na.__all__:
                bad.append(f"{path.name}:{line}: {alias}.{top}")
            elif sub is not None and hasattr(getattr(na, top), "__all__"):
                ns = getattr(na, top)
                if sub not in ns.__all__:
                    bad.append(f"{path.name}:{line}: {alias}.{top}.{sub}")
    assert not bad, "\n".join(bad)


def test_the_workflow_check_can_fail():
    tree = ast.parse("import nonaffine as na\nna.numerics.secret()\nna.hidden\nN = na.numerics\nN.other()\n")
    uses = list(_public_attribute_uses(tree, "na"))
    assert (2, "numerics", "secret") in uses and (3, "hidden", None) in uses and (5, "numerics", "other") in uses
    assert "secret" not in na.numerics.__all__ and "hidden" not in na.__all__
