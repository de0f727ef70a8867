"""The rejection-free (n-fold way) kernel samples the Metropolis process, clock included.

- bookkeeping: after runs of the kernel the environment words, the contact counts and the whole
  rate catalogue equal those rebuilt from scratch (so every class change was seen);
- exactness: on a 3 x 3 lattice with 3 peptides (2268 states) the distribution after n attempts
  is ``p0 P^n`` with ``P`` the one-attempt Metropolis matrix built here from the reference energy
  (:func:`lattice_contacts`); both kernels' mean energy and probability of a hydrogen bond match
  it at three times within 4 standard errors;
- ensembles: 20 seeds per kernel on a small lattice, energy and mean fibre length at three
  times, means within 4 combined standard errors (and the same comparison across two times
  does tell them apart, so the test can fail).
Fixed seeds: deterministic.
"""

import functools
import itertools

import numpy as np
import pytest

pytest.importorskip("numba")

from nonaffine.errors import InputError  # noqa: E402
from nonaffine.model.generators import peptide as pep  # noqa: E402
from nonaffine.model.generators import peptide_kmc as kmc  # noqa: E402
from nonaffine.model.generators import peptide_mc as mc  # noqa: E402
from nonaffine.pipeline.generate import generate_peptide  # noqa: E402


def _start(L, n_pep, seed):
    nb = mc.neighbour_table(L, L)
    state = np.empty(L * L, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = mc.seed_rng(seed)
    mc.init_state(state, pos, rng)
    env = mc.environment(state, nb)
    counts = np.array(mc.count_contacts(state, nb), np.int64)
    return nb, state, pos, rng, env, counts


class _Kmc:
    """The bare rejection-free kernel from the random initial state (no Metropolis start)."""

    def __init__(self, L, n_pep, xi, psi_h, seed, compact=True, slow_rate=kmc.SLOW_RATE):
        self.nb, self.state, self.pos, self.rng, self.env, self.counts = _start(L, n_pep, seed)
        self.acc = mc.acceptance_table(xi * psi_h, psi_h)
        self.hop_x, self.rot_x, self.rate_c = kmc.rate_classes(self.acc, slow_rate)
        self.cat = kmc.build_catalogue(self.env, self.pos, self.nb, self.hop_x, self.rot_x, self.rate_c.size)
        self.pending, self.carry = kmc.new_carry()
        # the table the production path uses (uint16 up to L = 256; int32 beyond)
        self.nb_run = kmc.compact_neighbours(self.nb) if compact else self.nb

    def advance(self, n):
        return kmc.run(
            self.state,
            self.pos,
            self.cat[0],
            self.nb_run,
            self.rng,
            self.acc,
            self.hop_x,
            self.rot_x,
            self.rate_c,
            *self.cat[1:],
            self.counts,
            self.pending,
            self.carry,
            n,
        )

    def rebuild(self):
        return kmc.build_catalogue(
            mc.environment(self.state, self.nb), self.pos, self.nb, self.hop_x, self.rot_x, self.rate_c.size
        )


@pytest.mark.parametrize(
    "L,n_pep,xi,psi_h,compact,slow_rate",
    [
        (3, 4, 2.0, 1.0, True, kmc.SLOW_RATE),
        (4, 9, 1.0, 1.0, True, kmc.SLOW_RATE),
        (16, 140, 10.0, 1.0, True, kmc.SLOW_RATE),
        (12, 70, 0.5, 2.0, True, kmc.SLOW_RATE),
        (16, 140, 10.0, 1.0, False, kmc.SLOW_RATE),
        (16, 140, 10.0, 1.0, True, 0.0),
        (16, 140, 5.0, 1.0, True, 1.0),
    ],
)
def test_catalogue_matches_a_rebuild(L, n_pep, xi, psi_h, compact, slow_rate):
    k = _Kmc(L, n_pep, xi, psi_h, seed=5, compact=compact, slow_rate=slow_rate)
    assert k.nb_run.dtype == (np.uint16 if compact else np.int32)
    total = 0
    for _ in range(15):
        total += k.advance(40 * n_pep)
        word_s, cs_m, list_cm, n_c = k.cat
        env = np.empty_like(k.env)
        kmc.environment_of(word_s, env)
        assert np.array_equal(env, mc.environment(k.state, k.nb))
        assert np.array_equal(k.state[k.pos] >= 0, np.ones(n_pep, bool))
        assert tuple(k.counts) == mc.count_contacts(k.state, k.nb)
        fresh = k.rebuild()
        # the site words hold the peptide on each site (0 on an empty one)
        assert np.array_equal(fresh[0], word_s)
        assert np.array_equal(word_s[k.pos] >> kmc.PEP_SHIFT, np.arange(n_pep))
        assert np.all(word_s[k.state < 0] >> kmc.PEP_SHIFT == 0)
        assert np.array_equal(fresh[1] & kmc.CS_MASK, cs_m & kmc.CS_MASK)
        assert np.array_equal(fresh[3], n_c)
        # the running total rate is the sum over the classes (no drift beyond rounding)
        assert k.carry[0] == pytest.approx(float(n_c @ k.rate_c), rel=1e-12, abs=1e-300)
        for c in range(k.rate_c.size):
            ids = list_cm[c, : n_c[c]]
            assert np.all((cs_m[ids] & kmc.CS_MASK) == c + 1)
            assert np.array_equal(cs_m[ids] >> kmc.CS_SHIFT, np.arange(n_c[c]))
    assert total > 50  # moves were made


def test_large_lattice_types():
    # N >= 65535 peptides: int32 neighbour table; int32 site and move words (N < 2**20,
    # 8 N < 2**23); a short run stays consistent
    k = _Kmc(360, 68040, 10.0, 1.0, seed=2)
    assert k.cat[0].dtype == np.int32 and k.cat[1].dtype == np.int32
    assert k.nb_run.dtype == np.int32
    assert k.advance(68040) > 0
    fresh = k.rebuild()
    assert np.array_equal(fresh[0], k.cat[0])
    assert np.array_equal(fresh[1] & kmc.CS_MASK, k.cat[1] & kmc.CS_MASK)
    assert np.array_equal(fresh[3], k.cat[3])


def test_compact_neighbours():
    nb = mc.neighbour_table(256, 256)
    small = kmc.compact_neighbours(nb)
    assert small.dtype == np.uint16 and np.array_equal(small, nb)
    assert kmc.compact_neighbours(mc.neighbour_table(257, 256)).dtype == np.int32


def test_near_table_is_the_affected_neighbourhood():
    # on a large lattice: the sites NEAR_MJK marks are exactly s, t and the 8 affected sites
    L = 9
    nb = mc.neighbour_table(L, L)
    s = 4 * L + 4
    for m in range(6):
        t = nb[s, m]
        aff = [nb[s, j] if j != m else nb[t, m] for j in range(6)]
        aff += [nb[t, (m + 5) % 6], nb[t, (m + 1) % 6]]
        near = {s, t, *aff}
        assert len(near) == 10
        for j, w in enumerate(aff):
            for k in range(6):
                assert kmc.NEAR_MJK[m, j, k] == (nb[w, k] in near)


@pytest.mark.parametrize("xi", [0.5, 3.0, 10.0])
def test_rate_classes(xi):
    acc = mc.acceptance_table(xi, 1.0)
    rates = np.concatenate([acc, 3.0 * acc])
    # one list per distinct rate
    hop_x, rot_x, rate_c = kmc.rate_classes(acc, 0.0)
    assert np.all(np.diff(rate_c) < 0)
    np.testing.assert_array_equal(rate_c[hop_x], acc)
    np.testing.assert_array_equal(rate_c[rot_x], 3.0 * acc)
    assert rate_c.size == np.unique(rates[rates > 0]).size
    # pooled: every rate above the threshold keeps its own list; the rates at or below it share
    # the last, whose weight is the largest of them (a bound of each)
    for slow in (kmc.SLOW_RATE, 1e-2, 1.0):
        hop_p, rot_p, rate_p = kmc.rate_classes(acc, slow)
        cls = np.concatenate([hop_p, rot_p])
        assert np.all((cls < 0) == (rates == 0)) and np.all(np.diff(rate_p) < 0)
        fast = rates > slow
        np.testing.assert_array_equal(rate_p[cls[fast]], rates[fast])
        pooled = (rates > 0) & ~fast
        if pooled.any():
            assert np.all(cls[pooled] == rate_p.size - 1)
            assert rate_p[-1] == rates[pooled].max()
        assert rate_p.size == np.unique(rates[fast]).size + (pooled.sum() > 0)


def test_rejection_free_is_chunking_invariant_and_checked():
    a = pep.run_peptide_mc(24, 0.5, 10.0, [50, 300, 900], seed=3, kernel="rejection-free")
    b = pep.run_peptide_mc(24, 0.5, 10.0, [900], seed=3, kernel="rejection-free")
    assert np.array_equal(a[-1].orient_yx, b[-1].orient_yx)
    assert a[-1].n_accepted == b[-1].n_accepted
    assert a[-1].recount() == (a[-1].n_hbond, a[-1].n_hydrophobic)
    with pytest.raises(InputError, match="kernel"):
        pep.run_peptide_mc(8, 0.5, 10.0, [1], seed=0, kernel="kmc")


def test_rejection_free_stream_is_pinned():
    # pinned like the Metropolis stream (test_peptide.py): ensembles resume by rerunning members,
    # so a member computed with this kernel must come out the same bit for bit (this run
    # switches from Metropolis to the n-fold way at 512 MCS and uses the pooled slow list)
    import zlib

    s = pep.run_peptide_mc(16, 0.5, 10.0, [1500], seed=1, kernel="rejection-free")[0]
    assert (zlib.crc32(s.orient_yx.tobytes()), s.n_accepted, s.n_hbond, s.n_hydrophobic) == (2505239375, 4189, 107, 142)


# ------------------------------------------------------------------------------------------------
@functools.cache
def _exact_chain(L, n_pep, xi, psi_h):
    """States, their energies and number of hydrogen bonds, and the one-attempt matrix P."""
    states = []
    for sites in itertools.combinations(range(L * L), n_pep):
        for ors in itertools.product(range(3), repeat=n_pep):
            o = -np.ones(L * L, np.int64)
            o[list(sites)] = ors
            states.append(tuple(o))
    index = {s: i for i, s in enumerate(states)}
    n_hb = np.empty(len(states))
    energy = np.empty(len(states))
    for i, s in enumerate(states):
        _, _, _, hb = pep.lattice_contacts(np.array(s).reshape(L, L))
        n_hb[i] = hb.sum()
        energy[i] = -xi * psi_h * hb.sum() - psi_h * (~hb).sum()
    iy, ix = np.divmod(np.arange(L * L), L)
    P = np.zeros((len(states), len(states)))
    w = 1.0 / (12 * n_pep)  # pick a peptide, then one of 12 proposals
    for i, s in enumerate(states):
        occ = [x for x in range(L * L) if s[x] >= 0]
        for x in occ:
            targets = []
            for dx, dy in pep.OFFSETS_K2:  # six hops
                y = ((iy[x] + dy) % L) * L + (ix[x] + dx) % L
                if s[y] >= 0:
                    targets.append(None)
                    continue
                t = list(s)
                t[y], t[x] = s[x], -1
                targets.append(tuple(t))
            for q in range(3):  # two rotations, three proposal slots each
                if q != s[x]:
                    t = list(s)
                    t[x] = q
                    targets += [tuple(t)] * 3
            for t in targets:
                if t is None:
                    P[i, i] += w
                    continue
                j = index[t]
                a = min(1.0, np.exp(-(energy[j] - energy[i])))
                P[i, j] += w * a
                P[i, i] += w * (1 - a)
    return states, index, energy, n_hb, P


@pytest.mark.parametrize("kernel", ["rejection-free", "pooled", "metropolis", "hybrid"])
def test_transient_distribution_is_exact_on_a_tiny_lattice(kernel, monkeypatch):
    # "hybrid": the production driver (kmc.rejection_free: Metropolis, then the n-fold way from
    # a relabelled state with the compact neighbour table), switching at the end of the first
    # block of 3 MCS = 9 attempts that accepted fewer than all of them: after the first time
    # (4 attempts), for most runs at 9, before the second (16)
    monkeypatch.setattr(kmc, "SWITCH_ACCEPTANCE", 1.0)
    monkeypatch.setattr(kmc, "SWITCH_BLOCK_MCS", 3)
    L, n_pep, xi, psi_h = 3, 3, 3.0, 1.0
    states, index, energy, n_hb, P = _exact_chain(L, n_pep, xi, psi_h)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, atol=1e-12)
    times = [4, 16, 64]  # attempts
    p = np.full(len(states), 1.0 / len(states))  # init_state: uniform sites and orientations
    exact = {}
    now = 0
    for t in times:
        for _ in range(t - now):
            p = p @ P
        now = t
        exact[t] = (p @ energy, p @ (n_hb > 0))
    runs = 4000
    switched = []
    e_rt = np.empty((runs, len(times)))
    h_rt = np.empty((runs, len(times)))
    for r in range(runs):
        if kernel in ("rejection-free", "pooled"):
            k = _Kmc(L, n_pep, xi, psi_h, seed=1000 + r, slow_rate=1.0 if kernel == "pooled" else kmc.SLOW_RATE)
            state, counts, advance = k.state, k.counts, k.advance
        elif kernel == "hybrid":
            nb, state, pos, rng, env, counts = _start(L, n_pep, 1000 + r)
            advance = kmc.rejection_free(state, env, pos, nb, rng, mc.acceptance_table(xi * psi_h, psi_h), counts)
        else:
            nb, state, pos, rng, env, counts = _start(L, n_pep, 1000 + r)
            acc = mc.acceptance_table(xi * psi_h, psi_h)

            def advance(n, nb=nb, state=state, env=env, pos=pos, rng=rng, acc=acc, counts=counts):
                return mc.sweep(state, env, pos, nb, rng, acc, counts, n)

        now = 0
        for j, t in enumerate(times):
            advance(t - now)
            now = t
            e_rt[r, j] = -xi * psi_h * counts[0] - psi_h * counts[1]
            h_rt[r, j] = counts[0] > 0
        if kernel == "hybrid":
            switched.append(advance.switch_attempts())
    for j, t in enumerate(times):
        for name, x in (("energy", e_rt[:, j]), ("P(hydrogen bond)", h_rt[:, j])):
            want = exact[t][0] if name == "energy" else exact[t][1]
            se = x.std(ddof=1) / np.sqrt(runs)
            assert abs(x.mean() - want) < 4 * se, (kernel, t, name, x.mean(), want, se)
    if kernel == "hybrid":  # the switch fell after the first time, mostly before the second
        assert all(s is not None and times[0] < s < times[2] for s in switched)
        assert sum(s < times[1] for s in switched) > 0.9 * runs
    # the three times are told apart (so the comparison above can fail)
    assert abs(exact[times[0]][0] - exact[times[2]][0]) > 8 * e_rt[:, 0].std() / np.sqrt(runs)


