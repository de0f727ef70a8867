"""BLAS threads: the library sets them per stage, so users do not have to.

OpenBLAS starts as many threads as there are cores and lets them spin. On a small shared machine
that is the wrong default for most of what this package does: sparse factorisations and the
small dense products of the Krylov routes run 1.9x slower with two threads than with one on an
idle two-core machine, and the whole README example 3-7x slower on a loaded one. A dense
eigen-decomposition of a few thousand degrees of freedom takes 0.65x the time with two threads
when the machine is idle, but it too spins on a loaded one, and its round-off then depends on the
core count: with two threads the modal route's per-frequency error estimate fell 1.7x below its
error against direct at 1e-9 (tests/test_defaults_extremes.py), so the default is one thread
everywhere (reproducible numbers) and ``--blas-threads 2`` buys the idle-machine speed-up. ``python benchmarks/bench_threads.py`` measures each stage with one thread
against the default, alternating in one run; the table is in docs/solvers.md ("BLAS threads").

Stages:

``"dense"``
    dense eigen-decompositions (the modal and pencil routes, ``compute_modes``): one thread.
``"sparse"``
    sparse factorisations, Krylov subspaces, Neumann series, KPM moments: one thread.

Override: the environment variable ``NONAFFINE_BLAS_THREADS`` (a positive integer, for every
stage), or :func:`set_blas_threads` (``None`` returns to the per-stage defaults), or the CLI's
``--blas-threads N``. Limits apply to BLAS only (``threadpoolctl`` ``user_api="blas"``); numba's
Monte Carlo kernels are single-threaded and unaffected.
"""

from __future__ import annotations

import contextlib
import functools
import os

from ..errors import InputError
from .strict_numbers import strict_int

ENV = "NONAFFINE_BLAS_THREADS"

_override: int | None = None


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


#: Threads per stage when nothing overrides them (None would mean every usable core).
STAGE_THREADS: dict[str, int | None] = {"dense": 1, "sparse": 1}


def _parse(value, what: str) -> int:
    try:
        n = value if isinstance(value, int) and not isinstance(value, bool) else strict_int(str(value).strip())
    except ValueError:
        raise InputError(f"{what} must be a positive integer, got {value!r}") from None
    if n < 1:
        raise InputError(f"{what} must be a positive integer, got {value!r}")
    return n


def set_blas_threads(n: int | None) -> None:
    """Use ``n`` BLAS threads in every stage from now on (``None``: the per-stage defaults)."""
    global _override
    _override = None if n is None else _parse(n, "BLAS threads")


def threads_for(stage: str) -> int:
    """The number of BLAS threads ``stage`` runs with, after the overrides."""
    if stage not in STAGE_THREADS:
        raise ValueError(f"unknown stage {stage!r}; stages: {sorted(STAGE_THREADS)}")
    if _override is not None:
        return _override
    env = os.environ.get(ENV)
    if env not in (None, ""):
        return _parse(env, ENV)
    n = STAGE_THREADS[stage]
    return usable_cores() if n is None else n


@functools.lru_cache(maxsize=1)
def _controller():
    """One threadpoolctl controller per process: building one scans the loaded libraries (a few
    ms), which at every solver entry tripled the time of a small ensemble member."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextlib.contextmanager
def blas_threads(stage: str):
    """Limit BLAS to the threads of ``stage`` inside the block (restored afterwards)."""
    n = threads_for(stage)
    with _controller().limit(limits=n, user_api="blas"):
        yield


def in_stage(stage: str):
    """Decorator: run the function inside :func:`blas_threads` of ``stage``."""

    def wrap(fn):
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            with blas_threads(stage):
                return fn(*args, **kwargs)

        return inner

    return wrap
