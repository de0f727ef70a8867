"""Output paths checked before any work, and output folders written whole or not at all.

**Output files** (``spectra --out``, ``modes --out/--distribution``, ``generate --out``,
``hessian --out``, ``relax --out``): :func:`check_output_paths` refuses, with one line and exit
status 2, before anything is computed: an empty name, a name that is a folder (or ends in
``/``, ``.`` or ``..``), a missing parent folder (nonaffine does not create the parents of an
output file), a file used as a parent, a parent folder that cannot be written, a path under
``/proc``, ``/sys`` or ``/dev`` (except ``/dev/shm``), an existing output that is not a regular
file, a name longer than 255 bytes, an output that is the same file as an input (same device
and inode, so also through symbolic links, hard links and spellings such as ``a/../b``), and
two outputs of one command on the same file. Files are written by
:func:`nonaffine.util.atomic.atomic_path`: temporary file, fsync, rename.

**Output folders** (``run -o DIR``, ``ensemble -o DIR``): an :class:`OutputSet`. ``DIR`` is
created if its parent exists (never a chain of missing parents). Then:

1. *Lock.* ``DIR/.nonaffine-lock`` is locked with ``fcntl.flock`` for the whole run; a second
   run into ``DIR`` is refused at once. The operating system releases the lock when the process
   dies, also by ``kill -9``. The lock file stays (an empty file; removing it would race).
2. *Recover and clean.* A commit interrupted by a kill (a journal ``DIR/.nonaffine-commit.json``
   exists) is finished first; staging folders ``DIR/.nonaffine-staging-<pid>-<random>`` of
   killed runs are removed. Every bookkeeping file is untrusted input (:mod:`.bookkeeping`): a
   symbolic link, a foreign name or a digest that does not match is refused, never followed.
3. *Check.* A file of ``DIR`` that this run would write, or that the previous set's manifest
   lists (and this run would remove), must not be an input of the run. A file of ``DIR`` that
   this run would write must be listed in the manifest ``DIR/.nonaffine-manifest.json``, i.e.
   written by an earlier nonaffine run, and unchanged since (its sha256): otherwise the run is
   refused (nonaffine never touches a file it did not write).
4. *Stage.* Every file of the set, and the new manifest with its digests, is written into the
   staging folder.
5. *Commit.* The journal (the new file list, the files of the previous set to remove, the new
   manifest) is written atomically: this is the commit point. The staged files are renamed
   into ``DIR`` one by one, the previous set's files that this run did not write are removed
   if their digest still matches (other provenance), the staged manifest is renamed in, the
   journal and the staging folder are removed. A full disk, a file-size limit or a name too long
   before the commit point is a :class:`~nonaffine.errors.WriteError` (one line, exit 2).

The guarantee: a run that ends before the commit point (an error, Ctrl-C, ``kill -9``) leaves
the previous set of ``DIR`` exactly as it was (files and manifest), plus at most a hidden
staging folder that the next run removes; a run that passes it leaves the new set whole, or,
if killed during the few renames of step 5, the journal, with which the next ``run`` or
``ensemble`` into ``DIR`` first completes the new set (before anything else; nothing is lost,
as the staged files are renamed, not copied). The manifest always lists the files of the one
set that is whole in ``DIR``, except while the journal exists. Files nonaffine did not write
are never opened, replaced or removed. An ensemble's member store ``DIR/members/`` is not part
of the set: members are written one by one as they finish (each atomically), so that a killed
ensemble resumes; stale temporary member files are removed under the lock.

For tests, the environment variable ``NONAFFINE_TEST_KILL_AT=<stage>`` makes the process kill
itself with SIGKILL at a stage, and ``NONAFFINE_TEST_PAUSE_AT=<stage>`` with
``NONAFFINE_TEST_PAUSE_FILE=<path>`` makes it create that file and wait until it is removed.
Stages: ``locked``, ``staged``, ``journal``, ``moved-one``, ``moved``, ``manifest``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import time
from pathlib import Path

from ..errors import InputError, WriteError
from ..util.atomic import atomic_write_text, fsync_dir, write_problem
from . import bookkeeping as bk
from .bookkeeping import JOURNAL, LOCK, MANIFEST, NAME_MAX, STAGING_PREFIX, read_manifest, same_file

__all__ = ["JOURNAL", "LOCK", "MANIFEST", "STAGING_PREFIX", "OutputSet", "read_manifest", "recover", "same_file"]
PATH_MAX = 4096  # bytes of a path the kernel takes (Linux), with its NUL
_RESERVE = 320  # bytes under an output folder that nonaffine adds (staging folder, temporary name)
_SPECIAL = ("/proc", "/sys", "/dev")


def stage_hook(stage: str) -> None:
    """Kill or pause this process at ``stage`` when a test asks for it (environment variables)."""
    if os.environ.get("NONAFFINE_TEST_KILL_AT") == stage:
        os.kill(os.getpid(), signal.SIGKILL)
    if os.environ.get("NONAFFINE_TEST_PAUSE_AT") == stage:
        flag = Path(os.environ["NONAFFINE_TEST_PAUSE_FILE"])
        flag.write_text(str(os.getpid()))
        while flag.exists():
            time.sleep(0.02)


# ------------------------------------------------------------------------------------ paths
def _special(p: Path) -> str | None:
    real = os.path.realpath(p)
    for root in _SPECIAL:
        if (real == root or real.startswith(root + "/")) and not (real == "/dev/shm" or real.startswith("/dev/shm/")):
            return root
    return None


def _probe_writable(folder: Path) -> bool:
    """Can a file be created in ``folder``? (os.access says yes to root on read-only trees.)"""
    import tempfile

    try:
        fd, tmp = tempfile.mkstemp(prefix=".nonaffine-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return True


def _missing_parent(parent: Path, shown) -> InputError:
    anc = parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if anc.exists() and not anc.is_dir():
        return InputError(f"{shown}: {anc} is a file, not a folder")
    return InputError(
        f"{shown}: no such folder {parent} (nonaffine does not create missing parent folders; create it first)"
    )


def _common_checks(text, what: str, reserve: int = 64) -> Path:
    if text is None or not str(text).strip():
        raise InputError(f"empty {what} name")
    s = str(text)
    if "\0" in s:
        raise InputError(f"{s!r}: {what} name contains a NUL byte")
    p = Path(s)
    if any(len(os.fsencode(part)) > NAME_MAX for part in p.parts):
        long = max(p.parts, key=lambda part: len(os.fsencode(part)))
        raise InputError(f"{s[:60]}...: {what} name has a part longer than {NAME_MAX} bytes ({long[:20]}...)")
    if len(os.fsencode(s)) + reserve >= PATH_MAX:
        raise InputError(
            f"{s[:60]}...: {what} path of {len(os.fsencode(s))} bytes, too long for the system "
            f"({PATH_MAX} bytes with the {reserve} nonaffine adds); choose a shorter path"
        )
    root = _special(p)
    if root is not None:
        raise InputError(f"{s}: under {root}, not a place for {what}s")
    return p


def check_output_file(path, what: str = "output file") -> Path:
    """``path`` as an output file that can be written, or InputError naming the problem."""
    p = _common_checks(path, what)
    s = str(path)
    if s.endswith("/") or p.name in ("", ".", "..") or s.endswith("/.") or s.endswith("/.."):
        raise InputError(f"{s}: names a folder, not an {what}")
    if p.is_dir():
        raise InputError(f"{s}: is a folder, not an {what}")
    parent = p.parent
    if not parent.is_dir():
        raise _missing_parent(parent, s)
    if os.path.lexists(p) and os.path.exists(p) and not p.is_file():
        raise InputError(f"{s}: exists and is not a regular file (a device, pipe or socket)")
    if not _probe_writable(parent):
        raise InputError(f"{s}: cannot write into the folder {parent}")
    return p


def check_output_dir(path, what: str = "output folder") -> Path:
    """``path`` as an output folder: existing and writable, or creatable (its parent exists)."""
    p = _common_checks(path, what, reserve=_RESERVE)
    s = str(path)
    if os.path.lexists(p) and not p.is_dir():
        raise InputError(f"{s}: is a file, not a folder")
    if p.is_dir():
        if not _probe_writable(p):
            raise InputError(f"{s}: cannot write into this folder")
        return p
    parent = p.parent
    if not parent.is_dir():
        raise _missing_parent(parent, s)
    if not _probe_writable(parent):
        raise InputError(f"{s}: cannot create it in the folder {parent}")
    return p


def check_output_paths(inputs=(), outputs=(), dirs=()) -> None:
    """Refuse bad output paths before any work (InputError, one line naming the problem).

    Parameters
    ----------
    inputs : iterable of path or None
        Files the command reads (None and empty entries are skipped).
    outputs : iterable of path or None
        Files the command writes (None entries are skipped; empty strings are refused).
    dirs : iterable of path or None
        Folders the command writes a set of files into (``run -o``, ``ensemble -o``).
    """
    inputs = [str(i) for i in inputs if i]
    outs = [str(o) for o in outputs if o is not None]  # as spelled, for the messages
    for o in outs:
        check_output_file(o)
    for d in dirs:
        if d is not None:
            check_output_dir(d)
    for k, o in enumerate(outs):
        for i in inputs:
            if same_file(o, i):
                raise InputError(f"{o}: is the same file as the input {i}; choose another output name")
        for o2 in outs[:k]:
            if same_file(o, o2):
                raise InputError(f"{o2} and {o}: two outputs on the same file")


def check_cli_paths(args) -> None:
    """The output paths of a parsed ``nonaffine`` command line (every command that writes)."""
    inputs = [getattr(args, k, None) for k in ("network", "coeffs", "hessian", "scene")]
    outputs = [getattr(args, k, None) for k in ("out", "distribution")]
    check_output_paths(inputs=inputs, outputs=outputs, dirs=[getattr(args, "output", None)])


def work_dir(beside, what: str):
    """A temporary folder ``.nonaffine-<what>-<pid>-*`` beside an output (same file system, so
    that its result can be renamed into place); those of killed processes are removed first."""
    import re
    import tempfile

    from ..util.atomic import _pid_alive

    folder = Path(beside).parent
    for p in folder.glob(f".nonaffine-{what}-*-*"):
        m = re.match(rf"\.nonaffine-{re.escape(what)}-(\d+)-", p.name)
        if m and p.is_dir() and not p.is_symlink() and not _pid_alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)
    return tempfile.TemporaryDirectory(prefix=f".nonaffine-{what}-{os.getpid()}-", dir=folder)


# ------------------------------------------------------------------------------ output sets
class OutputSet:
    """A set of files written into ``out_dir`` whole or not at all (module docstring).

    Use as a context manager: entering checks, locks, recovers and stages; write every file to
    :meth:`path`; :meth:`commit` moves them in. Leaving without a commit removes the staging
    folder (and ``out_dir`` itself if this set created it and it holds nothing else).

    Parameters
    ----------
    out_dir : path
        The output folder.
    kind : str
        "run" or "ensemble" (recorded in the manifest).
    provenance : dict
        JSON-able description of what made the set (version, scene hash, command).
    planned : iterable of str
        File names (no folders) this run may write: a superset of those it commits.
    inputs : iterable of path
        Files the run reads, which must not be in the set.
    adopt : callable or None
        ``adopt(out_dir) -> list of names``, only for a folder without a manifest: the files an
        earlier nonaffine version (before manifests) wrote there, to be treated as its set.
    """

    def __init__(self, out_dir, kind: str, provenance: dict, planned=(), inputs=(), adopt=None):
        self.adopt = adopt
        self.dir = Path(out_dir)
        self.kind = kind
        self.provenance = dict(provenance)
        self.planned = list(dict.fromkeys(planned))
        self.inputs = [str(i) for i in inputs if i]
        self.staging: Path | None = None
        self.created = False
        self.committed = False
        self.files: list[Path] = []
        self._lock_fd = None
        self._journal = False
        self.old: dict | None = None

    # -- entering ----------------------------------------------------------------------------
    def __enter__(self) -> OutputSet:
        check_output_dir(self.dir)
        if self.dir.is_dir():  # refuse what can be refused without leaving even a lock file
            try:
                self._read_old()
                self._check(also=bk.journal_files(self.dir))
            except InputError:
                if self._held_by_other():  # a run in progress: say that, not what it is changing
                    self._lock()
                raise
        if not self.dir.exists():
            try:
                self.dir.mkdir()
            except FileExistsError:
                pass
            except OSError as exc:
                raise InputError(f"{self.dir}: cannot create the output folder ({exc.strerror})") from None
            else:
                self.created = True
        try:
            self._lock()
            stage_hook("locked")
            bk.recover(self.dir, self.inputs, stage_hook)
            self._read_old()
            self._check()
            self.staging = bk.new_staging(self.dir)
        except BaseException as exc:
            self._release(remove_dir=True)
            self._raise_write_error(exc)
            raise
        return self

    def _read_old(self) -> None:
        self.old = bk.read_manifest(self.dir)
        if self.old is None and self.adopt is not None and not os.path.lexists(self.dir / bk.JOURNAL):
            names = [n for n in self.adopt(self.dir) if not bk.plain_name_problem(n)]
            names = [n for n in names if os.path.isfile(self.dir / n) and not os.path.islink(self.dir / n)]
            if names:
                legacy = {"format": 1, "files": names, "provenance": {"adopted": "written before manifests"}}
                self.old = bk.check_manifest(self.dir / bk.MANIFEST, legacy)

    def _held_by_other(self) -> bool:
        import fcntl

        try:
            fd = bk.open_lock(self.dir, create=False)
        except InputError:
            return False
        if fd is None:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        finally:
            os.close(fd)  # closing releases a lock taken here
        return False

    def _lock(self) -> None:
        import fcntl

        fd = bk.open_lock(self.dir)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
            except OSError:
                holder = ""
            os.close(fd)
            raise InputError(
                f"{self.dir}: another nonaffine run is writing into this folder"
                + (f" (pid {holder})" if holder else "")
                + "; wait for it to finish or choose another output folder"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._lock_fd = fd

    def _check(self, also=()) -> None:
        """Refuse before any work: an input that is a file of the set or of the bookkeeping, and
        a file this run would replace or remove that is not unchanged since nonaffine wrote it."""
        top = os.path.realpath(self.dir)
        for i in self.inputs:
            real = os.path.realpath(i)
            if os.path.dirname(real) == top and bk.is_bookkeeping(os.path.basename(real)):
                raise InputError(
                    f"{i}: an input of this run is nonaffine's bookkeeping in {self.dir}; copy it out first"
                )
        for name in self.planned:
            target = self.dir / name
            for i in self.inputs:
                if os.path.lexists(target) and bk.same_file(target, i):
                    raise InputError(
                        f"{target}: is an input of this run ({i}) and would be replaced; choose another output folder"
                    )
            problem = None if name in also else bk.replace_problem(self.dir, name, self.old)
            if problem:  # names an interrupted commit moves in are checked with its journal
                raise InputError(problem)
        for name in self.old["files"] if self.old else ():
            if name in self.planned:
                continue
            for i in self.inputs:
                if os.path.lexists(self.dir / name) and bk.same_file(self.dir / name, i):
                    raise InputError(
                        f"{self.dir / name}: is an input of this run ({i}) and, as a file "
                        "of the previous run in this folder, would be removed; "
                        "choose another output folder"
                    )
            problem = bk.replace_problem(self.dir, name, self.old) if self.old["sha256"][name] else None
            if problem:  # a file the new set lacks is removed only if it is unchanged
                raise InputError(problem)

    # -- writing -----------------------------------------------------------------------------
    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of the set (inside the staging folder)."""
        if bk.plain_name_problem(name):
            raise ValueError(f"not a plain file name: {name!r}")
        return self.staging / name

    def commit(self, names) -> list[Path]:
        """Move the staged files ``names`` into the folder with the manifest; the final paths."""
        names = list(dict.fromkeys(names))
        for n in names:
            self.path(n)
            problem = bk.replace_problem(self.dir, n, self.old)  # again: changed during the run?
            if problem:
                raise InputError(problem)
        missing = [n for n in names if bk.file_sha256(self.staging / n) is None]
        if missing:
            raise RuntimeError(f"not staged: {missing}")
        stage_hook("staged")
        manifest = {
            "format": bk.MANIFEST_FORMAT,
            "kind": self.kind,
            "files": names,
            "sha256": {n: bk.file_sha256(self.staging / n) for n in names},
            "provenance": self.provenance,
            "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        old = self.old or {"files": [], "sha256": {}}
        journal = {
            "staging": self.staging.name,
            "files": names,
            "remove": {f: old["sha256"][f] for f in old["files"] if f not in names and old["sha256"][f]},
            "manifest": manifest,
        }
        atomic_write_text(self.staging / bk.MANIFEST, json.dumps(manifest, indent=1))
        fsync_dir(self.staging)
        atomic_write_text(self.dir / bk.JOURNAL, json.dumps(journal, indent=1))  # the commit point
        self._journal = True
        stage_hook("journal")
        bk.apply_journal(self.dir, journal, stage_hook)
        self.committed = True
        bk.warn_kept(self.dir, bk.unverifiable(self.old, names))
        self.files = [self.dir / n for n in names]
        return self.files

    # -- leaving -----------------------------------------------------------------------------
    def __exit__(self, exc_type, exc, tb) -> None:
        if self._journal and not self.committed:
            with contextlib.suppress(Exception):
                bk.recover(self.dir, (), stage_hook)  # past the commit point: finish the set
        if self.staging is not None and self.staging.is_dir() and not self.staging.is_symlink():
            shutil.rmtree(self.staging, ignore_errors=True)
        self._release(remove_dir=not self.committed)
        self._raise_write_error(exc)

    def _raise_write_error(self, exc) -> None:
        """A full disk, a file-size limit or a long name as one line saying what was kept."""
        why = getattr(exc, "reason", None) if isinstance(exc, WriteError) else write_problem(exc)
        if why is None:
            return
        kept = (
            f"the commit is unfinished: rerun into {self.dir} to complete it"
            if self._journal and not self.committed
            else f"the previous files of {self.dir} are left as they were"
        )
        raise WriteError(f"{self.dir}: cannot write the outputs: {why}; {kept}") from None

    def _release(self, remove_dir: bool) -> None:
        if self._lock_fd is not None:
            if remove_dir and self.created:
                with contextlib.suppress(OSError):
                    os.unlink(self.dir / bk.LOCK)
                with contextlib.suppress(OSError):
                    self.dir.rmdir()  # only if empty: members stored by an ensemble stay
            os.close(self._lock_fd)
            self._lock_fd = None


def recover(out_dir, inputs=()) -> bool:
    """Finish an interrupted commit and remove stale staging folders (call under the lock).

    Returns True if an interrupted commit was finished (:func:`.bookkeeping.recover`).
    """
    return bk.recover(out_dir, inputs, stage_hook)
