"""Output sets (run -o DIR, ensemble -o DIR): whole or absent, locked, never touching foreign files.

Interrupts are made deterministic: the environment variable NONAFFINE_TEST_KILL_AT makes the
process SIGKILL itself at a named stage, NONAFFINE_TEST_PAUSE_AT makes it wait there (no sleeps
with timing assumptions, no wall-clock assertions).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nonaffine.cli import main
from nonaffine.outputs.outputset import JOURNAL, LOCK, MANIFEST, STAGING_PREFIX, recover

SCENE_A = """
[network]
nx = 6
ny = 6
p = 0.9
seed = 2
[frequencies]
n = 5
[outputs]
modes = true
results = true
figures = []
[ensemble]
seeds = [1, 2]
"""
SCENE_B = SCENE_A.replace("p = 0.9", "p = 0.95").replace("modes = true", "modes = false")
STAGES_BEFORE = ("locked", "staged")  # before the commit point
STAGES_AFTER = ("journal", "moved-one", "moved", "manifest")  # after it


@pytest.fixture
def scenes(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(SCENE_A)
    b.write_text(SCENE_B)
    return a, b


def _cmd(*argv):
    return [sys.executable, "-m", "nonaffine.cli", *map(str, argv)]


def _run_killed(stage, *argv):
    env = dict(os.environ, NONAFFINE_TEST_KILL_AT=stage)
    proc = subprocess.run(_cmd(*argv), env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, (stage, proc.returncode, proc.stderr)


def _data_lines(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]


def _visible(d: Path) -> dict:
    """{name: bytes} of the files of the folder that are not nonaffine's bookkeeping."""
    return {p.name: p.read_bytes() for p in d.iterdir() if p.is_file() and p.name not in (LOCK, MANIFEST, JOURNAL)}


def _assert_whole(d: Path, names):
    """The folder holds exactly the set ``names``, its manifest lists them, nothing stray."""
    m = json.loads((d / MANIFEST).read_text())
    assert sorted(m["files"]) == sorted(names)
    left = sorted(p.name for p in d.iterdir() if p.name not in (LOCK, "members", "notes.txt"))
    assert left == sorted([*names, MANIFEST]), left
    return m


def _default_signals():
    """In the child: SIGINT handled and unblocked, whatever the test process inherited or was
    given by a library (a child keeps an ignored or blocked SIGINT across exec)."""
    signal.pthread_sigmask(signal.SIG_SETMASK, [])
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _paused(argv, flag: Path, stage="locked"):
    """Start a run paused at ``stage``; returns the process once it waits there."""
    env = dict(os.environ, NONAFFINE_TEST_PAUSE_AT=stage, NONAFFINE_TEST_PAUSE_FILE=str(flag))
    proc = subprocess.Popen(
        _cmd(*argv), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals
    )
    while not flag.exists():
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.02)
    return proc


def test_kill_at_every_stage_leaves_old_set_or_new_set(tmp_path, scenes):
    a, b = scenes
    ref_a, ref_b = tmp_path / "ref_a", tmp_path / "ref_b"
    assert main(["run", str(a), "-o", str(ref_a), "-q"]) == 0
    assert main(["run", str(b), "-o", str(ref_b), "-q"]) == 0
    names_a, names_b = ["spectra.csv", "modes.csv", "results.h5"], ["spectra.csv", "results.h5"]
    _assert_whole(ref_a, names_a)
    old = _visible(ref_a)
    for stage in STAGES_BEFORE + STAGES_AFTER:
        d = tmp_path / f"killed_{stage}"
        shutil.copytree(ref_a, d)
        _run_killed(stage, "run", b, "-o", d, "-q")
        if stage in STAGES_BEFORE:  # the old set, untouched, manifest and all
            assert _visible(d) == old, stage
            _assert_whole(d, names_a) if stage == "locked" else None
            assert not (d / JOURNAL).exists()
        else:  # past the commit point: the journal completes the new set
            assert (d / JOURNAL).exists(), stage
            assert recover(d) is True
            _assert_whole(d, names_b)
            assert _data_lines(d / "spectra.csv") == _data_lines(ref_b / "spectra.csv"), stage
        assert main(["run", str(b), "-o", str(d), "-q"]) == 0  # a rerun: whole, nothing stray
        m = _assert_whole(d, names_b)
        assert m["provenance"]["scene_source"] == str(b)
        assert _data_lines(d / "spectra.csv") == _data_lines(ref_b / "spectra.csv")


def test_kill_creating_a_new_folder_leaves_nothing_a_rerun_does_not_clean(tmp_path, scenes):
    a, _ = scenes
    d = tmp_path / "fresh"
    _run_killed("staged", "run", a, "-o", d, "-q")
    assert not (d / MANIFEST).exists() and not [p for p in d.iterdir() if p.is_file() and p.name != LOCK]
    assert any(p.name.startswith(STAGING_PREFIX) for p in d.iterdir())
    assert main(["run", str(a), "-o", str(d), "-q"]) == 0
    _assert_whole(d, ["spectra.csv", "modes.csv", "results.h5"])


