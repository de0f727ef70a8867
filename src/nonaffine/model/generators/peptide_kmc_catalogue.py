"""The rate catalogue of the rejection-free peptide kernel (:mod:`peptide_kmc`): lists of moves
by rate, with the slow rates pooled in one thinned list, and the packed site and move words.

See :mod:`peptide_kmc` for the process and the exactness argument, and docs/peptide_model.md
(section 4b) for the layout and what it was measured to buy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .peptide_mc import N_DNP, NOCC_SHIFT, SELF_SHIFT

N_SLOTS = 8  # stored moves per peptide: 6 hops, then the rotations to o + 1 and o + 2
N_ATTEMPT = 12  # Metropolis proposals per peptide: 6 hops and 6 rotation slots (3 per target)
ROT_WEIGHT = 3.0  # each stored rotation stands for 3 of the 12 proposals
SLOW_RATE = 5e-4  # moves at or below this rate share one list (rate_classes), thinned in run
ENV_MASK, PEP_SHIFT = (1 << 11) - 1, 11  # site word: environment word, then the peptide
CS_MASK, CS_SHIFT = 255, 8  # move word: class + 1 (0: none), then the position in its list


def _near_table() -> np.ndarray:
    """``NEAR_MJK[m, j, k]``: after a hop along slot m, is the neighbour along slot k of the
    j-th affected site (see :func:`peptide_kmc.run`: ``s + e_j`` for ``j != m``, ``t + e_m``,
    ``t + e_(m-1)``, ``t + e_(m+1)``, with ``t = s + e_m``) one of s, t or the affected sites?
    Offsets on the infinite lattice: such a site is one of them on any periodic lattice too."""
    from .peptide_mc import OFFSETS_K2 as e

    out = np.zeros((6, 8, 6), np.bool_)
    for m in range(6):
        aff = [e[j] for j in range(6) if j != m]
        aff.insert(m, 2 * e[m])
        aff += [e[m] + e[(m + 5) % 6], e[m] + e[(m + 1) % 6]]
        near = {(0, 0), tuple(e[m])} | {tuple(a) for a in aff}
        for j, a in enumerate(aff):
            for k in range(6):
                out[m, j, k] = tuple(a + e[k]) in near
    return out


NEAR_MJK = _near_table()


def rate_classes(acc_x: np.ndarray, slow_rate: float = SLOW_RATE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lists of moves with equal rate, and one list pooling the slow rates.

    Parameters
    ----------
    acc_x : (65,) float
        Metropolis acceptance of every change of the contact counts
        (:func:`peptide_mc.acceptance_table`).
    slow_rate : float
        Every rate at or below it goes to the last list, whose weight is the largest of them
        (a bound: :func:`peptide_kmc.run` accepts a move drawn from it with its own rate over the bound).
        0: one list per distinct rate, no pooling.

    Returns
    -------
    hop_x, rot_x : (65,) int8
        List of a hop / a rotation with each table entry, ``-1`` where the acceptance is 0.
    rate_c : (C,) float
        Weight of each list in accepted moves per attempt times ``12 N``: the rate of its moves
        (the acceptance for a hop, 3 times the acceptance for a rotation: 3 of the 12 proposal
        slots), for the pooled last list the largest rate in it; decreasing.
    """
    acc_x = np.asarray(acc_x, float)
    rates = np.concatenate([acc_x, ROT_WEIGHT * acc_x])
    rate_c = np.unique(rates[rates > 0.0])[::-1].copy()
    n_fast = int(np.sum(rate_c > slow_rate))
    if n_fast < rate_c.size - 1:
        rate_c = rate_c[: n_fast + 1].copy()  # the largest slow rate bounds the pooled list
    cls = np.full(rates.size, -1, np.int8)
    for c, v in enumerate(rate_c):
        cls[rates == v] = c
    cls[(rates > 0.0) & (rates <= slow_rate)] = rate_c.size - 1
    return cls[: acc_x.size].copy(), cls[acc_x.size :].copy(), rate_c


@njit(inline="always")
def _hop_index(es, o, et, m):
    """Table index of the hop of a peptide (environment ``es``, orientation ``o``) to site ``t``
    (environment ``et``) along slot ``m``; ``-1`` if ``t`` is occupied."""
    if et >> SELF_SHIFT:
        return -1
    nh_s = (es >> (2 * o)) & 3
    nh_t = ((et >> (2 * o)) & 3) - (m % 3 == o)
    dnh = nh_t - nh_s
    dnp = ((et >> NOCC_SHIFT) - 1 - nh_t) - ((es >> NOCC_SHIFT) & 7) + nh_s
    return (dnh + 2) * N_DNP + dnp + 6


@njit(inline="always")
def _rot_index(es, o, q):
    dnh = ((es >> (2 * q)) & 3) - ((es >> (2 * o)) & 3)
    return (dnh + 2) * N_DNP - dnh + 6


