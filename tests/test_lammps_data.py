"""LAMMPS data files: reader, writer, coefficients (nonaffine.interop.io.lammps_data)."""

import gzip
import io
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nonaffine.errors import DataFileError, InputError
from nonaffine.interop.io.lammps_data import (
    Coefficients,
    format_coefficients,
    format_lammps_data,
    parse_coeff_options,
    read_coefficients,
    read_lammps_data,
    write_lammps_data,
)
from nonaffine.model.network import Network

DATA = Path(__file__).parent / "data" / "lammps"


# ------------------------------------------------------------------------------------------------
# networks


def triangular(nx: int, ny: int, *, seed: int | None = None, ids=None, box_lo=(0.0, 0.0)) -> Network:
    """A triangular patch periodic in x; with ``seed``: jittered, disordered k, l0, c, masses."""
    node = lambda i, j: j * nx + i % nx  # noqa: E731
    r = np.array([(i + 0.5 * (j % 2), j * np.sqrt(3) / 2) for j in range(ny) for i in range(nx)])
    i_b, j_b, i_t, j_t, k_t = [], [], [], [], []
    for j in range(ny):
        for i in range(nx):
            i_b.append(node(i, j)), j_b.append(node(i + 1, j))
            i_t.append(node(i - 1, j)), j_t.append(node(i, j)), k_t.append(node(i + 1, j))
            if j + 1 < ny:
                i_b.append(node(i, j)), j_b.append(node(i + (j % 2), j + 1))
    nb, nt, n = len(i_b), len(i_t), len(r)
    k_b, l0_b, c_t, mass = np.ones(nb), np.ones(nb), np.full(nt, 0.01), None
    if seed is not None:
        rng = np.random.default_rng(seed)
        r = r + 0.05 * rng.standard_normal(r.shape)
        r[:, 1] -= r[:, 1].min()
        k_b = rng.uniform(0.5, 2.0, nb)
        l0_b = np.linalg.norm(r[j_b] - r[i_b] - nx * np.round((r[j_b] - r[i_b]) / nx) * [1, 0], axis=1)
        l0_b *= 1 + 0.1 * rng.standard_normal(nb)
        c_t = rng.uniform(1e-3, 1e-2, nt)
        mass = rng.choice([1.0, 2.5], n)
    lo = np.array([box_lo[0], r[:, 1].min() - 0.5 + box_lo[1]])
    hi = np.array([box_lo[0] + nx, r[:, 1].max() + 0.5 + box_lo[1]])
    net = Network(
        r + [box_lo[0], box_lo[1]],
        float(nx),
        i_b,
        j_b,
        k_b,
        l0_b,
        i_t,
        j_t,
        k_t,
        c_t,
        [],
        [],
        atom_id_n=ids,
        mass_n=mass,
        box_lo=lo,
        box_hi=hi,
    )
    return net.with_boundary()


def roundtrip(net: Network, **kw) -> Network:
    return read_lammps_data(io.StringIO(format_lammps_data(net, **kw)))


NETWORKS = {
    "regular": lambda: triangular(4, 4),
    "disordered": lambda: triangular(6, 5, seed=1),
    "sparse_ids": lambda: triangular(5, 4, seed=2, ids=7 + 5 * np.arange(20) + np.arange(20) ** 2),
    "shifted_box": lambda: triangular(4, 6, seed=3, box_lo=(-2.0, 1.0)),
    "pruned": lambda: triangular(6, 6, seed=4).subnetwork(np.r_[0:10, 12:36]).with_boundary(),
}


# ------------------------------------------------------------------------------------------------
# round trip


@pytest.mark.parametrize("name", NETWORKS)
def test_roundtrip_is_exact(name, tmp_path):
    net = NETWORKS[name]()
    assert net.top_n.size and net.bottom_n.size
    assert roundtrip(net) == net
    write_lammps_data(net, tmp_path / "n.data")
    back = read_lammps_data(tmp_path / "n.data")
    assert back == net
    assert back.meta["source"] == str(tmp_path / "n.data")
    assert back.meta["atom_style"] == "angle"


@pytest.mark.parametrize("style", ["angle", "molecular"])
def test_roundtrip_atom_styles(style):
    net = NETWORKS["disordered"]()
    assert roundtrip(net, atom_style=style) == net


def test_roundtrip_bond_style_without_triplets():
    net = NETWORKS["disordered"]()
    net = replace(net, i_t=[], j_t=[], k_t=[], c_t=[])
    back = roundtrip(net, atom_style="bond")
    assert back == net and back.n_triplets == 0


