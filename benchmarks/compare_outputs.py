"""Proof that a refactoring changed no number: run the same commands with two source trees, diff.

    python benchmarks/compare_outputs.py --before OLD_SRC --after NEW_SRC --work DIR [--quick]

``OLD_SRC`` / ``NEW_SRC`` are ``src`` folders (e.g. ``git archive main src | tar -x -C /tmp/old``).
Each command runs once per tree, with ``PYTHONPATH`` set to it, into ``DIR/before`` and
``DIR/after``; then every CSV both wrote is compared number by number *as printed* (the text
of each field, so "identical to the printed digits" means equal strings), and comment lines
(``#``: headers, provenance, timings) are reported but not counted as differences. Both trees run
with one BLAS thread (``OPENBLAS_NUM_THREADS=1``, ``NONAFFINE_BLAS_THREADS=1``): a dense eigh on
two threads differs from one thread in the last bits, which is not the refactoring's doing. results.h5
datasets are compared to the last bit where both files have them. Exit status 1 if any number
differs.

Commands (``--quick`` skips the example scene, which takes a few minutes):

1. ``nonaffine run -o A`` (the embedded default scene);
2. ``nonaffine run inputs/example_scene.toml`` on the network the scene's header names;
3. ``nonaffine spectra`` (auto and krylov routes) and ``nonaffine modes`` (all, and --slowest)
   on a generated 20 x 20 lattice;
4. ``nonaffine ensemble`` on a tiny triangular-lattice scene (2 seeds, kappa0 control).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MAIN = "import sys; from nonaffine.cli import main; sys.exit(main(sys.argv[1:]))"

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


def commands(quick: bool):
    """(name, argv list, needs) : argv with {d} for the run folder."""
    net = ["generate", "triangular", "--nx", "20", "--ny", "20", "--p", "0.75", "--kappa", "1e-3",
           "--seed", "3", "--prune", "--intact-boundary", "--out", "{d}/net20.data"]
    cmds = [("default_run", ["run", "-o", "{d}/A", "-q"]),
            ("gen20", net),
            ("spectra_auto", ["spectra", "{d}/net20.data", "--omega-range", "1e-6", "1e2", "21",
                              "--out", "{d}/spectra_auto.csv", "-q"]),
            ("spectra_krylov", ["spectra", "{d}/net20.data", "--omega-range", "1e-6", "1e2", "21",
                                "--solver", "krylov", "--out", "{d}/spectra_krylov.csv", "-q"]),
            ("spectra_direct", ["spectra", "{d}/net20.data", "--omega-range", "1e-6", "1e2", "11",
                                "--solver", "direct", "--out", "{d}/spectra_direct.csv", "-q"]),
            ("modes_all", ["modes", "{d}/net20.data", "--out", "{d}/modes_all.csv", "-q"]),
            ("modes_slowest", ["modes", "{d}/net20.data", "--slowest", "20",
                               "--distribution", "{d}/dist.csv", "--out", "{d}/modes_slow.csv", "-q"]),
            ("ensemble", ["ensemble", "{d}/tiny.toml", "-o", "{d}/ens", "--serial", "-q"])]
    if not quick:
        cmds += [("gen40", ["generate", "triangular", "--nx", "40", "--ny", "40", "--p", "0.7", "--kappa",
                            "1e-3", "--seed", "2", "--prune", "--intact-boundary", "--out", "{d}/ex/net.data"]),
                 ("example_run", ["run", "{d}/ex/example_scene.toml", "-o", "{d}/ex/out", "-q"])]
    return cmds


def run_tree(src: Path, folder: Path, quick: bool) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.toml").write_text(TINY_ENSEMBLE)
    (folder / "ex").mkdir(exist_ok=True)
    shutil.copy(REPO / "inputs" / "example_scene.toml", folder / "ex" / "example_scene.toml")
    # one BLAS thread in both trees: the per-stage limits (nonaffine.util.threads) would otherwise run
    # the dense stage on every core, whose sums round differently in the last bit
    env = dict(os.environ, PYTHONPATH=str(src), OPENBLAS_NUM_THREADS="1", NONAFFINE_BLAS_THREADS="1")
    status = {}
    for name, argv in commands(quick):
        argv = [a.format(d=folder) for a in argv]
        p = subprocess.run([sys.executable, "-c", MAIN, *argv], env=env, capture_output=True, text=True)
        status[name] = p.returncode
        print(f"  {src.parent.name}/{name}: exit {p.returncode}" + (f"  {p.stderr.strip()[-300:]}" if p.returncode else ""))
    return status


def compare_csv(a: Path, b: Path) -> tuple[int, int, list[str]]:
    """(numbers compared, numbers differing, notes) of two CSV files, field text by field text."""
    la, lb = a.read_text().splitlines(), b.read_text().splitlines()
    da = [x for x in la if not x.startswith("#")]
    db = [x for x in lb if not x.startswith("#")]
    notes = []
    ca = [x for x in la if x.startswith("#")]
    cb = [x for x in lb if x.startswith("#")]
    changed_comments = [(x, y) for x, y in zip(ca, cb) if x != y] + [(x, "") for x in ca[len(cb):]] \
        + [("", y) for y in cb[len(ca):]]
    if changed_comments:
        notes.append(f"{len(changed_comments)} comment lines differ, e.g. {changed_comments[0]}")
    if len(da) != len(db):
        return 0, max(len(da), len(db)), notes + [f"row count {len(da)} != {len(db)}"]
    n = bad = 0
    header = da[0].split(",") if da else []
    wall = {i for i, name in enumerate(header) if "seconds" in name}  # wall times, not results
    if wall:
        notes.append(f"wall-time columns not compared: {[header[i] for i in sorted(wall)]}")
    for ra, rb in zip(da, db):
        fa, fb = ra.split(","), rb.split(",")
        if len(fa) != len(fb):
            bad += 1
            continue
        for i, (x, y) in enumerate(zip(fa, fb)):
            if i in wall:
                continue
            n += 1
            bad += x != y
    return n, bad, notes


def compare_h5(a: Path, b: Path) -> tuple[int, int, list[str]]:
    import h5py
    import numpy as np

    n = bad = 0
    notes = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names_a, names_b = [], []
        fa.visit(lambda k: names_a.append(k) if isinstance(fa[k], h5py.Dataset) else None)
        fb.visit(lambda k: names_b.append(k) if isinstance(fb[k], h5py.Dataset) else None)
        only_a = sorted(set(names_a) - set(names_b))
        only_b = sorted(set(names_b) - set(names_a))
        if only_a:
            notes.append(f"datasets only before: {only_a[:6]}{' ...' if len(only_a) > 6 else ''}")
        if only_b:
            notes.append(f"datasets only after: {only_b[:6]}")
        for k in sorted(set(names_a) & set(names_b)):
            x, y = fa[k][()], fb[k][()]
            if isinstance(x, bytes) or getattr(x, "dtype", None) is not None and x.dtype.kind in "OSU":
                continue  # text (provenance, JSON): not a number
            x, y = np.asarray(x), np.asarray(y)
            n += x.size
            if x.shape != y.shape:
                bad += x.size
                notes.append(f"{k}: shape {x.shape} != {y.shape}")
                continue
            same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind in "fc" else (x == y)
            if not np.all(same):
                bad += int((~same).sum())
                notes.append(f"{k}: {int((~same).sum())} values differ")
    return n, bad, notes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path, help="the old src folder")
    ap.add_argument("--after", default=REPO / "src", type=Path, help="the new src folder (default: this repo's)")
    ap.add_argument("--work", required=True, type=Path, help="folder for before/ and after/")
    ap.add_argument("--quick", action="store_true", help="skip the example scene (minutes)")
    ap.add_argument("--stage", choices=("both", "before", "after", "compare"), default="both",
                    help="run only one tree, or only diff existing before/ and after/ folders")
    args = ap.parse_args(argv)
    A, B = args.work / "before", args.work / "after"
    status = {}
    for stage, src, d in (("before", args.before, A), ("after", args.after, B)):
        if args.stage in (stage, "both"):
            if d.exists():
                shutil.rmtree(d)
            print(f"{stage}:")
            status[stage] = run_tree(src.resolve(), d, args.quick)
    if args.stage in ("before", "after"):
        return 0
    if len(status) == 2 and status["before"] != status["after"]:
        print(f"exit codes differ: {status}")
    total = bad_total = 0
    for fa in sorted(A.rglob("*")):
        if fa.suffix not in (".csv", ".h5") or "members" in fa.parts:
            continue
        fb = B / fa.relative_to(A)
        if not fb.exists():
            print(f"MISSING after: {fa.relative_to(A)}")
            bad_total += 1
            continue
        n, bad, notes = (compare_csv if fa.suffix == ".csv" else compare_h5)(fa, fb)
        total += n
        bad_total += bad
        print(f"{'SAME' if not bad else 'DIFF'} {fa.relative_to(A)}: {n} numbers, {bad} differ"
              + "".join(f"\n     {x}" for x in notes))
    print(f"total: {total} numbers compared, {bad_total} differ")
    return 1 if bad_total else 0


if __name__ == "__main__":
    sys.exit(main())
