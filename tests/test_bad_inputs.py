"""Every bad input is exit 2, ONE stderr line ``nonaffine: error: ...`` naming the problem, no
traceback and no output file (issue 9, item 5).

The cases are tables: data files, command-line options, scenes and Hessian files. Count them with

    python -m pytest --collect-only -q tests/test_bad_inputs.py | grep -c ::test_bad_
"""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import format_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian

NET = diluted_triangular(4, 3, 1.0, kappa=1e-2)
GOOD = format_lammps_data(NET)


def _check(capsys, code, needles, outputs):
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("nonaffine: error:"), err
    assert "Traceback" not in err
    for n in needles:
        assert n.lower() in lines[0].lower(), (n, lines[0])
    for out in outputs:
        assert not Path(out).exists(), out


# =========================================================================================== data
def line(old: str, new: str):
    """Replace the first line equal to ``old`` by ``new`` (several lines: '\\n' in new)."""

    def edit(text):
        lines = text.split("\n")
        i = lines.index(old)
        lines[i : i + 1] = new.split("\n") if new is not None else []
        return "\n".join(lines)

    return edit


def repl(old, new):
    def edit(text):
        assert old in text
        return text.replace(old, new, 1)

    return edit


A1 = "1 1 2 0.0 0.0 0.0"
B1 = "1 1 1 2"
ANG1 = "1 1 4 1 2"

# (id, edit, words the error line must contain besides the file name)
DATA = [
    ("x nan", line(A1, "1 1 2 nan 0.0 0.0"), ["nan"]),
    ("y nan", line(A1, "1 1 2 0.0 NaN 0.0"), ["nan"]),
    ("z nan", line(A1, "1 1 2 0.0 0.0 nan"), ["nan"]),
    ("x inf", line(A1, "1 1 2 inf 0.0 0.0"), ["inf"]),
    ("y -inf", line(A1, "1 1 2 0.0 -inf 0.0"), ["inf"]),
    ("x 1e999", line(A1, "1 1 2 1e999 0.0 0.0"), ["1e999"]),
    ("x word", line(A1, "1 1 2 abc 0.0 0.0"), ["abc"]),
    ("x hex", line(A1, "1 1 2 0x1p3 0.0 0.0"), ["0x1p3"]),
    ("xlo nan", repl("0.0 4.0 xlo xhi", "nan 4.0 xlo xhi"), ["xlo"]),
    ("xhi inf", repl("0.0 4.0 xlo xhi", "0.0 inf xlo xhi"), ["xlo"]),
    ("ylo nan", repl("0.0 1.7320508075688772 ylo yhi", "nan 1.7320508075688772 ylo yhi"), ["ylo"]),
    ("yhi inf", repl("0.0 1.7320508075688772 ylo yhi", "0.0 inf ylo yhi"), ["ylo"]),
    ("zlo nan", repl("-0.5 0.5 zlo zhi", "nan 0.5 zlo zhi"), ["zlo"]),
    ("box x empty", repl("0.0 4.0 xlo xhi", "4.0 4.0 xlo xhi"), ["box"]),
    ("box x inverted", repl("0.0 4.0 xlo xhi", "4.0 0.0 xlo xhi"), ["box"]),
    ("box y inverted", repl("0.0 1.7320508075688772 ylo yhi", "2.0 0.0 ylo yhi"), ["box"]),
    ("box word", repl("0.0 4.0 xlo xhi", "0.0 four xlo xhi"), ["four"]),
    ("no xlo", repl("0.0 4.0 xlo xhi\n", ""), ["xlo"]),
    ("triclinic", repl("-0.5 0.5 zlo zhi", "-0.5 0.5 zlo zhi\n0.5 0 0 xy xz yz"), ["triclinic"]),
    ("tilt nan", repl("-0.5 0.5 zlo zhi", "-0.5 0.5 zlo zhi\nnan 0 0 xy xz yz"), ["xy"]),
    ("atom above box", line("9 1 3 0.0 1.7320508075688772 0.0", "9 1 3 0.0 2.5 0.0"), ["outside", "9"]),
    ("atom below box", line(A1, "1 1 2 0.0 -0.75 0.0"), ["outside", "1"]),
    ("mass nan", line("1 1.0", "1 nan"), ["mass"]),
    ("mass inf", line("1 1.0", "1 inf"), ["mass"]),
    ("mass zero", line("1 1.0", "1 0.0"), ["mass"]),
    ("mass negative", line("1 1.0", "1 -1.0"), ["mass"]),
    ("mass word", line("1 1.0", "1 heavy"), ["heavy"]),
    ("bond K nan", line("1 0.5 1.0", "1 nan 1.0"), ["nan"]),
    ("bond K inf", line("1 0.5 1.0", "1 inf 1.0"), ["inf"]),
    ("bond K zero", line("1 0.5 1.0", "1 0.0 1.0"), ["bond type 1"]),
    ("bond K negative", line("1 0.5 1.0", "1 -0.5 1.0"), ["bond type 1"]),
    ("bond r0 negative", line("1 0.5 1.0", "1 0.5 -1.0"), ["rest"]),
    ("bond r0 nan", line("1 0.5 1.0", "1 0.5 nan"), ["nan"]),
    ("bond coeff missing value", line("1 0.5 1.0", "1 0.5"), ["bond"]),
    ("angle K nan", line("1 0.01", "1 nan"), ["nan"]),
    ("angle K inf", line("1 0.01", "1 -inf"), ["inf"]),
    ("angle K negative", line("1 0.01", "1 -0.01"), ["angle type 1"]),
    ("angle K word", line("1 0.01", "1 stiff"), ["stiff"]),
    ("bond style", repl("Bond Coeffs # harmonic", "Bond Coeffs # morse"), ["morse"]),
    ("angle style", repl("Angle Coeffs # cosine", "Angle Coeffs # charmm"), ["charmm"]),
    ("atom id zero", line(A1, "0 1 2 0.0 0.0 0.0"), ["atom id"]),
    ("atom id negative", line(A1, "-1 1 2 0.0 0.0 0.0"), ["atom id"]),
    ("atom id float", line(A1, "1.5 1 2 0.0 0.0 0.0"), ["1.5"]),
    ("atom id duplicate", line("2 1 2 1.0 0.0 0.0", "1 1 2 1.0 0.0 0.0"), ["duplicate"]),
    ("atom type zero", line(A1, "1 1 0 0.0 0.0 0.0"), ["type"]),
    ("atom type too large", line(A1, "1 1 7 0.0 0.0 0.0"), ["type"]),
    ("atom too few columns", line(A1, "1 1 2 0.0 0.0"), ["values"]),
    ("atom too many columns", line(A1, "1 1 2 0.0 0.0 0.0 0 0 0 9"), ["values"]),
    ("image flag float", line(A1, "1 1 2 0.0 0.0 0.0 0.5 0 0"), ["image"]),
    ("molecule word", line(A1, "1 mol 2 0.0 0.0 0.0"), ["mol"]),
    ("bond to missing atom", line(B1, "1 1 1 99"), ["99"]),
    ("bond to itself", line(B1, "1 1 1 1"), ["bond"]),
    ("bond type zero", line(B1, "1 0 1 2"), ["type"]),
    ("bond type too large", line(B1, "1 5 1 2"), ["type"]),
    ("bond atom word", line(B1, "1 1 one 2"), ["one"]),
    ("bond duplicate", line("2 1 2 3", "2 1 1 2"), ["duplicate"]),
    ("zero-length bond", line("2 1 2 1.0 0.0 0.0", "2 1 2 0.0 0.0 0.0"), ["length"]),
    ("angle to missing atom", line(ANG1, "1 1 4 1 77"), ["77"]),
    ("angle repeats centre", line(ANG1, "1 1 1 1 2"), ["repeats"]),
    ("angle type too large", line(ANG1, "1 3 4 1 2"), ["type"]),
    ("atoms count more", repl("12 atoms", "13 atoms"), ["atoms"]),
    ("atoms count fewer", repl("12 atoms", "11 atoms"), ["atoms"]),
    ("atoms count negative", repl("12 atoms", "-12 atoms"), ["negative"]),
    ("atoms count float", repl("12 atoms", "12.5 atoms"), ["12.5"]),
    ("atoms count huge", repl("12 atoms", "99999999999999999999 atoms"), ["atoms"]),
    ("bonds count more", repl("28 bonds", "29 bonds"), ["bonds"]),
    ("angles count fewer", repl("20 angles", "19 angles"), ["angles"]),
    ("header twice", repl("28 bonds", "28 bonds\n28 bonds"), ["twice"]),
    ("unknown header", repl("28 bonds", "28 bonds\n3 widgets"), ["widgets"]),
    ("unknown section", repl("Bonds\n", "Springs\n"), ["Springs"]),
    ("second section", repl("Angles\n", "Bonds\n"), ["Bonds"]),
    ("dihedrals", repl("20 angles", "20 angles\n4 dihedrals"), ["dihedrals"]),
    ("ellipsoids", repl("20 angles", "20 angles\n4 ellipsoids"), ["ellipsoids"]),
    ("no atoms section", lambda t: t[: t.index("Atoms # angle")], ["atoms"]),
    ("no atoms", lambda t: "title\n\n0 atoms\n0.0 1.0 xlo xhi\n0.0 1.0 ylo yhi\n", ["atoms"]),
    (
        "no bonds",
        lambda t: (
            "title\n\n2 atoms\n1 atom types\n0.0 4.0 xlo xhi\n0.0 2.0 ylo yhi\n\n"
            "Atoms # atomic\n\n1 1 0.0 0.0 0.0\n2 1 1.0 1.0 0.0\n"
        ),
        ["no bonds"],
    ),
    ("no bond coeffs", lambda t: t[: t.index("Bond Coeffs")] + t[t.index("Angle Coeffs") :], ["bond type 1"]),
    ("atom style unknown", repl("Atoms # angle", "Atoms # sphere"), ["sphere"]),
    ("empty", lambda t: "", ["empty"]),
    ("only title", lambda t: "just a title\n", ["atoms"]),
    ("truncated", lambda t: t[: t.index("Bonds")], ["Bonds"]),
    ("truncated mid atoms", lambda t: t[: t.index("7 1 1 2.5")], ["Atoms"]),
    # numbers LAMMPS would not read (issue 21, item 7): one strict ASCII syntax
    ("x digit separator", line(A1, "1 1 2 1_0.0 0.0 0.0"), ["1_0.0"]),
    ("y digit separator", line(A1, "1 1 2 0.0 0.0_1 0.0"), ["0.0_1"]),
    ("x fullwidth digits", line(A1, "1 1 2 \uff11.\uff10 0.0 0.0"), ["non-ascii", "U+FF11"]),
    ("x arabic-indic digit", line(A1, "1 1 2 \u0661 0.0 0.0"), ["non-ascii", "U+0661"]),
    ("no-break space between values", line(A1, "1 1 2 0.0\u00a00.0 0.0"), ["non-ascii", "U+00A0"]),
    ("x plus minus", line(A1, "1 1 2 +-1.0 0.0 0.0"), ["+-1.0"]),
    ("x bare exponent", line(A1, "1 1 2 1.0e 0.0 0.0"), ["1.0e"]),
    ("x nan payload", line(A1, "1 1 2 nan(1) 0.0 0.0"), ["nan(1)"]),
    ("x Infinity", line(A1, "1 1 2 Infinity 0.0 0.0"), ["infinity", "finite"]),
    ("atom id separator", line(A1, "1_0 1 2 0.0 0.0 0.0"), ["1_0"]),
    ("atom id exponent", line(A1, "1e0 1 2 0.0 0.0 0.0"), ["1e0"]),
    ("atom type separator", line(A1, "1 1 0_2 0.0 0.0 0.0"), ["0_2"]),
    ("molecule separator", line(A1, "1 1_1 2 0.0 0.0 0.0"), ["1_1"]),
    ("image flag separator", line(A1, "1 1 2 0.0 0.0 0.0 0 0 1_0"), ["image"]),
    ("bond atom separator", line(B1, "1 1 1 0_2"), ["0_2"]),
    ("bond type separator", line(B1, "1 0_1 1 2"), ["0_1"]),
    ("angle atom separator", line(ANG1, "1 1 4 1 0_2"), ["0_2"]),
    ("atoms count separator", repl("12 atoms", "1_2 atoms"), ["1_2"]),
    ("atoms count fullwidth", repl("12 atoms", "\uff11\uff12 atoms"), ["non-ascii"]),
    ("bonds count separator", repl("28 bonds", "2_8 bonds"), ["2_8"]),
    ("xhi separator", repl("0.0 4.0 xlo xhi", "0.0 4_0.0 xlo xhi"), ["4_0.0"]),
    ("ylo hex", repl("0.0 1.7320508075688772 ylo yhi", "0x0 1.7320508075688772 ylo yhi"), ["0x0"]),
    ("mass separator", line("1 1.0", "1 1_0.0"), ["1_0.0"]),
    ("bond K separator", line("1 0.5 1.0", "1 0_5 1.0"), ["0_5"]),
    ("bond r0 fullwidth", line("1 0.5 1.0", "1 0.5 \uff11.0"), ["non-ascii"]),
    ("angle K separator", line("1 0.01", "1 0.0_1"), ["0.0_1"]),
    # duplicate types in Coeffs sections (issue 21): the last one does not win
    (
        "bond coeffs duplicate type",
        lambda t: t.replace("1 bond types", "2 bond types").replace("\n1 0.5 1.0\n", "\n1 0.5 1.0\n1 0.7 1.0\n"),
        ["bond type 1", "twice"],
    ),
    (
        "angle coeffs duplicate type",
        lambda t: t.replace("1 angle types", "2 angle types").replace("\n1 0.01\n", "\n1 0.01\n1 0.02\n"),
        ["angle type 1", "twice"],
    ),
]