def test_roundtrip_detects_a_change():
    """The round-trip comparison is not vacuous: a changed network compares unequal."""
    net = NETWORKS["disordered"]()
    text = format_lammps_data(net)
    changed = replace(net, l0_b=net.l0_b * (1 + 1e-15 * np.arange(net.n_bonds)))
    assert read_lammps_data(io.StringIO(text)) != changed


def test_gzip_path(tmp_path):
    net = NETWORKS["sparse_ids"]()
    with gzip.open(tmp_path / "n.data.gz", "wt") as f:
        f.write(format_lammps_data(net))
    assert read_lammps_data(tmp_path / "n.data.gz") == net


def test_boundary_tol_is_passed_on():
    net = triangular(4, 4)
    tight = read_lammps_data(io.StringIO(format_lammps_data(net)), boundary_tol=1e-6)
    loose = read_lammps_data(io.StringIO(format_lammps_data(net)), boundary_tol=1.0)
    assert tight.top_n.size == 4 and loose.top_n.size == 8


# ------------------------------------------------------------------------------------------------
# the mapping and formats other programs write

HANDWRITTEN = """\
# a network written by hand, atoms out of order   (this first line is the title)

      5 atoms   # counts may carry comments
      4 bonds
      3 angles
      0 dihedrals
      0 impropers
      2 atom types
      2 bond types
      1 angle types
      0 dihedral types

     10.0 20.0 xlo xhi
     -1.0 3.0 ylo yhi
     -0.5 0.5 zlo zhi
     0.0 0.0 0.0 xy xz yz

Masses

2 3.0   # top and bottom
1 1.5

Bond Coeffs # harmonic

2 2.0 1.5
1 0.5 1.0

Angle Coeffs{angle_comment}

{angle_lines}

Atoms # {style}

{atoms}

Velocities

1 0 0 0
2 0 0 0
7 0 0 0
5 0 0 0
4 0 0 0

Bonds

1 1 1 2
2 2 2 7
3 1 7 4
4 2 4 5

Angles

1 1 1 2 7
2 1 2 7 4
3 1 7 4 5
"""

ATOMS = {  # id, type, x, y: atom 1 at the bottom, 5 at the top, 7 a non-contiguous ID
    1: (2, 19.5, 0.0),
    2: (1, 10.25, 0.5),
    7: (1, 11.0, 1.0),
    4: (1, 11.5, 1.5),
    5: (2, 12.0, 2.0),
}


def handwritten(
    style="angle", image=False, angle_comment=" # cosine", angle_lines="1 0.25", order=(4, 1, 7, 5, 2)
) -> str:
    rows = []
    for i in order:
        t, x, y = ATOMS[i]
        cols = {
            "atomic": f"{i} {t} {x} {y} 0.0",
            "charge": f"{i} {t} 0.0 {x} {y} 0.0",
            "full": f"{i} 1 {t} -0.5 {x} {y} 0.0",
        }.get(style, f"{i}\t1  {t} {x} {y} 0.0")
        rows.append(cols + (" 0 0 0" if image else ""))
    return HANDWRITTEN.format(style=style, atoms="\n".join(rows), angle_comment=angle_comment, angle_lines=angle_lines)


def test_handwritten_mapping():
    net = read_lammps_data(io.StringIO(handwritten()))
    np.testing.assert_array_equal(net.atom_id_n, [1, 2, 4, 5, 7])
    np.testing.assert_array_equal(net.r_nc, [[19.5, 0.0], [10.25, 0.5], [11.5, 1.5], [12.0, 2.0], [11.0, 1.0]])
    np.testing.assert_array_equal(net.mass_n, [3.0, 1.5, 1.5, 3.0, 1.5])
    assert net.box_x == 10.0
    np.testing.assert_array_equal(net.box_lo, [10.0, -1.0])
    np.testing.assert_array_equal(net.box_hi, [20.0, 3.0])
    # bonds 1-2, 2-7, 7-4, 4-5 as node indices, k = 2 K, l0 = r0
    np.testing.assert_array_equal(net.i_b, [0, 1, 4, 2])
    np.testing.assert_array_equal(net.j_b, [1, 4, 2, 3])
    np.testing.assert_array_equal(net.k_b, [1.0, 4.0, 1.0, 4.0])
    np.testing.assert_array_equal(net.l0_b, [1.0, 1.5, 1.0, 1.5])
    # angles: the centre is the second atom; cosine: c = K
    np.testing.assert_array_equal(net.j_t, [1, 4, 2])
    np.testing.assert_array_equal(net.i_t, [0, 1, 4])
    np.testing.assert_array_equal(net.k_t, [4, 2, 3])
    np.testing.assert_array_equal(net.c_t, [0.25] * 3)
    np.testing.assert_array_equal(net.top_n, [3])
    np.testing.assert_array_equal(net.bottom_n, [0])
    # the bond 1-2 crosses the periodic boundary in x: minimum image
    np.testing.assert_allclose(net.bond_lengths()[0], np.hypot(0.75, 0.5))
    assert net.meta["title"].startswith("# a network written by hand")


