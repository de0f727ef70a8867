"""Run the decks of ``inputs/`` with the ``lmp`` executable, serially or under ``mpiexec``.

``lmp`` is the wheel's wrapper (it sets the library path for ``libmpi.so.12`` itself), so no
environment needs preparing. A failed run raises :class:`LammpsRunError` carrying the first
``ERROR`` line LAMMPS printed.
"""

from __future__ import annotations

import os
import re
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from .library import clean_lammps_message, find_executable
from .paths import SafeDir, is_verbatim, potentials_dir
from .session import LammpsRunError


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out += [int(x) for x in fh.read().split()]
    except OSError:
        pass
    return out


def _hwm_kb(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def wait_watching_memory(proc: subprocess.Popen, *, interval: float = 0.02, timeout: float | None = None) -> int | None:
    """Wait for ``proc``; return the summed peak resident set (bytes) of its process tree.

    Each process's high-water mark (``VmHWM``) is sampled every ``interval`` seconds while it
    runs, and the marks are summed over the tree (``lmp`` wrapper, ``mpiexec``, every rank).
    ``wait4``'s ``ru_maxrss`` cannot be used: Linux starts a forked child's mark at the parent's
    resident set, so it reports this (possibly large) Python process instead. Returns None
    where ``/proc`` is not available. Raises ``subprocess.TimeoutExpired`` after ``timeout``.
    """
    peak: dict[int, int] = {}
    seen_proc = os.path.isdir(f"/proc/{proc.pid}")
    t_end = None if timeout is None else time.monotonic() + timeout
    while proc.poll() is None:
        stack = [proc.pid]
        while stack:
            pid = stack.pop()
            kb = _hwm_kb(pid)
            if kb is not None:
                peak[pid] = max(peak.get(pid, 0), kb)
            stack += _children(pid)
        if t_end is not None and time.monotonic() > t_end:
            raise subprocess.TimeoutExpired(proc.args, timeout)
        time.sleep(interval)
    return 1024 * sum(peak.values()) if seen_proc and peak else None


@dataclass(frozen=True)
class DeckResult:
    """A finished deck: its screen output, wall time, ranks and the peak resident memory of
    its process tree (bytes, :func:`wait_watching_memory`; None where not measurable)."""

    output: str
    seconds: float
    nprocs: int
    peak_rss_bytes: int | None

    def printed(self, prefix: str = "nonaffine:") -> list[str]:
        """Lines the deck printed that start with ``prefix``."""
        return [ln.strip() for ln in self.output.splitlines() if ln.strip().startswith(prefix)]


def lammps_command(deck, variables: dict, *, nprocs: int = 1) -> list[str]:
    """The command line that runs ``deck`` with ``-var`` settings on ``nprocs`` ranks."""
    cmd = [find_executable("lmp"), "-nocite", "-in", str(deck)]
    for k, v in variables.items():
        cmd += ["-var", str(k), str(v)]
    if nprocs > 1:
        cmd = [find_executable("mpiexec"), "-n", str(int(nprocs))] + cmd
    return cmd


def _first_error(text: str) -> str | None:
    lines = text.splitlines()
    for k, ln in enumerate(lines):
        if re.match(r"^\s*ERROR", ln):
            block = [ln] + [x for x in lines[k + 1 : k + 3] if x.startswith("Last input line")]
            return clean_lammps_message("\n".join(block))
    return None


def _safe_variables(variables: dict, safe: SafeDir, cwd) -> tuple[dict, list]:
    """``variables`` with every file name LAMMPS would misread replaced by a plain one.

    A :class:`~pathlib.Path` value whose name is not verbatim (:func:`.paths.is_verbatim`) is
    linked into ``safe`` when it exists (an input) or written there and moved afterwards (an
    output; the list of (written, destination) pairs is returned). Any other value must be
    verbatim already: a ``$``, ``#``, quote or blank would be LAMMPS syntax, so it is refused.
    """
    out, moves = {}, []
    for k, v in variables.items():
        if isinstance(v, os.PathLike):
            p = Path(v)
            if is_verbatim(p):
                out[k] = str(p)
                continue
            p = (Path(cwd) if cwd is not None else Path.cwd()) / p
            if p.exists():
                out[k] = str(safe.input(p, f"var_{k}{''.join(p.suffixes[-1:])}"))
            else:
                w = safe.output(f"out_{k}")
                out[k] = str(w)
                moves.append((w, p))
            continue
        text = str(v)
        if not is_verbatim(text):
            raise LammpsRunError(
                f"LAMMPS variable {k} = {text!r} would be read as LAMMPS "
                "syntax (blank, quote, '#' or '$'); pass file names as Path"
            )
        out[k] = text
    return out, moves


def run_deck(deck, variables: dict, *, nprocs: int = 1, cwd=None, timeout: float | None = None) -> DeckResult:
    """Run ``lmp -in deck -var ...`` (under ``mpiexec -n nprocs`` if nprocs > 1).

    ``variables`` gains ``pot`` (the shared include files) unless given. File names are passed
    as :class:`~pathlib.Path` values: any name works (blanks, quotes, ``#``, ``$``), as LAMMPS
    only ever sees plain names (:func:`_safe_variables`). The log goes to a temporary file that
    is removed afterwards.
    """
    with SafeDir(prefix="nonaffine-deck-") as safe:
        variables = {"pot": potentials_dir(), **variables}
        variables, moves = _safe_variables(variables, safe, cwd)
        tmp = safe.path
        log = Path(tmp) / "log.lammps"
        cmd = lammps_command(deck, variables, nprocs=nprocs)
        cmd[cmd.index("-in") : cmd.index("-in")] = ["-log", str(log)]
        out_path = Path(tmp) / "screen.txt"
        t0 = time.perf_counter()
        with open(out_path, "wb") as out:
            try:
                proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=cwd, stdin=subprocess.DEVNULL)
            except OSError as exc:
                raise LammpsRunError(f"cannot start LAMMPS ({cmd[0]}): {exc.strerror}") from None
            try:
                rss = wait_watching_memory(proc, timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                raise LammpsRunError(f"LAMMPS did not finish {Path(deck).name} within {timeout:g} s") from None
            except BaseException:
                proc.kill()
                proc.wait()
                raise
        seconds = time.perf_counter() - t0
        output = out_path.read_text(errors="replace")
        if proc.returncode != 0 or _first_error(output):
            err = _first_error(output) or (output.strip().splitlines() or ["no output"])[-1]
            raise LammpsRunError(f"LAMMPS failed running {Path(deck).name} (exit status {proc.returncode}): {err}")
        for written, dest in moves:
            if written.exists():
                SafeDir.deliver(written, dest)
    return DeckResult(output=output, seconds=seconds, nprocs=nprocs, peak_rss_bytes=rss)
