"""The Hessian routes behind one function, and their cross-validation.

Routes (each returns the same 2N x 2N ``csr_matrix``: node order = ascending atom ID, x and y
interleaved, at the network's own positions, prestress included):

============== =========================================================== =================
route          how                                                         cost
============== =========================================================== =================
analytic       :func:`nonaffine.physics.hessian.assemble_hessian`                  O(N)
lammps         LAMMPS ``dynamical_matrix`` (binary), z dropped, masses      6N force calls,
               undone (:mod:`nonaffine.interop.lammps.dynmat`)                      72 N^2 bytes
lammps-colored central differences of LAMMPS forces, many atoms displaced   4 x colours
               at once by a distance-2 colouring (:mod:`~.lammps.colored`)  (~30-40) calls
ase            ``ase.vibrations.Vibrations`` with an ASE calculator that    6N + 1 calls,
               drives LAMMPS (:mod:`nonaffine.interop.io.ase_io`)                   dense 3N x 3N
phonopy        phonopy force constants from +-x, +-y displacements with     4N calls,
               LAMMPS forces, Gamma, no symmetry (:mod:`~.io.phonopy_io`)   72 N^2 bytes
============== =========================================================== =================

Tolerances (:data:`TOLERANCE`), on max |H - H_analytic| / max |H_analytic|: 1e-6 for every
finite-difference route. Measured errors are 1e-11 to 1e-9 with the default displacement
(1e-5 x the median bond length); 1e-6 leaves room for stiff prestressed networks while still
catching any wrong term (a missing bending term or a clamped angle errs by 1e-3 or more).
"""

from __future__ import annotations

import contextlib
import importlib.util
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path

import scipy.sparse as sp

from ..errors import InputError, LammpsError, NonaffineError

ROUTES = ("analytic", "lammps", "lammps-colored", "ase", "phonopy")

#: Largest relative deviation from ``analytic`` each route may show.
TOLERANCE = {"analytic": 1e-12, "lammps": 1e-6, "lammps-colored": 1e-6, "ase": 1e-6, "phonopy": 1e-6}

#: Largest network each route runs by default (the dense routes grow as N^2 in time and memory).
MAX_NODES = {"analytic": None, "lammps": 6000, "lammps-colored": None, "ase": 1000, "phonopy": 1600}

_NEEDS = {
    "lammps": ("lammps",),
    "lammps-colored": ("lammps",),
    "ase": ("lammps", "ase"),
    "phonopy": ("lammps", "phonopy"),
}


@dataclass(frozen=True)
class RouteInfo:
    """How one route made its Hessian.

    Attributes
    ----------
    route : str
    seconds : float
        Wall time of the whole route (setup, force evaluations, assembly).
    peak_bytes : int or None
        Peak memory above the starting point: the process's resident set (``VmHWM``, reset
        first) or, where that cannot be reset, Python allocations (tracemalloc); for LAMMPS run
        as a subprocess, the larger of that and the subprocess's own peak.
    n_force_calls : int or None
        Force evaluations (None for ``analytic``).
    detail : object
        The route's own info object (e.g. :class:`nonaffine.interop.lammps.colored.ColoredInfo`).
    rank, nprocs : int
        MPI rank and size of the in-process LAMMPS (0 and 1 when serial).
    """

    route: str
    seconds: float
    peak_bytes: int | None
    n_force_calls: int | None
    detail: object = None
    rank: int = 0
    nprocs: int = 1


