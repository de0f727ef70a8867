"""Agreement of the default routes with ``direct`` at the extremes (issue 9 item 2).

For each network, ``modal``, ``krylov`` and ``auto`` run with NO tolerance arguments (rtol 1e-6,
the floppy threshold chosen from the spectrum) over w = 1e-12..1e12 times the fastest relaxation
rate lambda_max / zeta; the table gives each route's largest relative deviation from ``direct``
in G' and in G'', its reported error estimate, and the floppy threshold it reported. The
networks are those of tests/test_defaults_extremes.py (tests/extreme_networks.py). The last,
a network that flows, has G' at the lowest frequencies set by floppy eigenvalues at round-off
level (about 1e-16 lambda_max), which ``direct`` keeps and the others set to zero: there the
deviation is ``direct``'s error as much as theirs, and only the estimates are checked. That row is
above rtol on every route, so the script keeps it with ``accept_inaccurate=True`` (a table of
estimates, not a result: the command line would refuse it, exit 2, without --accept-inaccurate).

    PYTHONPATH=src OPENBLAS_NUM_THREADS=1 python benchmarks/agreement_table.py

prints the markdown table (docs/solvers.md "Defaults at the extremes" holds its output).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from extreme_networks import FLOWING, NETWORKS, sweep  # noqa: E402

from nonaffine.api import compute_spectra  # noqa: E402

ROUTES = ("modal", "krylov", "auto")


def max_rel(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def main() -> None:
    print("| network | route | max rel. err G' | max rel. err G'' | error estimate | floppy_tol | n_floppy |")
    print("|---|---|---|---|---|---|---|")
    for name, build in {**NETWORKS, **FLOWING}.items():
        net = build()
        omega = sweep(net)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ref, _ = compute_spectra(net, omega, solver="direct", nonaffinity=False, accept_inaccurate=True)
            for route in ROUTES:
                s, _ = compute_spectra(net, omega, solver=route, nonaffinity=False, accept_inaccurate=True)
                e1, e2 = max_rel(s.G_storage_w, ref.G_storage_w), max_rel(s.G_loss_w, ref.G_loss_w)
                i = s.info
                label = route if route != "auto" else f"auto ({i.solver})"
                print(
                    f"| {name} | {label} | {e1:.1e} | {e2:.1e} | {i.error_estimate:.1e} | "
                    f"{i.floppy_tol:.1e} | {i.n_floppy} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