@pytest.mark.parametrize("style", ["angle", "molecular", "bond", "full", None])
@pytest.mark.parametrize("image", [False, True])
def test_atom_styles_and_image_flags(style, image):
    text = handwritten(style or "angle", image)
    if style is None:  # no style comment: inferred from the number of columns
        text = text.replace("Atoms # angle", "Atoms")
    if style == "bond":
        text = text.replace("3 angles", "0 angles").split("Angles\n")[0]
    net = read_lammps_data(io.StringIO(text))
    np.testing.assert_array_equal(net.atom_id_n, [1, 2, 4, 5, 7])
    np.testing.assert_array_equal(net.r_nc[:, 0], [19.5, 10.25, 11.5, 12.0, 11.0])
    assert net.n_triplets == (0 if style == "bond" else 3)
    assert net.meta["atom_style"] == (style or "molecular")


@pytest.mark.parametrize("style", ["atomic", "charge"])
def test_atomic_styles_without_bonds(style):
    text = handwritten(style).replace("4 bonds", "0 bonds").replace("3 angles", "0 angles")
    text = text.split("Bonds\n")[0]
    with pytest.raises(DataFileError, match="no bonds"):  # nothing to compute by default
        read_lammps_data(io.StringIO(text))
    net = read_lammps_data(io.StringIO(text), allow_no_bonds=True)
    assert net.n_bonds == 0 and net.n_nodes == 5
    np.testing.assert_array_equal(net.r_nc[:, 1], [0.0, 0.5, 1.5, 2.0, 1.0])


def test_atom_style_argument_overrides_comment():
    text = handwritten("full").replace("Atoms # full", "Atoms # angle")
    with pytest.raises(DataFileError, match="has 7 values"):
        read_lammps_data(io.StringIO(text))
    assert read_lammps_data(io.StringIO(text), atom_style="full").n_nodes == 5


def test_angle_harmonic_maps_to_twice_k():
    net = read_lammps_data(io.StringIO(handwritten(angle_comment=" # harmonic", angle_lines="1 0.25 180.0")))
    np.testing.assert_array_equal(net.c_t, [0.5] * 3)
    assert net.meta["angle_style"] == "harmonic"


def test_angle_harmonic_must_be_straight():
    text = handwritten(angle_comment=" # harmonic", angle_lines="1 0.25 120.0")
    with pytest.raises(DataFileError, match="theta0 = 120"):
        read_lammps_data(io.StringIO(text))


def test_no_style_comment_means_harmonic_bonds_and_cosine_angles():
    text = handwritten(angle_comment="").replace("Bond Coeffs # harmonic", "Bond Coeffs")
    net = read_lammps_data(io.StringIO(text))
    np.testing.assert_array_equal(net.c_t, [0.25] * 3)
    np.testing.assert_array_equal(net.k_b, [1.0, 4.0, 1.0, 4.0])
    with pytest.raises(DataFileError, match="expected 2") as e:  # a harmonic line without comment
        read_lammps_data(io.StringIO(handwritten(angle_comment="", angle_lines="1 0.25 180")))
    assert e.value.line == text.splitlines().index("1 0.25") + 1


def test_line_endings_pair_coeffs_and_title():
    text = handwritten().replace(
        "Velocities", "PairIJ Coeffs # lj/cut\n\n1 1 1.0 1.0\n1 2 1.0 1.0\n2 2 1.0 1.0\n\nVelocities"
    )
    want = read_lammps_data(io.StringIO(text))
    assert want.n_bonds == 4
    assert read_lammps_data(io.StringIO(text.replace("\n", "\r\n"))) == want
    assert read_lammps_data(io.BytesIO(text.encode())) == want
    # the first line is always the title, even when it looks like a section keyword
    titled = "Atoms\n" + text.split("\n", 1)[1]
    assert read_lammps_data(io.StringIO(titled)) == want
    assert read_lammps_data(io.StringIO(titled)).meta["title"] == "Atoms"