# ------------------------------------------------------------------------------- memory
def _status_kb(key: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _release_free_heap() -> None:
    """Return freed heap memory to the system (glibc ``malloc_trim``), so that a block that
    reuses it still shows its growth in the resident set."""
    import ctypes
    import ctypes.util

    with contextlib.suppress(Exception):
        ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim(0)


class PeakMemory:
    """Context manager measuring peak memory of a block (``.peak_bytes`` afterwards): the growth
    of the resident set's high-water mark, or of Python's traced allocations where that mark
    cannot be reset."""

    def __enter__(self):
        self.peak_bytes = None
        self._rss = False
        _release_free_heap()
        try:
            with open("/proc/self/clear_refs", "w") as fh:
                fh.write("5")  # reset VmHWM to the current RSS (Linux >= 4.0)
            self._base = _status_kb("VmRSS")
            self._rss = self._base is not None and _status_kb("VmHWM") is not None
        except OSError:
            pass
        if not self._rss:
            self._tm = not tracemalloc.is_tracing()
            if self._tm:
                tracemalloc.start()
            tracemalloc.reset_peak()
            self._base = tracemalloc.get_traced_memory()[0]
        return self

    def __exit__(self, *exc):
        if self._rss:
            self.peak_bytes = max(0, (_status_kb("VmHWM") or 0) - self._base) * 1024
        else:
            self.peak_bytes = max(0, tracemalloc.get_traced_memory()[1] - self._base)
            if self._tm:
                tracemalloc.stop()
        return False


# ------------------------------------------------------------------------------- routes
def route_available(route: str) -> str | None:
    """None if ``route`` can run here, else why not (a missing package)."""
    if route not in ROUTES:
        raise InputError(f"unknown Hessian route '{route}' (choose from {', '.join(ROUTES)})")
    missing = missing_packages([route])
    if not missing:
        return None
    return f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} not installed (pip install 'nonaffine[{','.join(missing)}]')"


def missing_packages(routes) -> list[str]:
    """The packages the ``routes`` need that are not installed, in one list (each is also the
    name of its extra in pyproject.toml: lammps, ase, phonopy), so that one line names them all."""
    needed = dict.fromkeys(mod for r in routes for mod in _NEEDS.get(r, ()))
    return [mod for mod in needed if importlib.util.find_spec(mod) is None]


def hessian_from_route(
    net,
    route: str,
    *,
    data=None,
    nprocs: int = 1,
    delta: float | None = None,
    runner: str | None = None,
    max_nodes: int | None = None,
) -> tuple[sp.csr_matrix, RouteInfo]:
    """The Hessian of ``net`` by ``route``, and how it was made.

    Parameters
    ----------
    net : Network
    route : {'analytic', 'lammps', 'lammps-colored', 'ase', 'phonopy'}
    data : path, optional
        The LAMMPS data file ``net`` was read from: LAMMPS then reads this file, with its own
        coefficients, so the route also checks the reader. Default: write ``net`` to a
        temporary data file.
    nprocs : int
        MPI ranks for the ``lammps`` route's deck (``mpiexec -n nprocs lmp``). The other LAMMPS
        routes run in this process, on as many ranks as it was started with
        (``mpiexec -n P python ...``).
    delta : float, optional
        Finite-difference displacement (default 1e-5 x the median bond length).
    runner : {'python', 'deck'}, optional
        For ``lammps``: in-process, or ``inputs/dynmat.lmp``; default python when serial.
    max_nodes : int, optional
        Refuse larger networks (default :data:`MAX_NODES`); 0 means no limit.
    """
    why = route_available(route)
    if why:
        raise LammpsError(f"route '{route}' cannot run: {why}")
    limit = MAX_NODES[route] if max_nodes is None else (max_nodes or None)
    if limit is not None and net.n_nodes > limit:
        raise InputError(
            f"route '{route}' is limited to {limit} nodes (the network has "
            f"{net.n_nodes}): its cost grows as N^2; use lammps-colored"
        )
    t0 = time.perf_counter()
    rank, size, calls, detail, sub_peak = 0, 1, None, None, None
    with PeakMemory() as mem:
        if route == "analytic":
            from ..physics.hessian import assemble_hessian

            H = assemble_hessian(net)
        elif route == "lammps":
            from .lammps.dynmat import dynmat_hessian

            runner = runner or ("python" if nprocs == 1 else "deck")
            H, detail = dynmat_hessian(net, data=data, runner=runner, nprocs=nprocs, delta=delta)
            calls, sub_peak = detail.n_force_calls, detail.peak_rss_bytes
        elif route == "lammps-colored":
            from .lammps.colored import colored_hessian
            from .lammps.session import network_session

            with network_session(net, data=data) as s:
                H, detail = colored_hessian(s, net, step=delta)
            calls, rank, size = detail.n_force_calls, detail.rank, detail.nprocs
        elif route == "ase":
            from .route_ase import ase_hessian

            H, detail = ase_hessian(net, data=data, delta=delta)
            calls = detail.n_force_calls
        else:
            from .route_phonopy import phonopy_hessian

            H, detail = phonopy_hessian(net, data=data, delta=delta)
            calls = detail.n_force_calls
    peak = mem.peak_bytes
    if sub_peak is not None:
        peak = max(peak or 0, sub_peak)
    info = RouteInfo(
        route=route,
        seconds=time.perf_counter() - t0,
        peak_bytes=peak,
        n_force_calls=calls,
        detail=detail,
        rank=rank,
        nprocs=size,
    )
    return sp.csr_matrix(H), info