def test_second_run_into_a_locked_folder_is_refused(tmp_path, scenes, capsys):
    a, b = scenes
    d, flag = tmp_path / "out", tmp_path / "pause"
    proc = _paused(["run", a, "-o", d, "-q"], flag)
    try:
        for cmd in (["run", str(b), "-o", str(d)], ["ensemble", str(b), "-o", str(d), "--serial"]):
            assert main(cmd) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "another nonaffine run is writing into this folder" in err[0], err
            assert f"pid {proc.pid}" in err[0]
    finally:
        flag.unlink()
    assert proc.wait(timeout=600) == 0, proc.stderr.read()
    m = _assert_whole(d, ["spectra.csv", "modes.csv", "results.h5"])  # the first run's set, whole
    assert m["provenance"]["scene_source"] == str(a)


def test_lock_is_released_by_kill_9_and_ctrl_c_cleans_up(tmp_path, scenes):
    a, b = scenes
    d, flag = tmp_path / "out", tmp_path / "pause"
    assert main(["run", str(a), "-o", str(d), "-q"]) == 0
    old = _visible(d)
    proc = _paused(["run", b, "-o", d, "-q"], flag, stage="staged")
    proc.send_signal(signal.SIGINT)  # Ctrl-C while the new set is staged
    try:
        _, err = proc.communicate(timeout=600)  # drains stderr: a full pipe cannot block the child
    except subprocess.TimeoutExpired:
        status = Path(f"/proc/{proc.pid}/status").read_text()
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(
            "Ctrl-C did not end the run: "
            + " ".join(
                ln for ln in status.splitlines() if ln.startswith(("State", "SigBlk", "SigIgn", "SigCgt", "SigPnd"))
            )
            + " | stderr: "
            + err[-2000:]
        )
    assert proc.returncode == 130, err
    flag.unlink()
    assert _visible(d) == old and not any(p.name.startswith(STAGING_PREFIX) for p in d.iterdir())
    proc = _paused(["run", b, "-o", d, "-q"], flag, stage="staged")
    proc.kill()
    proc.wait()
    flag.unlink()
    assert _visible(d) == old
    assert main(["run", str(b), "-o", str(d), "-q"]) == 0  # the kill -9 released the lock
    _assert_whole(d, ["spectra.csv", "results.h5"])


def test_foreign_files_are_never_touched(tmp_path, scenes, capsys):
    a, b = scenes
    d = tmp_path / "out"
    d.mkdir()
    notes = d / "notes.txt"
    notes.write_text("my notes\n")
    (d / "spectra.csv").write_text("a spectra.csv nonaffine did not write\n")
    assert main(["run", str(a), "-o", str(d)]) == 2
    err = capsys.readouterr().err
    assert "spectra.csv: exists and was not written by nonaffine" in err and len(err.strip().splitlines()) == 1
    assert (d / "spectra.csv").read_text() == "a spectra.csv nonaffine did not write\n"
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt", "spectra.csv"]  # not even a lock
    (d / "spectra.csv").unlink()
    stamp = notes.stat().st_mtime_ns
    assert main(["run", str(a), "-o", str(d), "-q"]) == 0
    assert main(["run", str(b), "-o", str(d), "-q"]) == 0
    assert notes.read_text() == "my notes\n" and notes.stat().st_mtime_ns == stamp
    _assert_whole(d, ["spectra.csv", "results.h5"])


def test_stale_files_of_other_provenance_are_removed(tmp_path, scenes):
    a, b = scenes
    d = tmp_path / "out"
    assert main(["run", str(a), "-o", str(d), "-q"]) == 0
    assert (d / "modes.csv").exists()
    assert main(["run", str(b), "-o", str(d), "-q"]) == 0
    assert not (d / "modes.csv").exists()
    m = _assert_whole(d, ["spectra.csv", "results.h5"])
    assert m["kind"] == "run" and m["provenance"]["scene_sha256"] != ""
    assert main(["ensemble", str(b), "-o", str(d), "--serial", "-q"]) == 0  # a run's set -> an ensemble's
    m = json.loads((d / MANIFEST).read_text())
    assert m["kind"] == "ensemble" and "spectra.csv" not in m["files"] and not (d / "spectra.csv").exists()
    assert "scene.toml" in m["files"] and "ensemble_fits.csv" in m["files"]


def test_failed_run_leaves_nothing_new(tmp_path, scenes, monkeypatch):
    import nonaffine.pipeline.run as run_mod
    from nonaffine.errors import SolverError

    a, _ = scenes

    def fail(*args, **kw):
        raise SolverError("forced failure")

    monkeypatch.setattr(run_mod, "analyse_request", fail)  # where run computes (analysis.py)
    assert main(["run", str(a), "-o", str(tmp_path / "new"), "-q"]) == 2  # a refusal: exit 2
    assert not (tmp_path / "new").exists()
    d = tmp_path / "old"
    d.mkdir()
    (d / "notes.txt").write_text("x")
    assert main(["run", str(a), "-o", str(d), "-q"]) == 2
    assert sorted(p.name for p in d.iterdir()) == [LOCK, "notes.txt"]