# ------------------------------------------------------------------------------------------------
def _ensemble(kernel, seeds, times, xi=5.0):
    e = np.empty((len(seeds), len(times)))
    f = np.empty_like(e)
    for i, seed in enumerate(seeds):
        for j, snap in enumerate(pep.run_peptide_mc(20, 0.525, xi, times, seed, kernel=kernel)):
            e[i, j] = snap.energy / snap.n_peptides
            f[i, j] = pep.structure_stats(snap).summary()["mean_fibre_length"]
    return e, f


def _assert_same_means(e_m, f_m, e_k, f_k, fibre_steps=True):
    """Means within 4 combined standard errors at every time; consecutive times resolved (the
    fibre length, with ``fibre_steps=False``, only between the first and the last time)."""
    n = len(e_m)

    def se(a):
        return a.std(axis=0, ddof=1) / np.sqrt(n)

    for name, a, b in (("energy", e_m, e_k), ("fibre length", f_m, f_k)):
        combined = np.hypot(se(a), se(b))
        diff = np.abs(a.mean(axis=0) - b.mean(axis=0))
        assert np.all(diff < 4 * combined), (name, a.mean(axis=0), b.mean(axis=0), combined)
    # ageing is resolved: consecutive times differ by far more than 4 SE, in both observables
    for a in (e_m, f_m) if fibre_steps else (e_m, f_m[:, :: f_m.shape[1] - 1]):
        step = np.abs(np.diff(a.mean(axis=0)))
        assert np.all(step > 4 * np.hypot(se(a)[1:], se(a)[:-1]))