def test_zero_dihedrals_and_their_coeffs_are_skipped():
    text = handwritten().replace("0 dihedral types", "1 dihedral types")
    text = text.replace("Velocities", "Dihedral Coeffs # harmonic\n\n1 1.0 1 2\n\nVelocities")
    assert read_lammps_data(io.StringIO(text)) == read_lammps_data(io.StringIO(handwritten()))


def test_type_labels():
    text = handwritten().replace("Masses", "Atom Type Labels\n\n1 inner\n2 edge\n\nMasses")
    text = text.replace("2 3.0   # top", "edge 3.0   # top").replace("\n1 1.5\n", "\ninner 1.5\n")
    text = text.replace("Bond Coeffs # harmonic", "Bond Type Labels\n\n1 short\n2 long\n\nBond Coeffs")
    text = text.replace("\n2 2 2 7\n", "\n2 long 2 7\n")
    net = read_lammps_data(io.StringIO(text))
    assert net == read_lammps_data(io.StringIO(handwritten()))


def test_lammps_write_data_output():
    """A file LAMMPS wrote with write_data reads as the network it was made from."""
    src = read_lammps_data(DATA / "small.data")
    out = read_lammps_data(DATA / "small.write_data.data")
    assert out.box_x == src.box_x
    np.testing.assert_array_equal(out.atom_id_n, src.atom_id_n)
    np.testing.assert_array_equal(out.mass_n, src.mass_n)
    np.testing.assert_allclose(out.r_nc[:, 1], src.r_nc[:, 1], atol=1e-12)
    np.testing.assert_allclose(np.mod(out.r_nc[:, 0] - src.r_nc[:, 0] + 0.5, out.box_x), 0.5, atol=1e-12)

    def bonds(n):
        a, b = n.atom_id_n[n.i_b], n.atom_id_n[n.j_b]
        return sorted(zip(np.minimum(a, b), np.maximum(a, b), n.k_b, n.l0_b))

    def triplets(n):
        ids = n.atom_id_n
        return sorted(zip(ids[n.j_t], np.minimum(ids[n.i_t], ids[n.k_t]), np.maximum(ids[n.i_t], ids[n.k_t]), n.c_t))

    assert bonds(out) == bonds(src) and triplets(out) == triplets(src)
    np.testing.assert_array_equal(out.top_n, src.top_n)
    np.testing.assert_array_equal(out.bottom_n, src.bottom_n)


@pytest.mark.lammps
def test_lammps_reads_what_we_write(tmp_path):
    """LAMMPS accepts our file, and its write_data of it reads back to the same network."""
    if shutil.which("lmp") is None:
        pytest.skip("no lmp")
    net = NETWORKS["sparse_ids"]()
    net = replace(net, k_b=np.round(net.k_b, 3), l0_b=np.round(net.l0_b, 3), c_t=np.round(net.c_t, 5))
    write_lammps_data(net, tmp_path / "in.data")
    deck = (
        "units lj\ndimension 2\nboundary p s p\natom_style angle\nbond_style harmonic\n"
        "angle_style cosine\nread_data in.data\npair_style zero 3.0\npair_coeff * *\n"
        "write_data out.data\n"
    )
    (tmp_path / "in.deck").write_text(deck)
    subprocess.run(["lmp", "-in", "in.deck", "-log", "none", "-screen", "none"], cwd=tmp_path, check=True, timeout=120)
    out = read_lammps_data(tmp_path / "out.data")
    assert out.n_bonds == net.n_bonds and out.n_triplets == net.n_triplets
    np.testing.assert_array_equal(out.atom_id_n, net.atom_id_n)
    np.testing.assert_allclose(out.r_nc[:, 1], net.r_nc[:, 1], rtol=1e-15)
    np.testing.assert_allclose(np.sort(out.k_b), np.sort(net.k_b), rtol=1e-6)
    np.testing.assert_allclose(np.sort(out.c_t), np.sort(net.c_t), rtol=1e-6)


# ------------------------------------------------------------------------------------------------
# coefficients


POTENTIALS = """\
# potentials for a two-type network
units lj
pair_style zero 3.0
pair_coeff * *
comm_modify cutoff 4.0
bond_style harmonic
angle_style harmonic
bond_coeff * 0.5 1.0      # every type ...
bond_coeff 2 1.5 &
           1.25           # ... except type 2
angle_coeff 1*2 0.125 180.0
"""


def test_read_coefficients(tmp_path):
    (tmp_path / "pot.in").write_text(POTENTIALS)
    c = read_coefficients(tmp_path / "pot.in")
    assert c.bond_style == "harmonic" and c.angle_style == "harmonic"
    assert c.bond(1) == (0.5, 1.0) and c.bond(2) == (1.5, 1.25) and c.bond(7) == (0.5, 1.0)
    assert c.angle(1) == c.angle(2) == (0.125, 180.0) and c.angle(3) is None
    assert dict(c.bond_coeffs) == {2: (1.5, 1.25)} and c.bond_default == (0.5, 1.0)


