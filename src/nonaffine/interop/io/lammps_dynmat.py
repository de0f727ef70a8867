"""Dynamical matrices written by LAMMPS ``dynamical_matrix``, read as dN x dN sparse Hessians.

LAMMPS writes a dense 3N x 3N matrix even with ``dimension 2``: rows (atom i, alpha) and columns
(atom j, beta) by ascending atom ID, mass-weighted, D = H / sqrt(m_i m_j), in ``lj`` units as
is (other unit styles are scaled by LAMMPS's own conversion factors: use ``lj``).

- ``binary yes``: raw float64, no header: exactly 72 N^2 bytes (read through a memory map, in
  blocks of rows, so a file larger than memory can be reduced);
- ``binary no``: text, three ``%4.8f`` values a line (only about 5e-9 absolute precision);
- ``binary gzip``: the text, gzip-compressed (LAMMPS appends ``.gz`` to the name).

:func:`read_dynmat` keeps the x and y rows and columns for a 2D network (``fix enforce2d`` makes
the z ones zero) and every row and column for a 3D one (``dim=3``),
undoes the mass weighting with the network's masses and checks the size against the network.
:func:`load_hessian_file` also takes ``.npz`` (``scipy.sparse.save_npz``), for
``nonaffine spectra --hessian``.
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import DataFileError
from ...util.strict_numbers import strict_floats

_TEXT_BYTES = frozenset(b"0123456789+-.eEinfaINFA \t\r\n")


#: Largest x-z / y-z entry of a dynamical matrix read for a 2D network, relative to the largest
#: in-plane entry: LAMMPS's own (``fix enforce2d``) are exactly 0; above this, refused.
OUT_OF_PLANE_TOL = 1e-9


class DynmatError(DataFileError):
    """A dynamical-matrix (or Hessian) file that is unreadable, truncated or of the wrong size."""


def detect_format(path) -> str:
    """``'binary'``, ``'text'`` or ``'gzip'`` from the file's first bytes."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError as exc:
        raise DynmatError(path, None, f"cannot read the dynamical matrix: {exc.strerror}") from None
    if not head:
        raise DynmatError(path, None, "the dynamical matrix file is empty")
    if head[:2] == b"\x1f\x8b":
        return "gzip"
    return "text" if set(head) <= _TEXT_BYTES else "binary"


def _size_message(n_values: int, n_atoms: int, what: str) -> str:
    expected = 9 * n_atoms * n_atoms
    m3 = int(round(np.sqrt(n_values)))
    if m3 * m3 == n_values and m3 % 3 == 0 and n_values != expected:
        m = m3 // 3
        return (
            f"holds a {m3} x {m3} matrix ({m} atoms) but the network has {n_atoms} nodes "
            f"(expected {3 * n_atoms} x {3 * n_atoms})"
        )
    if n_values < expected:
        return f"is truncated: {what} {n_values} values, a 3N x 3N matrix for N = {n_atoms} needs {expected}"
    return f"has {n_values} values, not a 3N x 3N matrix for N = {n_atoms} ({expected} values)"


def _reduce_xy(D_rows, row0: int, n_atoms: int, dim: int = 2):
    """COO pieces (rows, cols, vals) of the first ``dim`` components of dense rows ``D_rows`` of
    a 3N matrix.

    ``D_rows`` holds full 3N-rows of atoms row0, row0 + 1, ...; the result indexes the dN matrix.
    """
    na = D_rows.shape[0] // 3
    D4 = np.asarray(D_rows).reshape(na, 3, n_atoms, 3)
    blk = D4[:, :dim, :, :dim].reshape(dim * na, dim * n_atoms)
    r, c = np.nonzero(blk)
    coupling = 0.0  # largest in-plane / out-of-plane (x-z, y-z) entry that dropping z would lose
    if dim == 2:
        coupling = max(float(np.abs(D4[:, :2, :, 2]).max(initial=0.0)), float(np.abs(D4[:, 2, :, :2]).max(initial=0.0)))
    return r + dim * row0, c, blk[r, c], coupling


