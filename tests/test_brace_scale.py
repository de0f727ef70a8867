"""brace_scale of the fibre mapping and the pure kappa = 0 control (issue 25): the welded braces'
stiffness scaled exactly at assembly or later, and the central-force control with the brace's
part of merged bonds subtracted exactly and its floppy modes counted exactly."""

import math

import numpy as np
import pytest
from test_peptide_fibre import _cross_snapshot, _rotate_H

import nonaffine as na
from nonaffine.errors import InputError, NetworkError
from nonaffine.model.generators.peptide import map_snapshot, run_peptide_mc
from nonaffine.model.generators.peptide_fibre import fibre_network
from nonaffine.model.generators.peptide_fibre_braces import brace_parts, central_force_control, with_brace_scale
from nonaffine.physics.hessian import assemble_hessian, energy

FIELDS = ("r_nc", "i_b", "j_b", "k_b", "l0_b", "i_t", "j_t", "k_t", "c_t", "top_n", "bottom_n", "atom_id_n")


@pytest.fixture(scope="module")
def gel():
    """A small grown gel whose welded network has bonds where a brace and a segment merged."""
    snap = run_peptide_mc(24, 0.525, 10.0, [1024], seed=4)[-1]
    net = fibre_network(snap, crosslink="welded", bundle="decoupled")
    assert (net.meta["kind_b"] == 2).sum() >= 3 and (net.meta["kind_b"] == 1).sum() >= 10
    return snap, net


def _same(a, b):
    return all(np.asarray(getattr(a, f)).tobytes() == np.asarray(getattr(b, f)).tobytes() for f in FIELDS)


def _bonds(net):
    a, b = net.atom_id_n[net.i_b], net.atom_id_n[net.j_b]
    return sorted(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist(), net.k_b.tolist(), net.l0_b.tolist()))


def test_brace_scale_one_is_the_mapping_of_before_bit_for_bit(gel):
    snap, net = gel
    one = fibre_network(snap, crosslink="welded", bundle="decoupled", brace_scale=1.0)
    assert _same(net, one)
    assert with_brace_scale(net, 1.0) is net
    k_fibre, k_brace = brace_parts(net)
    kind = net.meta["kind_b"]
    # the parts: a segment alone, a brace alone, both where merged; they sum to k exactly
    assert np.all(k_brace[kind == 0] == 0) and np.all(k_fibre[kind == 1] == 0)
    assert np.all(k_fibre[kind == 2] > 0) and np.all(k_brace[kind == 2] > 0)
    assert np.array_equal(k_fibre + k_brace, net.k_b)
    thick = net.meta["fibre_thickness_f"]
    seg = kind != 1
    assert np.array_equal(k_fibre[seg], thick[net.meta["fibre_b"][seg]].astype(float))
    # through map_snapshot and the package's generator
    assert _same(net, map_snapshot(snap, "fibre", crosslink="welded", bundle="decoupled", brace_scale=1.0))


@pytest.mark.parametrize("s", [0.3, 0.03])
def test_brace_scale_scales_exactly_the_brace_part(gel, s):
    snap, net = gel
    scaled = fibre_network(snap, crosslink="welded", bundle="decoupled", brace_scale=s)
    k_fibre, k_brace = brace_parts(net)
    assert np.array_equal(scaled.k_b, k_fibre + s * k_brace)
    assert np.array_equal(scaled.c_t, net.c_t) and np.array_equal(scaled.r_nc, net.r_nc)
    # energy: a random displacement's elastic energy is linear in s, its slope the braces' energy
    rng = np.random.default_rng(0)
    u = 1e-4 * rng.standard_normal(net.r_nc.shape)
    braces_only = net.subnetwork(np.arange(net.n_nodes))
    from dataclasses import replace

    braces_only = replace(braces_only, k_b=k_brace, c_t=np.zeros_like(net.c_t))
    e1, es, eb = energy(net, net.r_nc + u), energy(scaled, net.r_nc + u), energy(braces_only, net.r_nc + u)
    assert eb > 0
    assert es == pytest.approx(e1 - (1 - s) * eb, rel=1e-9)
    # the same network by rescaling the one at brace_scale = 1 (the rigid-part recipe)
    assert _same(with_brace_scale(net, s), scaled)


def test_brace_scale_on_the_crossing_gives_s_times_the_welded_stiffness():
    """Turning the bundle about the crossing costs 0.5 s dphi^2 (welded: 0.5 dphi^2, two braces)."""
    for s in (1.0, 0.1):
        net = fibre_network(_cross_snapshot(), crosslink="welded", brace_scale=s)
        v = ((_rotate_H(net, 1e-6) - net.r_nc) / 1e-6).reshape(-1)
        H = assemble_hessian(net).toarray()
        assert 0.5 * v @ H @ v == pytest.approx(0.5 * s, rel=1e-4)
        assert energy(net, _rotate_H(net, 1e-3)) == pytest.approx(0.5 * s * 1e-6, rel=2e-3)


def test_one_node_set_for_every_brace_scale(gel):
    """The recipe: the rigid part at brace_scale = 1, rescaled, is the network at s on that node set."""
    snap, net = gel
    rigid = na.rigid_part(net)
    for s in (0.3, 0.1):
        r_s = with_brace_scale(rigid, s)
        assert np.array_equal(r_s.atom_id_n, rigid.atom_id_n) and np.array_equal(r_s.i_b, rigid.i_b)
        full = fibre_network(snap, crosslink="welded", bundle="decoupled", brace_scale=s)
        keep = np.isin(full.atom_id_n, rigid.atom_id_n)
        assert _same(full.subnetwork(keep), r_s)


