"""The bookkeeping files of an output folder, read as untrusted input (docs/output_folders.md).

An output folder ``DIR`` (``run -o DIR``, ``ensemble -o DIR``) holds ``.nonaffine-lock``,
``.nonaffine-manifest.json``, during a commit ``.nonaffine-commit.json``, and staging folders
``.nonaffine-staging-<pid>-<random>``. Someone else may have prepared ``DIR``, so each of them is
checked before it is believed:

- every bookkeeping file is opened with ``O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK`` and must be a
  regular file (not a symbolic link, a folder or a pipe); the lock file must also have one link
  and hold nothing but a pid;
- every name a manifest or journal lists must be a plain name inside ``DIR``: no ``/``, no NUL,
  not ``.``, ``..`` or empty, at most 255 bytes, and not a bookkeeping name;
- a manifest (format 2) records the sha256 of each file: a file of the set is replaced or removed
  only if it is a regular file whose digest still matches. An older manifest (format 1, no
  digests): a listed file is replaced only if it is a regular file with one link, not modified
  after the manifest was written; a listed file the new set does not contain is left in place,
  with a warning;
- an entry named like a staging folder must be a real folder (then it is a killed run's and is
  removed, unless an input of the run lies in it).

Anything else is refused (:class:`~nonaffine.errors.InputError`, one line naming the fix, exit
status 2) before any file is touched.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
import warnings
from pathlib import Path

from ..errors import InputError
from ..util.atomic import atomic_write_text, fsync_dir, stale_temporaries

LOCK = ".nonaffine-lock"
MANIFEST = ".nonaffine-manifest.json"
JOURNAL = ".nonaffine-commit.json"
STAGING_PREFIX = ".nonaffine-staging-"
MANIFEST_FORMAT = 2  # 2: with a sha256 per file; 1: nonaffine 0.2 and earlier, no digests
NAME_MAX = 255
_MAX_BYTES = 4 << 20  # a manifest or journal larger than this is not ours
_STAGING_RE = re.compile(r"\.nonaffine-staging-[0-9]{1,10}(-[A-Za-z0-9_]{1,32})?")
_HEX_RE = re.compile(r"[0-9a-f]{64}")
_FLAGS = os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK


def is_bookkeeping(name: str) -> bool:
    """Is ``name`` one of the names nonaffine keeps for itself in an output folder?"""
    return name in (LOCK, MANIFEST, JOURNAL) or name.startswith(STAGING_PREFIX)


def plain_name_problem(name) -> str | None:
    """Why ``name`` is not a plain file name of an output set (None if it is one)."""
    if not isinstance(name, str):
        return f"{name!r} is not a file name"
    if name in ("", ".", ".."):
        return f"{name!r} is not a file name"
    if "/" in name or "\0" in name:
        return f"{name!r} is not a plain name inside the folder"
    if len(os.fsencode(name)) > NAME_MAX:
        return f"{name[:40]!r}... is longer than {NAME_MAX} bytes"
    if is_bookkeeping(name):
        return f"{name!r} is a name nonaffine keeps for its bookkeeping"
    return None


def _kind(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    return "not a regular file"


def _os_problem(exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "is a symbolic link"
    return f"cannot be opened ({exc.strerror})"


def read_bookkeeping(path: Path):
    """The JSON of the bookkeeping file ``path`` (None if absent); InputError if it is not ours."""
    try:
        fd = os.open(path, os.O_RDONLY | _FLAGS)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise InputError(f"{path}: {_os_problem(exc)}, not nonaffine's; remove it by hand") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: is {_kind(st.st_mode)}, not nonaffine's; remove it by hand")
        if st.st_size > _MAX_BYTES:
            raise InputError(f"{path}: {st.st_size} bytes, too large to be nonaffine's; remove it by hand")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(_MAX_BYTES + 1)
    finally:
        os.close(fd)
    try:
        return json.loads(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        why = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: not nonaffine's ({why}); remove it by hand") from None


def _names(path: Path, value, what: str) -> list[str]:
    if not isinstance(value, list):
        raise InputError(f"{path}: its {what!r} is not a list of file names; remove it by hand")
    for n in value:
        problem = plain_name_problem(n)
        if problem:
            raise InputError(f"{path}: lists {problem}; remove it by hand")
    if len(set(value)) != len(value):
        raise InputError(f"{path}: lists a file twice; remove it by hand")
    return list(value)


def check_manifest(path: Path, m) -> dict:
    """A manifest read from ``path`` checked and normalised: ``sha256`` maps every file to its
    digest, or to None for a format-1 manifest. InputError if it is not a manifest of ours."""
    if not isinstance(m, dict):
        raise InputError(f"{path}: not a nonaffine manifest (no JSON object); remove it by hand")
    fmt = m.get("format", 1)
    if fmt not in (1, 2) or isinstance(fmt, bool):
        raise InputError(
            f"{path}: manifest format {fmt!r}, not one this nonaffine reads "
            "(a newer version wrote it?); use that version, or remove the folder's files by hand"
        )
    files = _names(path, m.get("files"), "files")
    if fmt == 1:
        digests = dict.fromkeys(files)
    else:
        digests = m.get("sha256")
        if (
            not isinstance(digests, dict)
            or set(digests) != set(files)
            or not all(isinstance(v, str) and _HEX_RE.fullmatch(v) for v in digests.values())
        ):
            raise InputError(f"{path}: its sha256 digests do not match its files; remove it by hand")
    return {**m, "format": fmt, "files": files, "sha256": dict(digests)}


def read_manifest(out_dir) -> dict | None:
    """The checked manifest of ``out_dir`` (None if there is none); InputError if it is not ours."""
    p = Path(out_dir) / MANIFEST
    m = read_bookkeeping(p)
    return None if m is None else check_manifest(p, m)


def read_journal(out_dir) -> dict | None:
    """The checked commit journal of ``out_dir`` (None if there is none)."""
    p = Path(out_dir) / JOURNAL
    j = read_bookkeeping(p)
    if j is None:
        return None
    fix = f"move {p} away and check the folder by hand"
    if not isinstance(j, dict) or not isinstance(j.get("staging"), str) or not _STAGING_RE.fullmatch(j["staging"]):
        raise InputError(f"{p}: not a nonaffine commit journal (no staging folder of ours); {fix}")
    files = _names(p, j.get("files"), "files")
    remove = j.get("remove")
    if isinstance(remove, list):  # nonaffine 0.2: no digests, so nothing of it is removed
        remove = dict.fromkeys(_names(p, remove, "remove"))
    if not isinstance(remove, dict):
        raise InputError(f"{p}: not a nonaffine commit journal (no list of files to remove); {fix}")
    _names(p, list(remove), "remove")
    if not all(v is None or (isinstance(v, str) and _HEX_RE.fullmatch(v)) for v in remove.values()):
        raise InputError(f"{p}: its digests are not sha256 digests; {fix}")
    manifest = check_manifest(p, j.get("manifest"))
    if manifest["files"] != files:
        raise InputError(f"{p}: its manifest and its files differ; {fix}")
    return {**j, "files": files, "remove": remove, "manifest": manifest}


def file_sha256(path) -> str | None:
    """The sha256 of the regular file ``path`` (not following a symbolic link); None if it is
    not a regular file or cannot be read."""
    try:
        fd = os.open(path, os.O_RDONLY | _FLAGS)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        h = hashlib.sha256()
        while chunk := os.read(fd, 1 << 20):
            h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None
    finally:
        os.close(fd)


def replace_problem(out_dir: Path, name: str, manifest: dict | None) -> str | None:
    """Why the existing ``out_dir/name`` may not be replaced or removed (None if it may):
    it must be a file of ``manifest``, regular, and unchanged since nonaffine wrote it."""
    p = out_dir / name
    if not os.path.lexists(p):
        return None
    if manifest is None or name not in manifest["files"]:
        return (
            f"{p}: exists and was not written by nonaffine (not in {MANIFEST}); "
            "nonaffine leaves it alone: move it or choose another output folder"
        )
    st = os.lstat(p)
    if not stat.S_ISREG(st.st_mode):
        return f"{p}: is {_kind(st.st_mode)}, not the file nonaffine wrote; remove it by hand"
    digest = manifest["sha256"].get(name)
    if digest is not None:
        if file_sha256(p) != digest:
            return (
                f"{p}: changed since nonaffine wrote it (sha256 differs from {MANIFEST}); "
                "move it away or remove it by hand"
            )
        return None
    try:  # no manifest at all: a set adopted from a version before manifests
        newer = st.st_mtime_ns > os.lstat(out_dir / MANIFEST).st_mtime_ns
    except FileNotFoundError:
        newer = False
    if st.st_nlink != 1 or newer:
        return (
            f"{p}: an older manifest without digests lists it, and it has "
            + ("other links" if st.st_nlink != 1 else "changed since")
            + "; move it away or remove it by hand"
        )
    return None


def unverifiable(manifest: dict | None, keep) -> list[str]:
    """Files of an older manifest (no digests) that a new set without them would remove: kept."""
    if manifest is None:
        return []
    return [n for n in manifest["files"] if manifest["sha256"][n] is None and n not in keep]


def warn_kept(out_dir: Path, names) -> None:
    for n in names:
        if os.path.lexists(out_dir / n):
            warnings.warn(
                f"{out_dir / n}: left in place: an older manifest without digests lists it, so nonaffine "
                "cannot tell whether it changed; remove it by hand if it is not needed",
                stacklevel=3,
            )


# ---------------------------------------------------------------------------------- the lock
def open_lock(out_dir: Path, create: bool = True) -> int | None:
    """An open descriptor of ``out_dir/.nonaffine-lock`` (None if absent and not ``create``)."""
    path = out_dir / LOCK
    try:
        fd = os.open(path, os.O_RDWR | _FLAGS | (os.O_CREAT if create else 0), 0o644)
    except FileNotFoundError:
        if create:
            raise
        return None
    except OSError as exc:
        raise InputError(f"{path}: {_os_problem(exc)}, not nonaffine's lock file; remove it by hand") from None
    st = os.fstat(fd)
    problem = None
    if not stat.S_ISREG(st.st_mode):
        problem = f"is {_kind(st.st_mode)}"
    elif st.st_nlink != 1:
        problem = "has other links (another file's content)"
    elif st.st_size > 32 or not re.fullmatch(rb"[0-9]*\s*", os.pread(fd, 64, 0)):
        problem = "holds something else than a pid"
    if problem:
        os.close(fd)
        raise InputError(f"{path}: {problem}, not nonaffine's lock file; remove it by hand")
    return fd


# ---------------------------------------------------------------------------- staging folders
def new_staging(out_dir: Path) -> Path:
    """A new staging folder of this process in ``out_dir`` (a fresh name, never a planted one)."""
    return Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=out_dir))


def _inside(path, folder: Path) -> bool:
    real, top = os.path.realpath(path), os.path.realpath(folder)
    return real == top or real.startswith(top.rstrip("/") + "/")


def stale_staging(out_dir: Path, inputs=()) -> list[Path]:
    """Staging folders of killed runs in ``out_dir`` (call under the lock); InputError for an
    entry named like one that is not a real folder, or that holds an input of the run."""
    found = []
    with os.scandir(out_dir) as it:
        entries = [e for e in it if e.name.startswith(STAGING_PREFIX)]
    for e in entries:
        p = Path(e.path)
        if not e.is_dir(follow_symlinks=False):
            kind = _kind(os.lstat(p).st_mode)
            raise InputError(f"{p}: is {kind} where nonaffine keeps its staging folders; remove it by hand")
        for i in inputs:
            if _inside(i, p):
                raise InputError(
                    f"{i}: an input of this run lies in {p}, a staging folder nonaffine would "
                    "remove; move the input out first"
                )
        found.append(p)
    return found


# ----------------------------------------------------------------------------------- journals
def check_journal(out_dir: Path, journal: dict, manifest: dict | None, inputs=()) -> None:
    """Refuse a journal that would move anything but our staged files over our own files."""
    fix = f"move {out_dir / JOURNAL} away and check the folder by hand"
    staging = out_dir / journal["staging"]
    if os.path.lexists(staging) and not stat.S_ISDIR(os.lstat(staging).st_mode):
        raise InputError(f"{staging}: is {_kind(os.lstat(staging).st_mode)}, not a staging folder; {fix}")
    for name in journal["files"]:
        src, dst = staging / name, out_dir / name
        if not os.path.lexists(src):
            continue
        if not stat.S_ISREG(os.lstat(src).st_mode):
            raise InputError(f"{src}: not a staged file of nonaffine; {fix}")
        if os.path.lexists(dst):
            problem = replace_problem(out_dir, name, manifest)
            if problem and file_sha256(dst) != journal["manifest"]["sha256"].get(name):
                raise InputError(f"{problem.split(';')[0]}, and a commit journal would replace it; {fix}")
        for i in inputs:
            if os.path.lexists(dst) and same_file(dst, i):
                raise InputError(f"{dst}: is an input of this run ({i}) and a commit journal would replace it; {fix}")


def _identity(p) -> tuple | None:
    try:
        st = os.stat(p)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def same_file(a, b) -> bool:
    """Are ``a`` and ``b`` one file (one inode, or one resolved path)?"""
    ia, ib = _identity(a), _identity(b)
    if ia is not None and ia == ib:
        return True
    return os.path.realpath(a) == os.path.realpath(b)


def apply_journal(out_dir: Path, journal: dict, hook=lambda stage: None) -> None:
    """Carry out a checked journal: rename the staged files in, remove the old files whose digest
    still matches, put the manifest in place, remove the journal and the staging folder."""
    staging = out_dir / journal["staging"]
    for k, name in enumerate(journal["files"]):
        src = staging / name
        if os.path.lexists(src):
            os.replace(src, out_dir / name)
        if k == 0:
            hook("moved-one")
    for name, digest in journal["remove"].items():
        if digest is not None and file_sha256(out_dir / name) == digest:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(out_dir / name)
    fsync_dir(out_dir)
    hook("moved")
    staged_manifest = staging / MANIFEST
    if os.path.lexists(staged_manifest) and stat.S_ISREG(os.lstat(staged_manifest).st_mode):
        os.replace(staged_manifest, out_dir / MANIFEST)  # written before the commit point
    else:
        atomic_write_text(out_dir / MANIFEST, json.dumps(journal["manifest"], indent=1))
    hook("manifest")
    os.unlink(out_dir / JOURNAL)
    if os.path.isdir(staging) and not os.path.islink(staging):
        shutil.rmtree(staging, ignore_errors=True)
    fsync_dir(out_dir)


def journal_files(out_dir) -> list[str]:
    """The files an interrupted commit in ``out_dir`` is moving in (checked again under the lock)."""
    j = read_journal(out_dir)
    return j["files"] if j else []


def recover(out_dir, inputs=(), hook=lambda stage: None) -> bool:
    """Finish an interrupted commit and remove stale staging folders and temporary files (call
    under the lock). Returns True if an interrupted commit was finished."""
    out_dir = Path(out_dir)
    journal = read_journal(out_dir)
    stale = stale_staging(out_dir, inputs)
    if journal is not None:
        check_journal(out_dir, journal, read_manifest(out_dir), inputs)
        apply_journal(out_dir, journal, hook)
        stale = [p for p in stale if p.name != journal["staging"]]
    for p in stale:
        shutil.rmtree(p, ignore_errors=True)
    for p in stale_temporaries(out_dir):
        with contextlib.suppress(OSError):
            p.unlink()
    return journal is not None