def _write(tmp_path, name, data):
    p = tmp_path / name
    (p.write_bytes if isinstance(data, bytes) else p.write_text)(data)
    return p


RAW = [  # (id, file name, bytes, words)
    ("corrupt gzip", "net.data.gz", b"\x1f\x8b\x08\x00garbage" * 4, ["gz"]),
    ("truncated gzip", "net.data.gz", gzip.compress(GOOD.encode())[:200], ["net.data.gz"]),
    ("gzip of binary", "net.data.gz", gzip.compress(b"\xff\xfe\x00\x81" * 40), ["text"]),
    ("not gzip but .gz", "net.data.gz", GOOD.encode(), ["gz"]),
    ("latin-1", "net.data", GOOD.replace("LAMMPS", "L\xc4MMPS").encode("latin-1"), ["text"]),
    ("utf-16", "net.data", GOOD.encode("utf-16"), ["text"]),
    ("binary junk", "net.data", bytes(range(256)) * 8, ["text"]),
    ("nul bytes", "net.data", GOOD.replace("12 atoms", "12\x00 atoms").encode(), ["net.data"]),
]


@pytest.mark.parametrize("case", DATA, ids=[c[0] for c in DATA])
def test_bad_data_file(case, tmp_path, capsys):
    _, edit, words = case
    path = _write(tmp_path, "net.data", edit(GOOD))
    out = tmp_path / "s.csv"
    code = main(["spectra", str(path), "--omega", "1", "--out", str(out), "-q"])
    _check(capsys, code, ["net.data", *words], [out])


@pytest.mark.parametrize("case", RAW, ids=[c[0] for c in RAW])
def test_bad_file_bytes(case, tmp_path, capsys):
    _, name, data, words = case
    path = _write(tmp_path, name, data)
    out = tmp_path / "s.csv"
    code = main(["spectra", str(path), "--omega", "1", "--out", str(out), "-q"])
    _check(capsys, code, [name, *words], [out])


def test_zero_bending_is_legitimate(tmp_path):
    """kappa = 0 (a zero angle coefficient) is a physics case, not an error."""
    path = _write(tmp_path, "net.data", line("1 0.01", "1 0.0")(GOOD))
    out = tmp_path / "s.csv"
    assert main(["spectra", str(path), "--omega", "1", "--out", str(out), "-q"]) == 0
    assert out.exists()