def _weighting(n_atoms: int, masses, dim: int = 2) -> np.ndarray:
    if masses is None:
        return np.ones(dim * n_atoms)
    m = np.asarray(masses, float).reshape(-1)
    if m.size != n_atoms:
        raise ValueError(f"{m.size} masses for {n_atoms} atoms")
    return np.repeat(np.sqrt(m), dim)


def read_dynmat(
    source, n_atoms: int, *, masses=None, fmt: str = "auto", block_atoms: int | None = None, dim: int = 2
) -> sp.csr_matrix:
    """Read a LAMMPS dynamical matrix as the dN x dN Hessian (sparse, not symmetrised).

    Parameters
    ----------
    source : path
        The file written by ``dynamical_matrix ... file NAME binary yes|no|gzip``.
    n_atoms : int
        N, the number of atoms (network nodes); the file must hold 3N x 3N values.
    masses : (N,) float, optional
        Atom masses in ascending atom-ID order, to undo the mass weighting
        (H_ij = D_ij sqrt(m_i m_j)); default all 1.
    fmt : {'auto', 'binary', 'text', 'gzip'}
    block_atoms : int, optional
        Atoms per block of rows when reducing a binary file (bounds the memory used).
    dim : {2, 3}
        The network's dimension d: keep the x, y (2) or all (3) rows and columns.

    Raises
    ------
    DynmatError
        Unreadable, truncated, or sized for another number of atoms.
    """
    path = Path(source)
    n = int(n_atoms)
    if fmt == "auto":
        fmt = detect_format(path)
    w_d = _weighting(n, masses, dim)
    expected = 9 * n * n
    if fmt == "binary":
        size = path.stat().st_size
        if size % 8:
            raise DynmatError(
                path,
                None,
                f"is {size} bytes, not a whole number of float64 values (truncated, or not a binary dynamical matrix)",
            )
        if size // 8 != expected:
            raise DynmatError(path, None, _size_message(size // 8, n, "found"))
        D = np.memmap(path, dtype=np.float64, mode="r", shape=(3 * n, 3 * n))
        step = block_atoms or max(1, int(2e7 // max(9 * n, 1)))  # ~160 MB of rows at a time
        pieces = [_reduce_xy(D[3 * a0 : 3 * min(a0 + step, n)], a0, n, dim) for a0 in range(0, n, step)]
        del D
    elif fmt in ("text", "gzip"):
        opener = gzip.open if fmt == "gzip" else open
        try:
            with opener(path, "rt") as fh:
                text = fh.read()
        except (OSError, EOFError, UnicodeDecodeError, zlib.error) as exc:
            raise DynmatError(path, None, f"cannot read the text dynamical matrix: {exc}") from None
        try:
            vals = strict_floats(text.split())
        except ValueError as exc:
            raise DynmatError(path, None, f"is not a text dynamical matrix ({exc})") from None
        if vals.size != expected:
            raise DynmatError(path, None, _size_message(vals.size, n, "found"))
        pieces = [_reduce_xy(vals.reshape(3 * n, 3 * n), 0, n, dim)]
    else:
        raise ValueError(f"unknown dynamical matrix format {fmt!r}")
    rows = np.concatenate([p[0] for p in pieces])
    cols = np.concatenate([p[1] for p in pieces])
    raw = np.concatenate([p[2] for p in pieces])
    vals = raw * w_d[rows] * w_d[cols]
    if not np.all(np.isfinite(vals)):
        raise DynmatError(path, None, "holds non-finite values")
    coupling = max(p[3] for p in pieces)
    in_plane = float(np.abs(raw).max(initial=0.0))
    if not coupling <= OUT_OF_PLANE_TOL * in_plane:  # also catches nan
        raise DynmatError(
            path,
            None,
            f"couples the in-plane x, y to the out-of-plane z (largest x-z / y-z entry {coupling:.3e}, "
            f"{coupling / in_plane if in_plane else float('inf'):.1e} of the largest in-plane one): dropping z for "
            "a 2D network would lose that coupling (a 2D network's matrix has zero z coupling: fix enforce2d)",
        )
    return sp.csr_matrix((vals, (rows, cols)), shape=(dim * n, dim * n))


def write_dynmat(H, path, *, masses=None, dim: int = 2) -> None:
    """Write the dN x dN Hessian ``H`` as a LAMMPS-style binary 3N x 3N dynamical matrix
    (2D: zero z rows and columns; mass-weighted), atomically. For tests and round trips."""
    from ...util.atomic import atomic_path

    H = sp.csr_matrix(H)
    n = H.shape[0] // dim
    w_d = _weighting(n, masses, dim)
    Hw = sp.diags(1 / w_d) @ H @ sp.diags(1 / w_d)
    D = np.zeros((n, 3, n, 3))
    D[:, :dim, :, :dim] = Hw.toarray().reshape(n, dim, n, dim)
    with atomic_path(path) as tmp:
        D.reshape(3 * n, 3 * n).tofile(tmp)


def check_dynmat_ids(net, path) -> None:
    """Refuse a LAMMPS dynamical matrix for a network whose atom IDs are not 1..N.

    ``dynamical_matrix`` indexes rows and columns as if the atom IDs were 1..N, and its file
    carries no IDs: with gaps (every pruned network) or another numbering, its rows do not
    belong to the atoms they seem to (relative error 1.0, measured). ``nonaffine hessian
    --source lammps`` renumbers on the way in; a matrix made outside nonaffine cannot be
    mapped back.

    Raises
    ------
    DynmatError
        The IDs of ``net`` (ascending, ``net.atom_id_n``) are not exactly 1..N.
    """
    ids = np.asarray(net.atom_id_n)
    if np.array_equal(ids, np.arange(1, ids.size + 1)):
        return
    what = f"IDs {ids.min()}..{ids.max()} for {ids.size} atoms" if ids.size else "no atoms"
    raise DynmatError(
        path,
        None,
        f"a LAMMPS dynamical matrix is indexed as if the atom IDs were 1..N, but "
        f"the network has {what}: renumber them (nonaffine renumber IN --out OUT), run the "
        "deck and this command on OUT (or run inputs/dynmat.lmp with -var renumber yes -var "
        "relaxed OUT; LAMMPS: reset_atoms id), or pass a matrix from nonaffine hessian --source "
        "lammps --out H.npz, which renumbers by itself",
    )


#: Largest relative asymmetry max|H - H^T| / max|H| of a Hessian file: finite differences
#: (LAMMPS ``dynamical_matrix``, phonopy) and the 8-decimal text format stay far below it.
SYMMETRY_TOL = 1e-4


def check_hessian(H, path) -> None:
    """Refuse a Hessian that is complex, non-finite or asymmetric beyond :data:`SYMMETRY_TOL`."""
    H = sp.csr_matrix(H)
    if np.iscomplexobj(H.data):
        raise DynmatError(path, None, f"holds a {H.dtype} matrix; a Hessian is real")
    if not np.all(np.isfinite(H.data)):
        raise DynmatError(path, None, "holds non-finite values (nan or inf)")
    scale = abs(H).max() if H.nnz else 0.0
    asym = abs(H - H.T).max() if H.nnz else 0.0
    if asym > SYMMETRY_TOL * scale:
        raise DynmatError(
            path,
            None,
            f"is not symmetric: max|H - H^T| / max|H| = {asym / scale:.2e}, above the tolerance {SYMMETRY_TOL:g}",
        )


#: A Hessian file is the Hessian of a stable network only if it has no eigenvalue below
#: ``-STABILITY_TOL * max_i H_ii`` (round-off of finite differences and of the 8-decimal text
#: format stays far above -1e-6 of the scale) and some positive stiffness (max H_ii > 0).
STABILITY_TOL = 1e-6


def check_stable(H, path) -> None:
    """Refuse a symmetric Hessian with no positive stiffness, or with a negative eigenvalue
    below ``-STABILITY_TOL * max H_ii``: G' of such a "network" is no modulus (a zero matrix
    gave G' = 0, -H gave G' < 0, both with exit 0 and a warning).

    The test is the inertia of ``H + s I`` (s = STABILITY_TOL max H_ii): an LDL^T
    factorisation without pivoting (SuperLU, symmetric ordering, diagonal pivots) has only
    positive pivots exactly when ``H + s I`` is positive definite (Sylvester's law of inertia);
    a zero or negative pivot, or a pivot off the diagonal, means an eigenvalue of H below -s.
    One sparse factorisation, about the cost of one frequency of the direct solver.
    """
    from scipy.sparse.linalg import splu

    H = sp.csr_matrix(H)
    d = H.diagonal()
    top = float(d.max(initial=0.0))
    if not top > 0:
        raise DynmatError(
            path, None, "has no positive stiffness (no diagonal entry is > 0): not the Hessian of a stable network"
        )
    shift = STABILITY_TOL * top
    i = int(np.argmin(d))
    if d[i] < -shift:
        raise DynmatError(
            path,
            None,
            f"has a negative diagonal entry H[{i},{i}] = {d[i]:.3e} (max {top:.3e}), so a negative eigenvalue: "
            "not the Hessian of a stable network (a minimum of the energy)",
        )
    A = (H + sp.identity(H.shape[0], format="csr") * shift).tocsc()
    try:
        lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        pivots = lu.U.diagonal()
        definite = bool(np.array_equal(lu.perm_r, lu.perm_c) and np.all(pivots > 0))
    except RuntimeError:  # an exactly zero pivot: H + s I is singular
        definite = False
    if not definite:
        raise DynmatError(
            path,
            None,
            f"has an eigenvalue below -{STABILITY_TOL:g} max H_ii = {-shift:.3e}: not the Hessian of a "
            "stable network (a minimum of the energy; relax it first, nonaffine relax)",
        )


def load_hessian_file(path, net, *, symmetrize: bool = True) -> sp.csr_matrix:
    """The Hessian of ``net`` from a file: a LAMMPS dynamical matrix (binary, text or gzip),
    or a ``.npz`` of ``scipy.sparse.save_npz``.

    Returns a 2N x 2N ``csr_matrix`` in the network's node order (ascending atom ID), with the
    mass weighting undone using ``net.mass_n``; symmetrised, (H + H^T) / 2, unless asked not to
    (finite differences leave an asymmetry of about 1e-10 relative).

    A LAMMPS dynamical matrix carries no atom IDs and is indexed as if they were 1..N: it is
    refused for a network with other IDs (:func:`check_dynmat_ids`); an ``.npz`` written by
    ``nonaffine hessian`` is in node order and fits any IDs.

    Raises
    ------
    DynmatError
        Missing, unreadable, truncated, sized for a different network, complex, non-finite,
        asymmetric beyond :data:`SYMMETRY_TOL` (relative), not stable (:func:`check_stable`),
        x-z coupled for a 2D network, or a dynamical matrix for a network whose atom IDs are
        not 1..N.
    """
    path = Path(path)
    if not path.is_file():
        raise DynmatError(path, None, "no such Hessian or dynamical matrix file")
    n, d = net.n_nodes, net.dimension
    if path.suffix == ".npz":
        try:
            H = sp.load_npz(path).tocsr()
        except Exception as exc:  # numpy/scipy raise several kinds for a bad archive
            raise DynmatError(path, None, f"is not a scipy.sparse .npz file ({exc})") from None
        if H.shape != (d * n, d * n):
            raise DynmatError(
                path,
                None,
                f"holds a {H.shape[0]} x {H.shape[1]} matrix, but the network needs {d * n} x {d * n} ({n} nodes)",
            )
    else:
        check_dynmat_ids(net, path)
        H = read_dynmat(path, n, masses=net.mass_n, dim=d)
    check_hessian(H, path)
    Hs = ((H + H.T) * 0.5).tocsr()
    check_stable(Hs, path)
    return Hs if symmetrize else H
