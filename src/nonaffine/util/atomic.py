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
import glob
import os
import tempfile
from pathlib import Path

_TMP_NAME = 96  # characters of the target's name kept in the temporary name (NAME_MAX is 255 bytes)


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

    Raises :class:`~nonaffine.errors.InputError` if the parent folder does not exist.
    """
    from ..errors import InputError

    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"{path.parent}: no such folder for the output {path.name}")
    for old in stale_temporaries(path.parent, path.name):
        with contextlib.suppress(OSError):
            old.unlink()
    fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path.name), suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
    try:
        yield Path(tmp)
        _fsync_file(tmp)
        if os.environ.get("NONAFFINE_TEST_KILL_AT") == "file-written":  # tests: kill -9 here
            os.kill(os.getpid(), 9)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def atomic_write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
