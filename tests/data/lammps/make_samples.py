"""Make the sample LAMMPS data files of tests/data/lammps (see README.md).

Run from this folder with the project's venv (LAMMPS wheel installed):

    python make_samples.py

Writes ``small.data`` (nonaffine's writer) and ``small.write_data.data`` (LAMMPS read it with
``read_data`` and wrote it back with ``write_data``: header line, Pair Coeffs, image flags,
Velocities, bonds in LAMMPS's own order).
"""

import subprocess
from pathlib import Path

import numpy as np

from nonaffine.interop.io.lammps_data import write_lammps_data
from nonaffine.model.network import Network

HERE = Path(__file__).parent

DECK = """\
units lj
dimension 2
boundary p s p
atom_style angle
bond_style harmonic
angle_style cosine
read_data small.data
pair_style zero 3.0
pair_coeff * *
write_data small.write_data.data
"""


def small_network() -> Network:
    """A 4 x 4 triangular patch, periodic in x, with non-contiguous IDs and a few types."""
    nx, ny = 4, 4
    r = np.array([(i + 0.5 * (j % 2), j * 0.875) for j in range(ny) for i in range(nx)])
    node = lambda i, j: j * nx + i % nx  # noqa: E731
    i_b, j_b, i_t, j_t, k_t = [], [], [], [], []
    for j in range(ny):
        for i in range(nx):
            i_b.append(node(i, j)), j_b.append(node(i + 1, j))
            i_t.append(node(i - 1, j)), j_t.append(node(i, j)), k_t.append(node(i + 1, j))
            if j + 1 < ny:
                i_b.append(node(i, j)), j_b.append(node(i + (j % 2), j + 1))
    nb, nt = len(i_b), len(i_t)
    k_b = np.where(np.arange(nb) % 3 == 0, 2.0, 1.0)
    l0_b = np.where(np.arange(nb) % 2 == 0, 1.0, 1.125)
    c_t = np.where(np.arange(nt) % 2 == 0, 0.01, 0.02)
    ids = 10 + 3 * np.arange(nx * ny)
    net = Network(
        r,
        float(nx),
        i_b,
        j_b,
        k_b,
        l0_b,
        i_t,
        j_t,
        k_t,
        c_t,
        [],
        [],
        atom_id_n=ids,
        box_lo=[0.0, -0.5],
        box_hi=[float(nx), 3.5],
    )
    return net.with_boundary()


if __name__ == "__main__":
    write_lammps_data(small_network(), HERE / "small.data")
    (HERE / "in.write_data").write_text(DECK)
    subprocess.run(["lmp", "-in", "in.write_data", "-log", "none", "-screen", "none"], cwd=HERE, check=True)
    (HERE / "in.write_data").unlink()