def test_an_input_inside_the_folder_is_refused(tmp_path, scenes, capsys):
    _, b = scenes
    d = tmp_path / "ens"
    assert main(["ensemble", str(b), "-o", str(d), "--serial", "-q"]) == 0
    own = d / "scene.toml"  # written by the ensemble, now given back as its input
    before = own.read_bytes()
    assert main(["ensemble", str(own), "-o", str(d), "--serial"]) == 2
    err = capsys.readouterr().err
    assert "is an input of this run" in err and len(err.strip().splitlines()) == 1
    assert own.read_bytes() == before
    user = tmp_path / "u"
    user.mkdir()
    shutil.copy(b, user / "scene.toml")  # a user's scene named like the ensemble's copy
    assert main(["ensemble", str(user / "scene.toml"), "-o", str(user), "--serial"]) == 2
    assert "is an input of this run" in capsys.readouterr().err


def test_damaged_bookkeeping_is_refused(tmp_path, scenes, capsys):
    a, _ = scenes
    for name, text in (
        (MANIFEST, "{not json"),
        (MANIFEST, '{"files": ["../x"]}'),
        (JOURNAL, "[]"),
        (JOURNAL, '{"staging": ".nonaffine-staging-1", "files": [], "remove": []}'),
        (JOURNAL, '{"staging": "../x", "files": [], "remove": [], "manifest": {}}'),
    ):
        d = tmp_path / f"d{len(list(tmp_path.iterdir()))}"
        d.mkdir()
        (d / name).write_text(text)
        assert main(["run", str(a), "-o", str(d)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and name in err[0], err
        assert (d / name).read_text() == text


def _ensemble_killed(stage, scene, out):
    env = dict(os.environ, NONAFFINE_TEST_KILL_AT=stage)
    proc = subprocess.run(
        [sys.executable, "-m", "nonaffine", "ensemble", str(scene), "-o", str(out), "--serial", "-q"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr


@pytest.mark.parametrize("stage", ["staged", "moved-one"])
def test_ensemble_store_stays_resumable_after_kill(tmp_path, scenes, stage):
    from nonaffine.pipeline.ensemble import run_ensemble
    from nonaffine.pipeline.scene import load_scene

    a, _ = scenes
    d = tmp_path / "ens"
    _ensemble_killed(stage, a, d)  # every member stored, the aggregate staged or half moved in
    members = sorted(p.name for p in (d / "members").glob("*.npz"))
    assert len(members) == 2
    stamps = {p.name: p.stat().st_mtime_ns for p in (d / "members").iterdir()}
    (d / "members" / f".{members[0]}.nonaffine-999999999-x.tmp").write_text("half a member")
    res = run_ensemble(load_scene(a), d, serial=True)
    assert res.computed == [] and len(res.reused) == 2  # nothing recomputed
    assert {p.name: p.stat().st_mtime_ns for p in (d / "members").iterdir()} == stamps  # stray tmp gone
    m = json.loads((d / MANIFEST).read_text())
    assert sorted(m["files"]) == sorted(p.name for p in d.iterdir() if p.is_file() and p.name not in (LOCK, MANIFEST))
    assert not (d / JOURNAL).exists() and not any(p.name.startswith(STAGING_PREFIX) for p in d.iterdir())


def test_ensemble_folder_of_a_version_before_manifests_resumes(tmp_path, scenes, capsys):
    """A folder an earlier version wrote (members, aggregates, scene.toml, no manifest) of the same
    scene is adopted and resumed; one whose scene.toml differs is foreign and refused."""
    from nonaffine.pipeline.ensemble import run_ensemble
    from nonaffine.pipeline.scene import load_scene

    a, b = scenes
    d = tmp_path / "old"
    run_ensemble(load_scene(a), d, serial=True)
    (d / MANIFEST).unlink()
    (d / LOCK).unlink()
    res = run_ensemble(load_scene(a), d, serial=True)
    assert res.computed == [] and json.loads((d / MANIFEST).read_text())["kind"] == "ensemble"
    (d / MANIFEST).unlink()
    (d / "scene.toml").write_text("# edited by hand\n")
    assert main(["ensemble", str(a), "-o", str(d), "--serial"]) == 2
    assert "scene.toml: exists and was not written by nonaffine" in capsys.readouterr().err
    assert (d / "scene.toml").read_text() == "# edited by hand\n"


def test_a_held_lock_is_reported_before_what_the_holder_is_changing(tmp_path, scenes, capsys):
    import fcntl

    a, _ = scenes
    d = tmp_path / "out"
    d.mkdir()
    (d / "spectra.csv").write_text("mid-commit of another run\n")  # not yet in the manifest
    fd = os.open(d / LOCK, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # the other run
    try:
        assert main(["run", str(a), "-o", str(d)]) == 2
        assert "another nonaffine run is writing into this folder" in capsys.readouterr().err
    finally:
        os.close(fd)
    assert main(["run", str(a), "-o", str(d)]) == 2  # unlocked: now the foreign file is the problem
    assert "not written by nonaffine" in capsys.readouterr().err
