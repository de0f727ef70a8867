"""The crosslink braces of the fibre mapping (:mod:`.peptide_fibre`): central springs between
the arms of different fibres at a crosslink node (``crosslink = "welded"`` or ``"elastic"``),
the merging of springs in parallel on one node pair, and the braces changed later on a built
network (``with_brace_scale``, the pure kappa = 0 control ``central_force_control``); also the
mapping's parameter checks.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError

CROSSLINKS = ("hinged", "welded", "elastic")
BUNDLE_LAWS = {"coupled": 3, "decoupled": 1}  # exponent of n in the bending rigidity
DANGLING = ("keep", "trim")


def positive(name, value, *, allow_zero=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {value!r}")
    return v


def checked_parameters(periodic, E_f, crosslink, crosslink_bending, bundle, dangling):
    """The parameters of :func:`fibre_network` checked: ``(E_f, c_x)``, ``c_x`` None unless
    ``crosslink = "elastic"``; InputError for a bad one."""
    if periodic:
        raise InputError(
            "the fibre mapping has no periodic variant (its fibres are built with the "
            "cut across y); the periodic gel is snapshot_to_network(snap, periodic=True)"
        )
    E_f = positive("E_f", E_f)
    if crosslink not in CROSSLINKS:
        raise InputError(f"crosslink must be one of {', '.join(CROSSLINKS)}, got {crosslink!r}")
    if bundle not in BUNDLE_LAWS:
        raise InputError(f"bundle must be one of {', '.join(BUNDLE_LAWS)}, got {bundle!r}")
    if dangling not in DANGLING:
        raise InputError(f"dangling must be one of {', '.join(DANGLING)}, got {dangling!r}")
    c_x = None
    if crosslink == "elastic":
        if crosslink_bending is None:
            raise InputError('crosslink = "elastic" needs crosslink_bending (c_x, energy)')
        c_x = positive("crosslink_bending", crosslink_bending, allow_zero=True)
    elif crosslink_bending is not None:
        raise InputError(f'crosslink_bending applies to crosslink = "elastic" only, not {crosslink!r}')
    return E_f, c_x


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
    so k adds. A merged spring keeps the fibre of its segment and gets kind 2.

    Returns ``(i, j, k, l0, kind, fibre, k_fibre, k_brace)``: ``k_fibre`` and ``k_brace`` are the
    segment and brace parts of each merged k, summed separately (``kind_b == 1`` marks a brace),
    so either can be changed exactly later (:func:`with_brace_scale`, :func:`central_force_control`)."""
    brace = kind_b == 1
    lo, hi = np.minimum(i_b, j_b), np.maximum(i_b, j_b)
    key, first, inv = np.unique(lo * n + hi, return_index=True, return_inverse=True)
    if key.size == lo.size:
        return i_b, j_b, k_b, l0_b, kind_b, fibre_b, np.where(brace, 0.0, k_b), np.where(brace, k_b, 0.0)
    k = np.bincount(inv, weights=k_b, minlength=key.size)
    k_fibre = np.bincount(inv, weights=np.where(brace, 0.0, k_b), minlength=key.size)
    k_brace = np.bincount(inv, weights=np.where(brace, k_b, 0.0), minlength=key.size)
    multi = np.bincount(inv, minlength=key.size) > 1
    kind = kind_b[first].copy()
    kind[multi] = 2
    fib = -np.ones(key.size, np.int64)
    np.maximum.at(fib, inv, fibre_b)
    return i_b[first], j_b[first], k, l0_b[first], kind, fib, k_fibre, k_brace


# ------------------------------------------------------------------ the braces' part of k, later
def brace_parts(net):
    """``(k_fibre_b, k_brace_b)`` (B,) of a fibre-mapping network or any part of one (its rigid
    part, a component): the segment and the unscaled brace part of every bond's k, as
    :func:`merge_parallel` kept them, found by the bond's atom IDs (which subnetworks keep).
    NetworkError for a network without them (not from :func:`fibre_network`)."""
    from ...errors import NetworkError

    m = net.meta
    if m.get("mapping") != "fibre" or "bond_atoms_b" not in m:
        raise NetworkError("brace parts exist only on networks of the fibre mapping (fibre_network)")
    atoms = np.asarray(m["bond_atoms_b"], np.int64)
    big = int(max(atoms.max(initial=0), np.max(net.atom_id_n, initial=0))) + 1
    key = np.minimum(atoms[:, 0], atoms[:, 1]) * big + np.maximum(atoms[:, 0], atoms[:, 1])
    order = np.argsort(key)
    a, b = net.atom_id_n[net.i_b].astype(np.int64), net.atom_id_n[net.j_b].astype(np.int64)
    want = np.minimum(a, b) * big + np.maximum(a, b)
    pos = np.clip(np.searchsorted(key[order], want), 0, max(key.size - 1, 0))
    if key.size == 0 or not np.array_equal(key[order][pos], want):
        raise NetworkError("a bond of this network is not one of its fibre mapping's bonds")
    idx = order[pos]
    return np.asarray(m["k_fibre_b"], float)[idx], np.asarray(m["k_brace_b"], float)[idx]


def with_brace_scale(net, brace_scale: float):
    """The same network (same nodes, bonds, triplets) with every crosslink brace's stiffness
    ``brace_scale`` times the welded (or elastic) one: ``k = k_fibre + brace_scale k_brace``
    per bond, exactly what :func:`fibre_network` assembles for that ``brace_scale``. The recipe
    for one node set at every brace_scale: take the rigid part at ``brace_scale = 1`` and apply
    this to it. At the network's own brace_scale it is returned unchanged (bit for bit)."""
    from dataclasses import replace

    s = float(brace_scale)
    if not (math.isfinite(s) and s > 0):
        from ...errors import InputError

        raise InputError(f"brace_scale must be > 0 and finite, got {brace_scale!r}")
    k_fibre, k_brace = brace_parts(net)
    if s == float(net.meta.get("brace_scale", 1.0)):
        return net
    return replace(net, k_b=scaled_k(k_fibre, k_brace, s), meta={**net.meta, "brace_scale": s})


def scaled_k(k_fibre, k_brace, brace_scale: float):
    """Bond constants with the braces scaled (one formula for assembly and rescaling)."""
    return k_fibre + float(brace_scale) * k_brace


def central_force_control(net):
    """The pure kappa = 0 control of a fibre-mapping network: fibre bending *and* crosslink
    braces off, central forces of the fibre segments only, on the same nodes. A bond that was a
    brace alone is dropped; a bond where a brace and a segment were merged (``kind_b = 2``)
    keeps the segment's part of k exactly (the parts are kept apart at assembly); every bending
    triplet is dropped. Its floppy modes (many: every chain node between crosslinks moves
    sideways) are counted by the caller, e.g. ``count_floppy`` of its Hessian."""
    from dataclasses import replace

    k_fibre, _ = brace_parts(net)
    keep = k_fibre > 0
    none = np.zeros(0, np.int64)
    return replace(
        net,
        i_b=net.i_b[keep],
        j_b=net.j_b[keep],
        k_b=k_fibre[keep],
        l0_b=net.l0_b[keep],
        i_t=none,
        j_t=none,
        k_t=none,
        c_t=np.zeros(0),
        meta={**net.meta, "control": "central forces only: no fibre bending, no crosslink braces"},
    )
