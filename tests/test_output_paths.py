"""Bad output paths: exit 2, one line naming the problem, no traceback, nothing written, no work done.

Every command that writes is tried (spectra, modes, generate triangular/peptide, hessian, relax,
run, ensemble); the paths are refused before the data file is read (the reader is replaced by
one that fails the test).
"""

import os
import subprocess
from pathlib import Path

import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators import diluted_triangular

SCENE = """
[network]
nx = 6
ny = 6
p = 0.9
[frequencies]
n = 3
[outputs]
modes = false
results = false
figures = []
[ensemble]
seeds = [1]
"""


@pytest.fixture
def ws(tmp_path, monkeypatch):
    """A workspace: a data file, a coefficients file, a Hessian file, a scene, a plain file, a FIFO."""
    monkeypatch.chdir(tmp_path)
    write_lammps_data(diluted_triangular(5, 5, 1.0, seed=1), tmp_path / "net.data")
    (tmp_path / "pot.lmp").write_text("bond_coeff 1 0.5 1.0\n")
    (tmp_path / "H.npz").write_bytes(b"not read")
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "file.txt").write_text("a user's file\n")
    (tmp_path / "sub").mkdir()
    os.mkfifo(tmp_path / "fifo")
    return tmp_path


def _no_reading(monkeypatch):
    import nonaffine.interop.io.lammps_data as ld
    import nonaffine.pipeline.scene as sc

    def boom(*a, **k):
        raise AssertionError("work started before the output paths were checked")

    monkeypatch.setattr(ld, "read_lammps_data", boom)
    monkeypatch.setattr(sc, "load_scene", boom)


def _listing(root: Path):
    return sorted((str(p.relative_to(root)), p.is_dir()) for p in root.rglob("*"))


