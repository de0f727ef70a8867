"""Peptide gel networks from a lattice model of peptide self-assembly.

A documented reconstruction (docs/peptide_model.md) of the model of Rizzi, Head and Auer,
PRL 114, 078102 (2015): peptides on a periodic ``L x L`` triangular lattice, each with an
orientation (its hydrogen-bond direction, one of the three lattice directions), evolved by
Metropolis Monte Carlo (hops to empty neighbour sites and rotations). A snapshot is mapped to an
elastic :class:`~nonaffine.model.network.Network` (:func:`snapshot_to_network`) and characterised as
in the PRL (:func:`structure_stats`).

Lattice (sheared coordinates): site ``(ix, iy)``, index ``s = iy * L + ix``, position
``r = (ix + iy / 2, iy sqrt(3) / 2)``; directions ``e_0 = (1, 0)``, ``e_1 = (0, 1)``,
``e_2 = (-1, 1)`` in ``(ix, iy)``. Array suffixes as in the package docstring plus ``y, x``
(lattice row, column), ``p`` peptide, ``f`` fibre, ``h`` hydrogen-bonded chain, ``c`` crosslink,
``x`` crosslink gap.

Energy in kT, per occupied nearest-neighbour pair:

.. math:: E = -\\psi N_{hb} - \\psi_h N_{hp}, \\qquad \\psi = \\xi \\psi_h

The module is split by concern; everything public is importable from here:

- :mod:`.peptide` (this module): the driver, :func:`run_peptide_mc` (kernel selection) and
  :func:`map_snapshot` (the mapping by name); run, map and write is
  :func:`nonaffine.pipeline.generate.generate_peptide`;
- :mod:`.peptide_lattice`: constants and argument checks; :mod:`.peptide_snapshot`:
  :class:`LatticeSnapshot` and its ``.npz`` persistence; :mod:`.peptide_mapping`:
  :func:`lattice_contacts`, :func:`snapshot_to_network`; :mod:`.peptide_stats`:
  :class:`StructureStats`, :func:`structure_stats`; the command line is ``nonaffine.cli.generate``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ...errors import InputError
from .peptide_lattice import (  # noqa: F401
    AXIAL_D2,
    DEFAULT_KERNEL,
    KERNELS,
    MIN_SIZE,
    OFFSETS_K2,
    SQRT3_2,
    _check_int,
    _check_real,
    _check_size,
)
from .peptide_mapping import largest_block, lattice_contacts, snapshot_to_network  # noqa: F401
from .peptide_snapshot import LatticeSnapshot
from .peptide_stats import StructureStats, structure_stats  # noqa: F401

__all__ = [
    "DEFAULT_KERNEL",
    "KERNELS",
    "MAPPINGS",
    "LatticeSnapshot",
    "map_snapshot",
    "StructureStats",
    "largest_block",
    "lattice_contacts",
    "n_peptides_for",
    "run_peptide_mc",
    "snapshot_paths",
    "snapshot_to_network",
    "structure_stats",
]

CHUNK_MOVES = 1 << 22  # moves per compiled call: keeps the progress bar alive
MAPPINGS = ("contact", "fibre")  # docs/peptide_model.md, "Mappings"


def _mc():
    try:
        from . import peptide_mc
    except ImportError as exc:  # numba is a core dependency: a broken installation
        raise InputError(
            f"the peptide Monte Carlo needs numba ({exc}): pip install 'nonaffine' (numba>=0.59)"
        ) from None
    return peptide_mc


def n_peptides_for(size: int, coverage: float) -> int:
    """Number of peptides ``round(coverage L^2)`` (at least 1)."""
    size = _check_size(size)
    coverage = _check_real("coverage", coverage, low=0.0, high=1.0, low_open=True)
    return max(1, int(round(coverage * size * size)))


# ------------------------------------------------------------------------------------------------
def run_peptide_mc(
    size: int,
    coverage: float,
    xi: float,
    mcs_times,
    seed: int,
    psi_h: float = 1.0,
    progress: bool = False,
    kernel: str = DEFAULT_KERNEL,
) -> list[LatticeSnapshot]:
    """Run the lattice Monte Carlo and return snapshots at the requested times.

    Parameters
    ----------
    size : int
        Lattice side L (periodic L x L triangular lattice), at least 3.
    coverage : float
        Fraction of occupied sites, 0 < coverage <= 1; ``round(coverage L^2)`` peptides.
    xi : float
        Anisotropy ``psi / psi_h``; the hydrogen-bond strength is ``psi = xi psi_h``.
    mcs_times : sequence of int
        Strictly increasing snapshot times in MCS (0 is the random initial state).
    seed : int
        Seed, 0 <= seed < 2**63. The same seed gives the same snapshots bit for bit.
    psi_h : float
        Hydrophobic bond strength in kT.
    progress : bool
        Show a tqdm progress bar (in MCS) on stderr.
    kernel : {"rejection-free", "metropolis"}
        The rejection-free n-fold way (:func:`peptide_kmc.run`, after Metropolis while that
        accepts more than 2 % of its attempts; the default, :data:`DEFAULT_KERNEL`) or
        Metropolis attempts throughout (:func:`peptide_mc.sweep`, the default before): the same
        process in distribution, with the same clock in MCS, but other random numbers, so other
        snapshots for one seed once the first switch is made (docs/peptide_model.md, "Kernels").

    Returns
    -------
    list of LatticeSnapshot, one per time in ``mcs_times``.
    """
    size = _check_size(size)
    n_pep = n_peptides_for(size, coverage)
    xi = _check_real("xi", xi, low=0.0, low_open=True)
    psi_h = _check_real("psi_h", psi_h, low=0.0, low_open=True)
    seed = _check_int("seed", seed)
    if seed >= 2**63:
        raise InputError(f"seed must be below 2**63, got {seed}")
    if kernel not in KERNELS:
        raise InputError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    times = [_check_int("MCS time", t) for t in mcs_times]
    if not times:
        raise InputError("no snapshot times given")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise InputError(f"snapshot times must be strictly increasing, got {times}")

    k = _mc()
    nb = k.neighbour_table(size, size)
    state = np.empty(size * size, np.int8)
    pos = np.empty(n_pep, np.int32)
    rng = k.seed_rng(seed)
    k.init_state(state, pos, rng)
    env = k.environment(state, nb)
    counts = np.array(k.count_contacts(state, nb), np.int64)
    acc = k.acceptance_table(xi * psi_h, psi_h)
    params = dict(xi=xi, psi_h=psi_h, coverage=float(coverage), seed=seed)
    if kernel == "metropolis":

        def advance(n):
            return k.sweep(state, env, pos, nb, rng, acc, counts, n)
    else:
        from .peptide_kmc import rejection_free

        advance = rejection_free(state, env, pos, nb, rng, acc, counts)

    from tqdm.auto import tqdm

    snaps = []
    now = 0
    accepted = 0
    mcs_per_chunk = max(1, CHUNK_MOVES // n_pep)
    with tqdm(total=times[-1], unit="MCS", disable=not progress, desc="peptide MC", file=sys.stderr) as bar:
        for t_snap in times:
            while now < t_snap:
                step = min(mcs_per_chunk, t_snap - now)
                accepted += int(advance(step * n_pep))
                now += step
                bar.update(step)
            snaps.append(
                LatticeSnapshot(
                    orient_yx=state.reshape(size, size),
                    mcs=now,
                    n_hbond=int(counts[0]),
                    n_hydrophobic=int(counts[1]),
                    n_accepted=accepted,
                    **params,
                )
            )
    return snaps


# ------------------------------------------------------------------------------------------------
def map_snapshot(
    snap: LatticeSnapshot,
    mapping: str = "contact",
    *,
    E_f: float = 1.0,
    lateral_ratio: float | None = None,
    prune: bool = False,
    crosslink: str | None = None,
    crosslink_bending: float | None = None,
    bundle: str | None = None,
    dangling: str | None = None,
    brace_scale: float | None = None,
):
    """A snapshot's elastic network by the chosen mapping (docs/peptide_model.md, "Mappings").

    ``"contact"``: :func:`snapshot_to_network` (every contact a central spring, ``lateral_ratio``
    and ``prune`` = largest biconnected block). ``"fibre"``:
    :func:`nonaffine.model.generators.peptide_fibre.fibre_network` (bundles as beams, crosslinks as
    shared nodes: ``crosslink``, ``crosslink_bending``, ``bundle``, ``dangling``, ``brace_scale``). ``E_f`` is the
    fibre modulus of both. A parameter of the other mapping is an InputError (it would mean
    nothing); None means the mapping's default.
    """
    if mapping not in MAPPINGS:
        raise InputError(f"mapping must be one of {', '.join(MAPPINGS)}, got {mapping!r}")
    fibre = {"crosslink": crosslink, "crosslink_bending": crosslink_bending, "bundle": bundle, "dangling": dangling}
    fibre["brace_scale"] = brace_scale
    if mapping == "contact":
        given = [k for k, v in fibre.items() if v is not None]
        if given:
            raise InputError(f"{', '.join(given)} apply to the fibre mapping only, not mapping = 'contact'")
        return snapshot_to_network(
            snap, E_f=E_f, prune=prune, lateral_ratio=1.0 if lateral_ratio is None else lateral_ratio
        )
    if lateral_ratio is not None:
        raise InputError("lateral_ratio applies to the contact mapping only, not mapping = 'fibre'")
    if prune:
        raise InputError(
            "prune (largest biconnected block) applies to the contact mapping only; "
            "the fibre mapping has dangling = 'trim'"
        )
    from .peptide_fibre import fibre_network

    kw = {k: v for k, v in fibre.items() if v is not None and k != "crosslink_bending"}
    return fibre_network(snap, E_f=E_f, crosslink_bending=crosslink_bending, **kw)


def snapshot_paths(out, times) -> list[Path]:
    """Output file per snapshot: ``out`` itself for one time, ``STEM_t{T}SUFFIX`` for several."""
    out = Path(out)
    if len(times) == 1:
        return [out]
    return [out.with_name(f"{out.stem}_t{t}{out.suffix}") for t in times]
