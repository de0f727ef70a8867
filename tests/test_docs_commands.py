"""The README's and docs/*.md's commands run verbatim from a fresh copy of the repository, and
leave nothing that .gitignore does not cover.

Convention (README.md, "Commands in this README"): every line of a ```sh block is a command run
from the repository root; a line ending in ``# long: <cost>`` takes more than two minutes (or
installs software) and is not run here, every other line is quick (two minutes or less) and
is run here, in order, in one temporary copy (later lines use the files earlier ones wrote).
The docs' ```sh blocks follow the same convention and run after the README's, in the same copy.
The README's and docs/tutorial.md's ```python blocks are run too. The copy is a fresh git repository of the tracked files, so
``git status`` afterwards shows exactly what the commands left behind that .gitignore misses.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
LONG = re.compile(r"#\s*long:\s*\S")


def blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.M | re.S)


def sh_commands(text: str) -> tuple[list[str], list[str]]:
    """(quick, long) command lines of the ```sh blocks; ``\\`` continuations joined."""
    quick, long = [], []
    for block in blocks(text, "sh"):
        joined = re.sub(r"\s*\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            (long if LONG.search(line) else quick).append(line)
    return quick, long


def test_convention_is_parsed():
    quick, long = sh_commands(
        "```sh\na --x 1   # fine\nb \\\n  --y 2\nc   # long: 5 min\n```\n```python\nprint(1)\n```\n"
    )
    assert quick == ["a --x 1   # fine", "b --y 2"] and long == ["c   # long: 5 min"]


@pytest.mark.parametrize("path", [README, *DOCS], ids=lambda p: p.name)
def test_every_long_command_states_a_cost(path):
    quick, long = sh_commands(path.read_text())
    if path == README:
        assert quick and long
    assert not re.search(r"^ {4}(\S+=\S+ )*(nonaffine|python|lmp|mpiexec|pip) ", path.read_text(), re.M), (
        f"{path.name}: a command in an indented block: put it in a ```sh block (quick, or # long: cost)"
    )
    for line in long:
        cost = line.split("# long:", 1)[1]
        assert re.search(r"\d", cost), f"no cost stated: {line}"
    for line in quick + long:  # every scene a command names is a file of the repository
        for word in line.split("#")[0].split():
            if word.endswith(".toml"):
                assert (ROOT / word).is_file(), f"{line}: {word} does not exist"


def _fresh_copy(dest: Path) -> Path:
    """The tracked files (the working tree's version) in a new git repository at ``dest``."""
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    for name in filter(None, listed.stdout.decode().split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    git = ["git", "-c", "user.name=docs-test", "-c", "user.email=docs@test", "-c", "init.defaultBranch=main"]
    for args in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", "fresh copy"]):
        subprocess.run(git + args, cwd=dest, check=True, capture_output=True)
    return dest


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Run every quick README command once; {command: CompletedProcess}."""
    if (
        shutil.which("lmp", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
        is None
    ):
        pytest.skip("the README's LAMMPS commands need the lammps extra (lmp)")
    repo = _fresh_copy(tmp_path_factory.mktemp("clone"))
    env = dict(
        os.environ,
        PYTHONPATH=str(repo / "src"),
        OPENBLAS_NUM_THREADS="1",
        MPLBACKEND="Agg",
        PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]),
    )
    text = README.read_text()
    quick, _ = sh_commands(text)
    for doc in DOCS:
        quick += [q for q in sh_commands(doc.read_text())[0]]
    done = {}
    jobs = [(cmd, ["bash", "-c", cmd]) for cmd in quick]
    jobs += [(f"python block {k}", [sys.executable, "-c", code]) for k, code in enumerate(blocks(text, "python"))]
    tutorial = (ROOT / "docs" / "tutorial.md").read_text()  # its Python blocks, after its sh block
    jobs += [
        (f"tutorial python block {k}", [sys.executable, "-c", c]) for k, c in enumerate(blocks(tutorial, "python"))
    ]
    for name, argv in jobs:
        t0 = time.perf_counter()
        done[name] = subprocess.run(
            argv, cwd=repo, env=env, capture_output=True, text=True, timeout=900
        )  # a hang guard, not a speed claim
        print(f"{time.perf_counter() - t0:7.1f} s  {name}")  # shown with pytest -s: the costs
    return repo, done


@pytest.mark.slow
@pytest.mark.lammps
def test_quick_readme_commands_run_verbatim(ran):
    _, done = ran
    failed = [
        f"{cmd}\n  exit {p.returncode}: {p.stderr.strip()[-400:]}" for cmd, p in done.items() if p.returncode != 0
    ]
    assert not failed, "\n".join(failed)
    assert len(done) >= 10


@pytest.mark.slow
@pytest.mark.lammps
def test_gitignore_covers_what_the_commands_leave(ran):
    repo, _ = ran
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=repo, capture_output=True, text=True, check=True
    ).stdout
    assert status == "", f"left behind and not ignored, or tracked files changed:\n{status}"
