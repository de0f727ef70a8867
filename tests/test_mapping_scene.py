"""The peptide mapping as a scene choice (issue 13, items 1-3): scene keys round trip, the fibre
mapping through `run`, `ensemble` and `generate` equals fibre_network + rigid part by hand,
provenance names the mapping, the member store refuses other mapping parameters, w* two ways
and the units comparison in the ensemble fits, tau_m the fast interior peak, floppy counts.

The refusals (exit 2, one line) are rows of the tables in tests/test_bad_inputs.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from nonaffine.cli import main
from nonaffine.errors import InputError
from nonaffine.model.generators.peptide import map_snapshot, run_peptide_mc, snapshot_to_network
from nonaffine.model.generators.peptide_fibre import fibre_network
from nonaffine.observables.moduli import fit_spectrum
from nonaffine.observables.verdicts import W_STAR_FACTOR, omega_at_rise
from nonaffine.physics.rigidity import rigid_part
from nonaffine.pipeline.aggregate import write_aggregate
from nonaffine.pipeline.ensemble import MemberResult, fingerprint, members_of, run_ensemble
from nonaffine.pipeline.scene import parse_scene

FIBRE = """
[network]
source = "peptide"
size = 40
mcs = 4096
seed = 1
mapping = "fibre"
crosslink = "welded"
rigid = true
[drive]
balance = true
[frequencies]
omega = [1e-8, 1e-4, 1e-2, 1.0]
[solver]
name = "direct"
[outputs]
figures = []
modes = false
"""


def _csv(path):
    return np.genfromtxt(path, delimiter=",", names=True, comments="#")


@pytest.fixture(scope="module")
def snap():
    return run_peptide_mc(40, 0.525, 10.0, [4096], 1)[-1]


# ------------------------------------------------------------------------------- scene keys
@pytest.mark.parametrize(
    "extra,want",
    [
        ("", dict(mapping="contact", E_f=1.0, lateral_ratio=1.0)),
        ("lateral_ratio = 0.5\nfibre_modulus = 2.0\n", dict(mapping="contact", E_f=2.0, lateral_ratio=0.5)),
        ("mapping = 'contact'\n", dict(mapping="contact", E_f=1.0, lateral_ratio=1.0)),
        ("mapping = 'fibre'\n", dict(mapping="fibre", E_f=1.0, crosslink="hinged", bundle="coupled", dangling="keep")),
        (
            "mapping = 'fibre'\ncrosslink = 'welded'\nbundle = 'decoupled'\ndangling = 'trim'\nfibre_modulus = 3.0\n",
            dict(mapping="fibre", E_f=3.0, crosslink="welded", bundle="decoupled", dangling="trim"),
        ),
        (
            "mapping = 'fibre'\ncrosslink = 'elastic'\ncrosslink_bending = 0.25\n",
            dict(
                mapping="fibre", E_f=1.0, crosslink="elastic", bundle="coupled", dangling="keep", crosslink_bending=0.25
            ),
        ),
        (
            "mapping = 'fibre'\ncrosslink = 'elastic'\ncrosslink_bending = 0\n",  # c_x = 0 is hinged, allowed
            dict(
                mapping="fibre", E_f=1.0, crosslink="elastic", bundle="coupled", dangling="keep", crosslink_bending=0.0
            ),
        ),
    ],
)
def test_mapping_keys_round_trip(extra, want):
    sc = parse_scene("[network]\nsource = 'peptide'\n" + extra)
    assert sc.network.mapping_parameters() == want
    line = sc.network.mapping_summary()
    assert line.startswith(f"peptide mapping = {want['mapping']!r}")
    for k, v in want.items():
        if k != "mapping":
            assert (f"{k} = {v!r}" if isinstance(v, str) else f"{k} = {v:g}") in line


def test_non_peptide_sources_have_no_mapping():
    sc = parse_scene("[network]\nnx = 5\nny = 4\n")
    assert sc.network.mapping_parameters() == {} and sc.network.mapping_summary() == ""


def test_map_snapshot_is_each_mapping_and_refuses_the_others_parameters(snap):
    a, b = map_snapshot(snap), snapshot_to_network(snap)
    assert np.array_equal(a.r_nc, b.r_nc) and np.array_equal(a.k_b, b.k_b)
    f, g = (
        map_snapshot(snap, "fibre", crosslink="welded", bundle="decoupled"),
        fibre_network(snap, crosslink="welded", bundle="decoupled"),
    )
    assert np.array_equal(f.r_nc, g.r_nc) and np.array_equal(f.k_b, g.k_b) and np.array_equal(f.c_t, g.c_t)
    for bad in (dict(crosslink="welded"), dict(bundle="decoupled"), dict(dangling="trim"), dict(crosslink_bending=0.1)):
        with pytest.raises(InputError):
            map_snapshot(snap, "contact", **bad)
    with pytest.raises(InputError):
        map_snapshot(snap, "fibre", lateral_ratio=0.5)
    with pytest.raises(InputError):
        map_snapshot(snap, "fibre", prune=True)
    with pytest.raises(InputError):
        map_snapshot(snap, "beads")


# ------------------------------------------------------------------- run equals by hand
def test_fibre_run_equals_fibre_network_and_rigid_part_by_hand(snap, tmp_path):
    from nonaffine.api import compute_spectra
    from nonaffine.pipeline.run import run_scene

    sc = parse_scene(FIBRE)
    res = run_scene(sc, tmp_path / "out")
    hand, _ = rigid_part(fibre_network(snap, crosslink="welded"))
    net = res.network
    assert net.n_nodes == hand.n_nodes and net.meta["mapping"] == "fibre"
    assert np.array_equal(net.r_nc, hand.r_nc)
    assert np.array_equal(net.i_b, hand.i_b) and np.array_equal(net.j_b, hand.j_b)
    assert np.array_equal(net.k_b, hand.k_b) and np.array_equal(net.c_t, hand.c_t)
    ref, _ = compute_spectra(hand, sc.frequencies.values(), balance=True, solver="direct")
    assert np.allclose(res.spectra.G_storage_w, ref.G_storage_w, rtol=1e-10, atol=0)
    assert np.allclose(res.spectra.G_loss_w, ref.G_loss_w, rtol=1e-10, atol=0)
    # provenance: spectra.csv header and results.h5
    head = (tmp_path / "out" / "spectra.csv").read_text()
    assert "# peptide mapping = 'fibre': E_f = 1, crosslink = 'welded', bundle = 'coupled', dangling = 'keep'" in head
    import h5py

    with h5py.File(tmp_path / "out" / "results.h5") as h:
        got = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in h["network_mapping"].attrs.items()}
    assert got == {"mapping": "fibre", "E_f": 1.0, "crosslink": "welded", "bundle": "coupled", "dangling": "keep"}


def test_contact_run_is_unchanged_by_the_new_keys(snap, tmp_path):
    from nonaffine.pipeline.run import build_network_with_report

    text = FIBRE.replace('mapping = "fibre"\ncrosslink = "welded"\n', "")
    net, _ = build_network_with_report(parse_scene(text))
    hand, _ = rigid_part(snapshot_to_network(snap))
    assert np.array_equal(net.r_nc, hand.r_nc) and np.array_equal(net.k_b, hand.k_b)


def test_bending_scale_zero_on_the_fibre_mapping_removes_fibre_bending_only(snap):
    """kappa = 0 of the fibre mapping: chain triplets off, welded braces (stretch terms) kept."""
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.pipeline.run import build_network_with_report

    net, _ = build_network_with_report(parse_scene(FIBRE))
    H0 = assemble_hessian(net, bending_scale=0.0)
    from dataclasses import replace

    H_stretch = assemble_hessian(replace(net, c_t=np.zeros_like(net.c_t)))
    assert abs(H0 - H_stretch).max() == 0
    assert (net.meta["kind_b"] == 1).any()  # braces present, and in H0 via k_b


# ----------------------------------------------------------------------------- generate
def test_generate_fibre_data_file_is_the_mapped_rigid_network(snap, tmp_path, capsys):
    from nonaffine.interop.io.lammps_data import read_lammps_data

    out = tmp_path / "f.data"
    code = main(
        [
            "generate",
            "peptide",
            "--size",
            "40",
            "--coverage",
            "0.525",
            "--xi",
            "10",
            "--mcs",
            "4096",
            "--seed",
            "1",
            "--mapping",
            "fibre",
            "--crosslink",
            "welded",
            "--rigid",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0, capsys.readouterr().err
    got = read_lammps_data(out)
    hand, _ = rigid_part(fibre_network(snap, crosslink="welded"))
    assert got.n_nodes == hand.n_nodes and got.n_bonds == hand.n_bonds and got.n_triplets == hand.n_triplets
    assert np.allclose(got.r_nc, hand.r_nc)
    key = lambda n: sorted(zip(np.minimum(n.i_b, n.j_b), np.maximum(n.i_b, n.j_b), np.round(n.k_b, 12)))  # noqa: E731
    assert key(got) == key(hand)
    assert np.allclose(np.sort(got.c_t), np.sort(hand.c_t))


def test_generate_fibre_refuses_prune_dangling(tmp_path, capsys):
    out = tmp_path / "f.data"
    code = main(
        [
            "generate",
            "peptide",
            "--size",
            "12",
            "--coverage",
            "0.5",
            "--xi",
            "10",
            "--mcs",
            "4",
            "--mapping",
            "fibre",
            "--prune-dangling",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "prune-dangling" in err[0] and not out.exists()


# ----------------------------------------------------------------------------- ensemble
ENS = FIBRE.replace("[outputs]", "[ensemble]\nseeds = [1]\nkappa0 = true\n[outputs]").replace(
    "omega = [1e-8, 1e-4, 1e-2, 1.0]", "min = 1e-9\nmax = 1e2\nn = 23"
)


def test_ensemble_fibre_member_matches_by_hand_and_counts_floppy_modes(snap, tmp_path):
    from nonaffine.observables.mode_energy import mode_energies

    sc = parse_scene(ENS)
    run = run_ensemble(sc, tmp_path, serial=True)
    (r,) = run.results
    assert r.ok and r.mapping == sc.network.mapping_summary()
    hand, _ = rigid_part(fibre_network(snap, crosslink="welded"))
    assert r.n_nodes == hand.n_nodes and r.n_dof == hand.n_dof
    me = mode_energies(hand)
    assert r.n_floppy == me.n_floppy == 2  # the two translations
    assert r.n_floppy_kappa0 == me.n_floppy0 and me.n_floppy0 > 100  # chain nodes move sideways
    assert r.omega_star_rise == pytest.approx(omega_at_rise(r.omega_w, r.G_storage_w))
    fits = _csv(tmp_path / "ensemble_fits.csv")
    assert fits["n_floppy_kappa0_mean"] == me.n_floppy0
    assert fits["paper_G0_over_nu_omega_star_mean"] == pytest.approx(700 / (1e-3 * 240))
    ratio = 3 * np.pi * r.G0 / r.omega_star
    assert fits["G0_over_nu_omega_star_mean"] == pytest.approx(ratio)
    assert fits["E_f_for_paper_G0_Pa_mean"] == pytest.approx(700 / r.G0)
    head = (tmp_path / "ensemble_fits.csv").read_text()
    assert "# peptide mapping = 'fibre': E_f = 1, crosslink = 'welded'" in head
    members = (tmp_path / "ensemble_members.csv").read_text()
    assert "peptide mapping = 'fibre'" in members


@pytest.mark.parametrize(
    "change",
    [
        ('crosslink = "welded"', 'crosslink = "hinged"'),
        ('crosslink = "welded"', 'crosslink = "welded"\nbundle = "decoupled"'),
        ('mapping = "fibre"\ncrosslink = "welded"\n', ""),
    ],
)
def test_store_refuses_to_resume_with_other_mapping_parameters(change, tmp_path, monkeypatch):
    import nonaffine.pipeline.ensemble as ens

    sc = parse_scene(ENS)
    (m,) = members_of(sc)
    # a stored member of this scene (computing it is not the point here)
    fake = MemberResult(
        key=m.key,
        fingerprint=fingerprint(sc, m),
        xi=m.xi,
        mcs=m.mcs,
        seed=m.seed,
        ok=False,
        message="stored",
        mapping=sc.network.mapping_summary(),
    )
    (tmp_path / "members").mkdir()
    fake.to_npz(ens.member_path(tmp_path, m))
    assert ens.load_finished(sc, tmp_path)[m.key].message == "stored"
    other = parse_scene(ENS.replace(*change))
    with pytest.raises(InputError, match="peptide mapping") as exc:
        ens.load_finished(other, tmp_path)
    assert "fresh output folder" in str(exc.value)


def test_cli_refuses_resume_with_other_mapping_one_line(tmp_path, capsys):
    import nonaffine.pipeline.ensemble as ens

    sc = parse_scene(ENS)
    (m,) = members_of(sc)
    (tmp_path / "ens" / "members").mkdir(parents=True)
    MemberResult(
        key=m.key,
        fingerprint=fingerprint(sc, m),
        xi=m.xi,
        mcs=m.mcs,
        seed=m.seed,
        ok=False,
        mapping=sc.network.mapping_summary(),
    ).to_npz(ens.member_path(tmp_path / "ens", m))
    scene = tmp_path / "s.toml"
    scene.write_text(ENS.replace('crosslink = "welded"', 'crosslink = "hinged"'))
    code = main(["ensemble", str(scene), "-o", str(tmp_path / "ens"), "--serial", "-q"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(err) == 1 and err[0].startswith("nonaffine: error:")
    assert "crosslink = 'welded'" in err[0] and "crosslink = 'hinged'" in err[0]


# ------------------------------------------------------------------- w* two ways, units
def _broken_power_law(G0, wc, delta, n=400):
    w = np.logspace(-6, 3, n)
    return w, G0 * np.maximum(1.0, (w / wc) ** delta)


@pytest.mark.parametrize("delta,disagree", [(0.8, False), (0.5, True)])
def test_omega_star_two_ways_on_a_known_spectrum(delta, disagree):
    """G' = G0 max(1, (w/wc)^delta): the fit crossing is wc, G' = 1.5 G0 at wc 1.5^(1/delta)
    (2.25 wc at delta = 0.5: more than a factor 2, flagged; 1.66 wc at 0.8: not)."""
    w, G = _broken_power_law(2e-3, 1e-3, delta)
    fit = fit_spectrum(w, G)
    assert fit.omega_star == pytest.approx(1e-3, rel=1e-9)
    rise = omega_at_rise(w, G)
    assert rise == pytest.approx(1e-3 * W_STAR_FACTOR ** (1 / delta), rel=1e-9)
    from nonaffine.observables.verdicts import units_from_fit

    u = units_from_fit(fit.G0, fit.omega_star, rise, mcs=4**6)
    assert u.disagree is disagree
    assert u.ratio_fit == pytest.approx(3 * np.pi * 2e-3 / 1e-3)
    assert u.ratio_rise == pytest.approx(3 * np.pi * 2e-3 / rise)
    assert u.E_f_for_G0 == pytest.approx(700 / 2e-3)
    assert u.E_f_for_omega == pytest.approx(240 * 3 * np.pi * 1e-3 / 1e-3)
    assert u.k_for_G0 == pytest.approx(700 / 2e-3 * 2e-8)


def _member(seed, w, G, mcs=4**6, edges=None, relax=None):
    fit = fit_spectrum(w, G)
    edges = np.logspace(-2, 8, 51) if edges is None else edges
    relax = np.full(50, 0.02) if relax is None else relax
    return MemberResult(
        key=f"s{seed}",
        fingerprint="",
        xi=10.0,
        mcs=mcs,
        seed=seed,
        ok=True,
        n_nodes=10,
        G_aff=1.0,
        G0=fit.G0,
        Gamma0=0.5,
        omega_star=fit.omega_star,
        omega_star_rise=omega_at_rise(w, G),
        delta=fit.delta,
        plateau_variation=0.0,
        tau_m=float("nan"),
        omega_w=w,
        G_storage_w=G,
        G_loss_w=G,
        nonaffinity_w=0 * w + 0.5,
        tau_edges_e=edges,
        relaxation_b=relax,
        relaxation_kappa0_b=relax,
        ipr_b=relax,
        participation_b=relax,
        n_floppy=2,
        n_floppy_kappa0=7,
    )


def test_ensemble_fits_report_both_omega_star_and_flag_disagreement(tmp_path):
    sc = parse_scene("[network]\nsource = 'peptide'\n[units]\nexperimental = true\n")
    rs = [
        _member(1, *_broken_power_law(2e-3, 1e-3, 0.8)),
        _member(2, *_broken_power_law(2e-3, 1e-3, 0.5)),
        _member(3, *_broken_power_law(4e-3, 1e-3, 0.5)),
    ]
    write_aggregate(sc, rs, tmp_path)
    f = _csv(tmp_path / "ensemble_fits.csv")
    assert f["omega_star_mean"] == pytest.approx(1e-3)
    rises = [1e-3 * 1.5 ** (1 / 0.8), 1e-3 * 1.5**2, 1e-3 * 1.5**2]
    assert f["omega_star_rise_mean"] == pytest.approx(np.mean(rises))
    assert f["n_omega_star_disagree"] == 2 and f["omega_star_disagree_mean"] == pytest.approx(2 / 3)
    assert f["G0_over_nu_omega_star_mean"] == pytest.approx(np.mean([3 * np.pi * g / 1e-3 for g in (2e-3, 2e-3, 4e-3)]))
    assert f["paper_G0_over_nu_omega_star_mean"] == pytest.approx(700 / 0.24)
    m = _csv(tmp_path / "ensemble_members.csv")
    assert list(m["omega_star_disagree"]) == [0, 1, 1]
    assert np.allclose(m["omega_star_rise_rad_per_s"], np.array(rises) / (3 * np.pi * 1e-3 / 1e9))


def test_paper_numbers_only_at_the_paper_ages(tmp_path):
    sc = parse_scene("[network]\nsource = 'peptide'\n")
    write_aggregate(
        sc,
        [
            _member(1, *_broken_power_law(2e-3, 1e-3, 0.8), mcs=4**9),
            _member(2, *_broken_power_law(2e-3, 1e-3, 0.8), mcs=1000),
        ],
        tmp_path,
    )
    f = _csv(tmp_path / "ensemble_fits.csv")
    assert f["paper_G0_over_nu_omega_star_mean"][0] == pytest.approx(400 / 0.09)
    assert f["E_f_for_paper_G0_Pa_mean"][0] == pytest.approx(400 / 2e-3)
    assert np.isnan(f["paper_G0_over_nu_omega_star_mean"][1]) and np.isnan(f["E_f_for_paper_G0_Pa_mean"][1])


# ------------------------------------------------------------------------------- tau_m
def test_aggregate_tau_m_of_the_mean_density_is_interior_and_counts_members(tmp_path):
    x = np.arange(50)
    edges = np.logspace(-2, 8, 51)
    peak = np.exp(-0.5 * ((x - 12) / 2.0) ** 2) + 1e-3
    edge = 0.5 * np.exp(-x / 3.0)  # highest at the band edge: no interior peak
    w, G = _broken_power_law(2e-3, 1e-3, 0.8)
    rs = [_member(1, w, G, edges=edges, relax=peak), _member(2, w, G, edges=edges, relax=edge)]
    rs[0] = MemberResult(**{**rs[0].__dict__, "tau_m": float(np.sqrt(edges[12] * edges[13]))})
    write_aggregate(parse_scene("[network]\nsource = 'peptide'\n"), rs, tmp_path)
    f = _csv(tmp_path / "ensemble_fits.csv")
    assert f["n_with_tau_m"] == 1
    assert f["tau_m_of_mean_density"] == pytest.approx(np.sqrt(edges[12] * edges[13]))
    assert f["n_floppy_mean"] == 2 and f["n_floppy_kappa0_mean"] == 7


def _density(values):
    from nonaffine.observables.moduli import Histogram

    v = np.asarray(values, float)
    edges = 10 ** (-1.0 + 0.1 * np.arange(v.size + 1))
    return Histogram(edges, np.sqrt(edges[1:] * edges[:-1]), v, "")


def test_tau_m_is_the_fast_peak_also_when_the_slow_peak_is_higher():
    """Issue 13: tau_m is the fast interior peak. Before, main_peak returned the highest interior
    bin, so a slow peak above the fast one became tau_m."""
    from nonaffine.observables.moduli import main_peak

    x = np.arange(60)
    g = lambda mu, s: np.exp(-0.5 * ((x - mu) / s) ** 2)  # noqa: E731
    h = _density(0.6 * g(10, 3) + g(40, 4) + 1e-4)
    assert main_peak(h) == pytest.approx(h.centres[10])
    h = _density(g(10, 3) + 0.15 * g(40, 4) + 1e-4)  # the fast peak higher: unchanged
    assert main_peak(h) == pytest.approx(h.centres[10])
    # a bump on a tail that falls from the band edge is not a fast peak: none
    assert main_peak(_density(2.0 * np.exp(-x / 4.0) + 0.1 * g(35, 3))) is None
    # wiggles on the flank of a broad fast peak do not stop it: the top of the peak is found
    v = g(20, 5) + 1e-4
    v[14] *= 1.1  # a local maximum on the rising flank, no dip of 20 % after it
    assert main_peak(_density(v)) == pytest.approx(_density(v).centres[20])


def test_ensemble_member_tau_m_is_the_fast_peak(monkeypatch, tmp_path):
    """The member's tau_m comes from the same main_peak on its common bins."""
    from nonaffine.observables import moduli as obs

    sc = parse_scene(ENS)
    run = run_ensemble(sc, tmp_path, serial=True)
    (r,) = run.results
    h = obs.Histogram(r.tau_edges_e, np.sqrt(r.tau_edges_e[1:] * r.tau_edges_e[:-1]), r.relaxation_b, "")
    want = obs.main_peak(h)
    assert (np.isnan(r.tau_m) and want is None) or r.tau_m == pytest.approx(want)
    if want is not None:  # an interior bin, never the band edge
        nz = np.flatnonzero(r.relaxation_b > 0)
        k = int(np.argmin(abs(h.centres - want)))
        assert nz[0] < k < nz[-1]


