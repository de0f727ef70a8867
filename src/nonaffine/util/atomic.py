"""Write files atomically: to a temporary file in the same folder, fsync, then rename.

A run that fails half way leaves no half-written output behind, and an existing output is
replaced only as a whole file: a reader sees the old file or the new one, never a mix. The
parent folder must exist (nonaffine does not create the parents of an output file; see
:mod:`nonaffine.outputs.outputset`). A temporary file is named ``.<name>.nonaffine-<pid>-<random>.tmp``;
one left behind by a killed process (its pid no longer running) is removed by the next write
of the same file.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import re
import tempfile
from pathlib import Path

_TMP_NAME = 96  # characters of the target's name kept in the temporary name (NAME_MAX is 255 bytes)


#: what the operating system says when an output cannot be written, in words a user can act on
_WRITE_ERRNOS = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file too large (a file-size limit: ulimit -f)",
    errno.ENAMETOOLONG: "file name too long",
    errno.EROFS: "read-only file system",
}


def write_problem(exc: BaseException) -> str | None:
    """Why ``exc`` (an OSError, also one of h5py, which names the errno in its message) stopped
    writing an output, in words (None if it is not a full disk, a size limit or a long name)."""
    if not isinstance(exc, OSError):
        return None
    code = exc.errno
    if code not in _WRITE_ERRNOS:
        m = re.search(r"errno = (\d+)", str(exc))
        code = int(m.group(1)) if m else None
    return _WRITE_ERRNOS.get(code)


def _tmp_prefix(name: str, pid: int | None = None) -> str:
    return f".{name[:_TMP_NAME]}.nonaffine-{os.getpid() if pid is None else pid}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stale_temporaries(folder, name: str = "*") -> list[Path]:
    """Temporary files of atomic writes in ``folder`` whose writing process is gone."""
    stale = []
    pattern = os.path.join(
        glob.escape(str(folder)), f".{glob.escape(name[:_TMP_NAME]) if name != '*' else '*'}.nonaffine-*-*.tmp"
    )
    for p in glob.glob(pattern):
        try:
            pid = int(Path(p).name.rsplit(".nonaffine-", 1)[1].split("-", 1)[0])
        except (IndexError, ValueError):
            continue
        if not _pid_alive(pid):
            stale.append(Path(p))
    return stale


def fsync_dir(folder) -> None:
    """Make a rename in ``folder`` durable (no-op where folders cannot be opened)."""
    try:
        fd = os.open(str(folder), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path) -> None:
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; fsync and rename it to ``path`` if the block succeeds.

    Raises :class:`~nonaffine.errors.InputError` if the parent folder does not exist, and
    :class:`~nonaffine.errors.WriteError` for a full disk, a file-size limit or a name too long
    (:func:`write_problem`); ``path`` is then left as it was.
    """
    from ..errors import InputError, WriteError

    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"{path.parent}: no such folder for the output {path.name}")
    for old in stale_temporaries(path.parent, path.name):
        with contextlib.suppress(OSError):
            old.unlink()
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path.name), suffix=".tmp", dir=path.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        yield Path(tmp)
        _fsync_file(tmp)
        if os.environ.get("NONAFFINE_TEST_KILL_AT") == "file-written":  # tests: kill -9 here
            os.kill(os.getpid(), 9)
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        why = write_problem(exc)
        if why:
            err = WriteError(f"{path}: cannot write it: {why}; it is left as it was")
            err.reason = why
            raise err from None
        raise
    fsync_dir(path.parent)


def atomic_write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