COEFF_FILES = [  # a potentials file given with --coeffs: (text, words)
    ("bond_style harmonic\nbond_coeff 1 nan 1.0\n", ["nan"]),
    ("bond_style harmonic\nbond_coeff 1 inf 1.0\n", ["inf"]),
    ("bond_style harmonic\nbond_coeff 1 -1.0 1.0\n", ["bond type 1"]),
    ("bond_style harmonic\nbond_coeff 1 0.0 1.0\n", ["bond type 1"]),
    ("bond_style harmonic\nbond_coeff 1 1.0 -1.0\n", ["rest"]),
    ("bond_style harmonic\nbond_coeff 1 1.0\n", ["bond"]),
    ("bond_style morse\nbond_coeff 1 1.0 1.0 1.0\n", ["morse"]),
    ("angle_style cosine\nangle_coeff 1 -0.5\n", ["angle type 1"]),
    ("angle_style cosine\nangle_coeff 1 nan\n", ["nan"]),
    ("bond_style harmonic\nbond_coeff 1 1.0 1.0\nbond_style morse\n", ["bond_style"]),
    ("bond_style harmonic\nbond_coeff 0 1.0 1.0\n", ["type"]),
    ("bond_style harmonic\nbond_coeff 1 1.0 1.0 # caf\xe9\n".encode("latin-1"), ["text"]),
    # inputs are data, never scripts (issue 21, item 5): only coefficient commands are read
    ("bond_coeff 1 0.5 1.0\nshell touch PWNED\n", ["shell", "not a coefficient command"]),
    ("include other.lmp\nbond_coeff 1 0.5 1.0\n", ["include", "not a coefficient command"]),
    ("variable k equal 0.5\nbond_coeff 1 ${k} 1.0\n", ["variable", "not a coefficient command"]),
    ("python f source 'import os'\n", ["python", "not a coefficient command"]),
    ('if "1 > 0" then "shell touch PWNED"\n', ["if", "not a coefficient command"]),
    ("jump SELF\n", ["jump"]),
    ("label loop\n", ["label"]),
    ("log pwned.log\n", ["log"]),
    ("print 'hello'\n", ["print"]),
    ("shell &\n  touch PWNED\n", ["shell"]),
    ("${cmd} touch PWNED\n", ["${cmd}"]),
    ("mass 1 1.0\n", ["mass"]),
    ("units real\nbond_coeff 1 0.5 1.0\n", ["units lj"]),
    ("bond_coeff 1 ${k} 1.0\n", ["${k}", "not a number"]),
    ("bond_coeff 1 $k 1.0\n", ["$k", "not a number"]),
    ("bond_coeff 1 v_k 1.0\n", ["v_k", "not a number"]),
    ("bond_coeff 1 $(0.5) 1.0\n", ["not a number"]),
    ('bond_coeff 1 "0.5" 1.0\n', ["not a number"]),
    ("bond_coeff ${t} 0.5 1.0\n", ["${t}"]),
    ("bond_coeff 1 0.5 1.0 &\n  shell touch PWNED\n", ["bond"]),
    # numbers LAMMPS would not read (issue 21, item 7)
    ("bond_coeff 1 0_5 1.0\n", ["0_5"]),
    ("bond_coeff 1 0.5 1_0\n", ["1_0"]),
    ("bond_coeff 1_0 0.5 1.0\n", ["1_0"]),
    ("bond_coeff 1 \uff10.5 1.0\n", ["non-ascii"]),
    ("bond_coeff 1 0.5\u00a01.0\n", ["non-ascii"]),
    ("angle_coeff 1 0x1p-3\n", ["0x1p-3"]),
    ("bond_coeff 1*99999999 0.5 1.0\n", ["spans more than"]),
]


@pytest.mark.parametrize("text,words", COEFF_FILES, ids=[repr(t)[:50] for t, _ in COEFF_FILES])
def test_bad_coeffs_file(text, words, tmp_path, capsys):
    data = _write(tmp_path, "net.data", GOOD)
    pot = _write(tmp_path, "pot.lmp", text)
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data), "--coeffs", str(pot), "--omega", "1", "--out", str(out), "-q"])
    _check(capsys, code, ["pot.lmp", *words], [out])


# Potentials files that would be scripts if LAMMPS included them (issue 21, item 5): through
# every LAMMPS route (in-process session, the lmp deck under mpiexec, the dynmat route) they are
# refused by nonaffine's reader before LAMMPS starts, and no PWNED file appears.
HOSTILE = [
    "bond_coeff * 0.5 1.0\nangle_coeff * 0.01\nshell touch PWNED\n",
    "bond_coeff * 0.5 1.0\ninclude PWNED.lmp\n",
    "variable p string PWNED\nbond_coeff * 0.5 1.0\n",
    'python pwn source \'open("PWNED", "w")\'\nbond_coeff * 0.5 1.0\n',
    'bond_coeff * 0.5 1.0\nif "1 > 0" then "shell touch PWNED"\n',
    "bond_coeff * 0.5 1.0 &\n\nshell touch PWNED\n",
    "bond_coeff * 0.5 1.0\nshell &\n touch PWNED\n",
    "bond_coeff * ${x} 1.0\n",
    "bond_coeff * 0.5 1.0\nwrite_dump all atom PWNED\n",
]
LAMMPS_ROUTES = [
    ["relax", "--out", "{out}"],
    ["relax", "--out", "{out}", "--np", "2"],
    ["relax", "--out", "{out}", "--writer", "lammps"],
    ["hessian", "--source", "lammps", "--out", "{out}"],
    ["hessian", "--source", "lammps", "--np", "2", "--out", "{out}"],
    ["hessian", "--source", "lammps-colored", "--out", "{out}"],
]


@pytest.mark.parametrize(
    "route", LAMMPS_ROUTES, ids=[" ".join(r[:3]) + (" np2" if "2" in r else "") for r in LAMMPS_ROUTES]
)
@pytest.mark.parametrize("text", HOSTILE, ids=[t.split("\n")[-2][:30] for t in HOSTILE])
def test_bad_potentials_never_reach_lammps(text, route, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a 'shell touch PWNED' that ran would create tmp_path/PWNED
    (tmp_path / "PWNED.lmp").write_text("shell touch PWNED\n")
    data = _write(tmp_path, "net.data", GOOD)
    pot = _write(tmp_path, "pot.lmp", text)
    out = tmp_path / "out.x"
    argv = [route[0], str(data), "--coeffs", str(pot), *(a.format(out=out) for a in route[1:])]
    code = main(argv)
    _check(capsys, code, ["pot.lmp"], [out, tmp_path / "PWNED"])


ODD_POTENTIALS = ["pot $x.lmp", "pot ${y} #z.lmp", "pot 'q' \"d\".lmp", "pot & v_x $(1+1).lmp"]


@pytest.mark.parametrize("name", ODD_POTENTIALS)
def test_potentials_files_with_odd_names_reach_lammps_as_data(name, tmp_path, monkeypatch):
    """A potentials file with '$', blanks, quotes, '&' and ignored settings in its name and text:
    LAMMPS relaxes with the coefficients read from it (never the file), nothing else is created."""
    monkeypatch.chdir(tmp_path)
    data = _write(tmp_path, "net.data", GOOD)
    pot = _write(
        tmp_path,
        name,
        "units lj\npair_style zero 3.0 # ${x} $y\npair_coeff * *\nbond_coeff * 0.5 1.0  # shell touch PWNED\n"
        "angle_coeff * &\n 0.01\n",
    )
    out = tmp_path / f"relaxed {name}.data"
    assert main(["relax", str(data), "--coeffs", str(pot), "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([data.name, pot.name, out.name])


# ======================================================================================== options
@pytest.fixture
def data_file(tmp_path):
    return _write(tmp_path, "net.data", GOOD)


SPECTRA_OPTS = [
    (["--drag", "0"], ["drag"]),
    (["--drag", "-1"], ["drag"]),
    (["--drag", "nan"], ["drag"]),
    (["--drag", "inf"], ["drag"]),
    (["--drag", "fast"], ["drag"]),
    (["--f0", "nan"], ["f0"]),
    (["--f0", "inf"], ["f0"]),
    (["--f0", "0"], ["f0"]),
    (["--rtol", "0"], ["rtol"]),
    (["--rtol", "1"], ["rtol"]),
    (["--rtol", "-1e-6"], ["rtol"]),
    (["--rtol", "nan"], ["rtol"]),
    (["--rtol", "2"], ["rtol"]),
    (["--floppy-tol", "-1e-10"], ["floppy-tol"]),
    (["--floppy-tol", "1"], ["floppy-tol"]),
    (["--floppy-tol", "nan"], ["floppy-tol"]),
    (["--floppy-tol", "inf"], ["floppy-tol"]),
    (["--boundary-tol", "nan"], ["boundary-tol"]),
    (["--boundary-tol", "-1"], ["boundary-tol"]),
    (["--boundary-tol", "inf"], ["boundary-tol"]),
    (["--omega", "nan"], ["omega"]),
    (["--omega", "1,inf"], ["omega"]),
    (["--omega", "0"], ["omega"]),
    (["--omega", "1,-2"], ["omega"]),
    (["--omega", ","], ["omega"]),
    (["--omega", "a,b"], ["omega"]),
    (["--omega-range", "nan", "1", "5"], ["omega-range"]),
    (["--omega-range", "1e-3", "inf", "5"], ["omega-range"]),
    (["--omega-range", "1", "0.1", "5"], ["omega-range"]),
    (["--omega-range", "0", "1", "5"], ["omega-range"]),
    (["--omega-range", "1e-3", "1", "0"], ["omega-range"]),
    (["--omega-range", "1e-3", "1", "-3"], ["omega-range"]),
    (["--omega-range", "1e-3", "1", "2.5"], ["omega-range"]),
    (["--omega-range", "1e-3", "1", "1000000000000"], ["omega-range", "memory"]),
    (["--solver", "magic"], ["solver"]),
    (["--top", "1,2", "--bottom", "999"], ["999"]),
    (["--top", "1,2"], ["--bottom"]),
    (["--top", "x"], ["--top"]),
    (["--bond-coeff", "1 nan 1"], ["nan"]),
    (["--bond-coeff", "1 0 1"], ["bond type 1"]),
    (["--bond-coeff", "1 -1 1"], ["bond type 1"]),
    (["--bond-coeff", "1 inf 1"], ["inf"]),
    (["--bond-coeff", "one 1 1"], ["one"]),
    (["--bond-coeff", "1 1"], ["bond"]),
    (["--bond-coeff", ""], ["bond"]),
    (["--angle-coeff", "1 -1"], ["angle type 1"]),
    (["--angle-coeff", "1 nan"], ["nan"]),
    (["--coeffs", "/nonexistent/pot.lmp"], ["pot.lmp"]),
    (["--hessian", "/nonexistent/H.npz"], ["H.npz"]),
    (["--unknown-option"], ["unknown"]),
    # issue 21, item 7: numbers LAMMPS would not read, empty list items, duplicate coefficients
    (["--omega", "1,,2"], ["omega", "empty item"]),
    (["--omega", "1,"], ["omega", "empty item"]),
    (["--omega", ",1"], ["omega", "empty item"]),
    (["--omega", "1_0"], ["omega", "1_0"]),
    (["--omega", "\uff11"], ["omega"]),
    (["--omega", "\u0661"], ["omega"]),
    (["--omega", "1e"], ["omega"]),
    (["--omega", "0x10"], ["omega"]),
    (["--drag", "1_0"], ["drag"]),
    (["--drag", "\uff11.\uff10"], ["drag"]),
    (["--f0", "1_0"], ["f0"]),
    (["--rtol", "1e-6_0"], ["rtol"]),
    (["--floppy-tol", "1e-1_0"], ["floppy-tol"]),
    (["--omega-range", "1_0", "100", "5"], ["omega-range"]),
    (["--omega-range", "1e-3", "1", "1_0"], ["omega-range"]),
    (["--omega-range", "1e-3", "\uff11", "5"], ["omega-range"]),
    (["--top", "1_0", "--bottom", "2"], ["--top"]),
    (["--top", "1,,2", "--bottom", "3"], ["--top", "empty item"]),
    (["--bond-coeff", "1 0_5 1"], ["0_5"]),
    (["--angle-coeff", "1 0.0_1"], ["0.0_1"]),
    (["--bond-coeff", "1 1 1", "--bond-coeff", "1 2 1"], ["bond type 1", "twice"]),
    (["--bond-coeff", "1*2 1 1", "--bond-coeff", "2 2 1"], ["bond type 2", "twice"]),
    (["--bond-coeff", "* 1 1", "--bond-coeff", "* 2 1"], ["every type", "twice"]),
    (["--angle-coeff", "1 0.1", "--angle-coeff", "1 0.2"], ["angle type 1", "twice"]),
    (["--bond-coeff", "1*99999999 1 1"], ["spans more than"]),
    (["--coeffs", "/nonexistent/pot.lmp", "--bond-coeff", "1 1 1"], ["not both"]),
]


@pytest.mark.parametrize("args,words", SPECTRA_OPTS, ids=[" ".join(a) for a, _ in SPECTRA_OPTS])
def test_bad_spectra_option(args, words, data_file, tmp_path, capsys):
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data_file), *args, "--out", str(out), "-q"])
    _check(capsys, code, words, [out])