# ----------------------------------------------------------------------------- workflows
def _common():
    import importlib
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflows"))
    try:
        return importlib.import_module("_common")
    finally:
        sys.path.pop(0)


def test_workflow_mapping_options_make_a_fibre_scene_in_its_own_folder():
    C = _common()
    p = C.parser("x")
    lines, tag = C.mapping_lines(p.parse_args(["--out", "o"]))
    assert (lines, tag) == ("", "")  # the contact scenes and stores of before, unchanged
    args = p.parse_args(["--out", "o", "--mapping", "fibre", "--crosslink", "elastic", "--crosslink-bending", "0.5"])
    lines, tag = C.mapping_lines(args)
    text = C.peptide_scene(40, [10.0], [4096], 2).replace("prune = true\n", lines, 1)
    n = parse_scene(text).network
    assert (n.mapping, n.crosslink, n.crosslink_bending, n.prune) == ("fibre", "elastic", 0.5, False)
    assert tag == "_fibre_elastic_0.5"


def test_workflow_refuses_fibre_options_with_the_contact_mapping(tmp_path, capsys):
    C = _common()
    args = C.parser("x").parse_args(["--out", str(tmp_path / "o"), "--crosslink", "welded"])
    with pytest.raises(SystemExit) as exc:
        C.run(args, "t", C.peptide_scene(40, [10.0], [4096], 2))
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "network.crosslink" in err[0]
    assert not (tmp_path / "o").exists()