@njit(inline="always")
def _set_class(mid, c, cs_m, list_cm, n_c):
    """Move ``mid`` to class ``c`` (``-1``: none): swap-remove from its list, append to c's."""
    # peptide_kmc.run writes these lines out again (with its running total rate) instead of
    # calling this: the call costs it 36 % more CPU even inlined (the comment there)
    v = np.int64(cs_m[mid])
    old = (v & CS_MASK) - 1
    if old == c:
        return
    if old >= 0:
        i = v >> CS_SHIFT
        last = list_cm[old, n_c[old] - 1]
        list_cm[old, i] = last
        cs_m[last] = (i << CS_SHIFT) | (old + 1)
        n_c[old] -= 1
    if c >= 0:
        j = n_c[c]
        list_cm[c, j] = mid
        cs_m[mid] = (j << CS_SHIFT) | (c + 1)
        n_c[c] += 1
    else:
        cs_m[mid] = 0


@njit(inline="always")
def _refresh_peptide(p, u, word_s, nb_s6, hop_x, rot_x, cs_m, list_cm, n_c):
    """Reclassify the 8 moves of peptide ``p`` on site ``u``."""
    es = np.int64(word_s[u]) & ENV_MASK
    o = (es >> SELF_SHIFT) - 1
    base = N_SLOTS * p
    for m in range(6):
        ix = _hop_index(es, o, np.int64(word_s[nb_s6[u, m]]) & ENV_MASK, m)
        c = hop_x[ix] if ix >= 0 else np.int8(-1)
        _set_class(base + m, c, cs_m, list_cm, n_c)
    _set_class(base + 6, rot_x[_rot_index(es, o, (o + 1) % 3)], cs_m, list_cm, n_c)
    _set_class(base + 7, rot_x[_rot_index(es, o, (o + 2) % 3)], cs_m, list_cm, n_c)


def build_catalogue(env_s, pos_p, nb_s6, hop_x, rot_x, n_classes):
    """The rate catalogue of a state (its site words included).

    Returns
    -------
    word_s : (n_sites,) int32 if N < 2**20, else int64
        Site word: the environment word of :func:`peptide_mc.environment` in bits 0-10
        (``ENV_MASK``) and the peptide on the site above (``word >> PEP_SHIFT``; 0 on an empty
        site), so one load gives a site's environment, occupancy and peptide.
    cs_m : (8 N,) int32 if 8 N < 2**23, else int64
        Class and list position of each move: ``(slot << CS_SHIFT) | (c + 1)``, 0 for a move in
        no class. Move id ``8 p + m``: hop along slot ``m < 6``, rotation to ``o + 1`` (6) or
        ``o + 2`` (7).
    list_cm : (C, 8 N) int32
        Move ids of each class in its first ``n_c[c]`` entries.
    n_c : (C,) int64
        Number of moves in each class.
    """
    n_pep = pos_p.size
    if n_classes >= CS_MASK:
        raise ValueError(f"{n_classes} rate classes: at most {CS_MASK - 1} fit the move word")
    word_s = np.asarray(env_s, np.int32 if n_pep < 2**20 else np.int64).copy()
    cs_m = np.zeros(N_SLOTS * n_pep, np.int32 if N_SLOTS * n_pep < 2**23 else np.int64)
    return (word_s, cs_m, *_fill_catalogue(word_s, cs_m, pos_p, nb_s6, hop_x, rot_x, n_classes))


@njit(cache=True)
def _fill_catalogue(word_s, cs_m, pos_p, nb_s6, hop_x, rot_x, n_classes):
    n_pep = pos_p.size
    for p in range(n_pep):
        word_s[pos_p[p]] += p << PEP_SHIFT
    list_cm = np.empty((n_classes, N_SLOTS * n_pep), np.int32)
    n_c = np.zeros(n_classes, np.int64)
    for p in range(n_pep):
        _refresh_peptide(p, pos_p[p], word_s, nb_s6, hop_x, rot_x, cs_m, list_cm, n_c)
    return list_cm, n_c


@njit(cache=True)
def environment_of(word_s, env_s):
    """Write the environment words held in the site words ``word_s`` into ``env_s``."""
    for s in range(word_s.size):
        env_s[s] = word_s[s] & ENV_MASK


def compact_neighbours(nb_s6: np.ndarray) -> np.ndarray:
    """The neighbour table as uint16 when every site index fits (L^2 <= 65536), else as is.

    The n-fold way touches a few random places of the lattice per event and is bound by the
    latency of the loads that miss the cache; at L = 256 the uint16 table (768 kB instead of
    1.5 MB) made it 11-15 % faster per event (docs/peptide_model.md, section 4b).
    """
    if nb_s6.size and int(nb_s6.max()) < 2**16:
        return nb_s6.astype(np.uint16)
    return nb_s6


def relabel(pos_p: np.ndarray) -> None:
    """Number the peptides in site order (in place), so that the catalogue entries of
    neighbouring peptides are near each other in memory. Peptide labels do not enter the
    process (a Metropolis attempt picks a peptide uniformly), so this changes no law."""
    pos_p.sort()
