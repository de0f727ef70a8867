"""Networks in and out: LAMMPS data files, and the rigid part of a network.

``na.read_network`` and ``na.write_network`` wrap :mod:`nonaffine.interop.io.lammps_data`;
``na.rigid_part`` wraps :mod:`nonaffine.physics.rigidity`.
"""

from __future__ import annotations

from pathlib import Path

from ..model.network import Network


def read_network(
    path,
    *,
    coeffs=None,
    periodic: bool = False,
    dimension: int | None = None,
    boundary_tol: float | None = None,
    atom_style: str | None = None,
    allow_no_bonds: bool = False,
) -> Network:
    """Read a LAMMPS data file as a :class:`Network`.

    A thin wrapper of :func:`nonaffine.interop.io.lammps_data.read_lammps_data` (the same
    keywords), which also takes the coefficients as a potentials file.

    Parameters
    ----------
    path : str, Path or text stream
        The data file (a ``.gz`` path is decompressed).
    coeffs : Coefficients, str or Path, optional
        Bond / angle coefficients that replace the file's ``Bond Coeffs`` (``Angle Coeffs``)
        where they define bonds (angles): a :class:`~nonaffine.interop.io.lammps_coeffs.Coefficients`,
        or the path of a LAMMPS potentials / include file with ``bond_coeff`` / ``angle_coeff``
        lines (read by :func:`~nonaffine.interop.io.lammps_coeffs.read_coefficients`).
    periodic : bool
        Read the box as fully periodic (x and y; the Lees-Edwards cell of the affine-solvent
        protocol), not as a strip with free y and top / bottom boundary sets.
    dimension : {2, 3, None}
        Read as 2D or 3D; None decides from the nodes' z extent.
    boundary_tol : float, optional
        Height tolerance of the boundary sets (length units); default from the file.
    atom_style : str, optional
        Overrides the ``Atoms # style`` comment (atomic, charge, bond, angle, molecular, full).
    allow_no_bonds : bool
        Read a file without bonds instead of refusing it.

    Returns
    -------
    Network
        Nodes in ascending atom ID; positions (N, d) in the file's length units.

    Raises
    ------
    DataFileError
        For a malformed or unsupported file (naming the file and line).
    """
    from ..interop.io.lammps_coeffs import read_coefficients
    from ..interop.io.lammps_data import read_lammps_data

    if isinstance(coeffs, (str, Path)):
        coeffs = read_coefficients(coeffs)
    return read_lammps_data(
        path,
        coeffs=coeffs,
        boundary_tol=boundary_tol,
        atom_style=atom_style,
        allow_no_bonds=allow_no_bonds,
        dimension=dimension,
        periodic=periodic,
    )


def write_network(net: Network, path, *, atom_style: str = "angle") -> Path:
    """Write ``net`` as a LAMMPS data file, atomically (a temporary file, then a rename).

    Parameters
    ----------
    net : Network
    path : str or Path
        The file to write (replaced if it exists).
    atom_style : str
        The ``Atoms`` style written ("angle" by default; :func:`read_network` reads it back).

    Returns
    -------
    Path
        ``path``.
    """
    from ..interop.io.lammps_data import write_lammps_data

    write_lammps_data(net, path, atom_style=atom_style)
    return Path(path)


def rigid_part(net: Network, *, periodic: bool = False, floppy_tol: float | None = None, report: bool = False):
    """The largest rigid part of ``net``: every node that moves in a floppy mode other than
    the rigid translations removed, round after round.

    Wraps :func:`nonaffine.physics.rigidity.rigid_part` (a strip: the part keeps its top and
    bottom boundary) and, with ``periodic``, :func:`nonaffine.physics.rigidity.periodic_rigid_part`
    (a fully periodic gel: the part that still winds around the cell in y).

    Parameters
    ----------
    net : Network
    periodic : bool
        ``net`` is fully periodic (the affine-solvent protocol's networks).
    floppy_tol : float or None
        Relative eigenvalue threshold of a floppy mode; None: chosen from the spectrum.
    report : bool
        Also return what was removed.

    Returns
    -------
    Network, or (Network, report)
        The rigid part (the same object when nothing had to go); with ``report`` also a
        :class:`~nonaffine.physics.rigidity.RigidityReport` (strip) or a dict
        ``{"n_nodes_in", "removed", "floppy"}`` (periodic).

    Raises
    ------
    NetworkError
        When no rigid part spans the network (strip: top to bottom; periodic: around y).
    """
    from ..physics import rigidity

    out: tuple[Network, rigidity.RigidityReport | dict]  # the report: strip or periodic (docstring)
    if periodic:
        out = rigidity.periodic_rigid_part(net, floppy_tol=floppy_tol)
    else:
        out = rigidity.rigid_part(net, floppy_tol=floppy_tol)
    return out if report else out[0]
