"""Rejection-free (n-fold way, Bortz-Kalos-Lebowitz) kernel of the peptide lattice Monte Carlo.

It samples the same stochastic process as the Metropolis kernel :func:`peptide_mc.sweep`, in
distribution, with the clock in attempted moves (so in MCS) exact.

One Metropolis attempt picks a move ``(p, m)`` uniformly among the ``12 N`` moves of the ``N``
peptides (slot ``m < 6``: hop along slot ``m``, refused if the target is occupied; ``m >= 6``:
rotation to orientation ``(o + 1 + (m & 1)) mod 3``) and accepts it with probability
``a(p, m) = min(1, exp(-dE))``. So each attempt is accepted with probability
``A = sum_{p,m} a(p, m) / (12 N)``, the number of attempts up to and including the next accepted
one is geometric, ``P(K = k) = (1 - A)^(k - 1) A``, and the accepted move is ``(p, m)`` with
probability ``a(p, m) / sum a``. This kernel draws ``K`` and then the move from that law: the
embedded chain of accepted moves and the attempt count between them are those of Metropolis.

The rate catalogue: ``a(p, m)`` takes one of the values of the Metropolis acceptance table
``acc_x`` (indexed by the change ``(dN_hb, dN_hp)`` of the contact counts). A peptide's moves are
stored as 8 (move id ``8 p + m``: six hops, then the rotations to ``o + 1`` and ``o + 2``); a
stored rotation stands for its three proposal slots, so its rate is ``3 a``. Each distinct
non-zero rate above ``SLOW_RATE`` is a class ``c`` with a list of its moves; the rates at or
below it share the last list, whose weight ``rate_c[-1]`` is the largest of them
(:func:`rate_classes`; ``rate_c`` decreasing). Every move is in one list or in none (a hop onto
an occupied site, or an acceptance that underflows to 0); list ``c`` holds its moves in
``list_cm[c, :n_c[c]]`` and each move's word ``cs_m`` its list and position (O(1) removal), so
the total weight ``sum_c n_c rate_c`` comes from integer counts (kept as a running total,
recomputed from the counts every ``RECOMPUTE_EVENTS`` events). A move drawn from the pooled
list is made with probability ``a(p, m) / rate_c[-1]``, else the attempt that drew it is a
rejected one (thinning: each attempt makes a pooled move with probability
``rate_c[-1] / (12 N) * a / rate_c[-1] = a / (12 N)``, as Metropolis), so the weights need only
bound the pooled rates and a move whose rate changes within the pool stays where it is.

After a move only moves near it change rate: a move of a peptide at ``u`` reads the
environment words of ``u`` and of its hop target, and those change at the sites of the move and
their neighbours. After a hop ``s -> t`` every move of the moved peptide and of the peptides on
the 8 other neighbours of s and t, and every hop into an empty one of those, is re-evaluated;
after a rotation at ``s`` only the bits of the old and new axes changed, so only the moves that
read them. Hops onto sites occupied before and after the event are in no list either way and
are not re-evaluated, nor twice the hops into an empty affected site of a peptide that is
re-evaluated in full (``NEAR_MJK``).

Memory: an event touches a few random places of the lattice, so the data are kept small and
local: peptides are numbered in site order at the switch (:func:`relabel`), the neighbour table
is uint16 when the indices allow (:func:`compact_neighbours`), a site's environment word and
its peptide share one int32 site word (``word_s``: one load), and a move's list and position
one int32 move word (``cs_m``).

Waiting times that run past the end of a call are carried (``pending_1``, with the running total
in ``carry_f``: :func:`new_carry`), so a run is the same bit for bit whatever the chunking of the
calls. Arrays as in :mod:`peptide_mc` (``s`` site, ``p`` peptide, ``m`` move id, ``c`` class,
``x`` acceptance table entry).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .peptide_kmc_catalogue import (  # noqa: F401 (re-exported: the catalogue's API)
    CS_MASK,
    CS_SHIFT,
    ENV_MASK,
    N_ATTEMPT,
    N_SLOTS,
    NEAR_MJK,
    PEP_SHIFT,
    ROT_WEIGHT,
    SLOW_RATE,
    _hop_index,
    _rot_index,
    build_catalogue,
    compact_neighbours,
    environment_of,
    rate_classes,
    relabel,
)
from .peptide_mc import N_DNP, NOCC_SHIFT, SELF_SHIFT, _step, _uniform, sweep

# rejection_free: Metropolis sweeps until a block of SWITCH_BLOCK_MCS accepts < SWITCH_ACCEPTANCE
SWITCH_ACCEPTANCE, SWITCH_BLOCK_MCS = 0.02, 64
RECOMPUTE_EVENTS = 256  # the running total rate is recomputed from the counts this often


@njit(cache=True)
def run(
    state_s,
    pos_p,
    word_s,
    nb_s6,
    rng,
    acc_x,
    hop_x,
    rot_x,
    rate_c,
    cs_m,
    list_cm,
    n_c,
    counts_2,
    pending_1,
    carry_f,
    n_attempts,
):
    """Advance the process by ``n_attempts`` Metropolis attempts; return the accepted moves.

    ``pending_1`` (2,) int64 and ``carry_f`` (1,) float (from :func:`new_carry`) are carried
    between calls: the attempts still to wait for the next accepted move (0: draw it), the
    events since the running total rate was recomputed, and that total. ``nb_s6`` may be the
    uint16 table of :func:`compact_neighbours`. ``counts_2 = [n_hb, n_hp]``, ``state_s``,
    ``pos_p`` and the catalogue (:func:`build_catalogue`: site words, move words, class lists)
    are updated; the environment words live in the site words (:func:`environment_of`).

    One function (~245 lines) on purpose: the loop body handles the arrays itself, because
    numba helpers that take arrays cost reference counting on every call, even inlined. The
    same loop split into nine ``inline="always"`` helpers (total rate, wait, move draw, hop,
    rotation, affected sites, full and single reclassification, class changes; the same random
    stream and catalogue to the bit) took 10-14 % more CPU: median of per-round ratios 1.10 and
    1.14 over 40 and 30 interleaved rounds of 1024 and 2048 MCS after 4^6 MCS at L = 256,
    xi = 10 (measured 2026-12-25, the variants loaded side by side in one process).
    """
    n_pep = pos_p.size
    n_total = float(N_ATTEMPT * n_pep)
    n_cls = rate_c.size
    n_hb = counts_2[0]
    n_hp = counts_2[1]
    accepted = 0
    left = np.int64(n_attempts)
    s0, s1, s2, s3 = rng[0], rng[1], rng[2], rng[3]
    aff_w = np.empty(8, np.int64)  # sites whose environment changed (occupancy unchanged)
    full_p = np.empty(9, np.int64)  # peptides to reclassify in full, and their sites
    full_u = np.empty(9, np.int64)
    hop_q = np.empty(48, np.int64)  # single hops to reclassify: peptide, site, slot
    hop_v = np.empty(48, np.int64)
    hop_k = np.empty(48, np.int64)
    sgl_m = np.empty(4, np.int64)  # single rotations to reclassify and their new classes
    sgl_c = np.empty(4, np.int64)
    cand_m = np.empty(9 * N_SLOTS + 48 + 4, np.int64)  # moves changing class and their new classes
    cand_c = np.empty(9 * N_SLOTS + 48 + 4, np.int64)
    tot = carry_f[0]
    since = pending_1[1]
    rate_min = rate_c[n_cls - 1]
    while True:
        # the running total rate, recomputed from the integer counts every RECOMPUTE_EVENTS
        # events (rounding drift below 1e-12 relative) and when it is below the smallest rate
        if since >= RECOMPUTE_EVENTS or tot < rate_min:
            tot = 0.0
            for c in range(n_cls):
                tot += n_c[c] * rate_c[c]
            since = 0
        wait = pending_1[0]
        if wait == 0:
            acc = tot / n_total  # acceptance probability of one attempt
            if acc <= 0.0:
                break  # frozen: no move can ever be accepted
            if acc >= 1.0:
                wait = 1
            else:  # geometric number of attempts up to the accepted one
                r, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
                u = 1.0 - _uniform(r)  # (0, 1]
                wait = np.int64(1.0 + min(np.floor(np.log(u) / np.log1p(-acc)), 4.0e18))
        if wait > left:
            pending_1[0] = wait - left
            break
        left -= wait
        pending_1[0] = 0
        since += 1
        # the move: class c with probability n_c rate_c / tot, then uniformly within c (the
        # same uniform number, rescaled)
        r, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
        x = _uniform(r) * tot
        cc = -1
        for c in range(n_cls):
            if n_c[c] > 0:
                cc = c
                y = x - n_c[c] * rate_c[c]
                if y < 0.0:
                    break
                x = y
        nc = n_c[cc]
        mid = np.int64(list_cm[cc, min(max(np.int64(x / rate_c[cc]), 0), nc - 1)])
        p = mid // N_SLOTS
        m = mid - N_SLOTS * p
        s = np.int64(pos_p[p])
        es = np.int64(word_s[s]) & ENV_MASK
        o = (es >> SELF_SHIFT) - 1
        if m < 6:
            t = np.int64(nb_s6[s, m])
            ix = _hop_index(es, o, np.int64(word_s[t]) & ENV_MASK, m)
            w_mv = acc_x[ix]
        else:
            q = (o + m - 5) % 3
            ix = _rot_index(es, o, q)
            w_mv = ROT_WEIGHT * acc_x[ix]
        if cc == n_cls - 1 and w_mv < rate_c[cc]:
            # a move of the pooled slow list (weight: the largest rate in it) is made with
            # probability its rate over that weight; otherwise this attempt was a rejected one
            r, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
            if _uniform(r) * rate_c[cc] >= w_mv:
                continue
        if m < 6:
            for k in range(6):
                dk = (1 << NOCC_SHIFT) + ((1 << (2 * o)) if k % 3 == o else 0)
                word_s[nb_s6[s, k]] -= dk
                word_s[nb_s6[t, k]] += dk
            # the peptide and its state move from s to t (an empty site's word has no peptide)
            dw = ((o + 1) << SELF_SHIFT) + (p << PEP_SHIFT)
            word_s[s] -= dw
            word_s[t] += dw
            state_s[s] = -1
            state_s[t] = o
            pos_p[p] = t
            # environments changed at s, t and their 8 other neighbours (slots are in angular
            # order: t's neighbours that are not s's are along m - 1, m, m + 1). Every
            # neighbour of s or t is one of these or the peptide itself, so the hops into s and
            # t are covered by the full reclassifications below.
            full_p[0] = p
            full_u[0] = t
            for j in range(6):
                aff_w[j] = nb_s6[s, j] if j != m else nb_s6[t, m]
            aff_w[6] = nb_s6[t, (m + 5) % 6]
            aff_w[7] = nb_s6[t, (m + 1) % 6]
            n_aff = 8
            t_new = t
            j_keep = 1
            n_full = 1
            n_hop = 0
            n_sgl = 0
        else:
            word_s[nb_s6[s, o]] -= 1 << (2 * o)
            word_s[nb_s6[s, o + 3]] -= 1 << (2 * o)
            word_s[nb_s6[s, q]] += 1 << (2 * q)
            word_s[nb_s6[s, q + 3]] += 1 << (2 * q)
            word_s[s] += (q - o) << SELF_SHIFT
            state_s[s] = q
            # environments changed at s (its own state) and, in the bits of direction d, at its
            # neighbours along d = o and d = q. A neighbour oriented d: all its moves; any other
            # peptide there: only its rotation to d; an empty neighbour: the hops into it of
            # peptides oriented d (the only moves that read those bits)
            full_p[0] = p
            full_u[0] = s
            n_full = 1
            n_hop = 0
            n_sgl = 0
            for j in range(4):
                d = o if j < 2 else q
                w = nb_s6[s, d + 3 * (j & 1)]
                ww = np.int64(word_s[w])
                ew = ww & ENV_MASK
                if ew >> SELF_SHIFT:
                    pw = ww >> PEP_SHIFT
                    ow = (ew >> SELF_SHIFT) - 1
                    if ow == d:
                        full_p[n_full] = pw
                        full_u[n_full] = w
                        n_full += 1
                    else:
                        sgl_m[n_sgl] = N_SLOTS * pw + (6 if d == (ow + 1) % 3 else 7)
                        sgl_c[n_sgl] = rot_x[_rot_index(ew, ow, d)]
                        n_sgl += 1
                else:
                    for k in range(6):
                        v = nb_s6[w, k]
                        wv = np.int64(word_s[v])
                        if ((wv >> SELF_SHIFT) & 3) == d + 1:
                            hop_q[n_hop] = wv >> PEP_SHIFT
                            hop_v[n_hop] = v
                            hop_k[n_hop] = (k + 3) % 6
                            n_hop += 1
            n_aff = 0
            t_new = -1
            j_keep = 0
        dnh = ix // N_DNP - 2
        n_hb += dnh
        n_hp += ix - (dnh + 2) * N_DNP - 6
        accepted += 1
        # after a hop, what to reclassify: all moves of the peptide on an affected site, or
        # every hop into an affected empty site
        for j in range(n_aff):
            w = aff_w[j]
            ww = np.int64(word_s[w])
            if (ww >> SELF_SHIFT) & 3:
                full_p[n_full] = ww >> PEP_SHIFT
                full_u[n_full] = w
                n_full += 1
            else:
                for k in range(6):
                    if NEAR_MJK[m, j, k]:  # v is s, t or an affected site: done in full
                        continue
                    v = nb_s6[w, k]
                    wv = np.int64(word_s[v])
                    if (wv >> SELF_SHIFT) & 3:
                        hop_q[n_hop] = wv >> PEP_SHIFT
                        hop_v[n_hop] = v
                        hop_k[n_hop] = (k + 3) % 6
                        n_hop += 1
        n_cand = 0
        for j in range(n_full):
            u_ = full_u[j]
            eu = np.int64(word_s[u_]) & ENV_MASK
            ou = (eu >> SELF_SHIFT) - 1
            base = N_SLOTS * full_p[j]
            for k in range(N_SLOTS):
                if k < 6:
                    v = np.int64(nb_s6[u_, k])
                    ixk = _hop_index(eu, ou, np.int64(word_s[v]) & ENV_MASK, k)
                    # a hop onto a site that was occupied before the event too was in no class
                    # and stays there: every target except the moved peptide's new site, for
                    # every peptide but the moved one (whose move ids now start from another
                    # site)
                    if ixk < 0 and v != t_new and j >= j_keep:
                        continue
                    c = np.int64(hop_x[ixk]) if ixk >= 0 else -1
                else:
                    c = np.int64(rot_x[_rot_index(eu, ou, (ou + k - 5) % 3)])
                mj = base + k
                if (np.int64(cs_m[mj]) & CS_MASK) - 1 != c:
                    cand_m[n_cand] = mj
                    cand_c[n_cand] = c
                    n_cand += 1
        for j in range(n_hop):
            v = hop_v[j]
            k = hop_k[j]
            ev = np.int64(word_s[v]) & ENV_MASK
            ixk = _hop_index(ev, (ev >> SELF_SHIFT) - 1, np.int64(word_s[nb_s6[v, k]]) & ENV_MASK, k)
            cand_m[n_cand] = N_SLOTS * hop_q[j] + k
            cand_c[n_cand] = hop_x[ixk] if ixk >= 0 else -1
            n_cand += 1
        for j in range(n_sgl):
            cand_m[n_cand] = sgl_m[j]
            cand_c[n_cand] = sgl_c[j]
            n_cand += 1
        # every class change of the event, in the order found: swap-remove from the old list,
        # append to the new one. Written out here, not a call of the catalogue's _set_class
        # (which keeps no total rate): a call costs 36 % more CPU over 0 -> 4^9 at L = 256 even
        # inlined (29.4 s against 40.1, measured 2026-12-23 with benchmarks/bench_peptide_mc.py
        # --kernels --long-runs --which rejection-free)
        for j in range(n_cand):
            mj = cand_m[j]
            c = cand_c[j]
            vj = np.int64(cs_m[mj])
            old = (vj & CS_MASK) - 1
            if old == c:
                continue
            if old >= 0:
                i = vj >> CS_SHIFT
                last = list_cm[old, n_c[old] - 1]
                list_cm[old, i] = last
                cs_m[last] = (i << CS_SHIFT) | (old + 1)
                n_c[old] -= 1
                tot -= rate_c[old]
            if c >= 0:
                i = n_c[c]
                list_cm[c, i] = mj
                cs_m[mj] = (i << CS_SHIFT) | (c + 1)
                n_c[c] += 1
                tot += rate_c[c]
            else:
                cs_m[mj] = 0
    rng[0], rng[1], rng[2], rng[3] = s0, s1, s2, s3
    counts_2[0] = n_hb
    counts_2[1] = n_hp
    pending_1[1] = since
    carry_f[0] = tot
    return accepted


def new_carry() -> tuple[np.ndarray, np.ndarray]:
    """The state :func:`run` carries between calls: ``pending_1`` (2,) int64 (attempts still to
    wait for the next event, 0: draw it; events since the total rate was recomputed) and
    ``carry_f`` (1,) float (the running total rate)."""
    return np.array([0, RECOMPUTE_EVENTS], np.int64), np.zeros(1)


def rejection_free(state, env, pos, nb, rng, acc, counts):
    """``advance(n_attempts) -> accepted``: the rejection-free kernel on this state.

    The arrays are those of :func:`peptide_mc.sweep` (state, environment, positions, neighbour
    table, random state, acceptance table, counts), updated in place by each call.

    While Metropolis accepts more than ``SWITCH_ACCEPTANCE`` of its attempts it is the faster of
    the two, so the run starts with Metropolis sweeps and switches for good to the n-fold way
    at the end of the first block of ``SWITCH_BLOCK_MCS`` MCS (blocks counted from time 0,
    whatever the snapshot times) below that acceptance. Both sample the same process and the
    switch depends on the past only, so the run samples it too; the switch time does not
    depend on how the calls are chunked, so neither do the snapshots.
    """
    n_pep = pos.size
    block = SWITCH_BLOCK_MCS * n_pep
    st = dict(now=0, acc_block=0, cat=None, switch=None)
    pending, carry = new_carry()
    nb_small = compact_neighbours(nb)
    hop_x, rot_x, rate_c = rate_classes(acc)

    def advance(n):
        done = 0
        while n > 0 and st["cat"] is None:
            step = min(n, block - st["now"] % block)
            a = int(sweep(state, env, pos, nb, rng, acc, counts, step))
            done += a
            st["acc_block"] += a
            st["now"] += step
            n -= step
            if st["now"] % block == 0:
                if st["acc_block"] < SWITCH_ACCEPTANCE * block:
                    relabel(pos)
                    st["switch"] = st["now"]
                    st["cat"] = build_catalogue(env, pos, nb, hop_x, rot_x, rate_c.size)
                st["acc_block"] = 0
        if n > 0:
            cat = st["cat"]
            done += run(
                state, pos, cat[0], nb_small, rng, acc, hop_x, rot_x, rate_c, *cat[1:], counts, pending, carry, n
            )
            environment_of(cat[0], env)  # keep the caller's environment words current
        return done

    advance.switch_attempts = lambda: st["switch"]  # attempts done before the switch, or None
    return advance