MODES_OPTS = [
    (["--slowest", "0"], ["--slowest"]),
    (["--slowest", "-3"], ["--slowest"]),
    (["--slowest", "24"], ["--slowest"]),  # 12 nodes: 24 dof, K < n_dof needed
    (["--slowest", "20"], ["--slowest", "floppy"]),  # K < n_dof - n_floppy - 2 once they are counted
    (["--slowest", "1000000"], ["--slowest"]),
    (["--slowest", "two"], ["--slowest"]),
    (["--drag", "nan"], ["drag"]),
    (["--drag", "-2"], ["drag"]),
    (["--floppy-tol", "1.5"], ["floppy-tol"]),
    (["--floppy-tol", "-inf"], ["floppy-tol"]),
]


@pytest.mark.parametrize("args,words", MODES_OPTS, ids=[" ".join(a) for a, _ in MODES_OPTS])
def test_bad_modes_option(args, words, data_file, tmp_path, capsys):
    out = tmp_path / "m.csv"
    dist = tmp_path / "d.csv"
    code = main(["modes", str(data_file), *args, "--distribution", str(dist), "--out", str(out), "-q"])
    _check(capsys, code, words, [out, dist])


# the affine-solvent protocol (issue 11): a fully periodic data file, and the options it refuses
PERIODIC = format_lammps_data(diluted_triangular(6, 6, 0.9, kappa=1e-2, seed=1, periodic=True))
AS = ["--protocol", "affine-solvent"]
BULK_SPECTRA_OPTS = [  # (args, words); every boundary-drive option is refused, not ignored
    ([*AS, "--f0", "1"], ["--f0", "affine-solvent"]),
    ([*AS, "--f0", "2.5"], ["--f0", "affine-solvent"]),
    ([*AS, "--balance"], ["--balance", "affine-solvent"]),
    ([*AS, "--top", "1,2", "--bottom", "3,4"], ["--top", "affine-solvent"]),
    ([*AS, "--bottom", "3,4"], ["--bottom", "affine-solvent"]),
    ([*AS, "--per-node"], ["--per-node", "affine-solvent"]),
    ([*AS, "--boundary-tol", "0.1"], ["--boundary-tol", "affine-solvent"]),
    ([*AS, "--hydrodynamics", "rpy"], ["rpy", "affine-solvent"]),
    ([*AS, "--solver", "pencil"], ["pencil", "affine-solvent"]),
    ([*AS, "--solvent-viscosity", "-1"], ["argument --solvent-viscosity"]),
    ([*AS, "--solvent-viscosity", "nan"], ["argument --solvent-viscosity"]),
    ([*AS, "--solvent-viscosity", "inf"], ["argument --solvent-viscosity"]),
    (["--protocol", "lees-edwards"], ["--protocol", "invalid choice", "lees-edwards"]),
    (["--solvent-viscosity", "0.1"], ["--solvent-viscosity", "affine-solvent"]),  # boundary: refused
    (["--protocol", "boundary", "--solvent-viscosity", "0"], ["--solvent-viscosity needs --protocol affine-solvent"]),
    ([], ["triclinic", "crosses", "periodic"]),  # a periodic cell read free in y (boundary protocol)
]


@pytest.mark.parametrize("args,words", BULK_SPECTRA_OPTS, ids=[" ".join(a) or "boundary" for a, _ in BULK_SPECTRA_OPTS])
def test_bad_bulk_spectra_option(args, words, tmp_path, capsys):
    data = _write(tmp_path, "per.data", PERIODIC)
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data), *args, "--omega", "1,2", "--out", str(out), "-q"])
    _check(capsys, code, words, [out])


BULK_MODES_OPTS = [
    ([*AS, "--top", "1,2", "--bottom", "3,4"], ["--top", "affine-solvent"]),
    ([*AS, "--boundary-tol", "0.1"], ["--boundary-tol", "affine-solvent"]),
    ([*AS, "--hydrodynamics", "rpy"], ["rpy", "affine-solvent"]),
    ([*AS, "--solvent-viscosity", "1"], ["unrecognized arguments: --solvent-viscosity"]),  # modes of H
    (["--protocol", "bulk"], ["--protocol", "invalid choice"]),
]


@pytest.mark.parametrize("args,words", BULK_MODES_OPTS, ids=[" ".join(a) for a, _ in BULK_MODES_OPTS])
def test_bad_bulk_modes_option(args, words, tmp_path, capsys):
    data = _write(tmp_path, "per.data", PERIODIC)
    out = tmp_path / "m.csv"
    code = main(["modes", str(data), *args, "--out", str(out), "-q"])
    _check(capsys, code, words, [out])


def test_strip_file_under_the_bulk_protocol(data_file, tmp_path, capsys):
    """A boundary-drive data file (free in y) read as periodic: no bond crosses y, refused."""
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data_file), *AS, "--omega", "1", "--out", str(out), "-q"])
    _check(capsys, code, ["periodic in every direction", "crosses the cell boundary in y"], [out])


# the prestrain command (issue 20): DIR must not exist afterwards (nothing written)
PRESTRAIN_OPTS = [  # (args, words)
    (["--protocol", "boundary", "--strain", "0.1"], ["--strain", "--prestress", "stress-controlled"]),
    (["--protocol", "boundary", "--strain", "0.1", "--prestress", "0.01"], ["--strain", "--prestress"]),
    (["--protocol", "boundary"], ["--prestress", "required"]),
    (["--protocol", "boundary", "--prestress", "0.01", "--solvent-viscosity", "1"], ["--solvent-viscosity"]),
    (["--prestress", "0.01"], ["--prestress", "affine-solvent"]),
    (["--protocol", "affine-solvent", "--strain", "0.1", "--prestress", "0.01"], ["--prestress"]),
    ([], ["--strain"]),
    (["--strain", "0.2,0.1"], ["strictly increasing"]),
    (["--strain", "0.1,0.1"], ["strictly increasing"]),
    (["--strain", "0,0.2,0.1"], ["strictly increasing"]),
    (["--strain", "nan"], ["--strain", "nan"]),
    (["--strain", "0.1,inf"], ["--strain", "inf"]),
    (["--strain", "-0.1"], ["--strain", "-0.1"]),
    (["--strain", ","], ["--strain"]),
    (["--strain", "0.1", "--minimiser", "simplex"], ["minimiser", "simplex"]),
    (["--strain", "0.1", "--gtol", "0"], ["--gtol"]),
    (["--strain", "0.1", "--max-iter", "0"], ["--max-iter"]),
    (["--strain", "0.1", "--drag", "nan"], ["--drag"]),
    (["--strain", "0.1", "--omega", "1,-1"], ["--omega"]),
    (["--strain", "0.1", "--perturbation", "inf"], ["--perturbation"]),
]


