"""The lammps-colored route: distance-2 colouring, agreement with the analytic Hessian on
prestressed networks with bending, a network of >= 10,000 nodes, a number of force evaluations
independent of N, and MPI (mpiexec -n 2)."""

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import jittered

from nonaffine.interop.lammps.colored import (
    check_coloring,
    colored_hessian,
    distance2_coloring,
    interaction_graph,
)
from nonaffine.interop.lammps.session import network_session
from nonaffine.model.generators import diluted_triangular
from nonaffine.physics.hessian import assemble_hessian


def _rel(H, H_ref):
    return abs(H - H_ref).max() / abs(H_ref).max()


@pytest.mark.parametrize("p", [1.0, 0.7])
def test_coloring_is_distance_2_and_does_not_grow_with_n(p):
    counts = []
    for nx in (12, 40, 80):
        net = diluted_triangular(nx, nx, p, kappa=0.1, seed=1)
        g = interaction_graph(net)
        c = distance2_coloring(g)
        assert check_coloring(g, c)
        counts.append(int(c.max()) + 1)
    assert max(counts) <= 24 and max(counts) - min(counts) <= 4, counts


def test_interaction_graph_covers_the_hessian_pattern():
    net = diluted_triangular(10, 8, 0.8, kappa=0.3, seed=2)
    H = assemble_hessian(net)
    g = interaction_graph(net) + sp.identity(net.n_nodes, format="csr")
    n = net.n_nodes
    node_pattern = sp.csr_matrix((np.ones(H.nnz), (H.tocoo().row // 2, H.tocoo().col // 2)), shape=(n, n))
    assert (node_pattern.astype(bool) > g.astype(bool)).nnz == 0


@pytest.mark.lammps
@pytest.mark.parametrize("kind", ["stress-free", "prestressed"])
def test_colored_matches_analytic(kind):
    net = diluted_triangular(12, 10, 0.8, kappa=0.5, seed=3)
    if kind == "prestressed":
        net = jittered(net, 0.07, seed=4, rest_scale=0.1)
    with network_session(net) as s:
        H, info = colored_hessian(s, net)
    assert _rel(H, assemble_hessian(net)) <= 1e-8
    assert info.n_force_calls == 4 * info.n_colours


@pytest.mark.lammps
def test_ten_thousand_nodes_with_force_calls_independent_of_n():
    """Acceptance: >= 10,000 nodes, prestressed, with bending, agrees to 1e-6; the same number
    of force evaluations as a 400-node network of the same lattice."""
    calls = {}
    for nx in (20, 100):
        net = jittered(diluted_triangular(nx, nx, 1.0, kappa=0.2, seed=5), 0.03, seed=6, rest_scale=0.05)
        with network_session(net) as s:
            H, info = colored_hessian(s, net)
        calls[net.n_nodes] = info.n_force_calls
        assert _rel(H, assemble_hessian(net)) <= 1e-6
    assert max(calls) >= 10_000
    assert len(set(calls.values())) == 1, calls


MPI_SCRIPT = textwrap.dedent("""
    import os
    import sys
    sys.path.insert(0, {tests!r})
    from conftest import jittered
    from nonaffine.model.generators import diluted_triangular
    from nonaffine.physics.hessian import assemble_hessian
    from nonaffine.interop.lammps.colored import colored_hessian
    from nonaffine.interop.lammps.session import network_session
    net = jittered(diluted_triangular(16, 12, 0.8, kappa=0.3, seed=7), 0.05, seed=1,
                   rest_scale=0.05)
    with network_session(net) as s:
        H, info = colored_hessian(s, net)
    Ha = assemble_hessian(net)
    err = abs(H - Ha).max() / abs(Ha).max()
    os.write(1, f"rank {{info.rank}} of {{info.nprocs}} err {{float(err)!r}}\\n".encode())
""")


@pytest.mark.lammps
def test_colored_under_mpiexec_two_ranks():
    from pathlib import Path

    from nonaffine.interop.lammps.library import find_executable

    script = MPI_SCRIPT.format(tests=str(Path(__file__).parent))
    proc = subprocess.run(
        [find_executable("mpiexec"), "-n", "2", sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    found = re.findall(r"rank (\d) of (\d) err ([0-9.e+-]+\d)", proc.stdout)
    assert sorted(int(r) for r, _, _ in found) == [0, 1], proc.stdout
    assert all(size == "2" and float(err) <= 1e-6 for _, size, err in found)
