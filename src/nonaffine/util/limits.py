"""Sizes that cannot fit in memory are refused before anything is allocated.

Each ``*_bytes`` function is a LOWER estimate of the memory a request needs (the arrays that
must exist whatever the route), so a refusal is never wrong: if the estimate exceeds the memory
of this machine (physical RAM, or the cgroup limit when lower), the request cannot run.
:func:`memory_problem` returns the message to put in an error naming the field or option.
"""

from __future__ import annotations

import os

#: Lower estimate per network node: coordinates (16 B), ~3 bonds and ~3 bending triplets of
#: 4 words each (192 B), and the sparse Hessian, ~19 neighbours x 4 entries x 12 B (~900 B).
NODE_BYTES = 1000
#: Per frequency: omega, G', G'', Gamma and their ratios, float64 (8 arrays).
FREQUENCY_BYTES = 64
#: Per histogram bin: edges, counts and densities, float64 (4 arrays).
BIN_BYTES = 32


def available_memory() -> int:
    """Bytes of memory this process may use: physical RAM, or the cgroup v2 limit if lower."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        total = 2**63
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            text = fh.read().strip()
        if text.isdigit():
            total = min(total, int(text))
    except OSError:
        pass
    return total


def format_bytes(n: float) -> str:
    """``n`` bytes as '1.2 GB' (decimal units)."""
    for unit, scale in (("EB", 1e18), ("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def memory_problem(nbytes: float, what: str) -> str | None:
    """The refusal message when ``nbytes`` (a lower estimate for ``what``) cannot fit, else None."""
    have = available_memory()
    if nbytes <= have:
        return None
    return f"{what} needs at least {format_bytes(nbytes)} of memory, more than this machine's {format_bytes(have)}"


def lattice_bytes(n_nodes: float) -> float:
    return float(n_nodes) * NODE_BYTES


def frequencies_bytes(n: float) -> float:
    return float(n) * FREQUENCY_BYTES


def response_bytes(n_omega: float, n_dof: float, *, modal: bool) -> float:
    """The arrays of a response at ``n_omega`` frequencies for ``n_dof`` degrees of freedom: every
    route forms U (n_omega, n_dof) complex (16 bytes each); the modal and pencil routes also form
    the in-phase and out-of-phase amplitudes and their denominator, (n_omega, n_modes) floats."""
    per = 16.0 + (3 * 8.0 if modal else 0.0)
    return per * float(n_omega) * float(n_dof)


def bins_bytes(n: float) -> float:
    return float(n) * BIN_BYTES


def slow_modes_bytes(k: float, n_dof: float | None = None) -> float:
    """K mode vectors of n_dof >= K + 1 entries each (float64)."""
    n = float(k) + 1 if n_dof is None else float(n_dof)
    return 8.0 * float(k) * n


def seeds_bytes(n_seeds: float, n_frequencies: float, n_bins: float) -> float:
    """One member result per seed: its spectra (6 columns) and two histograms, float64,
    and the seed itself (a Python int in a tuple, 36 B)."""
    return float(n_seeds) * (36 + 8 * (6 * float(n_frequencies) + 2 * float(n_bins)))
