"""``run`` (one TOML scene -> an output folder) and ``ensemble`` (a scene over seeds, on dask)."""

from __future__ import annotations

import contextlib

from .common import add_accept_inaccurate, add_command, progress_enabled, report_line, spinner
from .numbers import integer


def register(sub) -> None:
    r = add_command(
        sub,
        "run",
        help="run a TOML scene (or the embedded default) -> CSV, HDF5, PNG",
        func=cmd_run,
        example="nonaffine run inputs/example_scene.toml -o out",
    )
    r.add_argument("scene", nargs="?", help="scene file (default: the embedded default scene)")
    r.add_argument("-o", "--out", "--output", dest="output", required=True, help="output folder")
    add_accept_inaccurate(r)

    e = add_command(
        sub,
        "ensemble",
        help="run a scene over independent seeds (and xi, t grids) on dask -> DIR",
        func=cmd_ensemble,
        example="nonaffine ensemble inputs/ensemble_peptide.toml -o ens --workers 2",
        description="Run the scene's [ensemble] members (seeds x xi x mcs) in parallel on "
        "dask.distributed, each stored at once (resumable after any interruption), "
        "then write mean and standard deviation over seeds as CSV and figures.",
    )
    e.add_argument("scene", help="scene file with an [ensemble] table")
    e.add_argument(
        "-o", "--out", "--output", dest="output", required=True, help="output folder (members/ and aggregates)"
    )
    e.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running dask scheduler (default: a LocalCluster on this machine)",
    )
    e.add_argument(
        "--workers", type=integer(), metavar="N", help="LocalCluster worker processes (default: one per core)"
    )
    e.add_argument("--serial", action="store_true", help="compute in this process, without dask")
    add_accept_inaccurate(e)  # per member: one above rtol is a failed member unless accepted


class _StepReport:
    """The ``report`` callback of a run: each line is logged; a line announcing a dense
    eigen-decomposition starts a spinner that the next line (the next step) stops."""

    def __init__(self, progress: bool):
        self.progress = progress
        self.step = contextlib.ExitStack()

    def __call__(self, msg: str) -> None:
        self.step.close()
        report_line(msg)
        if self.progress and msg.startswith(("eigen-decomposition", "eigenvalues of")):
            self.step.enter_context(spinner(msg.split(" (")[0], True))

    def close(self) -> None:
        self.step.close()


def cmd_run(args) -> int:
    from ..api.tools import run_scene_file

    report = _StepReport(progress_enabled(args))
    try:
        run_scene_file(
            args.scene,
            args.output,
            report=report,
            progress=progress_enabled(args),
            accept_inaccurate=args.accept_inaccurate,
        )
    finally:
        report.close()
    return 0


def cmd_ensemble(args) -> int:
    from ..api.tools import run_ensemble_file

    run_ensemble_file(
        args.scene,
        args.output,
        scheduler=args.scheduler,
        workers=args.workers,
        serial=args.serial,
        report=report_line,
        progress=progress_enabled(args),
        accept_inaccurate=args.accept_inaccurate,
    )
    return 0
