"""Start-up of the command line, as a ratio against the bare interpreter measured in the same run.

    python benchmarks/bench_startup.py [--repeat 11] [--command "--help"] [--src DIR] [--no-bytecode]

Times ``python -m nonaffine --help`` (a fresh interpreter each time, so imports included) and
the baseline ``python -c pass`` (the interpreter alone), interleaved, ``--repeat`` times each,
and reports the medians and their ratio (the machine is shared: the median of interleaved runs
is what to compare between machines and commits). Bytecode is cached (in a temporary
``PYTHONPYCACHEPREFIX``, the tree untouched) as for an installed package, even where
``PYTHONDONTWRITEBYTECODE`` is set (``--no-bytecode`` keeps the environment as it is: every
module of the package is then compiled at each start). ``--src`` times another tree's ``src``
(e.g. an older commit's worktree) with the same baseline. The excess over the baseline is what the
package's imports cost; tests/test_startup.py checks that they include no numerics, this page
says how long they take. docs/solvers.md, "Start-up", has the table.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def wall(cmd, env) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=11, help="runs of each command (default 11)")
    ap.add_argument("--command", default="--help", help="the nonaffine arguments to time (default --help)")
    ap.add_argument("--src", type=Path, default=SRC, help="the package tree to time (default: this one's src)")
    ap.add_argument("--no-bytecode", action="store_true", help="keep PYTHONDONTWRITEBYTECODE as it is")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(args.src), os.environ.get("PYTHONPATH", "")]))
        if not args.no_bytecode:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = cache
        run(args, env)


def run(args, env) -> None:
    base_cmd = [sys.executable, "-c", "pass"]
    cli_cmd = [sys.executable, "-m", "nonaffine", *shlex.split(args.command)]
    wall(cli_cmd, env)  # warm the file cache and the bytecode
    base, cli = [], []
    for _ in range(args.repeat):
        base.append(wall(base_cmd, env))
        cli.append(wall(cli_cmd, env))
    b, c = statistics.median(base), statistics.median(cli)
    print(f"{args.src}, bytecode {'as the environment says' if args.no_bytecode else 'cached'}")
    print(f"{args.repeat} interleaved runs each, medians:")
    print(f"baseline  python -c pass              {b:.3f} s")
    print(f"nonaffine {args.command:<27} {c:.3f} s  (ratio {c / b:.1f}, imports {c - b:.3f} s)")


if __name__ == "__main__":
    main()