# ------------------------------------------------------------------------------- comparison
def relative_error(H, H_ref) -> float:
    """max |H - H_ref| / max |H_ref| (0 if both vanish)."""
    scale = abs(H_ref).max()
    diff = abs(sp.csr_matrix(H) - H_ref).max()
    return float(diff / scale) if scale > 0 else float(diff)


def symmetry_error(H, scale: float | None = None) -> float:
    """max |H - H^T| / scale (default max |H|)."""
    H = sp.csr_matrix(H)
    s = abs(H).max() if scale is None else scale
    d = abs(H - H.T).max()
    return float(d / s) if s > 0 else float(d)


@dataclass(frozen=True)
class CrossvalRow:
    """One route's result. ``status``: 'ok', 'FAIL' (above tolerance), 'error' (the route
    failed: ``note`` says why) or 'skipped' (cannot run here or too large: ``note``)."""

    route: str
    status: str
    seconds: float | None = None
    peak_bytes: int | None = None
    rel_error: float | None = None
    sym_error: float | None = None
    tolerance: float | None = None
    n_force_calls: int | None = None
    note: str = ""


@dataclass(frozen=True)
class Crossval:
    """A cross-validation table (:func:`crossval`); ``passed`` if no row is FAIL or error."""

    rows: tuple[CrossvalRow, ...]
    n_nodes: int
    rank: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """No route FAILed or raised (see :attr:`n_compared` for whether any was compared)."""
        return all(r.status in ("ok", "skipped") for r in self.rows)

    @property
    def n_compared(self) -> int:
        """Routes other than ``analytic`` that ran and were compared with it ('ok' or 'FAIL')."""
        return sum(r.route != "analytic" and r.status in ("ok", "FAIL") for r in self.rows)

    def row(self, route: str) -> CrossvalRow:
        return next(r for r in self.rows if r.route == route)

    def format(self) -> str:
        return format_table(self)