def test_hybrid_kernel_matches_metropolis_across_its_switch():
    # the production rejection-free kernel: Metropolis blocks of 64 MCS, then the n-fold way for
    # good. At L = 20, xi = 10 the switch falls between 192 and 1280 MCS (at 256-384 for most
    # seeds): 128 MCS is before it for every seed, 384 MCS just after it for most, 2048 after
    seeds_m, seeds_k = range(1, 21), range(101, 121)
    times = [128, 384, 2048]
    switches = []
    for seed in seeds_k:
        L, n = 20, pep.n_peptides_for(20, 0.525)
        nb, state, pos, rng, env, counts = _start(L, n, seed)
        adv = kmc.rejection_free(state, env, pos, nb, rng, mc.acceptance_table(10.0, 1.0), counts)
        adv(times[-1] * n)
        switches.append(adv.switch_attempts() // n)
    assert min(switches) > times[0] and sum(s < times[1] for s in switches) >= 10, switches
    e_m, f_m = _ensemble("metropolis", seeds_m, times, xi=10.0)
    e_k, f_k = _ensemble("rejection-free", seeds_k, times, xi=10.0)
    _assert_same_means(e_m, f_m, e_k, f_k, fibre_steps=False)


def test_kernels_grow_the_same_structures(monkeypatch):
    # the bare n-fold way from the first MCS on (the default starts with Metropolis sweeps while
    # they accept more than 2 % of the attempts)
    monkeypatch.setattr(kmc, "SWITCH_ACCEPTANCE", 1.0)
    monkeypatch.setattr(kmc, "SWITCH_BLOCK_MCS", 1)
    times = [32, 256, 2048]
    e_m, f_m = _ensemble("metropolis", range(1, 21), times)
    e_k, f_k = _ensemble("rejection-free", range(101, 121), times)
    _assert_same_means(e_m, f_m, e_k, f_k)


# ------------------------------------------------------------------------------------------------
def test_cli_and_scene_select_the_kernel(tmp_path):
    from nonaffine.cli import build_parser
    from nonaffine.errors import SceneError
    from nonaffine.interop.io.lammps_data import read_lammps_data
    from nonaffine.pipeline.scene import parse_scene

    parser = build_parser()  # the peptide options are in nonaffine.cli.generate
    nets = {}
    for kernel in ("metropolis", "rejection-free"):
        out = tmp_path / f"{kernel}.data"
        args = parser.parse_args(
            [
                "generate",
                "peptide",
                "--size",
                "20",
                "--coverage",
                "0.525",
                "--xi",
                "10",
                "--mcs",
                "600",
                "--seed",
                "1",
                "--out",
                str(out),
                "--kernel",
                kernel,
            ]
        )
        assert args.kernel == kernel and args.func(args) == 0
        assert read_lammps_data(out).n_nodes > 0
        nets[kernel] = out.read_text()
    # other random numbers after the Metropolis start (switch near 320 MCS): another network
    assert nets["metropolis"] != nets["rejection-free"]
    with pytest.raises(InputError):  # the nonaffine parser raises InputError (exit 2 in main)
        parser.parse_args(
            [
                "generate",
                "peptide",
                "--size",
                "8",
                "--coverage",
                "0.5",
                "--xi",
                "3",
                "--mcs",
                "5",
                "--out",
                "x.data",
                "--kernel",
                "kmc",
            ]
        )
    scene = parse_scene('[network]\nsource = "peptide"\nkernel = "rejection-free"\n')
    assert scene.network.kernel == "rejection-free"
    assert parse_scene('[network]\nsource = "peptide"\n').network.kernel == "rejection-free"
    with pytest.raises(SceneError, match="network.kernel"):
        parse_scene('[network]\nsource = "peptide"\nkernel = "kmc"\n')


def test_default_is_rejection_free_at_every_entry_point(tmp_path):
    """The API, the scene and the command line each give, without a kernel named, the snapshot
    (and network) of kernel = "rejection-free", not Metropolis's: a run long enough that the two
    differ (L = 20, 600 MCS: the switch from the Metropolis start is near 320 MCS)."""
    from nonaffine.cli import main
    from nonaffine.model.generators.peptide_lattice import DEFAULT_KERNEL
    from nonaffine.pipeline.run import _source_network
    from nonaffine.pipeline.scene import parse_scene

    assert DEFAULT_KERNEL == "rejection-free" and pep.DEFAULT_KERNEL == DEFAULT_KERNEL
    args = (20, 0.525, 10.0, [600], 1)
    snap = {k: pep.run_peptide_mc(*args, kernel=k)[-1].orient_yx for k in pep.KERNELS}
    assert not np.array_equal(snap["rejection-free"], snap["metropolis"])  # the test can fail
    np.testing.assert_array_equal(pep.run_peptide_mc(*args)[-1].orient_yx, snap["rejection-free"])

    def written(how, **kw):  # generate_peptide, or the command line when ``how`` is "cli"
        out = tmp_path / f"{how}{kw.get('kernel', '')}.data"
        if how == "cli":
            extra = ["--kernel", kw["kernel"]] if kw else []
            assert (
                main(
                    [
                        "generate",
                        "peptide",
                        "--size",
                        "20",
                        "--coverage",
                        "0.525",
                        "--xi",
                        "10",
                        "--mcs",
                        "600",
                        "--seed",
                        "1",
                        "--no-progress",
                        "--out",
                        str(out),
                        *extra,
                    ]
                )
                == 0
            )
        else:
            generate_peptide(20, 0.525, 10.0, 600, seed=1, out=out, **kw)
        return out.read_text()

    for how in ("api", "cli"):
        default = written(how)
        assert default == written(how, kernel="rejection-free"), how
        assert default != written(how, kernel="metropolis"), how

    scene = '[network]\nsource = "peptide"\nsize = 20\nmcs = 600\nseed = 1\n'
    nets = {k: _source_network(parse_scene(scene + f'kernel = "{k}"\n')) for k in pep.KERNELS}
    net = _source_network(parse_scene(scene))
    same = lambda a, b: a.r_nc.shape == b.r_nc.shape and np.array_equal(a.r_nc, b.r_nc)  # noqa: E731
    assert same(net, nets["rejection-free"]) and not same(net, nets["metropolis"])


def test_store_of_the_old_default_is_refused_under_the_new_one(tmp_path, capsys):
    """An ensemble folder grown with Metropolis (the default before) resumed with a scene that
    names no kernel (now rejection-free): one line, exit 2, naming both kernels; naming
    kernel = "metropolis" resumes it (no member recomputed)."""
    from nonaffine.cli import main

    text = """[network]
source = "peptide"
kernel = "metropolis"
size = 20
coverage = 0.525
prune = true
[frequencies]
omega = [1e-4, 1e-2, 1.0]
[solver]
name = "direct"
[outputs]
figures = []
modes = false
[ensemble]
seeds = 1
xi = [10.0]
mcs = [600]
"""
    old, new = tmp_path / "old.toml", tmp_path / "new.toml"
    old.write_text(text)
    new.write_text(text.replace('kernel = "metropolis"\n', ""))
    out = tmp_path / "ens"
    assert main(["ensemble", str(old), "-o", str(out), "--serial", "-q"]) == 0
    (member,) = (out / "members").glob("*.npz")
    stamp = member.stat().st_mtime_ns
    capsys.readouterr()
    assert main(["ensemble", str(new), "-o", str(out), "--serial", "-q"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("nonaffine: error:"), err
    assert "grown with kernel = 'metropolis'" in err[0] and "asks for kernel = 'rejection-free'" in err[0]
    assert member.stat().st_mtime_ns == stamp  # nothing mixed in, nothing overwritten
    assert main(["ensemble", str(old), "-o", str(out), "--serial", "-q"]) == 0
    assert member.stat().st_mtime_ns == stamp
