"""Output folders someone else prepared (issue 21, section 4 and the output paths of section 6).

Each hostile case builds a folder (planted bookkeeping files, links, names), runs the command
line on it, and checks: exit status 2, one line ``nonaffine: error: ...``, and every file of the
workspace (the planted ones, the inputs, the previous set) byte-identical afterwards. Then the
positive cases: a rerun over a folder of this version or of the previous one (manifest without
digests) still works, and a full disk or a file-size limit leaves the previous set whole.
"""

import errno
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.outputs.outputset import JOURNAL, LOCK, MANIFEST, STAGING_PREFIX

SCENE = """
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
"""
SCENE_B = SCENE.replace("modes = true", "modes = false")  # a set without modes.csv
SET_A = ["spectra.csv", "modes.csv", "results.h5"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A whole output set written by this version (manifest with digests)."""
    root = tmp_path_factory.mktemp("ref")
    (root / "scene.toml").write_text(SCENE)
    assert main(["run", str(root / "scene.toml"), "-o", str(root / "out"), "-q"]) == 0
    return root / "out"


class WS:
    """A workspace: the scene, a user's notes beside the output folder, a network file, and the
    output folder holding the reference set."""

    def __init__(self, root: Path, reference: Path):
        self.root = root
        self.scene = root / "scene.toml"
        self.scene.write_text(SCENE)
        self.scene_b = root / "scene_b.toml"
        self.scene_b.write_text(SCENE_B)
        self.notes = root / "notes.txt"
        self.notes.write_text("a user's notes, not nonaffine's\n")
        self.outside = root / "outside"
        self.outside.mkdir()
        (self.outside / "thesis.tex").write_text("\\documentclass{article}\n")
        self.net = root / "net.data"
        write_lammps_data(diluted_triangular(5, 5, 1.0, seed=1), self.net)
        self.out = root / "out"
        shutil.copytree(reference, self.out, symlinks=True)
        (self.out / LOCK).unlink()  # the cases plant their own
        self.argv = ["run", str(self.scene), "-o", str(self.out), "-q"]

    def manifest(self) -> dict:
        return json.loads((self.out / MANIFEST).read_text())

    def write_manifest(self, m) -> None:
        p = self.out / MANIFEST
        p.unlink()
        p.write_text(m if isinstance(m, str) else json.dumps(m))

    def edit_manifest(self, **fields) -> None:
        self.write_manifest({**self.manifest(), **fields})

    def journal(self, staging=".nonaffine-staging-7", files=(), remove=None, manifest=None) -> None:
        m = manifest or {**self.manifest(), "files": list(files)}
        m.setdefault("sha256", {})
        m["sha256"] = {f: "0" * 64 for f in files}
        j = {"staging": staging, "files": list(files), "remove": remove or {}, "manifest": m}
        (self.out / JOURNAL).write_text(json.dumps(j))


def _snapshot(root: Path) -> dict:
    """Every entry under ``root`` (not following links): its kind and content."""
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            st = os.lstat(p)
            rel = str(p.relative_to(root))
            if os.path.islink(p):
                snap[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                snap[rel] = ("dir",)
            elif p.is_file():
                snap[rel] = ("file", p.read_bytes(), st.st_nlink)
            else:
                snap[rel] = ("other", st.st_mode)
    return snap


def _v1(ws: WS) -> None:
    """Make the set look as the previous version wrote it: format 1, no digests."""
    m = ws.manifest()
    del m["sha256"]
    ws.write_manifest({**m, "format": 1})


def _mkfifo(p):
    os.mkfifo(p)


# ----------------------------------------------------------------------------- the hostile table
def _lock_symlink_to_scene(ws):
    (ws.out / LOCK).symlink_to(ws.scene)


def _lock_symlink_dangling(ws):
    (ws.out / LOCK).symlink_to(ws.root / "created-by-the-lock")


def _lock_hardlink_to_scene(ws):
    os.link(ws.scene, ws.out / LOCK)


def _scene_is_the_lock(ws):
    (ws.out / LOCK).write_text(SCENE)
    ws.argv[1] = str(ws.out / LOCK)


def _manifest_lists(name):
    def build(ws):
        m = ws.manifest()
        m["files"].append(name)
        m["sha256"][name] = "0" * 64
        ws.write_manifest(m)

    return build


def _manifest_symlink(ws):
    shutil.copy(ws.out / MANIFEST, ws.outside / "m.json")
    (ws.out / MANIFEST).unlink()
    (ws.out / MANIFEST).symlink_to(ws.outside / "m.json")


def _manifest_dir(ws):
    (ws.out / MANIFEST).unlink()
    (ws.out / MANIFEST).mkdir()


def _manifest_fifo(ws):
    (ws.out / MANIFEST).unlink()
    os.mkfifo(ws.out / MANIFEST)


def _manifest_digest_dropped(ws):
    m = ws.manifest()
    del m["sha256"]["modes.csv"]
    ws.write_manifest(m)


def _edited(ws):
    with open(ws.out / "spectra.csv", "a") as fh:
        fh.write("# a user's remark\n")


def _removed_edited(ws):
    with open(ws.out / "modes.csv", "a") as fh:
        fh.write("# a user's remark\n")
    ws.argv[1] = str(ws.scene_b)  # its set has no modes.csv: it would remove the edited file


def _listed_symlink_to_notes(ws):
    import hashlib

    (ws.out / "spectra.csv").unlink()
    (ws.out / "spectra.csv").symlink_to(ws.notes)
    m = ws.manifest()
    m["sha256"]["spectra.csv"] = hashlib.sha256(ws.notes.read_bytes()).hexdigest()  # the digest agrees
    ws.write_manifest(m)


def _listed_dir(ws):
    (ws.out / "spectra.csv").unlink()
    (ws.out / "spectra.csv").mkdir()
    (ws.out / "spectra.csv" / "keep.txt").write_text("mine\n")


def _listed_fifo(ws):
    (ws.out / "modes.csv").unlink()
    os.mkfifo(ws.out / "modes.csv")


def _v1_hardlink_to_notes(ws):
    (ws.out / "spectra.csv").unlink()
    os.link(ws.notes, ws.out / "spectra.csv")
    _v1(ws)


def _v1_newer_than_manifest(ws):
    _v1(ws)
    st = os.stat(ws.out / MANIFEST)
    with open(ws.out / "spectra.csv", "a") as fh:
        fh.write("# edited after the run\n")
    os.utime(ws.out / "spectra.csv", ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))


def _journal_symlink(ws):
    (ws.outside / "j.json").write_text("{}")
    (ws.out / JOURNAL).symlink_to(ws.outside / "j.json")


def _journal_staging_symlink_outside(ws):
    (ws.out / ".nonaffine-staging-7").symlink_to(ws.outside)
    ws.journal(files=["thesis.tex"])


def _journal_over_foreign_file(ws):
    (ws.out / "mine.txt").write_text("not nonaffine's\n")
    (ws.out / ".nonaffine-staging-7").mkdir()
    (ws.out / ".nonaffine-staging-7" / "mine.txt").write_text("planted\n")
    ws.journal(files=["mine.txt"])


def _journal_manifest_differs(ws):
    ws.journal(files=["spectra.csv"], manifest={**ws.manifest(), "files": ["modes.csv"]})


def _staging_symlink(pid):
    def build(ws):
        (ws.out / f"{STAGING_PREFIX}{pid() if callable(pid) else pid}").symlink_to(ws.outside)

    return build


def _staging_file(ws):
    (ws.out / f"{STAGING_PREFIX}12").write_text("not a folder\n")


def _staging_fifo(ws):
    os.mkfifo(ws.out / f"{STAGING_PREFIX}13")


def _scene_in_stale_staging(ws):
    st = ws.out / f"{STAGING_PREFIX}14"
    st.mkdir()
    (st / "scene.toml").write_text(SCENE)
    ws.argv[1] = str(st / "scene.toml")


def _argv(build_argv):
    def build(ws):
        ws.argv = build_argv(ws)

    return build


LONG = "x" * 300
HOSTILE = {
    # the lock file
    "lock-symlink-to-scene": _lock_symlink_to_scene,
    "lock-symlink-dangling": _lock_symlink_dangling,
    "lock-folder": lambda ws: (ws.out / LOCK).mkdir(),
    "lock-fifo": lambda ws: os.mkfifo(ws.out / LOCK),
    "lock-hardlink-to-scene": _lock_hardlink_to_scene,
    "lock-foreign-content": lambda ws: (ws.out / LOCK).write_text("my notes\n"),
    "scene-is-the-lock": _scene_is_the_lock,
    # names in the manifest
    "manifest-parent-file": _manifest_lists("../notes.txt"),
    "manifest-dotdot": _manifest_lists(".."),
    "manifest-dot": _manifest_lists("."),
    "manifest-empty-name": _manifest_lists(""),
    "manifest-absolute": lambda ws: _manifest_lists(str(ws.notes))(ws),
    "manifest-nul": _manifest_lists("modes.csv\0x"),
    "manifest-lock-name": _manifest_lists(LOCK),
    "manifest-staging-name": _manifest_lists(f"{STAGING_PREFIX}1"),
    "manifest-long-name": _manifest_lists(LONG),
    "manifest-not-a-string": _manifest_lists(7),
    "manifest-twice": _manifest_lists("spectra.csv"),
    # the manifest file itself
    "manifest-symlink": _manifest_symlink,
    "manifest-folder": _manifest_dir,
    "manifest-fifo": _manifest_fifo,
    "manifest-not-json": lambda ws: ws.write_manifest("{not json"),
    "manifest-deep-json": lambda ws: ws.write_manifest("[" * 100000),
    "manifest-not-utf8": lambda ws: (ws.out / MANIFEST).write_bytes(b'{"files": ["\xff"]}'),
    "manifest-too-large": lambda ws: ws.write_manifest(" " * (5 << 20) + "{}"),
    "manifest-newer-format": lambda ws: ws.edit_manifest(format=99),
    "manifest-files-not-list": lambda ws: ws.edit_manifest(files="spectra.csv"),
    "manifest-digest-not-hex": lambda ws: ws.edit_manifest(sha256=dict.fromkeys(SET_A, "z" * 64)),
    "manifest-digest-dropped": _manifest_digest_dropped,
    # the files it lists
    "listed-file-edited": _edited,
    "removed-file-edited": _removed_edited,
    "listed-symlink-to-notes": _listed_symlink_to_notes,
    "listed-folder": _listed_dir,
    "listed-fifo": _listed_fifo,
    "v1-listed-hardlink-to-notes": _v1_hardlink_to_notes,
    "v1-listed-newer-than-manifest": _v1_newer_than_manifest,
    # the commit journal
    "journal-symlink": _journal_symlink,
    "journal-not-json": lambda ws: (ws.out / JOURNAL).write_text("[]"),
    "journal-staging-parent": lambda ws: ws.journal(staging="../outside"),
    "journal-staging-dotdot": lambda ws: ws.journal(staging=".."),
    "journal-staging-symlink-outside": _journal_staging_symlink_outside,
    "journal-over-foreign-file": _journal_over_foreign_file,
    "journal-files-parent": lambda ws: ws.journal(files=["../notes.txt"]),
    "journal-remove-parent": lambda ws: ws.journal(remove={"../notes.txt": "0" * 64}),
    "journal-manifest-differs": _journal_manifest_differs,
    # staging folders
    "staging-symlink-own-pid": _staging_symlink(os.getpid),
    "staging-symlink-other-pid": _staging_symlink(1),
    "staging-file": _staging_file,
    "staging-fifo": _staging_fifo,
    "scene-in-stale-staging": _scene_in_stale_staging,
    # output paths (ENAMETOOLONG)
    "run-path-over-PATH_MAX": _argv(lambda ws: ["run", str(ws.scene), "-o", "d/" * 2100, "-q"]),
    "run-path-near-PATH_MAX": _argv(lambda ws: ["run", str(ws.scene), "-o", "/".join(["y" * 200] * 19), "-q"]),
    "run-part-over-NAME_MAX": _argv(lambda ws: ["run", str(ws.scene), "-o", f"{ws.root}/{LONG}/out", "-q"]),
    "spectra-path-over-PATH_MAX": _argv(lambda ws: ["spectra", str(ws.net), "--omega", "1", "--out", "d/" * 2100]),
    "spectra-part-over-NAME_MAX": _argv(
        lambda ws: ["spectra", str(ws.net), "--omega", "1", "--out", f"{ws.root}/{LONG}/s.csv"]
    ),
    "ensemble-part-over-NAME_MAX": _argv(lambda ws: ["ensemble", str(ws.scene), "-o", f"{LONG}/e", "--serial"]),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_hostile_folder_is_refused_and_left_alone(case, tmp_path, reference, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ws = WS(tmp_path, reference)
    HOSTILE[case](ws)
    before = _snapshot(tmp_path)
    code = main(ws.argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("nonaffine: error: "), err
    _assert_unchanged(before, _snapshot(tmp_path))
    assert (ws.root / "created-by-the-lock").exists() is False


def _assert_unchanged(before: dict, after: dict) -> None:
    """Every entry as it was; a lock file nonaffine created before refusing may be new."""
    if "out/" + LOCK not in before and "out/" + LOCK in after:
        assert after.pop("out/" + LOCK)[0] == "file"
    assert after == before, sorted(set(after) ^ set(before)) or [k for k in after if after[k] != before[k]]


# --------------------------------------------------------------------------------- positive cases
def _assert_set(d: Path, names):
    import hashlib

    m = json.loads((d / MANIFEST).read_text())
    assert m["format"] == 2 and sorted(m["files"]) == sorted(names)
    for n in names:
        assert m["sha256"][n] == hashlib.sha256((d / n).read_bytes()).hexdigest()
    assert not (d / JOURNAL).exists() and not any(p.name.startswith(STAGING_PREFIX) for p in d.iterdir())


def test_rerun_over_this_versions_folder_replaces_and_removes_by_digest(tmp_path, reference):
    ws = WS(tmp_path, reference)
    assert main(ws.argv) == 0
    _assert_set(ws.out, SET_A)
    assert main(["run", str(ws.scene_b), "-o", str(ws.out), "-q"]) == 0  # modes.csv verified, removed
    _assert_set(ws.out, ["spectra.csv", "results.h5"])
    assert not (ws.out / "modes.csv").exists()


def test_rerun_over_the_previous_versions_folder(tmp_path, reference, capsys):
    """A manifest without digests (format 1): its files are replaced; one the new set lacks is
    left in place, with a warning saying what to do, and is no longer listed."""
    ws = WS(tmp_path, reference)
    _v1(ws)
    modes = (ws.out / "modes.csv").read_bytes()
    assert main(["run", str(ws.scene_b), "-o", str(ws.out)]) == 0
    err = capsys.readouterr().err
    assert "modes.csv: left in place" in err and "remove it by hand" in err
    _assert_set(ws.out, ["spectra.csv", "results.h5"])
    assert (ws.out / "modes.csv").read_bytes() == modes
    _v1(ws)
    assert main(ws.argv) == 2  # modes.csv is now a file nonaffine did not write (not listed)
    assert "modes.csv: exists and was not written by nonaffine" in capsys.readouterr().err
    (ws.out / "modes.csv").unlink()  # the fix the message names
    assert main(ws.argv) == 0
    _assert_set(ws.out, SET_A)


def test_stale_staging_folders_are_removed_and_a_new_one_never_reuses_a_name(tmp_path, reference):
    ws = WS(tmp_path, reference)
    for name in (f"{STAGING_PREFIX}{os.getpid()}", f"{STAGING_PREFIX}1-abc"):
        (ws.out / name).mkdir()
        (ws.out / name / "half.csv").write_text("half\n")
        (ws.out / name / "link").symlink_to(ws.notes)  # removing the folder keeps the target
    assert main(ws.argv) == 0
    _assert_set(ws.out, SET_A)
    assert ws.notes.read_text() == "a user's notes, not nonaffine's\n"


# ------------------------------------------------------------------------ a full disk, a size limit
def _one_line_old_set_kept(code, err, ws, before):
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("nonaffine: error: "), err
    _assert_unchanged(before, _snapshot(ws.root))


@pytest.mark.parametrize("style", ["errno", "h5py-message"])
def test_full_disk_at_every_write_leaves_the_old_set(tmp_path, reference, capsys, monkeypatch, style):
    """ENOSPC at the k-th file nonaffine flushes (each output, the staged manifest, the journal)."""
    import nonaffine.util.atomic as atomic

    ws = WS(tmp_path, reference)
    real = atomic._fsync_file
    calls = []
    monkeypatch.setattr(atomic, "_fsync_file", lambda p: (calls.append(p), real(p)))
    assert main(ws.argv) == 0
    n_writes = len(calls)
    assert n_writes >= len(SET_A) + 2  # the files, the staged manifest, the journal
    for k in range(n_writes):

        def fsync(p, k=k, count=[0]):  # noqa: B006 - a counter per k
            count[0] += 1
            if count[0] == k + 1:
                if style == "errno":
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(p))
                raise OSError("file write failed: errno = 28, error message = 'No space left on device'")
            real(p)

        monkeypatch.setattr(atomic, "_fsync_file", fsync)
        before = _snapshot(tmp_path)
        code = main(ws.argv)
        err = capsys.readouterr().err
        assert "no space left" in err, (k, err)
        _one_line_old_set_kept(code, err, ws, before)


def _limited(limit):
    def pre():
        import signal

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


def _cli(argv, limit):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run(
        [sys.executable, "-m", "nonaffine.cli", *argv],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        preexec_fn=_limited(limit),
    )


def test_file_size_limit_on_a_run_leaves_the_old_set(tmp_path, reference):
    ws = WS(tmp_path, reference)
    big = max((ws.out / n).stat().st_size for n in SET_A)
    before = _snapshot(tmp_path)
    proc = _cli(ws.argv, big // 2)  # the largest file of the set cannot be written
    assert "file too large" in proc.stderr, proc.stderr
    _one_line_old_set_kept(proc.returncode, proc.stderr, ws, before)


def test_file_size_limit_on_an_output_file_leaves_the_old_file(tmp_path, reference):
    ws = WS(tmp_path, reference)
    out = tmp_path / "s.csv"
    out.write_text("an older spectra file\n")
    before = _snapshot(tmp_path)
    proc = _cli(["spectra", str(ws.net), "--omega", "0.1,1,10", "--out", str(out)], 64)
    assert "file too large" in proc.stderr, proc.stderr
    _one_line_old_set_kept(proc.returncode, proc.stderr, ws, before)
