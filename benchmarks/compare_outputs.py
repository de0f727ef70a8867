"""Proof that a refactoring changed no number: run the same commands with two trees, diff.

    python benchmarks/compare_outputs.py --before-tree OLD --after-tree NEW --work DIR [--quick]
    python benchmarks/compare_outputs.py --before OLD_SRC --after NEW_SRC --work DIR [--quick]

``OLD`` / ``NEW`` are whole repository trees (``src/``, ``workflows/``, ``inputs/``, ``potentials/``:
e.g. ``git worktree add /tmp/old layout-base``); ``OLD_SRC`` / ``NEW_SRC`` are ``src`` folders
(e.g. ``git archive main src | tar -x -C /tmp/old``): the tree is then the folder above ``src``
if it holds ``workflows/``, else this script's repository (its workflows and inputs run on both
sides, so only ``src`` is compared; so do its LAMMPS decks, ``NONAFFINE_LAMMPS_DIR``). ``--after``
defaults to this repository.

Each command runs once per tree into ``DIR/before`` and ``DIR/after`` with the interpreter that
runs this script, ``PYTHONPATH=TREE/src`` (ahead of site-packages, so an editable install of
another checkout does not win: each side first checks that ``import nonaffine`` resolves into its
own ``TREE/src`` and stops otherwise), the run folder as working directory, no inherited
``NONAFFINE_*`` variable (``NONAFFINE_LAMMPS_DIR`` would point both trees at one set of decks), and
one BLAS thread (``OPENBLAS_NUM_THREADS=1``, ``NONAFFINE_BLAS_THREADS=1``): a dense eigh on two
threads differs from one thread in the last bits, which is not the refactoring's doing. Per side,
``_provenance.txt`` names the tree, its commit and the ``nonaffine`` imported, ``_commands.tsv``
each command's exit status and wall time, ``_logs/`` each command's stdout and stderr.

``--stage before`` / ``--stage after`` run one side only (the other can run later, e.g. after the
refactoring), ``--stage compare`` only diffs the two existing folders; ``--skip NAME`` / ``--only
NAME`` (repeatable, or comma-separated) choose commands by name (``--only`` adds what the chosen
ones need, e.g. the generated network).

Compared (``DIR/before`` against ``DIR/after``, file by file; a file missing after counts as a
difference, one only after is listed):

- every CSV, field by field *as printed* (the text of each field, so "identical to the printed
  digits" means equal strings; fields parsed with the csv module, quoted commas stay in their
  field); comment lines (``#``: headers, provenance) are reported but not counted;
- every results.h5 dataset to the last bit (a dataset missing after counts; text datasets,
  provenance and JSON, are skipped);
- every JSON file (the workflows' member caches), leaf by leaf (a number by its value, which is
  its printed text: JSON floats round-trip);
- the LAMMPS data files the commands generate, the scenes (``.toml``, comment lines reported, not
  counted) and the stdout of ``static-shear`` and ``crossval`` (saved as ``stdout/NAME.txt``),
  token by token (the data file's first line is its comment; crossval's fixed-width table
  column by column);
- the exit status of every command (a change counts as a difference).

Not compared, measured rather than computed (and listed at the end): CSV columns, JSON keys and
h5 datasets whose name contains one of TIMING_NAMES ("seconds", "time_s", "wall", "elapsed",
"cpu", and "timing": results.h5's ``timings/`` group of wall seconds per stage), crossval's
"time [s]" and "peak mem" columns (peak memory differs from run to run). Nor are ensemble member
stores (``members/*.npz``, ``members_L*/*.npz``; the aggregates computed from them are),
figures (PNG), the hidden files of an output set (``.nonaffine-manifest.json``: file list,
provenance and the time it was written) and this script's ``_*`` files. The run folder's and the
tree's paths are replaced by ``{d}``, ``{src}`` and ``{tree}`` before text is compared. Exit
status 1 if any number differs.

Commands (``--quick`` skips the example scene), in this order; ``--list`` prints them. Times are
the before stage's on the baseline (2 cores, shared), about 6 minutes in all, the workflows 5 of them:

1. ``nonaffine run -o A`` (the embedded default scene; 7 s);
2. ``nonaffine spectra`` (auto, krylov and direct routes) and ``nonaffine modes`` (all, and
   --slowest) on a generated 20 x 20 lattice (``gen20``; about 1 s each);
3. ``nonaffine ensemble`` on a tiny triangular-lattice scene (2 seeds, kappa0 control; 4 s);
4. ``nonaffine static-shear`` (LAMMPS box shear beside G(0)) on README's periodic 10 x 10 lattice
   (``gen_per10``; 10 s) and docs/bulk.md's periodic peptide gel L = 16 (``gen_pep16``; 8 s);
5. ``nonaffine crossval`` (every Hessian route against analytic: analytic, lammps,
   lammps-colored, ase, phonopy) on a pruned 12 x 12 lattice (``gen12``; 5 s) and a pruned 3D
   FCC slab (``gen_fcc``; 3 s);
6. ``nonaffine run inputs/example_scene.toml`` on the network the scene's header names
   (``gen40``; 5 s; not with ``--quick``);
7. every workflow, ``TREE/workflows/*.py`` except ``_common.py``, found in each tree and named by
   its file: ``python TREE/workflows/NAME.py --quick --out DIR/wf/NAME`` (the output flag and
   ``--quick`` as its ``--help`` shows them; a workflow without ``--quick``, bulk_vs_boundary,
   runs its default). fig4_plateau_vs_threshold runs in fig3_ageing's folder after it: the two
   share one ensemble (same grid, same folder), as their docstrings say. Measured: bulk_rheology
   19 s, bulk_vs_boundary 7 s, fig2_spectra 53 s, fig3_ageing 41 s, fig4_plateau_vs_threshold
   11 s (on fig3's stored members), hydrodynamics 68 s, mode_localisation 12 s, peptide_mappings
   81 s; all of them take several times longer when the machine is loaded.

A self-test, the same tree on both sides (``--before-tree X --after-tree X``), compares about
160,000 numbers and finds 0 differing: with the exclusions above, every output is deterministic
(dask's worker order included: each member is stored under its key, aggregated in scene order).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MAIN = "import sys; from nonaffine.cli import main; sys.exit(main(sys.argv[1:]))"
WHERE = "import nonaffine; print(nonaffine.__file__)"

#: names (CSV columns, JSON keys, h5 datasets) of measured times, not results; "timing": the
#: wall seconds per stage of results.h5 (timings/eigen, timings/network, timings/spectra)
TIMING_NAMES = ("seconds", "time_s", "wall", "elapsed", "cpu", "timing")
#: crossval's table columns that are measurements of the run, not results
MEASURED_COLUMNS = {"time [s]": "wall time", "peak mem": "peak memory, measured (differs run to run)"}
#: workflows that write into another one's folder: they share its ensemble (computed once)
SHARED_OUT = {"fig4_plateau_vs_threshold": "fig3_ageing"}
#: file kinds compared
SUFFIXES = (".csv", ".h5", ".json", ".txt", ".data", ".toml")

TINY_ENSEMBLE = """\
[network]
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
seeds = 2
kappa0 = true
bins = 30
"""


@dataclass
class Cmd:
    name: str
    argv: list  # with {d} for the run folder
    needs: tuple = ()
    workflow: Path | None = None  # run as python WORKFLOW argv, else the nonaffine CLI
    stdout: bool = False  # stdout is the result: saved as stdout/NAME.txt and compared
    note: str = ""


@dataclass
class Tree:
    src: Path
    root: Path  # workflows/ and inputs/ come from here
    notes: list = field(default_factory=list)


def resolve_tree(tree: Path | None, src: Path | None) -> Tree:
    if tree is not None:
        tree = tree.resolve()
        return Tree(tree / "src", tree)
    src = src.resolve()
    if (src.parent / "workflows").is_dir():
        return Tree(src, src.parent)
    return Tree(src, REPO, [f"{src.parent} has no workflows/: workflows and inputs from {REPO}"])


def cli_commands(quick: bool) -> list[Cmd]:
    net = [
        "generate",
        "triangular",
        "--nx",
        "20",
        "--ny",
        "20",
        "--p",
        "0.75",
        "--kappa",
        "1e-3",
        "--seed",
        "3",
        "--prune",
        "--intact-boundary",
        "--out",
        "{d}/net20.data",
    ]
    cmds = [
        Cmd("default_run", ["run", "-o", "{d}/A", "-q"]),
        Cmd("gen20", net),
        Cmd(
            "spectra_auto",
            ["spectra", "{d}/net20.data", "--omega-range", "1e-6", "1e2", "21", "--out", "{d}/spectra_auto.csv", "-q"],
            ("gen20",),
        ),
        Cmd(
            "spectra_krylov",
            [
                "spectra",
                "{d}/net20.data",
                "--omega-range",
                "1e-6",
                "1e2",
                "21",
                "--solver",
                "krylov",
                "--out",
                "{d}/spectra_krylov.csv",
                "-q",
            ],
            ("gen20",),
        ),
        Cmd(
            "spectra_direct",
            [
                "spectra",
                "{d}/net20.data",
                "--omega-range",
                "1e-6",
                "1e2",
                "11",
                "--solver",
                "direct",
                "--out",
                "{d}/spectra_direct.csv",
                "-q",
            ],
            ("gen20",),
        ),
        Cmd("modes_all", ["modes", "{d}/net20.data", "--out", "{d}/modes_all.csv", "-q"], ("gen20",)),
        Cmd(
            "modes_slowest",
            [
                "modes",
                "{d}/net20.data",
                "--slowest",
                "20",
                "--distribution",
                "{d}/dist.csv",
                "--out",
                "{d}/modes_slow.csv",
                "-q",
            ],
            ("gen20",),
        ),
        Cmd("ensemble", ["ensemble", "{d}/tiny.toml", "-o", "{d}/ens", "--serial", "-q"]),
        # LAMMPS (README "Bulk rheology", docs/bulk.md): stdout is the result, file names
        # relative to the run folder (the working directory) so the text names no side
        Cmd(
            "gen_per10",
            [
                "generate",
                "triangular",
                "--nx",
                "10",
                "--ny",
                "10",
                "--p",
                "0.85",
                "--kappa",
                "0.01",
                "--seed",
                "3",
                "--periodic",
                "--out",
                "per10.data",
            ],
        ),
        Cmd("static_shear_per10", ["static-shear", "per10.data"], ("gen_per10",), stdout=True),
        Cmd(
            "gen_pep16",
            [
                "generate",
                "peptide",
                "--size",
                "16",
                "--coverage",
                "0.6",
                "--xi",
                "10",
                "--mcs",
                "50",
                "--seed",
                "2",
                "--periodic",
                "--no-progress",
                "--out",
                "pep16.data",
            ],
        ),
        Cmd("static_shear_pep16", ["static-shear", "pep16.data"], ("gen_pep16",), stdout=True),
        # README "LAMMPS, ASE and phonopy" / "Three-dimensional networks": all five routes
        Cmd(
            "gen12",
            [
                "generate",
                "triangular",
                "--nx",
                "12",
                "--ny",
                "12",
                "--p",
                "0.8",
                "--kappa",
                "1e-3",
                "--seed",
                "2",
                "--prune",
                "--out",
                "net12.data",
            ],
        ),
        Cmd("crossval_net12", ["crossval", "net12.data"], ("gen12",), stdout=True),
        Cmd(
            "gen_fcc",
            [
                "generate",
                "fcc",
                "--nx",
                "3",
                "--ny",
                "4",
                "--nz",
                "3",
                "--p",
                "0.75",
                "--kappa",
                "1e-3",
                "--seed",
                "1",
                "--prune",
                "--out",
                "fcc.data",
            ],
        ),
        Cmd("crossval_fcc", ["crossval", "fcc.data"], ("gen_fcc",), stdout=True),
    ]
    if not quick:
        cmds += [
            Cmd(
                "gen40",
                [
                    "generate",
                    "triangular",
                    "--nx",
                    "40",
                    "--ny",
                    "40",
                    "--p",
                    "0.7",
                    "--kappa",
                    "1e-3",
                    "--seed",
                    "2",
                    "--prune",
                    "--intact-boundary",
                    "--out",
                    "{d}/ex/net.data",
                ],
            ),
            Cmd("example_run", ["run", "{d}/ex/example_scene.toml", "-o", "{d}/ex/out", "-q"], ("gen40",)),
        ]
    return cmds


def _has_flag(help_text: str, flag: str) -> bool:
    return re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", help_text) is not None


def workflow_commands(tree: Tree, env: dict, cwd: Path) -> list[Cmd]:
    """One command per TREE/workflows/*.py (not _common.py): --quick and the output flag as
    its --help shows them."""
    cmds = []
    for script in sorted((tree.root / "workflows").glob("*.py")):
        name = script.stem
        if name.startswith("_"):
            continue
        p = subprocess.run(
            [sys.executable, str(script), "--help"], env=env, cwd=cwd, capture_output=True, text=True, check=False
        )
        h = p.stdout
        out_flag = "--out" if _has_flag(h, "--out") else "-o" if _has_flag(h, "-o") else None
        argv, note = [], ""
        if _has_flag(h, "--quick"):
            argv.append("--quick")
        else:
            note = "no --quick: its default run"
        if out_flag is None:
            note += "; no output flag: its outputs are not found"
        else:
            argv += [out_flag, f"{{d}}/wf/{SHARED_OUT.get(name, name)}"]
        needs = (SHARED_OUT[name],) if name in SHARED_OUT else ()
        cmds.append(Cmd(name, argv, needs, workflow=script, note=note.strip("; ")))
    return cmds


def select(cmds: list[Cmd], only: set, skip: set) -> list[Cmd]:
    names = {c.name for c in cmds}
    unknown = (only | skip) - names
    if unknown:
        raise SystemExit(f"unknown command names {sorted(unknown)}; known: {', '.join(c.name for c in cmds)}")
    keep = set(names)
    if only:
        keep, todo = set(), list(only)
        by = {c.name: c for c in cmds}
        while todo:
            n = todo.pop()
            if n not in keep:
                keep.add(n)
                todo += list(by[n].needs)
    keep -= skip
    return [c for c in cmds if c.name in keep]


def side_env(tree: Tree) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NONAFFINE_")}
    env.update(PYTHONPATH=str(tree.src), OPENBLAS_NUM_THREADS="1", NONAFFINE_BLAS_THREADS="1", MPLBACKEND="Agg")
    if tree.src.parent != tree.root:  # a bare src folder: the LAMMPS decks of the tree used for the rest
        env["NONAFFINE_LAMMPS_DIR"] = str(tree.root)
    return env


def list_commands(tree: Tree, quick: bool, only: set, skip: set) -> int:
    env = side_env(tree)
    for c in select(cli_commands(quick) + workflow_commands(tree, env, Path.cwd()), only, skip):
        exe = f"python {c.workflow.relative_to(tree.root)}" if c.workflow else "nonaffine"
        print(f"{c.name:28s} {exe} {' '.join(c.argv)}" + (f"   ({c.note})" if c.note else ""))
    return 0


def _git(root: Path, *args) -> str:
    p = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=False)
    return p.stdout.strip() if p.returncode == 0 else f"(not a git tree: {p.stderr.strip()[:80]})"


def run_tree(tree: Tree, folder: Path, quick: bool, only: set, skip: set) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.toml").write_text(TINY_ENSEMBLE)
    (folder / "ex").mkdir(exist_ok=True)
    scene = tree.root / "inputs" / "example_scene.toml"
    shutil.copy(scene if scene.is_file() else REPO / "inputs" / "example_scene.toml", folder / "ex")
    logs = folder / "_logs"
    logs.mkdir(exist_ok=True)
    env = side_env(tree)
    where = subprocess.run(
        [sys.executable, "-c", WHERE], env=env, cwd=folder, capture_output=True, text=True, check=False
    )
    imported = Path(where.stdout.strip() or "?")
    if where.returncode or not imported.resolve().is_relative_to(tree.src):
        raise SystemExit(
            f"PYTHONPATH={tree.src} imports nonaffine from {imported} {where.stderr[-300:]}"
            "\n(not this tree's code: stopping)"
        )
    for n in tree.notes:
        print(f"  note: {n}")
    (folder / "_provenance.txt").write_text(
        f"folder {folder.resolve()}\ntree {tree.root}\nsrc {tree.src}\ncommit {_git(tree.root, 'rev-parse', 'HEAD')}\n"
        f"uncommitted changes: {len(_git(tree.root, 'status', '--porcelain').splitlines())} paths\n"
        f"nonaffine imported from {imported}\npython {sys.executable} {sys.version.split()[0]}\n"
        f"started {time.strftime('%Y-%m-%d %H:%M:%S')}\n" + "".join(f"note {n}\n" for n in tree.notes)
    )
    cmds = select(cli_commands(quick) + workflow_commands(tree, env, folder), only, skip)
    status = {}
    table = folder / "_commands.tsv"
    table.write_text("name\texit\tseconds\tcommand\n")
    t_all = time.perf_counter()
    for c in cmds:
        argv = [a.format(d=folder) for a in c.argv]
        exe = [sys.executable, str(c.workflow)] if c.workflow else [sys.executable, "-c", MAIN]
        if c.workflow:
            (folder / "wf" / SHARED_OUT.get(c.name, c.name)).parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        p = subprocess.run([*exe, *argv], env=env, cwd=folder, capture_output=True, text=True, check=False)
        sec = time.perf_counter() - t0
        (logs / f"{c.name}.out.log").write_text(p.stdout)
        (logs / f"{c.name}.err.log").write_text(p.stderr)
        if c.stdout:
            (folder / "stdout").mkdir(exist_ok=True)
            (folder / "stdout" / f"{c.name}.txt").write_text(p.stdout)
        status[c.name] = p.returncode
        shown = ("workflows/" + c.workflow.name if c.workflow else "nonaffine") + " " + " ".join(c.argv)
        with table.open("a") as fh:
            fh.write(f"{c.name}\t{p.returncode}\t{sec:.1f}\t{shown}\n")
        print(
            f"  {c.name}: exit {p.returncode}, {sec:.1f} s"
            + (f"  ({c.note})" if c.note else "")
            + (f"\n    {p.stderr.strip()[-300:]}" if p.returncode else ""),
            flush=True,
        )
    print(f"  {len(cmds)} commands, {time.perf_counter() - t_all:.0f} s")
    return status


# ------------------------------------------------------------------------------- comparison
def is_timing(name: str) -> bool:
    n = name.lower()
    return any(t in n for t in TIMING_NAMES)


class Norm:
    """Replaces the run folder's and the tree's paths in text by {d}, {src} and {tree} (as the
    side's _provenance.txt names them: the folder may have been moved since)."""

    def __init__(self, folder: Path):
        self.pairs = [(str(folder), "{d}")]
        prov = folder / "_provenance.txt"
        if prov.exists():
            for line in prov.read_text().splitlines():
                if line.startswith(("folder ", "src ", "tree ")):
                    key, path = line.split(" ", 1)
                    self.pairs.append((path, "{d}" if key == "folder" else "{" + key + "}"))
        self.pairs.sort(key=lambda p: -len(p[0]))  # longest first: src inside tree

    def __call__(self, text: str) -> str:
        for a, b in self.pairs:
            text = text.replace(a, b)
        return text


def compare_csv(a: Path, b: Path, na=str, nb=str) -> tuple[int, int, list[str]]:
    """(numbers compared, numbers differing, notes) of two CSV files, field text by field text."""
    la, lb = na(a.read_text()).splitlines(), nb(b.read_text()).splitlines()
    da = list(csv.reader([x for x in la if not x.startswith("#")]))
    db = list(csv.reader([x for x in lb if not x.startswith("#")]))
    notes = []
    ca = [x for x in la if x.startswith("#")]
    cb = [x for x in lb if x.startswith("#")]
    changed_comments = (
        [(x, y) for x, y in zip(ca, cb) if x != y] + [(x, "") for x in ca[len(cb) :]] + [("", y) for y in cb[len(ca) :]]
    )
    if changed_comments:
        notes.append(f"{len(changed_comments)} comment lines differ, e.g. {changed_comments[0]}")
    if len(da) != len(db):
        return 0, max(len(da), len(db)), notes + [f"row count {len(da)} != {len(db)}"]
    n = bad = 0
    header = da[0] if da else []
    wall = {i for i, name in enumerate(header) if is_timing(name)}  # wall times, not results
    if wall:
        notes.append(f"timing columns not compared: {[header[i] for i in sorted(wall)]}")
    for ra, rb in zip(da, db):
        if len(ra) != len(rb):
            bad += max(len(ra), len(rb))
            continue
        for i, (x, y) in enumerate(zip(ra, rb)):
            if i in wall:
                continue
            n += 1
            bad += x != y
    if bad:
        first = next(
            (
                (r, i)
                for r, (ra, rb) in enumerate(zip(da, db))
                for i, (x, y) in enumerate(zip(ra, rb))
                if i not in wall and x != y
            ),
            None,
        )
        if first:
            r, i = first
            notes.append(
                f"first difference: row {r}, column {header[i] if i < len(header) else i}: {da[r][i]!r} != {db[r][i]!r}"
            )
    return n, bad, notes


def compare_h5(a: Path, b: Path, na=str, nb=str) -> tuple[int, int, list[str]]:
    import h5py
    import numpy as np

    n = bad = 0
    notes = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names_a, names_b = [], []
        fa.visit(lambda k: names_a.append(k) if isinstance(fa[k], h5py.Dataset) else None)
        fb.visit(lambda k: names_b.append(k) if isinstance(fb[k], h5py.Dataset) else None)
        timing = sorted(k for k in set(names_a) | set(names_b) if is_timing(k))
        if timing:
            notes.append(f"timing datasets not compared: {timing}")
        only_a = sorted(set(names_a) - set(names_b) - set(timing))
        only_b = sorted(set(names_b) - set(names_a) - set(timing))
        if only_a:  # a number that is gone is a number that changed
            bad += sum(int(np.asarray(fa[k]).size) for k in only_a)
            notes.append(f"datasets only before: {only_a[:6]}{' ...' if len(only_a) > 6 else ''}")
        if only_b:
            notes.append(f"datasets only after: {only_b[:6]}")
        for k in sorted(set(names_a) & set(names_b) - set(timing)):
            x, y = fa[k][()], fb[k][()]
            if isinstance(x, bytes) or getattr(x, "dtype", None) is not None and x.dtype.kind in "OSU":
                continue  # text (provenance, JSON): not a number
            x, y = np.asarray(x), np.asarray(y)
            n += x.size
            if x.shape != y.shape or x.dtype != y.dtype:
                bad += x.size
                notes.append(f"{k}: shape/dtype {x.shape} {x.dtype} != {y.shape} {y.dtype}")
                continue
            same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind in "fc" else (x == y)
            if x.dtype.kind == "f":  # to the last bit: also +0.0 against -0.0
                same &= np.signbit(x) == np.signbit(y)
            if not np.all(same):
                bad += int((~same).sum())
                notes.append(f"{k}: {int((~same).sum())} values differ")
    return n, bad, notes


def _leaves(obj, path=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{path}/{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, obj


def compare_json(a: Path, b: Path, na=str, nb=str) -> tuple[int, int, list[str]]:
    """Leaf by leaf; keys named like timings are skipped; strings compared after path normalisation."""
    import math

    ja = dict(_leaves(json.loads(na(a.read_text()))))
    jb = dict(_leaves(json.loads(nb(b.read_text()))))
    notes = []
    timing = sorted({k for k in ja.keys() | jb.keys() if is_timing(k.rsplit("/", 1)[-1])})
    if timing:
        notes.append(f"timing keys not compared: {timing}")
    n = bad = 0
    for k in sorted(ja.keys() | jb.keys()):
        if k in timing:
            continue
        n += 1
        x, y = ja.get(k, "<missing>"), jb.get(k, "<missing>")
        same = type(x) is type(y) and (x == y or isinstance(x, float) and math.isnan(x) and math.isnan(y))
        if not same:
            bad += 1
            if bad == 1:
                notes.append(f"first difference: {k}: {x!r} != {y!r}")
    return n, bad, notes


_DASHES = re.compile(r"^-+(  -+)*$")
_NUMBER = re.compile(r"\d")


def _text_fields(lines: list[str], first_line_comment: bool):
    """[(label, token)] of a text file: the tokens of each line; a fixed-width table (a header
    line above a line of dash groups, as crossval prints) by column, labelled with the header's
    names, its rows the lines that follow and reach the last column."""
    out = []
    tables = {i: i - 1 for i, line in enumerate(lines) if i > 0 and _DASHES.match(line)}
    spans = None
    for i, line in enumerate(lines):
        if (first_line_comment and i == 0) or i + 1 in tables:
            continue  # the comment; a table's header (its names label the columns)
        if i in tables:
            starts = [m.start() for m in re.finditer(r"-+", line)]
            header = lines[tables[i]]
            spans = [(s, e, header[s:e].strip()) for s, e in zip(starts, starts[1:] + [None])]
            out += [(f"line {i} header", name) for _, _, name in spans]
            continue
        if spans and len(line) > spans[-1][0] and all(line[s - 2 : s] == "  " for s, _, _ in spans[1:]):
            out += [(f"line {i + 1} [{name}]", line[s:e].strip()) for s, e, name in spans]
            continue
        spans = None
        out += [(f"line {i + 1}", t) for t in line.split()]
    return out


def compare_text(a: Path, b: Path, na=str, nb=str) -> tuple[int, int, list[str]]:
    """Token by token (data files, saved stdout); numbers are tokens with a digit, every token
    that differs counts; crossval's measured columns are skipped."""
    first = a.suffix == ".data"  # the LAMMPS data file's first line is its comment
    la, lb = na(a.read_text()).splitlines(), nb(b.read_text()).splitlines()
    notes = []
    if a.suffix == ".toml":  # scenes: comment lines reported, not counted (as a CSV's)
        ca, cb = [x for x in la if x.startswith("#")], [x for x in lb if x.startswith("#")]
        if ca != cb:
            notes.append(f"comment lines differ: {ca[:2]} != {cb[:2]}")
        la, lb = [x for x in la if not x.startswith("#")], [x for x in lb if not x.startswith("#")]
    fa, fb = _text_fields(la, first), _text_fields(lb, first)
    if len(fa) != len(fb):
        notes.append(f"token count {len(fa)} != {len(fb)}")
    skipped = sorted(
        {
            lab.split("[", 1)[1][:-1]
            for lab, _ in fa + fb
            if "[" in lab and lab.split("[", 1)[1][:-1] in MEASURED_COLUMNS
        }
    )
    if skipped:
        notes.append("measured columns not compared: " + ", ".join(f"{s!r} ({MEASURED_COLUMNS[s]})" for s in skipped))
    n = bad = 0
    for (la, x), (lb, y) in zip(fa, fb):
        if "[" in la and la.split("[", 1)[1][:-1] in MEASURED_COLUMNS:
            continue
        n += bool(_NUMBER.search(x))
        if x != y or la != lb:
            bad += 1
            if bad == 1:
                notes.append(f"first difference: {la}: {x!r} != {y!r}")
    bad += abs(len(fa) - len(fb))
    return n, bad, notes


COMPARE = {
    ".csv": compare_csv,
    ".h5": compare_h5,
    ".json": compare_json,
    ".txt": compare_text,
    ".data": compare_text,
    ".toml": compare_text,
}


def compared_files(folder: Path) -> list[Path]:
    out = []
    for f in sorted(folder.rglob("*")):
        rel = f.relative_to(folder)
        if not f.is_file() or f.suffix not in SUFFIXES or rel.parts[0] == "_logs" or f.name[0] in "_.":
            continue  # this script's own files; hidden ones: an output set's manifest and journal
        if any(p == "members" or p.startswith("members_L") for p in rel.parts[:-1]):
            continue  # member stores (npz; their aggregates are compared)
        out.append(f)
    return out


def read_status(folder: Path) -> dict:
    t = folder / "_commands.tsv"
    if not t.exists():
        return {}
    rows = [line.split("\t") for line in t.read_text().splitlines()[1:] if line]
    return {r[0]: (int(r[1]), float(r[2])) for r in rows}


def compare(A: Path, B: Path) -> int:
    na, nb = Norm(A), Norm(B)
    sa, sb = read_status(A), read_status(B)
    total = bad_total = 0
    for name in sa:
        if name in sb and sa[name][0] != sb[name][0]:
            print(f"DIFF exit status of {name}: {sa[name][0]} before, {sb[name][0]} after")
            bad_total += 1
        elif name not in sb and sb:
            print(f"NOT RUN after: {name}")
    excluded = set()
    for fa in compared_files(A):
        rel = fa.relative_to(A)
        fb = B / rel
        if not fb.exists():
            print(f"MISSING after: {rel}")
            bad_total += 1
            continue
        n, bad, notes = COMPARE[fa.suffix](fa, fb, na, nb)
        excluded |= {x for x in notes if "not compared" in x}
        total += n
        bad_total += bad
        print(
            f"{'SAME' if not bad else 'DIFF'} {rel}: {n} numbers, {bad} differ" + "".join(f"\n     {x}" for x in notes)
        )
    rel_a = {f.relative_to(A) for f in compared_files(A)}
    for fb in compared_files(B):
        if fb.relative_to(B) not in rel_a:
            print(f"only after (not compared): {fb.relative_to(B)}")
    if excluded:
        print("excluded (measured, not computed):" + "".join(f"\n  {x}" for x in sorted(excluded)))
    print(f"total: {total} numbers compared, {bad_total} differ")
    return 1 if bad_total else 0


def _names(values) -> set:
    return {n for v in values or () for n in v.split(",") if n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, help="the old src folder")
    ap.add_argument("--after", type=Path, help="the new src folder (default: this repo's)")
    ap.add_argument("--before-tree", type=Path, help="the old repository tree (src/, workflows/, inputs/)")
    ap.add_argument("--after-tree", type=Path, help="the new repository tree (default: this repo)")
    ap.add_argument("--work", required=True, type=Path, help="folder for before/ and after/")
    ap.add_argument("--quick", action="store_true", help="skip the example scene (gen40, example_run)")
    ap.add_argument(
        "--stage",
        choices=("both", "before", "after", "compare"),
        default="both",
        help="run only one tree, or only diff existing before/ and after/ folders",
    )
    ap.add_argument("--only", action="append", metavar="NAME", help="run only these commands (and what they need)")
    ap.add_argument("--skip", action="append", metavar="NAME", help="do not run these commands")
    ap.add_argument(
        "--list",
        action="store_true",
        help="print the commands of the --before-tree (or --after-tree, or this repository) and exit",
    )
    args = ap.parse_args(argv)
    for old, new in (("before", "before_tree"), ("after", "after_tree")):
        if getattr(args, old) and getattr(args, new):
            ap.error(f"--{old} and --{new.replace('_', '-')}: one or the other")
    if args.stage in ("both", "before") and not (args.before or args.before_tree):
        ap.error("--before-tree (or --before) is needed to run the before stage")
    A, B = args.work / "before", args.work / "after"
    if args.list:
        tree = (
            resolve_tree(args.before_tree or args.after_tree, args.before or args.after)
            if (args.before_tree or args.after_tree or args.before or args.after)
            else resolve_tree(REPO, None)
        )
        return list_commands(tree, args.quick, _names(args.only), _names(args.skip))
    only, skip = _names(args.only), _names(args.skip)
    trees = {"before": (args.before_tree, args.before), "after": (args.after_tree, args.after)}
    for stage, d in (("before", A), ("after", B)):
        if args.stage in (stage, "both"):
            tree, src = trees[stage]
            tree = resolve_tree(tree, src) if (tree or src) else resolve_tree(REPO, None)
            if d.exists():
                shutil.rmtree(d)
            print(f"{stage}: {tree.root} (src {tree.src})", flush=True)
            run_tree(tree, d, args.quick, only, skip)
    if args.stage in ("before", "after"):
        return 0
    return compare(A, B)


if __name__ == "__main__":
    sys.exit(main())