@pytest.mark.parametrize("args,words", PRESTRAIN_OPTS, ids=[" ".join(a) or "no strain" for a, _ in PRESTRAIN_OPTS])
def test_bad_prestrain_option(args, words, tmp_path, capsys):
    data = _write(tmp_path, "per.data", PERIODIC)
    out = tmp_path / "strained"
    code = main(["prestrain", str(data), *args, "--out", str(out), "-q"])
    _check(capsys, code, words, [out])


# the strip under prestress (--protocol boundary) on a strip file
PRESTRESS_OPTS = [
    (["--prestress", "0.02,0.01"], ["strictly increasing"]),
    (["--prestress", "0.01,0.01"], ["strictly increasing"]),
    (["--prestress", "nan"], ["--prestress", "nan"]),
    (["--prestress", "0.01,inf"], ["--prestress", "inf"]),
    (["--prestress", "-0.01"], ["--prestress", "-0.01"]),
    (["--prestress", "0.01", "--minimiser", "simplex"], ["minimiser", "simplex"]),
]


@pytest.mark.parametrize("args,words", PRESTRESS_OPTS, ids=[" ".join(a) for a, _ in PRESTRESS_OPTS])
def test_bad_prestress_option(args, words, data_file, tmp_path, capsys):
    out = tmp_path / "loaded"
    code = main(["prestrain", str(data_file), "--protocol", "boundary", *args, "--out", str(out), "-q"])
    _check(capsys, code, words, [out])


def test_bad_prestress_of_a_periodic_cell(tmp_path, capsys):
    """A fully periodic data file under the boundary protocol: read as a strip, refused."""
    data = _write(tmp_path, "per.data", PERIODIC)
    out = tmp_path / "loaded"
    code = main(["prestrain", str(data), "--protocol", "boundary", "--prestress", "0.01", "--out", str(out), "-q"])
    _check(capsys, code, [], [out])


def test_bad_prestrain_of_a_strip(data_file, tmp_path, capsys):
    """A boundary-drive data file (free in y) under the affine-solvent protocol: not periodic."""
    out = tmp_path / "strained"
    code = main(["prestrain", str(data_file), "--strain", "0.1", "--out", str(out), "-q"])
    _check(capsys, code, ["periodic in every direction"], [out])


TRIANGULAR_OPTS = [
    (["--nx", "0"], ["nx"]),
    (["--nx", "2"], ["nx"]),
    (["--ny", "1"], ["ny"]),
    (["--nx", "-5"], ["nx"]),
    (["--nx", "ten"], ["nx"]),
    (["--nx", "1000000", "--ny", "1000000"], ["memory"]),
    (["--p", "0"], ["p"]),
    (["--p", "1.5"], ["p"]),
    (["--p", "nan"], ["p"]),
    (["--mu", "0"], ["mu"]),
    (["--mu", "-1"], ["mu"]),
    (["--mu", "nan"], ["mu"]),
    (["--mu", "inf"], ["mu"]),
    (["--kappa", "-1e-3"], ["kappa"]),
    (["--kappa", "nan"], ["kappa"]),
    (["--kappa", "inf"], ["kappa"]),
    (["--seed", "-1"], ["seed"]),
    (["--seed", "1.5"], ["seed"]),
    # issue 21, item 7: nothing to shear; numbers in the strict syntax
    (["--p", "1e-300"], ["--p", "no bond"]),
    (["--p", "1e-300", "--intact-boundary"], ["--p", "bottom and top"]),
    (["--p", "0.05", "--nx", "8", "--ny", "8"], ["--p", "bottom and top"]),
    (["--nx", "1_0"], ["nx"]),
    (["--ny", "\uff11\uff10"], ["ny"]),
    (["--seed", "\u0661"], ["seed"]),
    (["--p", "0.5_0"], ["p"]),
    (["--kappa", "1e-3_0"], ["kappa"]),
]


@pytest.mark.parametrize("args,words", TRIANGULAR_OPTS, ids=[" ".join(a) for a, _ in TRIANGULAR_OPTS])
def test_bad_triangular_option(args, words, tmp_path, capsys):
    out = tmp_path / "t.data"
    code = main(["generate", "triangular", *args, "--out", str(out)])
    _check(capsys, code, words, [out])


PEPTIDE_BASE = {"--size": "12", "--coverage": "0.5", "--xi": "10", "--mcs": "4"}
PEPTIDE_OPTS = [
    ({"--size": "100000"}, ["size"]),
    ({"--size": "0"}, ["size"]),
    ({"--size": "big"}, ["size"]),
    ({"--coverage": "1.5"}, ["coverage"]),
    ({"--coverage": "nan"}, ["coverage"]),
    ({"--coverage": "-0.1"}, ["coverage"]),
    ({"--xi": "nan"}, ["xi"]),
    ({"--xi": "-1"}, ["xi"]),
    ({"--xi": "inf"}, ["xi"]),
    ({"--mcs": "-1"}, ["mcs"]),
    ({"--mcs": "1e3"}, ["mcs"]),
    ({"--seed": "-1"}, ["seed"]),
    ({"--seed": "x"}, ["seed"]),
    ({"--psi-h": "nan"}, ["psi"]),
    ({"--psi-h": "0"}, ["psi"]),
    ({"--young": "0"}, ["young"]),
    ({"--young": "-1"}, ["young"]),
    ({"--young": "inf"}, ["young"]),
    ({"--snapshots": "9"}, ["snapshot"]),
    ({"--snapshots": "-1"}, ["snapshots"]),
    # the peptide mapping (issue 13)
    ({"--mapping": "beads"}, ["mapping"]),
    ({"--crosslink": "welded"}, ["crosslink", "contact"]),
    ({"--bundle": "decoupled"}, ["bundle", "contact"]),
    ({"--dangling": "trim"}, ["dangling", "contact"]),
    ({"--crosslink-bending": "0.1"}, ["crosslink-bending", "contact"]),
    ({"--mapping": "fibre", "--crosslink": "glued"}, ["crosslink"]),
    ({"--mapping": "fibre", "--crosslink": "elastic"}, ["crosslink-bending"]),
    ({"--mapping": "fibre", "--crosslink": "elastic", "--crosslink-bending": "-1"}, ["crosslink-bending"]),
    ({"--mapping": "fibre", "--crosslink": "elastic", "--crosslink-bending": "nan"}, ["crosslink-bending"]),
    ({"--mapping": "fibre", "--crosslink-bending": "0.1"}, ["crosslink-bending"]),
    ({"--mapping": "fibre", "--bundle": "solid"}, ["bundle"]),
    ({"--mapping": "fibre", "--dangling": "cut"}, ["dangling"]),
    ({"--size": "1_2"}, ["size"]),
    ({"--xi": "1_0"}, ["xi"]),
    ({"--coverage": "0.5_0"}, ["coverage"]),
    ({"--mcs": "\uff14"}, ["mcs"]),
]


@pytest.mark.parametrize(
    "opts,words", PEPTIDE_OPTS, ids=[" ".join(f"{k} {v}" for k, v in o.items()) for o, _ in PEPTIDE_OPTS]
)
def test_bad_peptide_option(opts, words, tmp_path, capsys):
    out = tmp_path / "p.data"
    argv = ["generate", "peptide"]
    for k, v in {**PEPTIDE_BASE, **opts}.items():
        argv += [k, v]
    code = main(argv + ["--out", str(out), "--no-progress"])
    _check(capsys, code, words, [out])


SCENE_FOR_ENSEMBLE = "[network]\nnx = 5\nny = 4\n[ensemble]\nseeds = 2\n"
ENSEMBLE_OPTS = [
    (["--workers", "0"], ["workers"]),
    (["--workers", "-2"], ["workers"]),
    (["--scheduler", "not a host:port"], ["scheduler"]),
    (["--scheduler", "tcp://"], ["scheduler"]),
    (["--scheduler", "tcp://localhost:99999"], ["scheduler"]),
    (["--scheduler", "ftp://x:1"], ["scheduler"]),
]


@pytest.mark.parametrize("args,words", ENSEMBLE_OPTS, ids=[" ".join(a) for a, _ in ENSEMBLE_OPTS])
def test_bad_ensemble_option(args, words, tmp_path, capsys):
    scene = _write(tmp_path, "e.toml", SCENE_FOR_ENSEMBLE)
    out = tmp_path / "ens"
    code = main(["ensemble", str(scene), "-o", str(out), *args, "-q"])
    _check(capsys, code, words, [out])