def crossval(
    net,
    *,
    routes=ROUTES,
    data=None,
    nprocs: int = 1,
    delta: float | None = None,
    tolerance: dict | None = None,
    max_nodes: dict | None = None,
) -> Crossval:
    """Run every route in ``routes`` and compare each with ``analytic``.

    A route that cannot run here (package missing) or exceeds its size limit is 'skipped'; one
    that raises is 'error' (its message in ``note``), which fails the cross-validation too.
    """
    from ..physics.hessian import assemble_hessian

    tol = {**TOLERANCE, **(tolerance or {})}
    limits = {**MAX_NODES, **(max_nodes or {})}
    for r in routes:
        route_available(r)  # unknown names are an InputError
    H_ref = assemble_hessian(net)
    scale = abs(H_ref).max()
    if any(r != "analytic" and route_available(r) is None for r in routes):
        _warm_up_lammps()
    rows, rank = [], 0
    for route in routes:
        why = route_available(route)
        lim = limits.get(route)
        if why is None and lim is not None and net.n_nodes > lim:
            why = f"{net.n_nodes} nodes > limit {lim}"
        if why:
            rows.append(CrossvalRow(route, "skipped", tolerance=tol[route], note=why))
            continue
        try:
            H, info = hessian_from_route(net, route, data=data, nprocs=nprocs, delta=delta, max_nodes=0)
        except (NonaffineError, OSError, ValueError, MemoryError) as exc:
            rows.append(CrossvalRow(route, "error", tolerance=tol[route], note=f"{type(exc).__name__}: {exc}"))
            continue
        rank = max(rank, info.rank)
        err = relative_error(H, H_ref)
        rows.append(
            CrossvalRow(
                route,
                "ok" if err <= tol[route] else "FAIL",
                seconds=info.seconds,
                peak_bytes=info.peak_bytes,
                rel_error=err,
                sym_error=symmetry_error(H, scale),
                tolerance=tol[route],
                n_force_calls=info.n_force_calls,
            )
        )
    return Crossval(
        rows=tuple(rows),
        n_nodes=net.n_nodes,
        rank=rank,
        meta={"data": None if data is None else str(data), "nprocs": nprocs},
    )


def _warm_up_lammps() -> None:
    """Load the LAMMPS library once, so that its ~30 MB are not charged to the first route."""
    from .lammps.library import new_lammps

    with contextlib.suppress(LammpsError):
        new_lammps(["-nocite", "-screen", "none", "-log", "none"]).close()


def _fmt_bytes(b) -> str:
    if b is None:
        return "-"
    for unit, f in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= f:
            return f"{b / f:.1f} {unit}"
    return f"{b} B"


def format_table(cv: Crossval) -> str:
    """The table as fixed-width text: route, status, time, peak memory, force calls,
    max |H - H_analytic| / max |H_analytic|, symmetry error, tolerance."""
    head = ("route", "status", "time [s]", "peak mem", "forces", "rel. error", "sym. error", "tolerance")
    lines = []
    for r in cv.rows:
        lines.append(
            (
                r.route,
                r.status,
                "-" if r.seconds is None else f"{r.seconds:.3f}",
                _fmt_bytes(r.peak_bytes),
                "-" if r.n_force_calls is None else str(r.n_force_calls),
                "-" if r.rel_error is None else f"{r.rel_error:.2e}",
                "-" if r.sym_error is None else f"{r.sym_error:.2e}",
                "-" if r.tolerance is None else f"{r.tolerance:.0e}",
            )
        )
    w = [max(len(h), *(len(x[k]) for x in lines)) if lines else len(h) for k, h in enumerate(head)]
    out = ["  ".join(h.ljust(w[k]) for k, h in enumerate(head)).rstrip()]
    out.append("  ".join("-" * x for x in w))
    for x in lines:
        out.append("  ".join(v.ljust(w[k]) for k, v in enumerate(x)).rstrip())
    notes = [f"  {r.route}: {r.note}" for r in cv.rows if r.note]
    if notes:
        out += ["notes:"] + notes
    missing = missing_packages(r.route for r in cv.rows if r.status == "skipped")
    if missing:  # every skipped route's packages, named together
        out.append(f"to run the skipped routes: pip install 'nonaffine[{','.join(missing)}]'")
    return "\n".join(out)


def save_npz_atomic(path, H) -> None:
    """``scipy.sparse.save_npz`` to ``path`` through a temporary file and a rename."""
    from ..util.atomic import atomic_path

    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as fh:
        sp.save_npz(fh, sp.csr_matrix(H))


__all__ = [
    "ROUTES",
    "TOLERANCE",
    "MAX_NODES",
    "RouteInfo",
    "Crossval",
    "CrossvalRow",
    "hessian_from_route",
    "crossval",
    "format_table",
    "relative_error",
    "symmetry_error",
    "route_available",
    "save_npz_atomic",
    "PeakMemory",
]