def _refused(argv, capsys, root, monkeypatch, *words):
    _no_reading(monkeypatch)
    before = _listing(root)
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("nonaffine: error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert _listing(root) == before  # no output, no temporary file, no folder
    return lines[0]


# the output value -> a word the message must contain
FILE_CASES = {
    "": "empty",
    "   ": "empty",
    "sub": "is a folder",
    "newdir/": "names a folder",
    ".": "names a folder",
    "..": "names a folder",
    "sub/.": "names a folder",
    "nosuch/out.csv": "no such folder",
    "a/b/c/out.csv": "no such folder",
    "file.txt/out.csv": "is a file, not a folder",
    "file.txt/deeper/out.csv": "is a file, not a folder",
    "/proc/self/out.csv": "under /proc",
    "/proc/version": "under /proc",
    "/sys/out.csv": "under /sys",
    # never a real device here: a command whose check is broken would replace it by a file
    "/dev/nonaffine-no-such-dir/out.csv": "under /dev",
    "fifo": "not a regular file",
    "x" * 256 + ".csv": "longer than 255 bytes",
}


def _commands(out):
    """argv of every single-file-writing command with ``out`` as its output."""
    return {
        "spectra": ["spectra", "net.data", "--omega", "1", "--out", out],
        "modes": ["modes", "net.data", "--out", out],
        "modes-distribution": ["modes", "net.data", "--out", "ok.csv", "--distribution", out],
        "generate": ["generate", "triangular", "--nx", "4", "--ny", "4", "--out", out],
        "generate-peptide": [
            "generate",
            "peptide",
            "--size",
            "8",
            "--coverage",
            "0.3",
            "--xi",
            "1",
            "--mcs",
            "1",
            "--out",
            out,
        ],
        "hessian": ["hessian", "net.data", "--out", out],
        "relax": ["relax", "net.data", "--out", out],
    }


@pytest.mark.parametrize("out", list(FILE_CASES), ids=lambda s: repr(s[:20]))
@pytest.mark.parametrize("cmd", list(_commands("x")))
def test_bad_output_file(ws, capsys, monkeypatch, cmd, out):
    argv = _commands(out)[cmd]
    if cmd.startswith("generate-peptide"):
        pytest.importorskip("numba")
    if cmd in ("relax", "hessian"):
        pytest.importorskip("nonaffine.cli.lammps")
    _refused(argv, capsys, ws, monkeypatch, FILE_CASES[out])


@pytest.mark.parametrize("dev", ["/dev/null", "/dev/zero"])
def test_devices_are_refused_without_running_a_command(dev):
    """The device itself is checked by the function alone: no command runs that could write it."""
    from nonaffine.errors import InputError
    from nonaffine.outputs.outputset import check_output_paths

    with pytest.raises(InputError, match="under /dev"):
        check_output_paths(outputs=[dev])


@pytest.fixture
def readonly_dir(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() == 0:
        r = subprocess.run(["chattr", "+i", str(d)], capture_output=True)
        if r.returncode != 0:
            pytest.skip("root and no chattr: cannot make an unwritable folder")
    else:
        d.chmod(0o555)
    yield d
    if os.geteuid() == 0:
        subprocess.run(["chattr", "-i", str(d)], capture_output=True)
    d.chmod(0o755)


def test_unwritable_folder(ws, readonly_dir, capsys, monkeypatch):
    for argv in (
        ["spectra", "net.data", "--omega", "1", "--out", str(readonly_dir / "s.csv")],
        ["generate", "triangular", "--out", str(readonly_dir / "n.data")],
        ["run", "scene.toml", "-o", str(readonly_dir)],
        ["run", "scene.toml", "-o", str(readonly_dir / "new")],
    ):
        _refused(argv, capsys, ws, monkeypatch, "cannot")


# ------------------------------------------------------------------- an output is an input
def _same_file_cases(ws):
    os.link(ws / "net.data", ws / "hard.data")
    os.symlink(ws / "net.data", ws / "link.data")
    os.symlink(ws / "H.npz", ws / "link.npz")
    return {
        "the input itself": (["spectra", "net.data", "--omega", "1", "--out", "net.data"], "net.data"),
        "a hard link": (["spectra", "net.data", "--omega", "1", "--out", "hard.data"], "hard.data"),
        "a symbolic link": (["modes", "net.data", "--out", "link.data"], "link.data"),
        "a ../ spelling": (["hessian", "net.data", "--out", "sub/../net.data"], "sub/../net.data"),
        "an absolute spelling": (["modes", "net.data", "--out", str(ws / "net.data")], "net.data"),
        "a ./ and // spelling": (["generate", "triangular", "--out", "x"], None),  # no inputs: fine
        "the Hessian input": (
            ["spectra", "net.data", "--hessian", "H.npz", "--omega", "1", "--out", "link.npz"],
            "H.npz",
        ),
        "the coefficients input": (
            ["spectra", "net.data", "--coeffs", "pot.lmp", "--omega", "1", "--out", ".//pot.lmp"],
            "pot.lmp",
        ),
        "the relax input": (["relax", "hard.data", "--out", "./net.data"], "net.data"),
        "the distribution": (["modes", "net.data", "--out", "ok.csv", "--distribution", "link.data"], "link.data"),
    }


def test_output_same_file_as_input_is_refused(ws, capsys, monkeypatch):
    data = (ws / "net.data").read_bytes()
    for name, (argv, word) in _same_file_cases(ws).items():
        if word is None:
            continue
        if argv[0] == "relax":
            pytest.importorskip("nonaffine.cli.lammps")
        line = _refused(argv, capsys, ws, monkeypatch, "same file as the input")
        assert word in line, name
    assert (ws / "net.data").read_bytes() == data


def test_two_outputs_on_one_file(ws, capsys, monkeypatch):
    os.symlink("d.csv", ws / "d-link.csv")
    (ws / "d.csv").write_text("old\n")
    os.link(ws / "d.csv", ws / "d-hard.csv")
    for other in ("d.csv", "./d.csv", "sub/../d.csv", "d-link.csv", "d-hard.csv", str(ws / "d.csv")):
        _refused(
            ["modes", "net.data", "--out", "d.csv", "--distribution", other],
            capsys,
            ws,
            monkeypatch,
            f"d.csv and {other}: two outputs on the same file",
        )
    assert (ws / "d.csv").read_text() == "old\n"


# ------------------------------------------------------------------------- output folders
DIR_CASES = {
    "": "empty",
    "file.txt": "is a file, not a folder",
    "nosuch/deeper/out": "no such folder",
    "file.txt/out": "is a file, not a folder",
    "/proc/self/out": "under /proc",
    "/sys/kernel/out": "under /sys",
    "fifo": "is a file, not a folder",
}


@pytest.mark.parametrize("out", list(DIR_CASES))
@pytest.mark.parametrize("cmd", ["run", "ensemble"])
def test_bad_output_folder(ws, capsys, monkeypatch, cmd, out):
    _refused([cmd, "scene.toml", "-o", out], capsys, ws, monkeypatch, DIR_CASES[out])


def test_output_folder_symlink_to_file(ws, capsys, monkeypatch):
    os.symlink("file.txt", ws / "dirlink")
    _refused(["run", "scene.toml", "-o", "dirlink"], capsys, ws, monkeypatch, "is a file")


def test_good_paths_pass(ws):
    """The checks let through what is fine: a new file, a replaced one, a dangling symlink's folder."""
    from nonaffine.outputs.outputset import check_output_paths

    (ws / "old.csv").write_text("x")
    check_output_paths(
        inputs=["net.data"],
        outputs=["new.csv", "old.csv", "sub/new.csv", str(ws / "sub" / "b.csv"), "/dev/shm/nonaffine-x.csv"],
        dirs=["sub", "newdir", "sub/new"],
    )
    assert not (ws / "new.csv").exists() and not (ws / "newdir").exists()
    assert [p.name for p in (ws / "sub").iterdir()] == []


def test_atomic_write_refuses_missing_parent(tmp_path):
    from nonaffine.errors import InputError
    from nonaffine.util.atomic import atomic_write_text

    with pytest.raises(InputError, match="no such folder"):
        atomic_write_text(tmp_path / "missing" / "x.txt", "x")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_replaces_whole_and_cleans_stale_temporaries(tmp_path):
    from nonaffine.util.atomic import atomic_path, atomic_write_text

    target = tmp_path / "x.txt"
    target.write_text("old")
    dead = subprocess.Popen(["true"])
    dead.wait()  # a pid that no longer runs: its temporary file is stale
    stale = tmp_path / f".x.txt.nonaffine-{dead.pid}-abc.tmp"
    stale.write_text("half")
    alive = tmp_path / f".x.txt.nonaffine-{os.getpid()}-def.tmp"
    alive.write_text("another write in progress")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new but failing")
            raise RuntimeError
    assert target.read_text() == "old"
    assert not stale.exists() and alive.exists()
    atomic_write_text(target, "new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["x.txt", alive.name])


@pytest.mark.parametrize("out", ["", "file.txt", "nosuch/deeper", "/proc/self/x", "file.txt/x"])
def test_workflow_bad_out_folder(ws, out):
    import sys

    wf = Path(__file__).resolve().parent.parent / "workflows" / "fig2_spectra.py"
    before = _listing(ws)
    r = subprocess.run(
        [sys.executable, str(wf), "--smoke", "--serial", "--out", out],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ws,
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("nonaffine: error: "), r.stderr
    assert _listing(ws) == before


def test_work_dir_beside_an_output_cleans_those_of_killed_runs(tmp_path):
    from nonaffine.outputs.outputset import work_dir

    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".nonaffine-relax-{dead.pid}-abc"
    stale.mkdir()
    (stale / "relaxed.data").write_text("half")
    live = tmp_path / f".nonaffine-relax-{os.getpid()}-def"
    live.mkdir()
    with work_dir(tmp_path / "out.data", "relax") as tmp:
        assert Path(tmp).parent == tmp_path and Path(tmp).name.startswith(f".nonaffine-relax-{os.getpid()}-")
        assert not stale.exists() and live.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [live.name]


def test_kill_before_the_rename_keeps_the_old_file_and_a_rerun_cleans(tmp_path):
    import signal
    import sys

    out = tmp_path / "net.data"
    out.write_text("the previous file\n")
    cmd = [sys.executable, "-m", "nonaffine.cli", "generate", "triangular", "--nx", "4", "--ny", "4", "--out", str(out)]
    r = subprocess.run(cmd, env=dict(os.environ, NONAFFINE_TEST_KILL_AT="file-written"), capture_output=True)
    assert r.returncode == -signal.SIGKILL
    assert out.read_text() == "the previous file\n"  # whole old file
    assert len(list(tmp_path.glob(".net.data.nonaffine-*.tmp"))) == 1  # the killed run's temporary file
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert out.read_text().startswith("LAMMPS data file written by nonaffine")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["net.data"]  # the rerun removed it
