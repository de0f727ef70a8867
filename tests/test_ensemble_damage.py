"""An ensemble's member store after damage (issue 21, §6 and §8): a corrupt member is one line and
leaks no file handle; a run killed with SIGKILL while some members are stored and others are
not resumes to aggregates equal to a clean run's."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

SCENE = """[network]
source = "triangular"
nx = 12
ny = 10
p = 0.8
prune = true
intact_boundary = true

[frequencies]
min = 1e-6
max = 1e2
n = 21

[outputs]
figures = []

[ensemble]
seeds = 6
bins = 30
"""
AGGREGATES = ("ensemble_fits.csv", "ensemble_members.csv", "ensemble_relaxation.csv", "ensemble_spectra.csv")


def _ensemble(scene: Path, out: Path, *extra, check=True, **kw):
    cmd = [sys.executable, "-X", "dev", "-W", "error::ResourceWarning", "-m", "nonaffine", "ensemble"]
    return subprocess.run(
        [*cmd, str(scene), "-o", str(out), "--serial", "-q", *extra], capture_output=True, text=True, check=check, **kw
    )


def _table(path: Path) -> list[list[str]]:
    """The CSV's rows without comments and without its measured columns (wall seconds)."""
    rows = [r for r in csv.reader(ln for ln in path.read_text().splitlines() if not ln.startswith("#"))]
    drop = {i for i, name in enumerate(rows[0]) if "seconds" in name}
    return [[v for i, v in enumerate(r) if i not in drop] for r in rows]


def test_a_corrupt_member_is_one_line_and_leaks_no_handle(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.replace("seeds = 6", "seeds = 2"))
    _ensemble(scene, tmp_path / "e")
    member = sorted((tmp_path / "e" / "members").glob("*.npz"))[0]
    good = member.read_bytes()
    for bad in (b"PK\x03\x04garbage", good[: len(good) // 2], good[:100] + b"\0" * 50 + good[150:]):
        member.write_bytes(bad)
        r = _ensemble(scene, tmp_path / "e", check=False)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1, r.stderr  # -W error::ResourceWarning: a leak fails
        assert lines[0].startswith("nonaffine: error:") and member.name in lines[0]
        assert member.read_bytes() == bad  # the damaged file is the user's to inspect: left as it was


def test_sigkill_with_some_members_stored_resumes_to_the_clean_aggregates(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    _ensemble(scene, tmp_path / "clean")
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "nonaffine", "ensemble", str(scene), "-o", str(out), "--serial", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    stored = []
    try:
        while proc.poll() is None:  # kill once some, not all, members are stored
            stored = sorted(p.name for p in out.glob("members*/*.npz"))
            if 2 <= len(stored) < 6:
                os.killpg(proc.pid, signal.SIGKILL)
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL and 2 <= len(stored) < 6, (proc.returncode, stored)
    assert not (out / "ensemble_members.csv").exists()  # no aggregate from a partial set
    r = _ensemble(scene, out)
    assert "reused" in r.stderr or r.returncode == 0
    for name in AGGREGATES:
        assert _table(out / name) == _table(tmp_path / "clean" / name), name


def test_reading_a_corrupt_member_closes_its_file(tmp_path):
    """In process, where a leaked handle is seen when it is collected (numpy's np.load(path) leaks
    its own handle when the zip is corrupt; the reader opens the file itself)."""
    import gc
    import warnings

    import pytest

    from nonaffine.pipeline.ensemble import MemberResult

    path = tmp_path / "m.npz"
    path.write_bytes(b"PK\x03\x04garbage")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(Exception):
            MemberResult.from_npz(path)
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)], [str(w.message) for w in caught]
