"""The crosslink braces of the fibre mapping (:mod:`.peptide_fibre`): central springs between
the arms of different fibres at a crosslink node (``crosslink = "welded"`` or ``"elastic"``),
and the merging of springs in parallel on one node pair.
"""

from __future__ import annotations

import math

import numpy as np


def crosslink_braces(i_b, j_b, fibre_b, shared_n, r_nc, L, k_f, kind, c_x):
    """Central springs between adjacent arms of different fibres at every crosslink node.

    Returns (i, j, k, l0) of the braces. Arms are the chain neighbours of the node in each fibre
    (from the segments ``i_b, j_b`` of fibre ``fibre_b``); around the node they are sorted by
    angle and every consecutive pair of arms of different fibres less than 180 degrees apart is
    braced (all four pairs where two fibres cross, two where one ends on the other, one at a
    corner).
    """
    bi, bj, bk, bl = [], [], [], []
    members = {int(x): [] for x in np.flatnonzero(shared_n >= 2)}
    if not members:
        return (np.zeros(0, np.int64),) * 2 + (np.zeros(0),) * 2
    for i, j, f in zip(i_b.tolist(), j_b.tolist(), fibre_b.tolist()):
        if i in members:
            members[i].append((f, j))
        if j in members:
            members[j].append((f, i))
    for x, nbrs in members.items():
        arms = []  # (angle, fibre, node)
        for f, j in nbrs:
            v = r_nc[j] - r_nc[x]
            v[0] -= L * np.round(v[0] / L)
            arms.append((math.atan2(v[1], v[0]), int(f), int(j)))
        arms.sort()
        if len(arms) < 2:
            continue
        seen = set()
        for p in range(len(arms)):
            (ang1, f1, n1), (ang2, f2, n2) = arms[p], arms[(p + 1) % len(arms)]
            gap = (ang2 - ang1) % (2 * math.pi)
            if f1 == f2 or not 1e-9 < gap < math.pi - 1e-9 or (min(n1, n2), max(n1, n2)) in seen:
                continue
            seen.add((min(n1, n2), max(n1, n2)))
            v = r_nc[n2] - r_nc[n1]
            v[0] -= L * np.round(v[0] / L)
            if kind == "welded":
                k = float(min(k_f[f1], k_f[f2]))
            else:
                k = c_x / math.cos(gap / 2) ** 2
            bi.append(n1)
            bj.append(n2)
            bk.append(k)
            bl.append(float(np.linalg.norm(v)))
    return (np.array(bi, np.int64), np.array(bj, np.int64), np.array(bk, float), np.array(bl, float))


def merge_parallel(i_b, j_b, k_b, l0_b, kind_b, fibre_b, n):
    """One spring per node pair: springs on the same pair (a brace along another fibre's
    segment where crosslinks are next to each other) are in parallel at the same rest length,
    so k adds. A merged spring keeps the fibre of its segment and gets kind 2."""
    lo, hi = np.minimum(i_b, j_b), np.maximum(i_b, j_b)
    key, first, inv = np.unique(lo * n + hi, return_index=True, return_inverse=True)
    if key.size == lo.size:
        return i_b, j_b, k_b, l0_b, kind_b, fibre_b
    k = np.bincount(inv, weights=k_b, minlength=key.size)
    multi = np.bincount(inv, minlength=key.size) > 1
    kind = kind_b[first].copy()
    kind[multi] = 2
    fib = -np.ones(key.size, np.int64)
    np.maximum.at(fib, inv, fibre_b)
    return i_b[first], j_b[first], k, l0_b[first], kind, fib
