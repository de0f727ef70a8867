"""The fibre network: an immutable value object.

A network is a set of nodes in d = 2 or 3 dimensions joined by bonds (stretching springs) and
bending triplets (consecutive bonds of one fibre, the centre node second). The dimension is data,
not code: ``d = r_nc.shape[1]`` (jax-md style), and every per-node block is d x d. The network is
periodic in x with box length ``box_x`` and free in y; in 3D it is also periodic in z with box
length ``box_z`` (docs/conventions.md, "Three dimensions"). Boundary node sets ``top_n`` and
``bottom_n`` (by y) receive the shear force.

Shapes (see the package docstring): ``r_nc`` (N, d), bonds ``i_b``, ``j_b``, ``k_b``, ``l0_b``
(B,), triplets ``i_t``, ``j_t`` (centre), ``k_t``, ``c_t`` (T,).

Energies (docs/conventions.md):

.. math:: E_b = \\tfrac{k_b}{2} (|r_j - r_i| - l_{0,b})^2, \\qquad
          E_t = c_t (1 + \\cos\\theta_t)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import NetworkError

BENDING_FORMS = ("cosine",)


def _frozen_array(a, dtype) -> np.ndarray:
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


def minimum_image(
    d_bc: np.ndarray, box_x: float | None, box_z: float | None = None, box_y: float | None = None, tilt_xy: float = 0.0
) -> np.ndarray:
    """Return bond vectors ``d_bc`` (..., d) wrapped to the minimum image in x (and in z, 3D).

    ``box_z`` applies only to 3D vectors (last axis of length 3); ``None`` means not periodic.
    ``box_y`` (fully periodic networks, docs/conventions.md "Bulk protocol"): the image across y
    is the cell vector (tilt_xy, box_y[, 0]), so a vector is first wrapped in y by that vector
    (the Lees-Edwards shift: under a shear gamma the tilt grows by gamma box_y) and then in x.
    """
    if box_x is None and box_z is None and box_y is None:
        return d_bc
    d = np.array(d_bc, dtype=float, copy=True)
    if box_y is not None:
        n_y = np.round(d[..., 1] / box_y)
        d[..., 1] -= box_y * n_y
        d[..., 0] -= tilt_xy * n_y
    if box_x is not None:
        d[..., 0] -= box_x * np.round(d[..., 0] / box_x)
    if box_z is not None and d.shape[-1] == 3:
        d[..., 2] -= box_z * np.round(d[..., 2] / box_z)
    return d


def boundary_by_height(r_nc: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Top and bottom node indices: nodes within ``tol`` of the largest and smallest y."""
    y = np.asarray(r_nc)[:, 1]
    if y.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    top = np.flatnonzero(y >= y.max() - tol)
    bottom = np.flatnonzero(y <= y.min() + tol)
    return top, bottom


