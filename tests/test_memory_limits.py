"""Every allocation that grows with an input count is estimated before it is made (issue 21, §6):
10^7 frequencies are refused with one line naming the need, and an allocation no estimate
foresaw (an address-space limit below the estimate's view of the machine) is one line too."""

from __future__ import annotations

import subprocess
import sys

import pytest

from nonaffine.cli import main
from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.generators import diluted_triangular
from nonaffine.util.limits import available_memory, response_bytes


@pytest.fixture(scope="module")
def net10(tmp_path_factory):
    path = tmp_path_factory.mktemp("mem") / "net.data"
    write_lammps_data(diluted_triangular(10, 10, 0.8, kappa=1e-2, seed=1), path)
    return path


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("nonaffine: error:") and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("solver", ["modal", "direct", "auto"])
def test_ten_million_frequencies_are_refused_before_any_allocation(net10, tmp_path, capsys, solver):
    n = max(10_000_000, int(2 * available_memory() / response_bytes(1, 200, modal=False)))  # never fits
    out = tmp_path / "s.csv"
    code = main(["spectra", str(net10), "--omega-range", "1e-6", "1e2", str(n), "--solver", solver, "--out", str(out)])
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and f"{n} frequencies" in line and "memory" in line and not out.exists()


def test_the_estimate_counts_the_modal_amplitudes():
    assert response_bytes(10, 100, modal=True) > response_bytes(10, 100, modal=False) == 16 * 10 * 100


def test_an_unforeseen_memory_error_is_one_line(net10, tmp_path):
    """Under an address-space limit (which the estimate does not see) the allocation fails: exit 2,
    one line, no output file."""
    out = tmp_path / "s.csv"
    code = (
        "import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30)); "
        "from nonaffine.cli import main; "
        f"sys.exit(main(['spectra', {str(net10)!r}, '--omega-range', '1e-6', '1e2', '2000000', "
        f"'--out', {str(out)!r}]))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2, r.stderr
    assert "out of memory" in _one_error_line(r.stderr) and not out.exists()
