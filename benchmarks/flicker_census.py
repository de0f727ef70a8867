"""Census of the flicker in the peptide Monte Carlo: how much of it could be integrated out.

    python benchmarks/flicker_census.py [--size L] [--xi XI] [--mcs T [T ...]] [--seed S]

Grows one gel with the rejection-free kernel (theta = 0.525) and, at each time, classifies the
rate (accepted moves per attempt, summed over the catalogue) of the state:

- ``flip``: rotations with dN_hb = dN_hp = 0 (acceptance 1 both ways: a peptide with as many
  hydrogen bonds in two orientations flips between them), split by the peptide's bonds;
- ``fast other``: every other move above the pooling rate ``SLOW_RATE`` (mostly hops of
  peptides without hydrogen bonds along fibre surfaces);
- ``pooled``: the moves at or below it.

Each two-state flipper (one or more hydrogen bonds in either orientation) is then put in one of
four groups by the moves that read its orientation: its own hops and its rotation to the third
orientation, every move of a peptide on one of its six neighbours, every hop into an empty
neighbour. ``alone`` means each of those moves has the same rate list (``rate_classes``) in both
orientations of the flipper, so the flipper could be integrated out by itself (a two-state
chain whose surroundings do not see it: the condition of an exact lazy or MCAMC-type scheme);
``coupled`` means only the rotations of neighbouring peptides change list, i.e. it flickers
together with other flippers (an integration would need the joint chain of the cluster); ``hop``
means a fast hop nearby reads it (a diffusing peptide: no local chain holds it), alone or with
coupled rotations (``coupled+hop``).

The last columns bound what integrating the flicker out could buy: if the integrated flips cost
nothing and nothing else cost more, the events per attempt would fall by their rate share, so the
kernel's speed-up is at most ``1 / (1 - share)``: for the ``alone`` flippers, and for ``alone``
plus ``coupled`` (a cluster scheme). docs/peptide_model.md (section 4b, "Tried and dropped")
quotes this table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from nonaffine.model.generators import peptide as pep
from nonaffine.model.generators import peptide_mc as mc
from nonaffine.model.generators.peptide_kmc_catalogue import SLOW_RATE, _hop_index, _rot_index, rate_classes

GROUPS = ("alone", "coupled", "hop", "coupled+hop")


@njit(cache=True)
def _move_table(state_s, env_s, pos_p, nb_s6, acc_x, hop_x, rot_x):
    """Rate and list of the 8 stored moves of every peptide, and dN_hb of its two rotations."""
    n = pos_p.size
    rate = np.zeros((n, 8))
    cls = np.full((n, 8), -1, np.int64)
    dnh = np.zeros((n, 2), np.int64)
    for p in range(n):
        s = pos_p[p]
        es = np.int64(env_s[s])
        o = (es >> mc.SELF_SHIFT) - 1
        for m in range(6):
            ix = _hop_index(es, o, np.int64(env_s[nb_s6[s, m]]), m)
            if ix >= 0:
                rate[p, m] = acc_x[ix]
                cls[p, m] = hop_x[ix]
        for j in range(2):
            ix = _rot_index(es, o, (o + 1 + j) % 3)
            rate[p, 6 + j] = 3.0 * acc_x[ix]
            cls[p, 6 + j] = rot_x[ix]
            dnh[p, j] = ix // mc.N_DNP - 2
    return rate, cls, dnh


@njit(cache=True)
def _reading_classes(state_s, env_s, nb_s6, hop_x, rot_x, s_f, third, out):
    """Lists of the moves that read the orientation of the flipper on ``s_f``, into ``out``
    (a fixed order, so that two calls compare entry by entry); returns the entries written and
    a flag array telling which entries are rotations of a neighbouring peptide."""
    n = 0
    kind = np.zeros(out.size, np.int64)  # 0: flipper's own or a hop, 1: neighbour's rotation
    es = np.int64(env_s[s_f])
    o = (es >> mc.SELF_SHIFT) - 1
    for m in range(6):  # the flipper's hops, by slot
        ix = _hop_index(es, o, np.int64(env_s[nb_s6[s_f, m]]), m)
        out[n] = hop_x[ix] if ix >= 0 else -1
        n += 1
    out[n] = rot_x[_rot_index(es, o, third)]  # its rotation to the third orientation
    n += 1
    for k in range(6):
        w = nb_s6[s_f, k]
        ew = np.int64(env_s[w])
        if state_s[w] >= 0:  # a neighbouring peptide: all its moves, rotations by target
            ow = (ew >> mc.SELF_SHIFT) - 1
            for m in range(6):
                ix = _hop_index(ew, ow, np.int64(env_s[nb_s6[w, m]]), m)
                out[n] = hop_x[ix] if ix >= 0 else -1
                n += 1
            for q in range(3):
                out[n] = rot_x[_rot_index(ew, ow, q)] if q != ow else -1
                kind[n] = 1
                n += 1
        else:  # an empty neighbour: the hops into it
            for j in range(6):
                v = nb_s6[w, j]
                if state_s[v] >= 0:
                    ev = np.int64(env_s[v])
                    mv = (j + 3) % 6
                    ix = _hop_index(ev, (ev >> mc.SELF_SHIFT) - 1, ew, mv)
                    out[n] = hop_x[ix] if ix >= 0 else -1
                else:
                    out[n] = -1
                n += 1
    return n, kind


@njit(cache=True)
def _set_orientation(state_s, env_s, nb_s6, s, q):
    """Turn the peptide on ``s`` to ``q`` and update the environment words around it."""
    o = state_s[s]
    for k in range(6):
        d = k % 3
        w = nb_s6[s, k]
        if o == d:
            env_s[w] -= 1 << (2 * d)
        if q == d:
            env_s[w] += 1 << (2 * d)
    env_s[s] += (q - o) << mc.SELF_SHIFT
    state_s[s] = q


@njit(cache=True)
def _census(state_s, env_s, pos_p, nb_s6, rate, cls, dnh, hop_x, rot_x):
    """Group of every two-state flipper (-1: not one) and its flip rate."""
    n = pos_p.size
    group = np.full(n, -1, np.int64)
    a = np.empty(128, np.int64)
    b = np.empty(128, np.int64)
    for p in range(n):
        s = pos_p[p]
        es = np.int64(env_s[s])
        o = (es >> mc.SELF_SHIFT) - 1
        if ((es >> (2 * o)) & 3) == 0:
            continue  # no hydrogen bond: a free rotor, not a two-state flipper
        for j in range(2):
            if dnh[p, j] != 0:
                continue
            q = (o + 1 + j) % 3
            third = 3 - o - q
            na, kind = _reading_classes(state_s, env_s, nb_s6, hop_x, rot_x, s, third, a)
            _set_orientation(state_s, env_s, nb_s6, s, q)
            nb_, _ = _reading_classes(state_s, env_s, nb_s6, hop_x, rot_x, s, third, b)
            _set_orientation(state_s, env_s, nb_s6, s, o)
            coupled = False
            hop = False
            for i in range(na):
                if a[i] != b[i]:
                    if kind[i] == 1:
                        coupled = True
                    else:
                        hop = True
            group[p] = (1 if coupled else 0) + (2 if hop else 0)
            break
    return group


def census(size, xi, times, seed):
    snaps = pep.run_peptide_mc(size, 0.525, xi, times, seed, kernel="rejection-free")
    nb = mc.neighbour_table(size, size)
    acc = mc.acceptance_table(xi, 1.0)
    hop_x, rot_x, _ = rate_classes(acc)
    rows = []
    for snap in snaps:
        state = np.where(np.asarray(snap.occupied_yx).reshape(-1), np.asarray(snap.orient_yx).reshape(-1), -1).astype(
            np.int8
        )
        env = mc.environment(state, nb)
        pos = np.flatnonzero(state >= 0).astype(np.int64)
        rate, cls, dnh = _move_table(state, env, pos, nb, acc, hop_x, rot_x)
        tot = rate.sum()
        flip = np.zeros(rate.shape, bool)
        flip[:, 6:] = dnh == 0
        pooled = (rate > 0) & (rate <= SLOW_RATE)
        group = _census(state.copy(), env.copy(), pos, nb, rate, cls, dnh, hop_x, rot_x)
        flip_rate = (rate * flip).sum(1)
        share = {g: flip_rate[group == i].sum() / tot for i, g in enumerate(GROUPS)}
        rows.append(
            dict(
                mcs=snap.mcs,
                acceptance=tot / (12 * pos.size),
                flip=flip_rate.sum() / tot,
                fast_other=rate[(rate > SLOW_RATE) & ~flip].sum() / tot,
                pooled=rate[pooled].sum() / tot,
                flippers=int((group >= 0).sum()),
                **{f"n_{g}": int((group == i).sum()) for i, g in enumerate(GROUPS)},
                **share,
                bound_alone=1.0 / (1.0 - share["alone"]),
                bound_cluster=1.0 / (1.0 - share["alone"] - share["coupled"]),
            )
        )
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--xi", type=float, default=10.0)
    ap.add_argument("--mcs", type=int, nargs="+", default=[4096, 262144])
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    t0 = time.process_time()
    rows = census(a.size, a.xi, a.mcs, a.seed)
    print(
        f"# flicker census: L = {a.size}, theta = 0.525, xi = {a.xi:g}, seed {a.seed}, "
        f"rejection-free kernel; shares of the total rate; {time.process_time() - t0:.1f} CPU s"
    )
    print(
        f"{'MCS':>8} {'accept':>8} {'flip':>6} {'fast':>6} {'pooled':>7} {'flippers':>8} "
        + " ".join(f"{g:>12}" for g in GROUPS)
        + f" {'bound alone':>11} {'bound clus':>10}"
    )
    for r in rows:
        print(
            f"{r['mcs']:>8} {r['acceptance']:>8.2e} {r['flip']:>6.3f} {r['fast_other']:>6.3f} "
            f"{r['pooled']:>7.4f} {r['flippers']:>8} "
            + " ".join(f"{r['n_' + g]:>5} {r[g]:>6.3f}" for g in GROUPS)
            + f" {r['bound_alone']:>11.2f} {r['bound_cluster']:>10.2f}"
        )


if __name__ == "__main__":
    main()