def test_pure_control_has_no_bending_and_no_brace_energy(gel):
    snap, net = gel
    pure = central_force_control(net)
    assert pure.n_triplets == 0 and pure.n_nodes == net.n_nodes
    assert pure.n_bonds == int((net.meta["kind_b"] != 1).sum())
    # exactly the hinged mapping's segments (same nodes) without bending: merged bonds keep
    # their segment's k to the bit
    hinged = fibre_network(snap, crosslink="hinged", bundle="decoupled")
    assert np.array_equal(hinged.atom_id_n, net.atom_id_n)
    assert _bonds(pure) == _bonds(hinged)  # the same springs, k to the bit (order aside)
    H0 = assemble_hessian(pure)
    Hh = assemble_hessian(hinged, bending_scale=0.0)
    assert abs(H0 - Hh).max() <= 1e-14 * abs(Hh).max()  # summation order only
    # the same from the control of the network at another brace_scale
    scaled = central_force_control(fibre_network(snap, crosslink="welded", bundle="decoupled", brace_scale=0.1))
    assert _bonds(scaled) == _bonds(pure)
    # no brace energy: turning the crossing's bundle costs nothing
    cross = central_force_control(fibre_network(_cross_snapshot(), crosslink="welded"))
    assert energy(cross, _rotate_H(cross, 1e-3)) == pytest.approx(0.0, abs=1e-18)


def test_pure_control_floppy_count_is_exact(gel):
    """Inertia count (na.count_floppy) against a dense eigen count on the small gel's rigid part."""
    _, net = gel
    pure = central_force_control(na.rigid_part(net))
    H = assemble_hessian(pure)
    count = na.numerics.count_floppy(H)
    lam = np.linalg.eigvalsh(H.toarray())
    dense = int(np.count_nonzero(np.abs(lam) <= count.floppy_tol * lam.max()))
    assert count.n_floppy == dense
    # a gap around the threshold: the count does not hang on it
    tiny, real = np.abs(lam[:dense]).max(), lam[dense]
    assert real > 1e3 * tiny
    # many floppy modes: every chain node between crosslinks moves sideways
    assert dense > 10 + int(na.numerics.count_floppy(assemble_hessian(na.rigid_part(net))).n_floppy)
    assert math.isfinite(count.lambda_max)


def test_brace_scale_is_checked(gel):
    snap, net = gel
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError):
            fibre_network(snap, crosslink="welded", brace_scale=bad)
        with pytest.raises(InputError):
            with_brace_scale(net, bad)
    with pytest.raises(InputError, match="hinged"):
        fibre_network(snap, crosslink="hinged", brace_scale=0.5)
    with pytest.raises(InputError, match="fibre mapping only"):
        map_snapshot(snap, "contact", brace_scale=0.5)
    with pytest.raises(NetworkError):
        brace_parts(map_snapshot(snap, "contact"))


def test_cli_and_scene_take_brace_scale(tmp_path, capsys):
    from nonaffine.cli import main

    base = ["generate", "peptide", "--size", "24", "--coverage", "0.525", "--xi", "10", "--mcs", "1024"]
    base += ["--seed", "4", "--mapping", "fibre", "--no-progress"]
    out = tmp_path / "g.data"
    assert main([*base, "--crosslink", "welded", "--brace-scale", "0.1", "--out", str(out)]) == 0
    net = na.read_network(out)
    snap = run_peptide_mc(24, 0.525, 10.0, [1024], seed=4)[-1]
    ref = fibre_network(snap, crosslink="welded", brace_scale=0.1)
    assert np.allclose(np.sort(net.k_b), np.sort(ref.k_b), rtol=1e-12)
    for bad in (["--crosslink", "hinged", "--brace-scale", "0.1"], ["--crosslink", "welded", "--brace-scale", "0"]):
        capsys.readouterr()
        try:
            code = main([*base, *bad, "--out", str(tmp_path / "b.data")])
        except SystemExit as exc:  # argparse's type check
            code = exc.code
        assert code == 2 and "brace" in capsys.readouterr().err
        assert not (tmp_path / "b.data").exists()
    text = '[network]\nsource = "peptide"\nmapping = "fibre"\ncrosslink = "welded"\nbrace_scale = %s\n'
    assert na.load_scene(text % "0.3").network.mapping_parameters()["brace_scale"] == 0.3
    assert "brace_scale" not in na.load_scene(text % "1.0").network.mapping_parameters()  # stores of before
    with pytest.raises(na.SceneError, match="brace_scale"):
        na.load_scene(text.replace("welded", "hinged") % "0.3")


def test_public_api_gives_the_same_networks(gel):
    snap, net = gel
    rigid = na.generate.map_snapshot(snap, "fibre", crosslink="welded", bundle="decoupled", rigid=True)
    assert _same(na.generate.with_brace_scale(rigid, 0.1), with_brace_scale(na.rigid_part(net), 0.1))
    assert _bonds(na.generate.central_force_control(rigid)) == _bonds(central_force_control(na.rigid_part(net)))
    assert "brace_scale" in na.generate.FIBRE_OPTIONS
