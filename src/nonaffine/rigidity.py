"""The rigid part of a network: remove every node that moves in a non-trivial floppy mode.

A floppy mode (|lambda_a| <= floppy_tol lambda_max, docs/conventions.md "Modes"; by default
floppy_tol is chosen from the spectrum, :func:`nonaffine.solvers.floppy.floppy_threshold`, the
same policy as every solver's) only flows: it has
u'_a = 0 and u''_a = f_a / (zeta w), so when the boundary drive has a component on it the strain
diverges as w -> 0 and G' -> 0 instead of showing the plateau of a solid. Peptide networks
(:func:`nonaffine.generators.peptide.snapshot_to_network`) have such parts even after pruning to
the largest biconnected block: a peptide held by one central spring, a dangling fibre, a ring of
rigid pieces joined by single hinges. This module finds them from the floppy subspace of H
itself, so it applies to any network, whatever made it.

Algorithm (:func:`rigid_part`), repeated until only trivial modes are left:

1. The floppy subspace F of H: dense ``eigh`` up to ``DENSE_MAX_DOF`` degrees of freedom,
   shift-invert block Krylov with a slightly negative shift above (:mod:`nonaffine.solvers.partial`).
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

The count of floppy modes after the last step (2, the translations) is reported; the
boundary drive with ``balance = true`` then has no component on any of them, so
``SolveInfo.floppy_force_fraction`` vanishes to round-off and G' has a plateau.

Letters: n node, d degree of freedom (2N), a mode.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .errors import NetworkError
from .hessian import assemble_hessian
from .network import Network
from .solvers import modal, partial, policy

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
        return (f"rigid part: {self.n_nodes_out} of {self.n_nodes_in} nodes kept in {self.iterations} "
                f"rounds ({self.method}); floppy modes {list(self.floppy_per_iteration)}, "
                f"{self.n_trivial} trivial")


def floppy_subspace(H, *, floppy_tol: float | None = None, method: str = "auto",
                    return_tol: bool = False):
    """Orthonormal basis (2N, M) of the floppy modes of H and the method used (and the relative
    threshold used, given or chosen from the spectrum, with ``return_tol``)."""
    n = H.shape[0]
    if method == "auto":
        method = policy.floppy_method(n)
    if method == "dense":
        basis = modal.decompose(H, floppy_tol=floppy_tol, vectors=True)
        out = basis.h_da[:, basis.floppy_a], method
        return (*out, basis.floppy_tol) if return_tol else out
    if method != "shift-invert":
        raise ValueError(f"unknown method {method!r}")
    pm = partial.slowest_modes(H, 1, floppy_tol=floppy_tol, vectors=True, max_floppy=n // 2)
    out = pm.h_da[:, pm.floppy_a], method
    return (*out, pm.floppy_tol) if return_tol else out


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
    return np.median(P_nk[order[start:end[start]]], axis=0)


def relative_motion(net: Network, F_da: np.ndarray, T_dk: np.ndarray,
                    tol: float = DEFAULT_MOTION_TOL) -> np.ndarray:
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


def rigid_part(net: Network, *, floppy_tol: float | None = None,
               motion_tol: float = DEFAULT_MOTION_TOL, method: str = "auto",
               max_iterations: int = MAX_ITERATIONS) -> tuple[Network, RigidityReport]:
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
    n_in = net.n_nodes
    removed, floppy_counts = [], []
    used = method
    n_trivial = 2
    current = net
    tols = []
    for _ in range(max_iterations):
        H = assemble_hessian(current)
        F_da, used, tol = floppy_subspace(H, floppy_tol=floppy_tol, method=method, return_tol=True)
        tols.append(tol)
        T_dk = trivial_modes(current)
        n_trivial = T_dk.shape[1]
        floppy_counts.append(F_da.shape[1])
        if F_da.shape[1] <= n_trivial:
            break
        moving = relative_motion(current, F_da, T_dk, motion_tol) > motion_tol
        if not moving.any():  # floppy modes that move no node relative to the bulk: stop
            break
        if moving.all():
            raise NetworkError("every node moves in a floppy mode: the network has no rigid part")
        pruned = current.subnetwork(~moving).largest_component()
        removed.append(current.n_nodes - pruned.n_nodes)
        if pruned.top_n.size == 0 or pruned.bottom_n.size == 0:
            raise NetworkError(
                f"the rigid part of the network ({pruned.n_nodes} of {n_in} nodes) lost its "
                f"{'top' if pruned.top_n.size == 0 else 'bottom'} boundary: nothing rigid spans the box")
        current = pruned
    else:
        raise NetworkError(f"rigid_part did not converge in {max_iterations} rounds")
    if current is not net:
        current = replace(current, meta={**current.meta, "rigid_part": {
            "n_nodes_in": n_in, "removed": list(removed), "floppy": list(floppy_counts)}})
    report = RigidityReport(n_nodes_in=n_in, n_nodes_out=current.n_nodes,
                            removed_per_iteration=tuple(removed),
                            floppy_per_iteration=tuple(floppy_counts), n_trivial=n_trivial,
                            method=used, floppy_tol=float(max(tols)), motion_tol=motion_tol,
                            seconds=time.perf_counter() - t0)
    return current, report