@dataclass(frozen=True, eq=False)
class Network:
    """A fibre network in 2D or 3D, periodic in x (``box_x``), free in y, periodic in z (3D).

    Parameters
    ----------
    r_nc : (N, d) float, d in {2, 3}
        Node positions (simulation length units). The dimension is ``r_nc.shape[1]``.
    box_x : float or None
        Periodic box length in x; ``None`` for a network that is not periodic.
    i_b, j_b : (B,) int
        Bond ends (node indices, 0-based).
    k_b, l0_b : (B,) float
        Spring constants (energy / length^2) and rest lengths.
    i_t, j_t, k_t : (T,) int
        Bending triplets; ``j_t`` is the centre node.
    c_t : (T,) float
        Bending constants (energy), ``E_t = c_t (1 + cos theta_t)``.
    top_n, bottom_n : (n_top,), (n_bot,) int
        Boundary node indices that receive +f0 x and -f0 x.
    atom_id_n : (N,) int, optional
        Atom IDs (LAMMPS), ascending; default 1..N.
    mass_n : (N,) float, optional
        Node masses (only used to undo mass weighting of dynamical matrices); default 1.
    box_lo, box_hi : (d,) float, optional
        Box bounds in x, y (and z) as written to data files; default from the positions.
    box_z : float or None
        Periodic box length in z (3D only); ``None`` for a network free in z.
    box_y : float or None
        Periodic box length in y: a fully periodic network (the bulk protocol,
        docs/conventions.md "Bulk protocol"); ``None`` (default) for a network free in y.
        Needs ``box_x`` (and ``box_z`` in 3D).
    tilt_xy : float
        Tilt of the periodic cell (LAMMPS ``xy``): the image across y is shifted by ``tilt_xy``
        in x. Reference geometry (a rhombic cell has tilt L/2 at zero strain); a shear gamma
        adds gamma box_y to it (Lees-Edwards). Only with ``box_y``; default 0.
    """

    r_nc: np.ndarray
    box_x: float | None
    i_b: np.ndarray
    j_b: np.ndarray
    k_b: np.ndarray
    l0_b: np.ndarray
    i_t: np.ndarray
    j_t: np.ndarray
    k_t: np.ndarray
    c_t: np.ndarray
    top_n: np.ndarray
    bottom_n: np.ndarray
    atom_id_n: np.ndarray | None = None
    mass_n: np.ndarray | None = None
    box_lo: np.ndarray | None = None
    box_hi: np.ndarray | None = None
    bending_form: str = "cosine"
    meta: dict = field(default_factory=dict)
    box_z: float | None = None
    box_y: float | None = None
    tilt_xy: float = 0.0

    def __post_init__(self):
        s = object.__setattr__
        r = np.asarray(self.r_nc, dtype=float)
        if r.ndim != 2 or r.shape[1] not in (2, 3):
            raise NetworkError(f"positions must have shape (N, 2) or (N, 3), got {r.shape}")
        if self.box_z is not None:
            if r.shape[1] != 3:
                raise NetworkError("a box length in z (box_z) needs 3D positions, shape (N, 3)")
            if not (np.isfinite(self.box_z) and self.box_z > 0):
                raise NetworkError(f"box length in z must be positive and finite, got {self.box_z}")
            s(self, "box_z", float(self.box_z))
        if self.box_y is not None:
            if not (np.isfinite(self.box_y) and self.box_y > 0):
                raise NetworkError(f"box length in y must be positive and finite, got {self.box_y}")
            if self.box_x is None or (r.shape[1] == 3 and self.box_z is None):
                raise NetworkError("a network periodic in y (box_y) must be periodic in every direction")
            s(self, "box_y", float(self.box_y))
        if not np.isfinite(self.tilt_xy):
            raise NetworkError(f"the tilt xy must be finite, got {self.tilt_xy}")
        if self.tilt_xy != 0 and self.box_y is None:
            raise NetworkError("a tilt xy needs a network periodic in y (box_y)")
        s(self, "tilt_xy", float(self.tilt_xy))
        n = r.shape[0]
        s(self, "r_nc", _frozen_array(r, float))
        for name in ("i_b", "j_b", "i_t", "j_t", "k_t", "top_n", "bottom_n"):
            s(self, name, _frozen_array(np.asarray(getattr(self, name)).reshape(-1), np.int64))
        for name in ("k_b", "l0_b", "c_t"):
            s(self, name, _frozen_array(np.asarray(getattr(self, name)).reshape(-1), float))
        ids = np.arange(1, n + 1) if self.atom_id_n is None else self.atom_id_n
        s(self, "atom_id_n", _frozen_array(ids, np.int64))
        mass = np.ones(n) if self.mass_n is None else self.mass_n
        s(self, "mass_n", _frozen_array(mass, float))
        if self.box_x is not None:
            s(self, "box_x", float(self.box_x))
        lo, hi = self._default_bounds(r)
        s(self, "box_lo", _frozen_array(lo if self.box_lo is None else self.box_lo, float))
        s(self, "box_hi", _frozen_array(hi if self.box_hi is None else self.box_hi, float))
        s(self, "meta", dict(self.meta))
        self._validate()

    def _default_bounds(self, r):
        d = r.shape[1]
        if r.shape[0] == 0:
            return np.zeros(d), np.ones(d)
        lo = r.min(axis=0)
        hi = r.max(axis=0).copy()
        if self.box_x is not None:
            hi[0] = lo[0] + self.box_x
        if self.box_z is not None:
            hi[2] = lo[2] + self.box_z
        if self.box_y is not None:
            hi[1] = lo[1] + self.box_y
        return lo, hi

    def _validate(self):
        n = self.n_nodes
        if n == 0:
            raise NetworkError("the network has no nodes")
        if not np.all(np.isfinite(self.r_nc)):
            bad = int(np.flatnonzero(~np.isfinite(self.r_nc).all(axis=1))[0])
            raise NetworkError(f"node {self.atom_id_n[bad]} has a non-finite coordinate")
        if self.box_x is not None and not (np.isfinite(self.box_x) and self.box_x > 0):
            raise NetworkError(f"box length in x must be positive and finite, got {self.box_x}")
        if self.bending_form not in BENDING_FORMS:
            raise NetworkError(f"unknown bending form '{self.bending_form}'")
        nb = self.i_b.size
        for name in ("j_b", "k_b", "l0_b"):
            if getattr(self, name).size != nb:
                raise NetworkError(f"bond arrays disagree in length ({name})")
        nt = self.i_t.size
        for name in ("j_t", "k_t", "c_t"):
            if getattr(self, name).size != nt:
                raise NetworkError(f"triplet arrays disagree in length ({name})")
        if self.atom_id_n.size != n or self.mass_n.size != n:
            raise NetworkError("atom IDs or masses disagree with the number of nodes")
        for name in ("i_b", "j_b", "i_t", "j_t", "k_t", "top_n", "bottom_n"):
            a = getattr(self, name)
            if a.size and (a.min() < 0 or a.max() >= n):
                raise NetworkError(f"{name} refers to a node that does not exist")
        if nb:
            if np.any(self.i_b == self.j_b):
                b = int(np.flatnonzero(self.i_b == self.j_b)[0])
                raise NetworkError(f"bond {b + 1} joins node {self.atom_id_n[self.i_b[b]]} to itself")
            l_b = self.bond_lengths()
            if np.any(l_b <= 0):
                b = int(np.flatnonzero(l_b <= 0)[0])
                ids = self.atom_id_n
                raise NetworkError(
                    f"bond {b + 1} between atoms {ids[self.i_b[b]]} and {ids[self.j_b[b]]} has zero length"
                )
            lo = np.minimum(self.i_b, self.j_b)
            hi = np.maximum(self.i_b, self.j_b)
            key = lo * n + hi
            uniq, counts = np.unique(key, return_counts=True)
            if np.any(counts > 1):
                dup = uniq[counts > 1][0]
                a, b = self.atom_id_n[dup // n], self.atom_id_n[dup % n]
                raise NetworkError(f"duplicate bond between atoms {a} and {b}")
            if not np.all(np.isfinite(self.k_b)) or not np.all(np.isfinite(self.l0_b)):
                raise NetworkError("bond constants must be finite")
            if np.any(self.k_b < 0) or np.any(self.l0_b < 0):
                raise NetworkError("spring constants and rest lengths must be >= 0")
        if nt and not np.all(np.isfinite(self.c_t)):
            raise NetworkError("bending constants must be finite")
        if nt and np.any(self.c_t < 0):  # c = 0 is kappa = 0, central forces: allowed
            raise NetworkError("bending constants must be >= 0")
        if nt and (np.any(self.i_t == self.j_t) or np.any(self.k_t == self.j_t)):
            raise NetworkError("a bending triplet repeats its centre node")
        if np.any(np.diff(self.atom_id_n) <= 0):
            raise NetworkError("atom IDs must be strictly ascending")

    # ----------------------------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self.r_nc.shape[0]

    @property
    def dimension(self) -> int:
        """d, the number of Cartesian components per node (2 or 3): ``r_nc.shape[1]``."""
        return self.r_nc.shape[1]

    @property
    def n_dof(self) -> int:
        return self.dimension * self.n_nodes

    @property
    def fully_periodic(self) -> bool:
        """Periodic in every direction (``box_y`` set): the bulk protocol's networks."""
        return self.box_y is not None

    @property
    def volume(self) -> float:
        """Box area (2D) or volume (3D) of a fully periodic network: L_x L_y (L_z)."""
        if self.box_y is None:
            raise NetworkError("the network is not periodic in y: it has no box volume")
        return self.box_x * self.box_y * (self.box_z if self.dimension == 3 else 1.0)

    def minimum_image(self, d_bc: np.ndarray) -> np.ndarray:
        """Vectors ``d_bc`` (..., d) wrapped to the minimum image of this network's cell."""
        return minimum_image(d_bc, self.box_x, self.box_z, self.box_y, self.tilt_xy)

    @property
    def length_z(self) -> float:
        """The slab's depth L_z for stress and volume: ``box_z`` in 3D, 1 in 2D (per unit depth)."""
        if self.dimension == 2:
            return 1.0
        if self.box_z is None:
            raise NetworkError("the 3D network has no periodic box length in z, needed for the stress")
        return self.box_z

    @property
    def n_bonds(self) -> int:
        return self.i_b.size

    @property
    def n_triplets(self) -> int:
        return self.i_t.size

    @property
    def y_top(self) -> float:
        return float(self.r_nc[self.top_n, 1].mean())

    @property
    def y_bottom(self) -> float:
        return float(self.r_nc[self.bottom_n, 1].mean())

    def bond_vectors(self, r_nc: np.ndarray | None = None) -> np.ndarray:
        """Minimum-image bond vectors ``r_j - r_i``, shape (B, d)."""
        r = self.r_nc if r_nc is None else r_nc
        return self.minimum_image(r[self.j_b] - r[self.i_b])

    def bond_lengths(self, r_nc: np.ndarray | None = None) -> np.ndarray:
        return np.linalg.norm(self.bond_vectors(r_nc), axis=1)

    def check_boundary(self) -> None:
        """Raise :class:`NetworkError` unless top and bottom are non-empty, disjoint, apart in y."""
        if self.top_n.size == 0 or self.bottom_n.size == 0:
            raise NetworkError("the network has no top or no bottom boundary nodes")
        if np.intersect1d(self.top_n, self.bottom_n).size:
            raise NetworkError("the network has no distinct top and bottom boundary (they share nodes)")
        if not self.r_nc[self.top_n, 1].min() > self.r_nc[self.bottom_n, 1].max():
            raise NetworkError("every top boundary node must lie above every bottom boundary node")

    # ----------------------------------------------------------------------------------------
    def with_boundary(self, top_n=None, bottom_n=None, *, tol: float | None = None) -> Network:
        """A copy with new boundary sets, given explicitly or found by height within ``tol``."""
        if top_n is None or bottom_n is None:
            t, b = boundary_by_height(self.r_nc, default_boundary_tol(self) if tol is None else tol)
            top_n = t if top_n is None else top_n
            bottom_n = b if bottom_n is None else bottom_n
        return replace(self, top_n=np.asarray(top_n), bottom_n=np.asarray(bottom_n))

    def indices_of_ids(self, ids) -> np.ndarray:
        """Node indices of atom IDs; NetworkError naming the first ID that does not exist."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        pos = np.searchsorted(self.atom_id_n, ids)
        pos = np.minimum(pos, self.n_nodes - 1)
        bad = self.atom_id_n[pos] != ids
        if bad.any():
            raise NetworkError(f"atom ID {ids[bad][0]} named as a boundary node does not exist")
        return pos

    def with_boundary_ids(self, top_ids, bottom_ids) -> Network:
        """A copy whose boundary sets are the nodes with these atom IDs."""
        return self.with_boundary(self.indices_of_ids(top_ids), self.indices_of_ids(bottom_ids))

    def with_positions(self, r_nc) -> Network:
        return replace(self, r_nc=r_nc)

    def subnetwork(self, keep_n: np.ndarray) -> Network:
        """The network restricted to nodes ``keep_n`` (bool mask or indices), renumbered."""
        keep = np.zeros(self.n_nodes, bool)
        keep[np.asarray(keep_n)] = True
        new_index = -np.ones(self.n_nodes, np.int64)
        new_index[keep] = np.arange(int(keep.sum()))
        kb = keep[self.i_b] & keep[self.j_b]
        kt = keep[self.i_t] & keep[self.j_t] & keep[self.k_t]
        return replace(
            self,
            r_nc=self.r_nc[keep],
            i_b=new_index[self.i_b[kb]],
            j_b=new_index[self.j_b[kb]],
            k_b=self.k_b[kb],
            l0_b=self.l0_b[kb],
            i_t=new_index[self.i_t[kt]],
            j_t=new_index[self.j_t[kt]],
            k_t=new_index[self.k_t[kt]],
            c_t=self.c_t[kt],
            top_n=new_index[self.top_n[keep[self.top_n]]],
            bottom_n=new_index[self.bottom_n[keep[self.bottom_n]]],
            atom_id_n=self.atom_id_n[keep],
            mass_n=self.mass_n[keep],
        )

    def largest_component(self) -> Network:
        """The network pruned to its largest connected component (by bonds)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        n = self.n_nodes
        g = coo_matrix((np.ones(self.n_bonds), (self.i_b, self.j_b)), shape=(n, n))
        _, label = connected_components(g, directed=False)
        biggest = np.bincount(label).argmax()
        return self.subnetwork(label == biggest)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Network):
            return NotImplemented
        names = (
            "r_nc",
            "i_b",
            "j_b",
            "k_b",
            "l0_b",
            "i_t",
            "j_t",
            "k_t",
            "c_t",
            "top_n",
            "bottom_n",
            "atom_id_n",
            "mass_n",
            "box_lo",
            "box_hi",
        )
        return (
            self.box_x == other.box_x
            and self.box_z == other.box_z
            and self.box_y == other.box_y
            and self.tilt_xy == other.tilt_xy
            and self.bending_form == other.bending_form
            and all(np.array_equal(getattr(self, a), getattr(other, a)) for a in names)
        )

    __hash__ = None


def connects_boundaries(net: Network) -> bool:
    """True if some path of bonds joins a bottom node to a top one (the boundary drive can load
    the network); True for a network without boundary rows (fully periodic)."""
    if net.top_n.size == 0 or net.bottom_n.size == 0:
        return True
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if net.n_bonds == 0:
        return False
    g = coo_matrix((np.ones(net.n_bonds), (net.i_b, net.j_b)), shape=(net.n_nodes, net.n_nodes))
    _, label_n = connected_components(g, directed=False)
    return bool(np.intersect1d(label_n[net.top_n], label_n[net.bottom_n]).size)


def default_boundary_tol(net: Network) -> float:
    """Default tolerance for boundary detection: 1e-3 of the median bond length."""
    if net.n_bonds == 0:
        return 1e-9
    return 1e-3 * float(np.median(net.bond_lengths()))