def test_star_after_explicit_overrides_it(tmp_path):
    (tmp_path / "pot.in").write_text("bond_coeff 2 1.5 1.25\nbond_coeff * 0.5 1.0\n")
    assert read_coefficients(tmp_path / "pot.in").bond(2) == (0.5, 1.0)


def test_format_coefficients_reads_back(tmp_path):
    (tmp_path / "pot.in").write_text(POTENTIALS)
    c = read_coefficients(tmp_path / "pot.in")
    (tmp_path / "again.in").write_text(format_coefficients(c))
    assert read_coefficients(tmp_path / "again.in") == c
    d = parse_coeff_options(["1 0.1 1.0", "3 0.30000000000000004 2.0"], ["2 1e-300"])
    (tmp_path / "d.in").write_text(format_coefficients(d))
    assert read_coefficients(tmp_path / "d.in") == d != c


def test_parse_coeff_options():
    c = parse_coeff_options(["1 0.5 1.0", "2 1 1.5"], ["1 0.01"])
    assert c == Coefficients({1: (0.5, 1.0), 2: (1.0, 1.5)}, "harmonic", {1: (0.01,)}, "cosine")
    h = parse_coeff_options([], ["* 0.02 180"], angle_style="harmonic")
    assert h.angle(5) == (0.02, 180.0) and not h.has_bonds


@pytest.mark.parametrize(
    "bonds, angles, kw, match",
    [
        (["1 0.5"], [], {}, "expects TYPE K R0"),
        (["1 0.5 1 2"], [], {}, "expects TYPE K R0"),
        (["x 0.5 1"], [], {}, "bond type 'x' is not an integer"),
        (["0 0.5 1"], [], {}, "must be positive"),
        (["1 nan 1"], [], {}, "not finite"),
        (["1 0.5 one"], [], {}, "not a number"),
        (["3* 0.5 1"], [], {}, "upper bound"),
        ([], ["1 0.01 180"], {}, "expects TYPE K"),
        ([], ["1 0.01"], {"angle_style": "harmonic"}, "TYPE K THETA0"),
        ([], [], {"angle_style": "cosine/squared"}, "unsupported angle_style 'cosine/squared'"),
        (["1 0.5 1"], [], {"bond_style": "fene"}, "unsupported bond_style 'fene'"),
        ([""], [], {}, "empty bond"),
    ],
)
def test_parse_coeff_options_errors(bonds, angles, kw, match):
    with pytest.raises(DataFileError, match=match) as e:
        parse_coeff_options(bonds, angles, **kw)
    assert e.value.path == "command line"


@pytest.mark.parametrize(
    "text, line, match",
    [
        ("bond_style fene\n", 1, "unsupported bond_style 'fene'"),
        ("angle_style hybrid cosine harmonic\n", 1, "hybrid"),
        ("# c\nbond_coeff 1 ${k} 1.0\n", 2, "not a number"),
        ("angle_coeff 1 0.1\nangle_style harmonic\n", 2, "changes after"),
        ("\n\nangle_coeff 1 0.1 180\n", 3, "expects TYPE K"),
    ],
)
def test_read_coefficients_errors(tmp_path, text, line, match):
    (tmp_path / "pot.in").write_text(text)
    with pytest.raises(DataFileError, match=match) as e:
        read_coefficients(tmp_path / "pot.in")
    assert e.value.line == line and e.value.path == str(tmp_path / "pot.in")


def test_coefficients_validate():
    with pytest.raises(InputError, match="2 finite"):
        Coefficients(bond_coeffs={1: (1.0,)})
    with pytest.raises(InputError, match="unsupported angle_style"):
        Coefficients(angle_style="quartic")
    c = Coefficients(bond_coeffs={1: (1, 2)})
    with pytest.raises(TypeError):
        c.bond_coeffs[2] = (1.0, 1.0)