# ========================================================================================= scenes
SCENES = [
    ("[network]\nnx = nan\n", "network.nx"),
    ("[network]\nnx = 0\n", "network.nx"),
    ("[network]\nnx = 2\n", "network.nx"),
    ("[network]\nny = 1\n", "network.ny"),
    ("[network]\nnx = 1000000\nny = 1000000\n", "memory"),
    ("[network]\np = nan\n", "network.p"),
    ("[network]\np = 0.0\n", "network.p"),
    ("[network]\np = 1.2\n", "network.p"),
    ("[network]\nmu = 0.0\n", "network.mu"),
    ("[network]\nmu = -1.0\n", "network.mu"),
    ("[network]\nmu = inf\n", "network.mu"),
    ("[network]\nkappa = -1e-3\n", "network.kappa"),
    ("[network]\nkappa = nan\n", "network.kappa"),
    ("[network]\nkappa = inf\n", "network.kappa"),
    ("[network]\nseed = -1\n", "network.seed"),
    ("[network]\nseed = 1.5\n", "network.seed"),
    ("[network]\nboundary_tol = nan\n", "network.boundary_tol"),
    ("[network]\nboundary_tol = inf\n", "network.boundary_tol"),
    ("[network]\nsource = 'peptide'\nsize = 100000\n", "network.size"),
    ("[network]\nsource = 'peptide'\nsize = 0\n", "network.size"),
    ("[network]\nsource = 'peptide'\ncoverage = 1.5\n", "network.coverage"),
    ("[network]\nsource = 'peptide'\ncoverage = nan\n", "network.coverage"),
    ("[network]\nsource = 'peptide'\nxi = -1.0\n", "network.xi"),
    ("[network]\nsource = 'peptide'\nxi = nan\n", "network.xi"),
    ("[network]\nsource = 'peptide'\nmcs = -5\n", "network.mcs"),
    ("[network]\nsource = 'peptide'\npsi_h = 0.0\n", "network.psi_h"),
    ("[network]\nsource = 'peptide'\npsi_h = inf\n", "network.psi_h"),
    ("[network]\nsource = 'peptide'\nfibre_modulus = 0.0\n", "network.fibre_modulus"),
    ("[network]\nsource = 'peptide'\nfibre_modulus = nan\n", "network.fibre_modulus"),
    ("[network]\nlateral_ratio = nan\n", "network.lateral_ratio"),
    # the peptide mapping (issue 13): unknown values, and keys that mean nothing for the mapping
    ("[network]\nsource = 'peptide'\nmapping = 'beads'\n", "network.mapping"),
    ("[network]\nsource = 'peptide'\nmapping = 1\n", "network.mapping"),
    ("[network]\nmapping = 'fibre'\n", "network.mapping"),  # triangular source
    ("[network]\ncrosslink = 'welded'\n", "network.crosslink"),  # triangular source
    ("[network]\nsource = 'peptide'\ncrosslink = 'welded'\n", "network.crosslink"),  # contact
    ("[network]\nsource = 'peptide'\nbundle = 'decoupled'\n", "network.bundle"),  # contact
    ("[network]\nsource = 'peptide'\ndangling = 'trim'\n", "network.dangling"),  # contact
    ("[network]\nsource = 'peptide'\ncrosslink_bending = 0.1\n", "network.crosslink_bending"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink = 'glued'\n", "network.crosslink"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\nbundle = 'solid'\n", "network.bundle"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\ndangling = 'cut'\n", "network.dangling"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\nlateral_ratio = 0.5\n", "network.lateral_ratio"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\nprune = true\n", "network.prune"),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink = 'elastic'\n", "network.crosslink_bending"),
    (
        "[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink = 'elastic'\ncrosslink_bending = -1.0\n",
        "network.crosslink_bending",
    ),
    (
        "[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink = 'elastic'\ncrosslink_bending = nan\n",
        "network.crosslink_bending",
    ),
    (
        "[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink = 'welded'\ncrosslink_bending = 0.1\n",
        "network.crosslink_bending",
    ),
    ("[network]\nsource = 'peptide'\nmapping = 'fibre'\ncrosslink_bending = 0.1\n", "network.crosslink_bending"),
    ("[network]\nlateral_ratio = -1.0\n", "network.lateral_ratio"),
    ("[network]\nsource = 'file'\n", "network.path"),
    ("[network]\nsource = 'file'\npath = 'missing.data'\n", "missing.data"),
    ("[network]\nsource = 'lattice'\n", "network.source"),
    ("[network]\ntop = [1, 2]\n", "network"),
    ("[network]\ntop = [1, -2]\nbottom = [3]\n", "network.top"),
    ("[network]\nsizes = 3\n", "network.sizes"),
    ("[network]\nnx = 'ten'\n", "network.nx"),
    ("[network]\nprune = 1\n", "network.prune"),
    ("[physic]\ndrag = 1\n", "physic"),
    ("[physics]\ndrag = -1.0\n", "physics.drag"),
    ("[physics]\ndrag = 0.0\n", "physics.drag"),
    ("[physics]\ndrag = nan\n", "physics.drag"),
    ("[physics]\ndrag = inf\n", "physics.drag"),
    ("[physics]\nbending_scale = -1.0\n", "physics.bending_scale"),
    ("[physics]\nbending_scale = nan\n", "physics.bending_scale"),
    ("[physics]\nbending_scale = inf\n", "physics.bending_scale"),
    ("[drive]\nf0 = nan\n", "drive.f0"),
    ("[drive]\nf0 = 0.0\n", "drive.f0"),
    ("[frequencies]\nomega = [1.0, -1.0]\n", "frequencies.omega"),
    ("[frequencies]\nomega = [1.0, nan]\n", "frequencies.omega"),
    ("[frequencies]\nomega = [inf]\n", "frequencies.omega"),
    ("[frequencies]\nomega = [0.0]\n", "frequencies.omega"),
    ("[frequencies]\nomega = ['1']\n", "frequencies.omega"),
    ("[frequencies]\nmin = nan\n", "frequencies.min"),
    ("[frequencies]\nmax = inf\n", "frequencies.m"),
    ("[frequencies]\nmin = 10.0\nmax = 1.0\n", "frequencies.min"),
    ("[frequencies]\nmin = -1.0\n", "frequencies.min"),
    ("[frequencies]\nn = 0\n", "frequencies.n"),
    ("[frequencies]\nn = -4\n", "frequencies.n"),
    ("[frequencies]\nn = 1000000000000\n", "frequencies.n"),
    ("[solver]\nname = 'fastest'\n", "solver.name"),
    ("[solver]\nrtol = 0.0\n", "solver.rtol"),
    ("[solver]\nrtol = 1.0\n", "solver.rtol"),
    ("[solver]\nrtol = nan\n", "solver.rtol"),
    ("[solver]\nrtol = -1e-6\n", "solver.rtol"),
    ("[solver]\nfloppy_tol = -1e-10\n", "solver.floppy_tol"),
    ("[solver]\nfloppy_tol = 1.0\n", "solver.floppy_tol"),
    ("[solver]\nfloppy_tol = nan\n", "solver.floppy_tol"),
    ("[solver]\nslowest_modes = -1\n", "solver.slowest_modes"),
    ("[solver]\nslowest_modes = 100000000000\n", "solver.slowest_modes"),
    ("[outputs]\nfigures = ['nope']\n", "outputs.figures"),
    ("[outputs]\nfigures = 'moduli'\n", "outputs.figures"),
    ("[outputs]\nrelaxation_bins = 0\n", "outputs.relaxation_bins"),
    ("[outputs]\nrelaxation_bins = 100000000000\n", "outputs.relaxation_bins"),
    ("[outputs]\nnetwork_omega = nan\n", "outputs.network_omega"),
    ("[outputs]\nnetwork_omega = inf\n", "outputs.network_omega"),
    ("[units]\nviscosity = 0.0\n", "units.viscosity"),
    ("[units]\nviscosity = -1e-3\n", "units.viscosity"),
    ("[units]\nviscosity = nan\n", "units.viscosity"),
    ("[units]\nyoung_modulus = 0.0\n", "units.young_modulus"),
    ("[units]\nyoung_modulus = -1e9\n", "units.young_modulus"),
    ("[units]\nyoung_modulus = inf\n", "units.young_modulus"),
    ("[units]\nbead_radius = 0.0\n", "units.bead_radius"),
    ("[units]\nbead_radius = -1e-8\n", "units.bead_radius"),
    ("[units]\nbead_radius = nan\n", "units.bead_radius"),
    ("[ensemble]\nseeds = 0\n", "ensemble.seeds"),
    ("[ensemble]\nseeds = -3\n", "ensemble.seeds"),
    ("[ensemble]\nseeds = [1, -2]\n", "ensemble.seeds"),
    ("[ensemble]\nseeds = [1, 1]\n", "ensemble.seeds"),
    ("[ensemble]\nseeds = 1000000000000\n", "ensemble.seeds"),
    ("[ensemble]\nseeds = 2.5\n", "ensemble.seeds"),
    ("[ensemble]\nxi = [1.0]\n", "ensemble.xi"),
    ("[network]\nsource = 'peptide'\n[ensemble]\nxi = [nan]\n", "ensemble.xi"),
    ("[network]\nsource = 'peptide'\n[ensemble]\nmcs = [-1]\n", "ensemble.mcs"),
    ("[ensemble]\ntau_min = nan\n", "ensemble.tau_min"),
    ("[ensemble]\ntau_max = inf\n", "ensemble.tau_m"),
    ("[ensemble]\ntau_min = 10.0\ntau_max = 1.0\n", "ensemble.tau_min"),
    ("[ensemble]\nbins = 0\n", "ensemble.bins"),
    ("[ensemble]\nbins = 100000000000\n", "ensemble.bins"),
    ("[network\n", "TOML"),
    ("network = 3\n", "network"),
    ("[network]\nnx = 1\nnx = 2\n", "TOML"),
    ("x = " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    ("[network]\nnx = " + "[" * 50 + "]" * 50 + "\n", "network.nx"),
    ("[network]\nsource = 'file'\npath = 'x.data'\n[network.inner]\na = 1\n", "network.inner"),
    # the affine-solvent protocol (issue 11)
    ("[drive]\nprotocol = 'lees-edwards'\n", "field 'drive.protocol': must be 'boundary' or 'affine-solvent'"),
    ("[drive]\nprotocol = 1\n", "field 'drive.protocol': must be a string"),
    ("[physics]\nsolvent_viscosity = 0.1\n", "field 'physics.solvent_viscosity': is only defined under"),  # boundary
    (
        "[physics]\nsolvent_viscosity = -1.0\n[drive]\nprotocol = 'affine-solvent'\n",
        "field 'physics.solvent_viscosity': must be >= 0",
    ),
    (
        "[physics]\nsolvent_viscosity = nan\n[drive]\nprotocol = 'affine-solvent'\n",
        "field 'physics.solvent_viscosity': must be finite",
    ),
    (
        "[physics]\nsolvent_viscosity = inf\n[drive]\nprotocol = 'affine-solvent'\n",
        "field 'physics.solvent_viscosity': must be finite",
    ),
    ("[drive]\nprotocol = 'affine-solvent'\nf0 = 1.0\n", "drive.f0"),
    ("[drive]\nprotocol = 'affine-solvent'\nbalance = false\n", "drive.balance"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\ntop = [1]\nbottom = [2]\n", "network.top"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nboundary_tol = 0.1\n", "network.boundary_tol"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nintact_boundary = true\n", "network.intact_boundary"),
    ("[drive]\nprotocol = 'affine-solvent'\n[outputs]\nper_node = true\n", "outputs.per_node"),
    ("[drive]\nprotocol = 'affine-solvent'\n[outputs]\nfigures = ['network']\n", "outputs.figures"),
    ("[drive]\nprotocol = 'affine-solvent'\n[physics]\nhydrodynamics = 'rpy'\n", "physics.hydrodynamics"),
    ("[drive]\nprotocol = 'affine-solvent'\n[solver]\nname = 'pencil'\n", "solver.name"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nsource = 'peptide'\n", "network.source"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nsource = 'fcc'\n", "network.source"),
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nny = 9\n", "network.ny"),  # a periodic lattice: even rows
    ("[drive]\nprotocol = 'affine-solvent'\n[network]\nrigid = true\n", "network.rigid"),
    # issue 21, item 7: an empty list is not the default sweep; a list and a sweep are not both
    ("[frequencies]\nomega = []\n", "frequencies.omega"),
    ("[frequencies]\nomega = [1.0]\nn = 5\n", "frequencies.omega"),
    ("[frequencies]\nomega = [1.0]\nmin = 1e-3\n", "frequencies.omega"),
    ("[frequencies]\nomega = [1.0]\nmax = 10.0\n", "frequencies.omega"),
    ("[frequencies]\nn = 5\nomega = [1.0, 2.0]\n", "frequencies.omega"),
    # a generated lattice with nothing to shear
    ("[network]\nsource = 'triangular'\nnx = 5\nny = 4\np = 1e-300\n", "network.p"),
    ("[network]\nsource = 'triangular'\nnx = 8\nny = 8\np = 0.05\nintact_boundary = false\n", "network.p"),
    ("[network]\nsource = 'fcc'\nnx = 3\nny = 3\nnz = 3\np = 1e-300\n", "network.p"),
]


@pytest.mark.parametrize("text,field", SCENES, ids=[t.replace("\n", " ")[:60] for t, _ in SCENES])
def test_bad_scene(text, field, tmp_path, capsys):
    scene = _write(tmp_path, "bad.toml", text)
    out = tmp_path / "out"
    code = main(["run", str(scene), "-o", str(out), "-q"])
    _check(capsys, code, ["bad.toml", field], [out])


SCENE_BYTES = [
    ("latin-1", "[network]\nsource = 'triangular' # caf\xe9\n".encode("latin-1"), "UTF-8"),
    ("utf-16", "[network]\nnx = 5\n".encode("utf-16"), "UTF-8"),
    ("binary", bytes(range(256)), "UTF-8"),
    ("nul", b"[network]\nnx = 5\x00\n", "TOML"),
]


@pytest.mark.parametrize("case", SCENE_BYTES, ids=[c[0] for c in SCENE_BYTES])
def test_bad_scene_bytes(case, tmp_path, capsys):
    _, data, word = case
    scene = _write(tmp_path, "bad.toml", data)
    out = tmp_path / "out"
    code = main(["run", str(scene), "-o", str(out), "-q"])
    _check(capsys, code, ["bad.toml", word], [out])


@pytest.mark.parametrize(
    "text,field",
    [
        ("[ensemble]\nseeds = 2\n", "network.seed"),  # fine
    ][:0]
    + [
        ("[network]\nnx = 5\nny = 4\n[ensemble]\nseeds = [1, -7]\n", "ensemble.seeds"),
        ("[network]\nnx = 5\nny = 4\n[ensemble]\nbins = -1\n", "ensemble.bins"),
        (
            "[network]\nnx = 5\nny = 4\n[drive]\nprotocol = 'affine-solvent'\n[ensemble]\nseeds = 2\n",
            "ensembles support only the boundary protocol",
        ),
    ],
)
def test_bad_ensemble_scene(text, field, tmp_path, capsys):
    scene = _write(tmp_path, "bad.toml", text)
    out = tmp_path / "ens"
    code = main(["ensemble", str(scene), "-o", str(out), "--serial", "-q"])
    _check(capsys, code, ["bad.toml", field], [out])


# ================================================================================ Hessian files
def _H():
    return assemble_hessian(NET).tocsr()


def _asym(H):
    H = H.tolil()
    H[0, 1] = H[0, 1] + 0.5 * abs(H).max()
    return H.tocsr()


def _with(H, value):
    H = H.tolil()
    H[2, 2] = value
    H = H.tocsr()
    return H


def _dense3(H):
    n = H.shape[0] // 2
    D = np.zeros((n, 3, n, 3))
    D[:, :2, :, :2] = H.toarray().reshape(n, 2, n, 2)
    return D.reshape(3 * n, 3 * n)


def _npz(H):
    def make(path):
        sp.save_npz(path, sp.csr_matrix(H))

    return make


def _binary(D):
    return lambda path: np.asarray(D, float).tofile(path)


def _text(D, opener=open):
    def make(path):
        with opener(path, "wt") as fh:
            for row in np.asarray(D).reshape(-1, 3):
                fh.write(" ".join(f"{v:.8f}" for v in row) + "\n")

    return make


def _shifted(H, frac):
    return (H + frac * H.diagonal().max() * sp.identity(H.shape[0])).tocsr()


def _negative_mode(H):
    """H with its stiffest mode turned negative: every diagonal entry stays positive."""
    A = H.toarray()
    lam, V = np.linalg.eigh(A)
    v = V[:, -1]
    return sp.csr_matrix(A - (lam[-1] + 0.1 * lam[-1]) * np.outer(v, v))


def _coupled(D, i, j):
    """A 3N matrix with a symmetric in-plane / z entry at (i, j): one of i, j is a z index."""
    D = np.array(D)
    D[i, j] = D[j, i] = 0.1 * np.abs(D).max()
    return D


def _text_edit(D, word):
    """A text dynamical matrix whose last value is ``word`` (past the 512 bytes of detection)."""

    def make(path):
        rows = [" ".join(f"{v:.8f}" for v in row) for row in np.asarray(D).reshape(-1, 3)]
        rows[-1] = " ".join(rows[-1].split()[:2] + [word])
        Path(path).write_text("\n".join(rows) + "\n", encoding="utf-8")

    return make


def _raw(data: bytes):
    return lambda path: Path(path).write_bytes(data)


HESSIANS = [
    ("npz asymmetric", "H.npz", lambda: _npz(_asym(_H())), ["symmetric"]),
    ("npz nan", "H.npz", lambda: _npz(_with(_H(), np.nan)), ["finite"]),
    ("npz inf", "H.npz", lambda: _npz(_with(_H(), np.inf)), ["finite"]),
    ("npz wrong shape", "H.npz", lambda: _npz(sp.eye(10)), ["10 x 10"]),
    ("npz not square", "H.npz", lambda: _npz(sp.random(24, 12, 0.1)), ["24 x 12"]),
    ("npz corrupt", "H.npz", lambda: _raw(b"PK\x03\x04not a zip at all"), ["npz"]),
    ("npz empty", "H.npz", lambda: _raw(b""), ["npz"]),
    ("npz complex", "H.npz", lambda: _npz(_H() * (1 + 1j)), ["real"]),
    ("binary asymmetric", "H.bin", lambda: _binary(_dense3(_asym(_H()))), ["symmetric"]),
    ("binary nan", "H.bin", lambda: _binary(_dense3(_with(_H(), np.nan))), ["finite"]),
    ("binary inf", "H.bin", lambda: _binary(_dense3(_with(_H(), -np.inf))), ["finite"]),
    ("binary truncated", "H.bin", lambda: _binary(_dense3(_H()).ravel()[:-9]), ["truncated"]),
    ("binary odd bytes", "H.bin", lambda: _raw(b"\x01" * 13), ["bytes"]),
    ("binary other size", "H.bin", lambda: _binary(np.zeros((33, 33))), ["11 atoms"]),
    ("text asymmetric", "H.txt", lambda: _text(_dense3(_asym(_H()))), ["symmetric"]),
    ("text nan", "H.txt", lambda: _text(_dense3(_with(_H(), np.nan))), ["finite"]),
    ("text inf", "H.txt", lambda: _text(_dense3(_with(_H(), np.inf))), ["finite"]),
    ("text truncated", "H.txt", lambda: _text(_dense3(_H())[:-1]), ["truncated"]),
    ("text words", "H.txt", lambda: _raw(b"1.0 2.0 x\n" * 3), ["H.txt"]),
    ("empty", "H.txt", lambda: _raw(b""), ["empty"]),
    ("gzip asymmetric", "H.gz", lambda: _text(_dense3(_asym(_H())), gzip.open), ["symmetric"]),
    ("gzip nan", "H.gz", lambda: _text(_dense3(_with(_H(), np.nan)), gzip.open), ["finite"]),
    ("gzip corrupt", "H.gz", lambda: _raw(b"\x1f\x8b\x08\x00" + b"junk" * 20), ["H.gz"]),
    ("gzip truncated", "H.gz", lambda: _raw(gzip.compress(b"1.0 2.0 3.0\n" * 500)[:40]), ["H.gz"]),
    ("gzip of binary", "H.gz", lambda: _raw(gzip.compress(bytes(range(256)) * 4)), ["H.gz"]),
    ("directory", "Hdir", lambda: lambda path: Path(path).mkdir(), ["Hdir"]),
    # issue 21, item 7: not the Hessian of a stable network; z coupling that a 2D read would lose
    ("npz zeros", "H.npz", lambda: _npz(sp.csr_matrix(_H().shape)), ["no positive stiffness"]),
    ("npz -H", "H.npz", lambda: _npz(-_H()), ["stable network"]),
    ("npz shifted below zero", "H.npz", lambda: _npz(_shifted(_H(), -0.01)), ["stable network"]),
    ("npz one negative mode", "H.npz", lambda: _npz(_negative_mode(_H())), ["stable network"]),
    ("binary zeros", "H.bin", lambda: _binary(np.zeros((36, 36))), ["no positive stiffness"]),
    ("binary -H", "H.bin", lambda: _binary(_dense3(-_H())), ["stable network"]),
    ("binary one negative mode", "H.bin", lambda: _binary(_dense3(_negative_mode(_H()))), ["stable network"]),
    ("text -H", "H.txt", lambda: _text(_dense3(-_H())), ["stable network"]),
    ("binary x-z coupling", "H.bin", lambda: _binary(_coupled(_dense3(_H()), 0, 2)), ["couples", "z"]),
    ("binary y-z coupling", "H.bin", lambda: _binary(_coupled(_dense3(_H()), 4, 5)), ["couples"]),
    ("binary z-x coupling", "H.bin", lambda: _binary(_coupled(_dense3(_H()), 8, 9)), ["couples"]),
    ("text x-z coupling", "H.txt", lambda: _text(_coupled(_dense3(_H()), 0, 2)), ["couples"]),
    ("gzip x-z coupling", "H.gz", lambda: _text(_coupled(_dense3(_H()), 3, 5), gzip.open), ["couples"]),
    ("text digit separator", "H.txt", lambda: _text_edit(_dense3(_H()), "0.0000_000"), ["0.0000_000"]),
    ("text fullwidth digit", "H.txt", lambda: _text_edit(_dense3(_H()), "\uff10.00000000"), ["H.txt"]),
    ("text hex", "H.txt", lambda: _text_edit(_dense3(_H()), "0x0"), ["0x0"]),
]


@pytest.mark.parametrize("case", HESSIANS, ids=[c[0] for c in HESSIANS])
def test_bad_hessian_file(case, data_file, tmp_path, capsys):
    _, name, maker, words = case
    path = tmp_path / name
    maker()(path)
    out = tmp_path / "s.csv"
    code = main(["spectra", str(data_file), "--omega", "1", "--hessian", str(path), "--out", str(out), "-q"])
    _check(capsys, code, [name, *words], [out])


def test_good_hessian_files_are_accepted(data_file, tmp_path):
    """The round-off asymmetry of a finite-difference matrix is within the tolerance."""
    H = _H()
    noise = sp.random(*H.shape, density=0.2, random_state=1) * 1e-12 * abs(H).max()
    out = tmp_path / "s.csv"
    for name, maker in (("ok.npz", _npz(H + noise)), ("ok.bin", _binary(_dense3(H))), ("ok.txt", _text(_dense3(H)))):
        maker(tmp_path / name)
        assert (
            main(
                ["spectra", str(data_file), "--omega", "1", "--hessian", str(tmp_path / name), "--out", str(out), "-q"]
            )
            == 0
        )


# ===================================================================== missing optional extras
MISSING = [  # (module made unimportable, argv, extra named)
    ("dask", ["ensemble", "{scene}", "-o", "{out}", "-q"], "nonaffine[dask]"),
    ("distributed", ["ensemble", "{scene}", "-o", "{out}", "-q"], "nonaffine[dask]"),
    ("lammps", ["relax", "{data}", "--out", "{out}"], "nonaffine[lammps]"),
    ("lammps", ["hessian", "{data}", "--source", "lammps", "--out", "{out}"], "nonaffine[lammps]"),
    ("ase", ["hessian", "{data}", "--source", "ase", "--out", "{out}"], "nonaffine[ase]"),
    ("phonopy", ["hessian", "{data}", "--source", "phonopy", "--out", "{out}"], "nonaffine[phonopy]"),
]


@pytest.mark.parametrize("module,argv,extra", MISSING, ids=[f"{m} {a[0]}" for m, a, _ in MISSING])
def test_missing_extra_names_it(module, argv, extra, tmp_path):
    scene = _write(tmp_path, "e.toml", SCENE_FOR_ENSEMBLE)
    data = _write(tmp_path, "net.data", GOOD)
    out = tmp_path / "out.x"
    argv = [a.format(scene=scene, data=data, out=out) for a in argv]
    code = "import sys; sys.modules[%r] = None\nfrom nonaffine.cli import main\nsys.exit(main(%r))" % (module, argv)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("nonaffine: error:"), proc.stderr
    assert f"pip install '{extra}'" in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "module,test",
    [("lammps", "tests/test_lammps_session.py"), ("distributed", "tests/test_ensemble.py::test_existing_scheduler")],
)
def test_tests_of_a_missing_extra_are_skipped_with_the_reason(module, test):
    root = Path(__file__).resolve().parents[1]
    code = (
        "import sys; sys.modules[%r] = None\nimport pytest\n"
        "sys.exit(pytest.main(['-q', '-rs', '-p', 'no:cacheprovider', %r]))" % (module, test)
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=root)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "skipped" in proc.stdout and "passed" not in proc.stdout, proc.stdout
    assert f"{module} is not installed (pip install 'nonaffine[" in proc.stdout, proc.stdout


def test_install_numba_is_core_and_every_named_extra_exists():
    """`pip install -e .` alone runs the main job (numba grows the peptide gel); dask, LAMMPS, ASE and
    phonopy stay extras, and every extra an error message names is one pyproject.toml defines."""
    import tomllib

    from nonaffine.errors import EXTRAS

    meta = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    core = {d.split(">")[0].split("[")[0].split("=")[0].strip() for d in meta["dependencies"]}
    assert "numba" in core
    assert not core & {"dask", "lammps", "ase", "phonopy", "mpich"}
    extras = meta["optional-dependencies"]
    for extra in set(EXTRAS.values()) | {"interop"}:
        assert extra in extras, extra
    assert any(d.startswith("lammps") for d in extras["lammps"])
    assert any(d.startswith("dask") for d in extras["dask"])


def test_default_scene_passes_its_own_validation():
    from nonaffine.pipeline.scene import load_scene

    scene = load_scene()
    assert scene.network.source == "peptide"
