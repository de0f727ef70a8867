"""The rigid part of a network: remove every node that moves in a non-trivial floppy mode.

A floppy mode (|lambda_a| <= floppy_tol lambda_max, docs/conventions.md "Modes"; by default
floppy_tol is chosen from the spectrum, :func:`nonaffine.solvers.floppy.floppy_threshold`, the
same policy as every solver's) only flows: it has
u'_a = 0 and u''_a = f_a / (zeta w), so when the boundary drive has a component on it the strain
diverges as w -> 0 and G' -> 0 instead of showing the plateau of a solid. Peptide networks
(:func:`nonaffine.model.generators.peptide.snapshot_to_network`) have such parts even after pruning to
the largest biconnected block: a peptide held by one central spring, a dangling fibre, a ring of
rigid pieces joined by single hinges. This module finds them from the floppy subspace of H
itself, so it applies to any network, whatever made it.

Algorithm (:func:`rigid_part`), repeated until only trivial modes are left:

0. (Sparse route, ``graph=True``: the default above ``DENSE_MAX_DOF``.) Remove what the
   constraint graph alone proves floppy, :func:`pendant_parts`: every node outside the largest
   biconnected block of the graph whose edges join every pair of nodes sharing an energy term
   (bond or bending triplet). Such a part P hangs from the block at one node a, and no term
   joins P to anything else, so the rigid rotation of P about a is an exact floppy mode (its
   energy is rotation invariant and nothing else moves) in which every node of P moves
   relative to the block: the spectral step below would remove P in this round. And removing
   P changes nothing else: every floppy mode of the rest extends to P by translating P with a,
   and every floppy mode of the whole restricts to one of the rest (translation invariance of
   P's energy), so the floppy space of the rest, and which of its nodes move, are the same.
   The proof needs P not to wind around a periodic box (a rotation of a wound part is not a
   symmetry) and P in mechanical equilibrium (the rotation of a loaded part costs energy): a
   part that fails either check, or has a node at a's position, is left to the spectral step.
   After the last round the rigid part must be larger than every part removed this way (else
   the largest rigid piece, the "bulk" of step 3, could have been inside one): otherwise, or
   if the graph route ends in a NetworkError, the whole pruning is redone without it.
   On the L = 256 peptide member this leaves 55 of its 366 floppy modes to the spectral step.
1. The floppy subspace F of H: dense ``eigh`` up to ``DENSE_MAX_DOF`` degrees of freedom,
   shift-invert block inverse iteration with a slightly negative shift above
   (:func:`nonaffine.solvers.partial.floppy_modes`, its block sized from an inertia count).
2. The trivial modes: the rigid translations in x and y (not the rotation: a network that does
   not wrap around the periodic box turns under the shear couple, so it is not rigid).
3. For each basis vector of F the motion of node i relative to the bulk is
   ``m_ai = |v_ai - t_a|^2``, with ``t_a`` the displacement shared by the largest group of
   nodes that move alike in every floppy mode (:func:`bulk_displacement`), i.e. the translation
   of the largest rigid piece. A node whose summed relative motion ``sum_a m_ai`` exceeds
   ``motion_tol`` moves in a non-trivial floppy mode and is removed. (Subtracting the mean
   instead would smear a one-node mode over all N nodes as 1/N^2 and leave no node still.)
4. The network is cut to its largest connected component; if it lost its top or its bottom
   boundary, :class:`~nonaffine.errors.NetworkError` (no rigid spanning part).

The floppy space of the last round is that of the rigid part's own Hessian (bending at full
strength): with the shift-invert method the report keeps it (``RigidityReport.floppy_space``, a
:class:`~nonaffine.solvers.floppy.FloppySpace`) so that the analysis of the same H takes it
instead of finding it again (:func:`nonaffine.solvers.partial.slowest_modes` checks that it is
the same H).

The count of floppy modes after the last step (2, the translations) is reported; the
boundary drive with ``balance = true`` then has no component on any of them, so
``SolveInfo.floppy_force_fraction`` vanishes to round-off and G' has a plateau. With the graph
step the floppy counts reported are those of the network the spectral step saw (the parts
removed by the graph are not counted), and ``removed_by_graph_per_iteration`` says how many
nodes the graph removed in each round.

Letters: n node, d degree of freedom (2N), a mode.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import NetworkError
from ..model.network import Network
from ..solvers import modal, partial, policy
from .hessian import assemble_hessian
from .rigidity_graph import (  # noqa: F401  (EQUILIBRIUM_TOL and the graph: the deprecated nonaffine.rigidity's *)
    EQUILIBRIUM_TOL,
    constraint_graph,
    largest_block,
    pendant_parts,
)

DENSE_MAX_DOF = policy.RIGIDITY_DENSE_MAX_DOF  # the limit lives in solvers/policy.py
DEFAULT_MOTION_TOL = 1e-8
MAX_ITERATIONS = 50


@dataclass(frozen=True)
class RigidityReport:
    """What :func:`rigid_part` did.

    Attributes
    ----------
    n_nodes_in, n_nodes_out : int    nodes before and after
    removed_per_iteration : tuple    nodes removed in each round (floppy movers plus the pieces
                                     cut off by the largest-component step)
    floppy_per_iteration : tuple     floppy modes found in each round (the last is the final one)
    n_trivial : int                  trivial modes (the 2 translations)
    method : str                     "dense" or "shift-invert"
    floppy_tol, motion_tol : float
    seconds : float
    removed_by_graph_per_iteration : tuple  nodes of those removed by the constraint graph
                                     (:func:`pendant_parts`) in each round; () without it
    timings : dict                   seconds per sub-stage ("graph", "hessian", "floppy space",
                                     "motion"), summed over the rounds (of the route kept)
    floppy_space : FloppySpace or None  the last round's floppy space, of the returned network's
                                     Hessian at bending_scale 1 (shift-invert method only): pass
                                     it to the analysis (``analyse(..., floppy_space=...)``)
    """

    n_nodes_in: int
    n_nodes_out: int
    removed_per_iteration: tuple
    floppy_per_iteration: tuple
    n_trivial: int
    method: str
    floppy_tol: float
    motion_tol: float
    seconds: float
    removed_by_graph_per_iteration: tuple = ()
    timings: dict = field(default_factory=dict)
    floppy_space: object = field(default=None, repr=False, compare=False)

    @property
    def iterations(self) -> int:
        return len(self.floppy_per_iteration)

    @property
    def n_floppy_final(self) -> int:
        return int(self.floppy_per_iteration[-1])

    @property
    def changed(self) -> bool:
        return self.n_nodes_out != self.n_nodes_in

    def summary(self) -> str:
        graph = (
            f", {sum(self.removed_by_graph_per_iteration)} of them removed by the graph first"
            if self.removed_by_graph_per_iteration
            else ""
        )
        return (
            f"rigid part: {self.n_nodes_out} of {self.n_nodes_in} nodes kept in {self.iterations} "
            f"rounds ({self.method}); floppy modes {list(self.floppy_per_iteration)}, "
            f"{self.n_trivial} trivial{graph}"
        )


def floppy_subspace(
    H, *, floppy_tol: float | None = None, method: str = "auto", return_tol: bool = False, return_space: bool = False
):
    """Orthonormal basis (2N, M) of the floppy modes of H and the method used (and the relative
    threshold used, given or chosen from the spectrum, with ``return_tol``; and with
    ``return_space`` last the :class:`~nonaffine.solvers.floppy.FloppySpace` that
    :func:`~nonaffine.solvers.partial.slowest_modes` can reuse, None with the dense method)."""
    n = H.shape[0]
    if method == "auto":
        method = policy.floppy_method(n)
    if method == "dense":
        basis = modal.decompose(H, floppy_tol=floppy_tol, vectors=True)
        out = (basis.h_da[:, basis.floppy_a], method) + ((basis.floppy_tol,) if return_tol else ())
        return out + (None,) if return_space else out
    if method != "shift-invert":
        raise ValueError(f"unknown method {method!r}")
    space = partial.floppy_modes(H, floppy_tol=floppy_tol, max_floppy=n // 2, return_space=True)
    out = (space.basis_da, method) + ((space.floppy_tol,) if return_tol else ())
    return out + (space,) if return_space else out


def trivial_modes(net: Network) -> np.ndarray:
    """Orthonormal (dN, d): the rigid translations in x, y (and z in 3D).

    A rigid rotation is not trivial here: a network that does not wrap around the periodic box
    can turn as a whole, and the shear couple of the drive turns it (it flows).
    """
    n, d = net.n_nodes, net.dimension
    T = np.zeros((d * n, d))
    for c in range(d):
        T[c::d, c] = 1.0
    return T / np.sqrt(n)


def bulk_displacement(P_nk: np.ndarray, tol: float) -> np.ndarray:
    """The displacement (2M,) shared by the largest group of nodes that move alike, i.e. the
    translation of the largest rigid piece in every floppy mode at once.

    Nodes are grouped by a random projection of their rows of ``P_nk`` (node n, its x and y
    displacement in each of the M floppy modes): the largest run of projections within
    ``sqrt(tol)`` of each other, and the group's median row is returned. Unlike the median over
    all nodes this needs no majority, and unlike the mean it leaves the group exactly still.
    """
    n, k = P_nk.shape
    g = np.random.default_rng(0).standard_normal(k)
    s_n = P_nk @ (g / np.linalg.norm(g))
    order = np.argsort(s_n)
    s_sorted = s_n[order]
    end = np.searchsorted(s_sorted, s_sorted + np.sqrt(tol), side="right")
    start = int(np.argmax(end - np.arange(n)))
    return np.median(P_nk[order[start : end[start]]], axis=0)


def relative_motion(net: Network, F_da: np.ndarray, T_dk: np.ndarray, tol: float = DEFAULT_MOTION_TOL) -> np.ndarray:
    """Summed squared motion of each node relative to the rigid bulk over the floppy basis, (N,).

    The translations are projected out first; what is left of the bulk's translation in each
    vector is removed with :func:`bulk_displacement`.
    """
    n = net.n_nodes
    if F_da.shape[1] == 0:
        return np.zeros(n)
    V = F_da - T_dk @ (T_dk.T @ F_da)
    P_nk = V.reshape(n, -1)  # row n: (v_a[2n], v_a[2n+1]) for every mode a, interleaved
    P_nk = P_nk - bulk_displacement(P_nk, tol)[None, :]
    return (P_nk**2).sum(axis=1)


def rigid_part(
    net: Network,
    *,
    floppy_tol: float | None = None,
    motion_tol: float = DEFAULT_MOTION_TOL,
    method: str = "auto",
    max_iterations: int = MAX_ITERATIONS,
    graph: bool | None = None,
) -> tuple[Network, RigidityReport]:
    """The largest rigid part of ``net``: only trivial floppy modes are left.

    Parameters
    ----------
    net : Network
        Any network with a top and a bottom boundary. Its own Hessian (bending included, at
        full strength) decides what is floppy.
    floppy_tol : float
        Relative eigenvalue threshold of a floppy mode; None (default): chosen from the spectrum
        in every round, as everywhere (:func:`nonaffine.solvers.floppy.floppy_threshold`); the
        report gives the largest used.
    motion_tol : float
        A node moves if its summed squared relative motion over the (normalised) floppy basis
        exceeds this (default 1e-8; eigen-solver noise is many orders below).
    method : "auto" | "dense" | "shift-invert"
        How the floppy subspace is found ("auto": :func:`solvers.policy.floppy_method`).
    graph : bool or None
        First remove in every round the parts the constraint graph proves floppy
        (:func:`pendant_parts`, step 0 of the module docstring: the same nodes kept, a much
        smaller floppy space to find). None (default): with the shift-invert method only (the
        dense one is the reference and is cheap).

    Returns
    -------
    (Network, RigidityReport)
        The rigid part (the same object when nothing had to go) and what was done.

    Raises
    ------
    NetworkError
        If no rigid part keeps both a top and a bottom boundary node.
    """
    t0 = time.perf_counter()
    if graph is None:
        graph = (policy.floppy_method(net.n_dof) if method == "auto" else method) == "shift-invert"
    try:
        out = _prune(net, floppy_tol, motion_tol, method, max_iterations, graph)
    except NetworkError:
        if not graph:
            raise
        out = None
    if graph and (out is None or out[0].n_nodes <= out[1]["largest_pendant"]):
        # the graph step's proof needs the largest rigid piece outside the parts it removed
        # (module docstring, step 0): not so here, or it ended in an error: redo without it
        out = _prune(net, floppy_tol, motion_tol, method, max_iterations, False)
    current, info = out
    if current is not net:
        current = replace(
            current,
            meta={
                **current.meta,
                "rigid_part": {
                    "n_nodes_in": net.n_nodes,
                    "removed": list(info["removed"]),
                    "floppy": list(info["floppy"]),
                },
            },
        )
    report = RigidityReport(
        n_nodes_in=net.n_nodes,
        n_nodes_out=current.n_nodes,
        removed_per_iteration=tuple(info["removed"]),
        floppy_per_iteration=tuple(info["floppy"]),
        n_trivial=info["n_trivial"],
        method=info["method"],
        floppy_tol=float(max(info["tols"])),
        motion_tol=motion_tol,
        seconds=time.perf_counter() - t0,
        removed_by_graph_per_iteration=tuple(info["by_graph"]),
        timings=dict(info["timings"]),
        floppy_space=info["floppy_space"],
    )
    return current, report


def _prune(net, floppy_tol, motion_tol, method, max_iterations, graph):
    """The rounds of :func:`rigid_part`: (rigid part, what was done) or NetworkError."""
    n_in = net.n_nodes
    info = dict(
        removed=[],
        floppy=[],
        by_graph=[],
        tols=[],
        n_trivial=2,
        method=method,
        largest_pendant=0,
        floppy_space=None,
        timings={"graph": 0.0, "hessian": 0.0, "floppy space": 0.0, "motion": 0.0},
    )
    clock = info["timings"]
    current = net
    for _ in range(max_iterations):
        n_round = current.n_nodes
        if graph:
            t = time.perf_counter()
            pendant, largest = pendant_parts(current)
            info["by_graph"].append(int(pendant.sum()))
            info["largest_pendant"] = max(info["largest_pendant"], largest)
            if pendant.any():
                current = current.subnetwork(~pendant)
                _check_boundaries(current, n_in)
            clock["graph"] += time.perf_counter() - t
        t = time.perf_counter()
        H = assemble_hessian(current)
        clock["hessian"] += time.perf_counter() - t
        t = time.perf_counter()
        # the last round's space is that of the returned network (nothing is removed after it)
        F_da, info["method"], tol, info["floppy_space"] = floppy_subspace(
            H, floppy_tol=floppy_tol, method=method, return_tol=True, return_space=True
        )
        clock["floppy space"] += time.perf_counter() - t
        info["tols"].append(tol)
        T_dk = trivial_modes(current)
        info["n_trivial"] = T_dk.shape[1]
        info["floppy"].append(F_da.shape[1])
        t = time.perf_counter()
        done = F_da.shape[1] <= T_dk.shape[1]
        if not done:
            moving = relative_motion(current, F_da, T_dk, motion_tol) > motion_tol
            done = not moving.any()  # floppy modes that move no node relative to the bulk: stop
        clock["motion"] += time.perf_counter() - t
        if done:
            if current.n_nodes != n_round:
                info["removed"].append(n_round - current.n_nodes)
            break
        if moving.all():
            raise NetworkError("every node moves in a floppy mode: the network has no rigid part")
        current = current.subnetwork(~moving).largest_component()
        info["floppy_space"] = None  # it was the space of the network before this cut
        info["removed"].append(n_round - current.n_nodes)
        _check_boundaries(current, n_in)
    else:
        raise NetworkError(f"rigid_part did not converge in {max_iterations} rounds")
    return current, info


def _check_boundaries(pruned: Network, n_in: int) -> None:
    if pruned.top_n.size == 0 or pruned.bottom_n.size == 0:
        raise NetworkError(
            f"the rigid part of the network ({pruned.n_nodes} of {n_in} nodes) lost its "
            f"{'top' if pruned.top_n.size == 0 else 'bottom'} boundary: nothing rigid spans the box"
        )


def periodic_rigid_part(net: Network, *, floppy_tol: float | None = None) -> tuple[Network, dict]:
    """The rigid part of a fully periodic gel: :func:`rigid_part`'s rounds
    (remove every node that moves in a floppy mode other than the translations, keep the largest
    component), with "still winds around the cell in y" in place of "keeps its top and bottom".

    Returns the network and ``{"n_nodes_in", "removed", "floppy"}`` (nodes removed and floppy
    modes counted per round; the last count is 2, the translations). NetworkError when the
    rigid part no longer winds in y.
    """
    from ..model.generators.peptide_mapping import winds_in_y

    n_in, removed, floppy = net.n_nodes, [], []
    current = net
    for _ in range(MAX_ITERATIONS):
        F_da, _ = floppy_subspace(assemble_hessian(current), floppy_tol=floppy_tol)
        T_dk = trivial_modes(current)
        floppy.append(int(F_da.shape[1]))
        if F_da.shape[1] <= T_dk.shape[1]:
            break
        moving = relative_motion(current, F_da, T_dk, DEFAULT_MOTION_TOL) > DEFAULT_MOTION_TOL
        if not moving.any():
            break
        if moving.all():
            raise NetworkError("every node moves in a floppy mode: the periodic gel has no rigid part")
        pruned = current.subnetwork(~moving).largest_component()
        removed.append(current.n_nodes - pruned.n_nodes)
        if not winds_in_y(pruned):
            raise NetworkError(
                f"the rigid part of the periodic gel ({pruned.n_nodes} of {n_in} nodes) "
                "no longer winds around the cell in y: nothing rigid percolates"
            )
        current = pruned
    else:
        raise NetworkError(f"the rigid part did not converge in {MAX_ITERATIONS} rounds")
    report = {"n_nodes_in": n_in, "removed": removed, "floppy": floppy}
    if current is not net:
        from dataclasses import replace

        meta = {**current.meta, "rigid_part": report}
        kept = current.atom_id_n - net.atom_id_n[0]  # subnetwork keeps the atom IDs
        for key in ("site_n", "orient_n"):  # per-node lattice data follow the nodes kept
            if key in meta and len(meta[key]) == n_in:
                meta[key] = np.asarray(meta[key])[kept]
        current = replace(current, meta=meta)
    return current, report
