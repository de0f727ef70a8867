"""Compiled kernels of the peptide lattice Monte Carlo (numba).

The lattice is an ``Lx x Ly`` triangular lattice in sheared coordinates: site ``s = iy * Lx + ix``
and the three lattice directions are ``e_0 = (1, 0)``, ``e_1 = (0, 1)``, ``e_2 = (-1, 1)`` in
``(ix, iy)``, periodic in both. The state of a site is ``-1`` (empty) or the orientation ``o`` in
``{0, 1, 2}`` of its peptide (the direction of its hydrogen bonds). A neighbour table ``nb_s6``
lists, per site, the neighbours along ``+e_0, +e_1, +e_2, -e_0, -e_1, -e_2`` (slot ``k``, direction
``k mod 3``).

Energy (kT), counted per occupied nearest-neighbour pair:

.. math:: E = -\\psi\\, N_{hb} - \\psi_h\\, N_{hp}

where a pair along direction ``d`` whose two peptides both have orientation ``d`` is a hydrogen
bond (counted in ``N_hb``) and every other occupied pair is hydrophobic (``N_hp``). The kernels
only ever track the integer counts, so the energy is exact and the bookkeeping is testable.

Random numbers come from xoshiro256** seeded by splitmix64, carried in a ``uint64[4]`` array, so
a run is reproducible bit for bit from its seed whatever the chunking of the calls.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# slot k -> lattice offset (dx, dy); slot k and k + 3 are opposite, direction k mod 3
OFFSETS_K2 = np.array([(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)], dtype=np.int64)

# acceptance table index: (dnh + 2) * N_DNP + (dnp + 6)
N_DNH, N_DNP = 5, 13


def neighbour_table(lx: int, ly: int) -> np.ndarray:
    """Neighbour sites ``nb_s6`` (Lx*Ly, 6) int32 of the periodic sheared triangular lattice."""
    iy, ix = np.divmod(np.arange(lx * ly), lx)
    nb = np.empty((lx * ly, 6), np.int32)
    for k, (dx, dy) in enumerate(OFFSETS_K2):
        nb[:, k] = ((iy + dy) % ly) * lx + (ix + dx) % lx
    return nb


def acceptance_table(psi: float, psi_h: float) -> np.ndarray:
    """Metropolis acceptance ``min(1, exp(-dE))`` for every change ``(dnh, dnp)`` of the counts."""
    dnh = np.arange(N_DNH) - 2
    dnp = np.arange(N_DNP) - 6
    de = -psi * dnh[:, None] - psi_h * dnp[None, :]
    with np.errstate(over="ignore"):
        return np.minimum(1.0, np.exp(-de)).reshape(-1)


# ------------------------------------------------------------------------------------------------
# random numbers: splitmix64 (seeding) and xoshiro256** (stream)

_M64 = (1 << 64) - 1


def seed_rng(seed: int) -> np.ndarray:
    """The xoshiro256** state (4,) uint64 for an integer seed, via splitmix64."""
    x = int(seed) & _M64
    out = np.empty(4, np.uint64)
    for i in range(4):
        x = (x + 0x9E3779B97F4A7C15) & _M64
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
        out[i] = np.uint64(z ^ (z >> 31))
    return out


@njit(inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(inline="always")
def _step(s0, s1, s2, s3):
    """One xoshiro256** step on a state held in registers: (result, s0, s1, s2, s3)."""
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    return result, s0, s1, s2, s3


@njit(inline="always")
def _next(rng):
    """One xoshiro256** step on a state held in an array (4,) uint64."""
    r, s0, s1, s2, s3 = _step(rng[0], rng[1], rng[2], rng[3])
    rng[0], rng[1], rng[2], rng[3] = s0, s1, s2, s3
    return r


@njit(inline="always")
def _below(r32, n):
    """Map a 32-bit random number to [0, n) by multiply-shift (bias below n / 2**32)."""
    return np.int64((r32 * np.uint64(n)) >> np.uint64(32))


@njit(inline="always")
def _uniform(r):
    return np.float64(r >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# ------------------------------------------------------------------------------------------------
@njit(cache=True)
def init_state(state_s, pos_p, rng):
    """Place ``len(pos_p)`` peptides on distinct random sites with random orientations."""
    n_sites = state_s.size
    perm = np.arange(n_sites)
    for p in range(pos_p.size):  # partial Fisher-Yates shuffle
        r = _next(rng)
        q = p + _below(r >> np.uint64(32), n_sites - p)
        perm[p], perm[q] = perm[q], perm[p]
        pos_p[p] = perm[p]
    state_s[:] = -1
    for p in range(pos_p.size):
        r = _next(rng)
        state_s[pos_p[p]] = np.int8(_below(r >> np.uint64(32), 3))


@njit(cache=True)
def count_contacts(state_s, nb_s6):
    """Numbers of hydrogen-bond and hydrophobic pairs ``(n_hb, n_hp)`` (each pair once)."""
    n_hb = 0
    n_hp = 0
    for s in range(state_s.size):
        o = state_s[s]
        if o < 0:
            continue
        for d in range(3):
            u = state_s[nb_s6[s, d]]
            if u < 0:
                continue
            if o == d and u == d:
                n_hb += 1
            else:
                n_hp += 1
    return n_hb, n_hp


# Site environment ``env_s`` (int16), kept up to date by :func:`sweep` so that a move reads two
# words instead of a dozen sites (the loop is bound by the latency of dependent loads):
#   bits 2d, 2d+1 (d = 0, 1, 2): neighbours along +-e_d whose orientation is d (0..2)
#   bits 6-8: occupied neighbours (0..6)
#   bits 9-10: the site's own state + 1 (0 empty, 1..3 orientation + 1)
NOCC_SHIFT, SELF_SHIFT = 6, 9


@njit(cache=True)
def environment(state_s, nb_s6):
    """The site environment ``env_s`` (N,) int16 of a state, computed from scratch."""
    env = np.zeros(state_s.size, np.int16)
    for s in range(state_s.size):
        e = (np.int64(state_s[s]) + 1) << SELF_SHIFT
        for k in range(6):
            u = state_s[nb_s6[s, k]]
            if u >= 0:
                e += 1 << NOCC_SHIFT
                d = k % 3
                if u == d:
                    e += 1 << (2 * d)
        env[s] = e
    return env


@njit(cache=True)
def sweep(state_s, env_s, pos_p, nb_s6, rng, acc_x, counts_2, n_moves):
    """Attempt ``n_moves`` Metropolis moves; update ``counts_2 = [n_hb, n_hp]``; return accepted.

    A move picks a peptide uniformly, then with probability 1/2 a hop along one of the six
    directions (rejected if the target is occupied) and with probability 1/2 a rotation to one
    of the two other orientations. Both proposals are symmetric, so Metropolis acceptance
    ``min(1, exp(-dE))`` satisfies detailed balance with respect to ``exp(-E)``.
    ``state_s`` and ``env_s`` (see :func:`environment`) are kept consistent.
    """
    n_pep = pos_p.size
    n_hb = counts_2[0]
    n_hp = counts_2[1]
    accepted = 0
    mask32 = np.uint64(0xFFFFFFFF)
    s0, s1, s2, s3 = rng[0], rng[1], rng[2], rng[3]
    for _ in range(n_moves):
        r, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
        p = _below(r >> np.uint64(32), n_pep)
        m = _below(r & mask32, 12)
        s = np.int64(pos_p[p])
        es = np.int64(env_s[s])
        o = (es >> SELF_SHIFT) - 1
        nh_s = (es >> (2 * o)) & 3
        if m < 6:  # hop along slot m
            t = np.int64(nb_s6[s, m])
            et = np.int64(env_s[t])
            if et >> SELF_SHIFT:
                continue
            # s (still occupied) is a neighbour of t, and on t's axis o if the hop is along o
            nh_t = ((et >> (2 * o)) & 3) - (m - 3 * (m >= 3) == o)
            dnh = nh_t - nh_s
            dnp = ((et >> NOCC_SHIFT) - 1 - nh_t) - ((es >> NOCC_SHIFT) & 7) + nh_s
            a = acc_x[(dnh + 2) * N_DNP + dnp + 6]
            if a < 1.0:
                u, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
                if _uniform(u) >= a:
                    continue
            for k in range(6):
                dk = (1 << NOCC_SHIFT) + ((1 << (2 * o)) if k % 3 == o else 0)
                env_s[nb_s6[s, k]] -= dk
                env_s[nb_s6[t, k]] += dk
            env_s[s] -= (o + 1) << SELF_SHIFT
            env_s[t] += (o + 1) << SELF_SHIFT
            state_s[s] = -1
            state_s[t] = o
            pos_p[p] = t
        else:  # rotation to (o + 1) or (o + 2) mod 3
            q = (o + 1 + (m & 1)) % 3
            dnh = ((es >> (2 * q)) & 3) - nh_s
            dnp = -dnh
            a = acc_x[(dnh + 2) * N_DNP + dnp + 6]
            if a < 1.0:
                u, s0, s1, s2, s3 = _step(s0, s1, s2, s3)
                if _uniform(u) >= a:
                    continue
            env_s[nb_s6[s, o]] -= 1 << (2 * o)
            env_s[nb_s6[s, o + 3]] -= 1 << (2 * o)
            env_s[nb_s6[s, q]] += 1 << (2 * q)
            env_s[nb_s6[s, q + 3]] += 1 << (2 * q)
            env_s[s] += (q - o) << SELF_SHIFT
            state_s[s] = q
        n_hb += dnh
        n_hp += dnp
        accepted += 1
    rng[0], rng[1], rng[2], rng[3] = s0, s1, s2, s3
    counts_2[0] = n_hb
    counts_2[1] = n_hp
    return accepted


@njit(cache=True)
def sample_state_histogram(state_s, env_s, pos_p, nb_s6, rng, acc_x, counts_2, n_samples, moves_between, hist_c):
    """Diagnostic for tiny lattices: histogram the state code every ``moves_between`` moves.

    The code of a state is ``sum_s (state_s + 1) 4**s``; ``hist_c`` must have ``4**n_sites``
    entries. Runs the same :func:`sweep` as production runs.
    """
    for _ in range(n_samples):
        sweep(state_s, env_s, pos_p, nb_s6, rng, acc_x, counts_2, moves_between)
        code = 0
        w = 1
        for s in range(state_s.size):
            code += (state_s[s] + 1) * w
            w *= 4
        hist_c[code] += 1