def strip_coeffs(text: str) -> str:
    """The data file without its Bond Coeffs and Angle Coeffs sections."""
    out, skip = [], False
    for line in text.splitlines():
        if line.strip().startswith(("Bond Coeffs", "Angle Coeffs")):
            skip = True
        elif line.strip() and line.strip()[0].isalpha():
            skip = False
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def test_coefficients_when_file_has_none():
    text = strip_coeffs(handwritten())
    assert "Coeffs" not in text
    with pytest.raises(DataFileError, match="no coefficients for bond type 1") as e:
        read_lammps_data(io.StringIO(text))
    assert text.splitlines()[e.value.line - 1] == "1 1 1 2"
    c = parse_coeff_options(["1 0.5 1.0", "2 2.0 1.5"], ["1 0.25"])
    assert read_lammps_data(io.StringIO(text), coeffs=c) == read_lammps_data(io.StringIO(handwritten()))
    with pytest.raises(DataFileError, match="no coefficients for bond type 2"):
        read_lammps_data(io.StringIO(text), coeffs=parse_coeff_options(["1 0.5 1.0"], ["1 0.25"]))
    with pytest.raises(DataFileError, match="no coefficients for angle type 1"):
        read_lammps_data(io.StringIO(text), coeffs=parse_coeff_options(["* 0.5 1.0"], []))


def test_explicit_coefficients_win_per_kind():
    text = handwritten()
    only_angles = parse_coeff_options([], ["1 0.75"])
    net = read_lammps_data(io.StringIO(text), coeffs=only_angles)
    np.testing.assert_array_equal(net.c_t, [0.75] * 3)
    np.testing.assert_array_equal(net.k_b, [1.0, 4.0, 1.0, 4.0])  # from the file
    only_bonds = parse_coeff_options(["* 3.0 2.0"], [])
    net = read_lammps_data(io.StringIO(text), coeffs=only_bonds)
    np.testing.assert_array_equal(net.k_b, [6.0] * 4)
    np.testing.assert_array_equal(net.c_t, [0.25] * 3)
    # an explicit override makes an unsupported style in the file's section harmless
    fene = text.replace("Bond Coeffs # harmonic", "Bond Coeffs # fene")
    with pytest.raises(DataFileError, match="unsupported bond_style 'fene'"):
        read_lammps_data(io.StringIO(fene))
    assert read_lammps_data(io.StringIO(fene), coeffs=only_bonds).n_bonds == 4


# ------------------------------------------------------------------------------------------------
# errors


def line_of(text: str, needle: str) -> int:
    return next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith(needle))


BASE = handwritten()

