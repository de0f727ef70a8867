"""One table of scene keys (issue 23 item 3): ``nonaffine scene keys`` and docs/scene.md come from
nonaffine.pipeline.scene_keys, which derives its rows from the spec dataclasses; ``nonaffine scene
show`` prints the embedded default scene as TOML that runs and reproduces ``nonaffine run``."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.pipeline import scene_keys
from nonaffine.pipeline.resolve import resolve
from nonaffine.pipeline.scene import load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[1]


def test_docs_scene_md_is_current():
    r = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "gen_scene.py"), "--check"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    assert (ROOT / "docs" / "scene.md").read_text(encoding="utf-8") == scene_keys.markdown()


def test_every_spec_field_has_a_row_and_every_row_a_field():
    assert scene_keys.missing() == []
    assert scene_keys.stale() == []
    rows = {k.path for k in scene_keys.keys()}
    specs = {f"{t}.{f.name}" for t, cls in scene_keys.tables().items() for f in fields(cls)}
    assert rows == specs
    doc = (ROOT / "docs" / "scene.md").read_text(encoding="utf-8")
    for table, cls in scene_keys.tables().items():
        section = doc.split(f"## [{table}]", 1)[1].split("\n## ", 1)[0]
        assert [f.name for f in fields(cls) if f"| `{f.name}` |" not in section] == [], table


def test_every_row_has_a_type_default_units_and_meaning():
    for k in scene_keys.keys():
        assert k.type and k.default and k.units and k.meaning, k


#: the keys that a scene names only beside others (the peptide mapping's)
CONTEXT = {
    "mapping": 'source = "peptide"\n',
    "crosslink": 'source = "peptide"\nmapping = "fibre"\n',
    "bundle": 'source = "peptide"\nmapping = "fibre"\n',
    "dangling": 'source = "peptide"\nmapping = "fibre"\n',
    "brace_scale": 'source = "peptide"\nmapping = "fibre"\ncrosslink = "welded"\n',
}


def test_the_shown_defaults_are_those_the_parser_fills_in():
    """A default shown as a TOML value, written into a scene, gives the spec's own default back
    (defaults shown in words, such as "the height rule", are rules, not values)."""
    empty = parse_scene("")
    checked = 0
    for k in scene_keys.keys():
        if not _toml_value(k.default):  # words: "the height rule", "[network.seed]", "[] (no sweep)"
            continue
        context = CONTEXT.get(k.name, "") if k.table == "network" else ""
        text = f"[{k.table}]\n{context}{k.name} = {k.default}\n"
        if k.table == "prestrain":  # a [prestrain] table needs its strains and the periodic protocol
            text = '[drive]\nprotocol = "affine-solvent"\n[prestrain]\nstrains = [0.1]\n' + text.split("\n", 1)[1]
            empty_ = parse_scene('[drive]\nprotocol = "affine-solvent"\n[prestrain]\nstrains = [0.1]\n')
        else:
            empty_ = empty
        got = getattr(getattr(parse_scene(text), k.table), k.name)
        assert got == getattr(getattr(empty_, k.table), k.name), k.path
        checked += 1
    assert checked > 40


def _toml_value(s: str) -> bool:
    try:
        tomllib.loads(f"x = {s}")
    except tomllib.TOMLDecodeError:
        return False
    return True


def test_scene_keys_lists_every_key(capsys):
    assert main(["scene", "keys"]) == 0
    out = capsys.readouterr().out
    for k in scene_keys.keys():
        assert f"  {k.path} " in out, k.path
    assert "[physics]" in out and "bead_radius" in out


def test_a_table_added_later_gets_its_rows_from_its_fields():
    """The row-adding mechanism: a new table (a [prestrain] one, say) documents its keys in the
    fields' metadata or with register(); a field without a row is named."""

    @dataclass(frozen=True)
    class NewSpec:
        gtol: float = field(default=1e-10, metadata={"units": "k l0", "meaning": "convergence"})
        minimiser: str = "newton"

    @dataclass(frozen=True)
    class WiderScene:
        new_table: NewSpec = field(default_factory=NewSpec)
        source: str = "<x>"

    assert scene_keys.tables(WiderScene) == {"new_table": NewSpec}
    assert scene_keys.missing(WiderScene) == ["new_table.minimiser"]
    with pytest.raises(KeyError, match="new_table.minimiser"):
        scene_keys.keys(WiderScene)
    try:
        scene_keys.register("new_table", {"minimiser": scene_keys.KeyDoc("-", "newton | lammps")})
        rows = {k.path: k for k in scene_keys.keys(WiderScene)}
        assert rows["new_table.gtol"].default == "1e-10" and rows["new_table.gtol"].units == "k l0"
        assert rows["new_table.minimiser"].default == '"newton"'
        assert scene_keys.missing(WiderScene) == []
    finally:
        scene_keys.DOCS.pop("new_table")


def test_scene_show_prints_the_embedded_default_scene(capsys):
    assert main(["scene", "show"]) == 0
    text = capsys.readouterr().out
    shown, default = parse_scene(text, source="<embedded default scene>"), load_scene()
    assert resolve(shown) == resolve(default)  # the same network, request and outputs: the same numbers


@pytest.mark.slow
def test_the_shown_scene_run_gives_the_numbers_of_nonaffine_run(tmp_path, capsys):
    assert main(["scene", "show"]) == 0
    scene = tmp_path / "default.toml"
    scene.write_text(capsys.readouterr().out)
    assert main(["-q", "run", "-o", str(tmp_path / "a")]) == 0
    assert main(["-q", "run", str(scene), "-o", str(tmp_path / "b")]) == 0
    a = np.genfromtxt(tmp_path / "a" / "spectra.csv", delimiter=",", names=True, comments="#")
    b = np.genfromtxt(tmp_path / "b" / "spectra.csv", delimiter=",", names=True, comments="#")
    assert a.dtype.names == b.dtype.names
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
