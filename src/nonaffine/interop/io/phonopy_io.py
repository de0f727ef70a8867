"""phonopy interop: networks as phonopy structures and our Hessian as phonopy force constants (the
``phonopy`` Hessian route that uses them is :mod:`nonaffine.interop.route_phonopy`).

The route builds a :class:`phonopy.Phonopy` object for the network as its own supercell
(``supercell_matrix`` identity, ``primitive_matrix="P"``: in phonopy 4.x ``None`` means "auto"
and silently permuted axes), with symmetry off, a displacement dataset of +-x and +-y on every
atom (z is not needed in 2D: half the work), LAMMPS forces for each displaced structure, and
phonopy's own force-constant fit. At the Gamma point the force constants are the Hessian:
``fc[i, j, a, b] = d^2 E / dr_ia dr_jb``.

Phonopy's structures put the network into a cell with the origin at ``box_lo`` and a margin in
y so that no node leaves it; forces are evaluated at the network's own positions plus
phonopy's displacement. Force constants are dense (N, N, 3, 3): 72 N^2 bytes, so this is a
cross-check for small networks.

Units: the data file's own (phonopy's frequency conversion factors do not apply).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import InputError
from ...model.network import Network


def _need_phonopy():
    try:
        import phonopy  # noqa: F401
    except ImportError:
        raise InputError("phonopy is not installed: pip install 'nonaffine[phonopy]'") from None


def _cell_origin(net: Network) -> tuple[np.ndarray, np.ndarray]:
    """Cell (3, 3) and the shift that puts every node inside it."""
    lo = np.minimum(net.box_lo, net.r_nc.min(axis=0))
    hi = np.maximum(net.box_hi, net.r_nc.max(axis=0))
    span = hi - lo
    pad = max(float(span.max()), 1.0)
    lx = net.box_x if net.box_x is not None else float(span[0] + 2 * pad)
    ly = float(span[1] + 2 * pad)
    shift = np.array([-lo[0] if net.box_x is not None else pad - lo[0], pad - lo[1]])
    if net.dimension == 2:
        return np.diag([lx, ly, pad]), shift
    lz = net.box_z if net.box_z is not None else float(span[2] + 2 * pad)
    shift = np.append(shift, -lo[2] if net.box_z is not None else pad - lo[2])
    return np.diag([lx, ly, lz]), shift


def network_to_phonopy(net: Network, *, is_symmetry: bool = False):
    """A :class:`phonopy.Phonopy` whose unit cell (and supercell) is the network."""
    _need_phonopy()
    from phonopy import Phonopy
    from phonopy.structure.atoms import PhonopyAtoms

    cell, shift = _cell_origin(net)
    d = net.dimension
    pos = np.zeros((net.n_nodes, 3))
    pos[:, :d] = net.r_nc + shift
    if d == 2:
        pos[:, 2] = 0.5 * cell[2, 2]
    unit = PhonopyAtoms(symbols=["H"] * net.n_nodes, cell=cell, positions=pos, masses=np.array(net.mass_n))
    return Phonopy(
        unit, supercell_matrix=np.eye(3, dtype=int), primitive_matrix="P", is_symmetry=is_symmetry, log_level=0
    )


def xy_dataset(n_atoms: int, delta: float, dim: int = 2) -> dict:
    """A phonopy displacement dataset: +-x and +-y (and +-z, 3D) on every atom (2 dN)."""
    first = []
    for i in range(n_atoms):
        for a in range(dim):
            for s in (1.0, -1.0):
                d = [0.0, 0.0, 0.0]
                d[a] = s * delta
                first.append({"number": i, "displacement": d})
    return {"natom": n_atoms, "first_atoms": first}


def force_constants_to_hessian(fc: np.ndarray, dim: int = 2) -> sp.csr_matrix:
    """dN x dN Hessian from phonopy force constants (N, N, 3, 3): their x/y (d = 2) part."""
    n = fc.shape[0]
    H = np.asarray(fc)[:, :, :dim, :dim].transpose(0, 2, 1, 3).reshape(dim * n, dim * n)
    H = sp.csr_matrix(H)
    H.eliminate_zeros()
    return H


def hessian_to_force_constants(H, dim: int = 2) -> np.ndarray:
    """Phonopy force constants (N, N, 3, 3) from a dN x dN Hessian (2D: zero z rows/columns)."""
    H = sp.csr_matrix(H)
    n = H.shape[0] // dim
    fc = np.zeros((n, n, 3, 3))
    fc[:, :, :dim, :dim] = H.toarray().reshape(n, dim, n, dim).transpose(0, 2, 1, 3)
    return fc


def export_phonopy(
    net: Network, H, folder, *, yaml_name: str = "phonopy_disp.yaml", fc_name: str = "force_constants.hdf5"
) -> tuple[Path, Path]:
    """Write ``H`` for phonopy in its compact pair of files, atomically, into ``folder``.

    ``phonopy_disp.yaml``: the structure only (unit cell = supercell = the network, masses; no
    displacements, forces or force constants); ``force_constants.hdf5``: the force constants
    (N, N, 3, 3), gzip-compressed (a sparse Hessian's zeros compress away: 0.5 MB at 1,600
    nodes, where the dense text of ``phonopy_params.yaml`` is 640 MB). Load them with::

        phonopy.load("phonopy_disp.yaml", force_constants_filename="force_constants.hdf5",
                     is_symmetry=False, is_nac=False)

    Returns the two paths. ``folder`` must exist.
    """
    _need_phonopy()
    from phonopy.file_IO import write_force_constants_to_hdf5

    from ...util.atomic import atomic_path

    folder = Path(folder)
    fc = _checked_fc(net, H)
    yaml_path, fc_path = folder / yaml_name, folder / fc_name
    with atomic_path(yaml_path) as tmp:
        network_to_phonopy(net).save(
            filename=str(tmp), settings={"force_constants": False, "displacements": False, "force_sets": False}
        )
    try:
        with atomic_path(fc_path) as tmp:
            tmp.unlink()
            write_force_constants_to_hdf5(fc, filename=str(tmp), compression="gzip")
    except BaseException:
        yaml_path.unlink(missing_ok=True)  # the pair or nothing
        raise
    return yaml_path, fc_path


def _checked_fc(net: Network, H) -> np.ndarray:
    H = sp.csr_matrix(H)
    if H.shape != (net.n_dof, net.n_dof):
        raise InputError(f"a {H.shape[0]} x {H.shape[1]} Hessian does not fit a network of {net.n_nodes} nodes")
    return hessian_to_force_constants(H, net.dimension)


def export_force_constants(net: Network, H, path) -> Path:
    """Write ``H`` as phonopy force constants for ``net``, atomically.

    ``*.hdf5``: ``force_constants.hdf5`` (gzip-compressed); ``*.yaml``: a self-contained
    ``phonopy_params.yaml``-style file with the structure and the force constants as dense text
    (about 250 N^2 bytes: 640 MB and a 340 s ``phonopy.load`` at 1,600 nodes, so for small
    networks only; :func:`export_phonopy` writes the compact pair); any other name: a
    ``FORCE_CONSTANTS`` text file. Returns the path.
    """
    _need_phonopy()
    from phonopy.file_IO import write_FORCE_CONSTANTS, write_force_constants_to_hdf5

    from ...util.atomic import atomic_path

    path = Path(path)
    fc = _checked_fc(net, H)
    with atomic_path(path) as tmp:
        if path.suffix == ".yaml":
            ph = network_to_phonopy(net)
            ph.force_constants = fc
            ph.save(filename=str(tmp), settings={"force_constants": True})
        elif path.suffix == ".hdf5":
            tmp.unlink()
            write_force_constants_to_hdf5(fc, filename=str(tmp), compression="gzip")
        else:
            write_FORCE_CONSTANTS(fc, filename=str(tmp))
    return path