# (name, edit of the text, message fragment, line of the error or None, or a needle to find it)
BAD = [
    ("empty", lambda t: "", "empty", None),
    ("blank", lambda t: "\n\n  \n", "empty", None),
    ("title only", lambda t: "title\n", "no 'Atoms' section", None),
    ("header only", lambda t: t.split("Masses")[0], "no 'Atoms' section: truncated", None),
    ("truncated atoms", lambda t: t.split("\n2\t1")[0], "ends after 4 of the 5 lines", None),
    ("truncated angles", lambda t: t.rsplit("\n", 2)[0], "ends after 2 of the 3 lines", None),
    ("short section", lambda t: t.replace("7 0 0 0\n", ""), "has 4 lines, fewer than the 5", "Velocities"),
    ("long section", lambda t: t.replace("5 atoms", "4 atoms"), "has 5 lines, more than the 4", "2\t1"),
    ("no bonds keyword", lambda t: t.replace("Bonds\n", "\n"), "'Velocities' section has 9 lines", "1 1 1 2"),
    (
        "unknown section",
        lambda t: t.replace("Velocities", "Accelerations"),
        "unknown section 'Accelerations'",
        "Accelerations",
    ),
    (
        "unknown header",
        lambda t: t.replace("2 atom types", "2 atom kinds"),
        "unknown header keyword or section 'atom kinds'",
        "      2 atom kinds",
    ),
    ("count not int", lambda t: t.replace("4 bonds", "4.5 bonds"), "not an integer", "      4.5 bonds"),
    ("header twice", lambda t: t.replace("0 impropers", "6 atoms"), "'atoms' given twice", "      6 atoms"),
    ("missing atom", lambda t: t.replace("3 1 7 4\n", "3 1 7 40\n"), "atom ID 40", "3 1 7 40"),
    ("missing angle atom", lambda t: t.replace("3 1 7 4 5", "3 1 7 4 6"), "atom ID 6", "3 1 7 4 6"),
    ("nan coordinate", lambda t: t.replace("11.5 1.5", "nan 1.5"), "'nan' is not finite", "4\t1"),
    ("inf z", lambda t: t.replace("11.5 1.5 0.0", "11.5 1.5 inf"), "not finite", "4\t1"),
    ("text coordinate", lambda t: t.replace("11.5 1.5", "11.5 y"), "'y' is not a number", "4\t1"),
    ("float id", lambda t: t.replace("2 1 2 7", "2 1 2.0 7"), "'2.0' is not an integer", "2 1 2.0 7"),
    ("duplicate id", lambda t: t.replace("5\t1  2 12.0", "7\t1  2 12.0"), "duplicate atom ID 7", None),
    (
        "zero id",
        lambda t: t.replace("4\t1  1", "0\t1  1").replace(" 7 4\n", " 7 0\n").replace(" 4 5", " 0 5"),
        "atom ID 0 must be positive",
        "0\t1",
    ),
    ("atom type range", lambda t: t.replace("7\t1  1", "7\t1  3"), "atom type 3 is outside 1..2", "7\t1  3"),
    ("bond type range", lambda t: t.replace("2 2 2 7", "2 3 2 7"), "bond type 3 is outside 1..2", "2 3 2 7"),
    ("angle type range", lambda t: t.replace("2 1 2 7 4", "2 0 2 7 4"), "angle type 0 is outside", "2 0 2 7 4"),
    ("bond columns", lambda t: t.replace("2 2 2 7", "2 2 2 7 9"), "has 5 values, expected 4", "2 2 2 7 9"),
    ("atom columns", lambda t: t.replace("4\t1  1 11.5 1.5 0.0", "4\t1  1 11.5 1.5"), "has 5 values", "4\t1"),
    ("self bond", lambda t: t.replace("3 1 7 4\n", "3 1 7 7\n"), "repeats atom 7", "3 1 7 7"),
    ("angle centre", lambda t: t.replace("2 1 2 7 4", "2 1 2 2 4"), "repeats atom 2", "2 1 2 2 4"),
    ("zero length", lambda t: t.replace("11.5 1.5", "11.0 1.0"), "zero length", "3 1 7 4"),
    ("zero length image", lambda t: t.replace("11.5 1.5", "21.0 1.0"), "zero length", "3 1 7 4"),
    ("duplicate bond", lambda t: t.replace("4 2 4 5", "4 2 7 2"), "duplicate bond between atoms 2 and 7", None),
    ("bad mass", lambda t: t.replace("1 1.5\n", "1 -1.5\n"), "must be positive", "1 -1.5"),
    ("mass twice", lambda t: t.replace("2 3.0   #", "1 3.0   #"), "atom type 1 is listed twice", "1 1.5"),
    (
        "bad atom style",
        lambda t: t.replace("Atoms # angle", "Atoms # sphere"),
        "unsupported atom style 'sphere'",
        "Atoms",
    ),
    ("bad bond style", lambda t: t.replace("Coeffs # harmonic", "Coeffs # morse"), "bond_style 'morse'", "Bond Coeffs"),
    (
        "bad angle style",
        lambda t: t.replace("Coeffs # cosine", "Coeffs # cosine/squared"),
        "angle_style 'cosine/squared'",
        "Angle Coeffs",
    ),
    ("zero box", lambda t: t.replace("10.0 20.0 xlo", "10.0 10.0 xlo"), "positive size", "     10.0 10.0"),
    ("negative box", lambda t: t.replace("-1.0 3.0 ylo", "3.0 -1.0 ylo"), "positive size", "     3.0 -1.0"),
    ("no x box", lambda t: t.replace("10.0 20.0 xlo xhi", ""), "no 'xlo xhi'", None),
    ("nan box", lambda t: t.replace("10.0 20.0 xlo", "nan 20.0 xlo"), "not finite", "     nan"),
    ("tilt", lambda t: t.replace("0.0 0.0 0.0 xy", "0.5 0.0 0.0 xy"), "triclinic", "     0.5 0.0"),
    (
        "dihedrals",
        lambda t: t.replace("0 dihedrals", "2 dihedrals"),
        "dihedrals are not supported",
        "      2 dihedrals",
    ),
    ("dihedral section", lambda t: t + "\nDihedrals\n\n", "'Dihedrals' sections are not supported", "Dihedrals"),
    ("second section", lambda t: t + "\nMasses\n\n1 1.0\n2 1.0\n", "second 'Masses'", None),
    ("no atoms", lambda t: t.replace("5 atoms", "0 atoms"), "more than the 0", None),
    (
        "atomic with bonds",
        lambda t: t.replace("Atoms # angle", "Atoms # atomic"),
        "'atomic' cannot hold bonds",
        "      4 bonds",
    ),
    (
        "bond style with angles",
        lambda t: t.replace("Atoms # angle", "Atoms # bond"),
        "cannot hold angles",
        "      3 angles",
    ),
    ("no type count", lambda t: t.replace("2 bond types", ""), "no 'bond types' line", "Bond Coeffs"),
]


@pytest.mark.parametrize("name, edit, match, where", BAD, ids=[b[0] for b in BAD])
def test_malformed_input_raises_datafileerror(name, edit, match, where):
    text = edit(BASE)
    assert text != BASE
    with pytest.raises(DataFileError, match=match) as e:
        read_lammps_data(io.StringIO(text))
    assert e.value.path == "<stream>"
    if where is not None:
        assert e.value.line == line_of(text, where), str(e.value)
    assert str(e.value).startswith("<stream>")


def test_error_names_the_file(tmp_path):
    path = tmp_path / "bad.data"
    path.write_text(BASE.replace("3 1 7 4\n", "3 1 7 40\n"))
    with pytest.raises(DataFileError) as e:
        read_lammps_data(path)
    assert e.value.path == str(path)
    assert str(e.value).startswith(f"{path}:{line_of(path.read_text(), '3 1 7 40')}: bond refers to atom ID 40")
    with pytest.raises(DataFileError, match="cannot read"):
        read_lammps_data(tmp_path / "missing.data")
    (tmp_path / "binary.data").write_bytes(b"\xff\xfe\x00\x81 atoms\n")
    with pytest.raises(DataFileError, match="not a text file"):
        read_lammps_data(tmp_path / "binary.data")
    with open(path) as f, pytest.raises(DataFileError) as e:
        read_lammps_data(f)
    assert e.value.path == str(path)


def test_fuzz_truncation():
    """A valid file cut anywhere reads or raises DataFileError, nothing else."""
    text = format_lammps_data(triangular(3, 3, seed=5))
    outcomes = set()
    for cut in [*range(0, len(text), 3), len(text) - 1, len(text)]:
        try:
            read_lammps_data(io.StringIO(text[:cut]))
            outcomes.add("ok")
        except DataFileError:
            outcomes.add("error")
    assert outcomes == {"ok", "error"}  # cuts inside trailing digits can still be valid


def test_fuzz_corrupted_tokens():
    """Replacing random tokens by junk gives a network or a DataFileError, nothing else."""
    rng = np.random.default_rng(0)
    base = handwritten(image=True).splitlines()
    junk = [
        "x",
        "nan",
        "-inf",
        "1e999",
        "-1",
        "0",
        "99",
        "1.5",
        "",
        "#",
        "1 2",
        "Atoms",
        "999999999999999999999999",
        "Bonds",
        "*",
        "\t",
        "0x1",
        "1_0",
        "\u00e9",
    ]
    errors = 0
    for _ in range(1500):
        lines = list(base)
        for _ in range(rng.integers(1, 4)):
            i = rng.integers(len(lines))
            words = lines[i].split()
            if words:
                words[rng.integers(len(words))] = junk[rng.integers(len(junk))]
            lines[i] = " ".join(words)
        try:
            read_lammps_data(io.StringIO("\n".join(lines)))
        except DataFileError:
            errors += 1
    assert errors > 500


def test_fuzz_dropped_and_repeated_lines():
    rng = np.random.default_rng(1)
    base = format_lammps_data(triangular(3, 3, seed=6)).splitlines()
    for _ in range(300):
        lines = list(base)
        i = rng.integers(len(lines))
        if rng.random() < 0.5:
            del lines[i]
        else:
            lines.insert(i, lines[rng.integers(len(lines))])
        try:
            read_lammps_data(io.StringIO("\n".join(lines)))
        except DataFileError:
            pass


def test_fuzz_coefficients(tmp_path):
    rng = np.random.default_rng(2)
    junk = ["x", "nan", "1e999", "-1", "0", "", "*", "1*", "*2", "2*1", "&", "#", "hybrid", "cosine"]
    base = POTENTIALS.splitlines()
    for _ in range(300):
        lines = list(base)
        i = rng.integers(len(lines))
        words = lines[i].split() or [""]
        words[rng.integers(len(words))] = junk[rng.integers(len(junk))]
        lines[i] = " ".join(words)
        (tmp_path / "p.in").write_text("\n".join(lines))
        try:
            read_coefficients(tmp_path / "p.in")
        except DataFileError:
            pass
        try:
            parse_coeff_options([" ".join(words)], [" ".join(words[1:])])
        except DataFileError:
            pass


# ------------------------------------------------------------------------------------------------
# speed


def test_reads_40k_atoms():
    """A 40,000-atom file reads back to the same network (its speed is benchmarks/' business:
    no wall-clock assertion in the test suite)."""
    net = triangular(200, 200, seed=7)
    text = format_lammps_data(net)
    back = read_lammps_data(io.StringIO(text))
    assert back == net
