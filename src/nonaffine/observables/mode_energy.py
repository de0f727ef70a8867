"""Which energy each normal mode stores: the bending share, and the kappa = 0 control.

For a mode ``h_a`` of the Hessian ``H = H_stretch + H_bend`` (assembled term by term,
:func:`nonaffine.physics.hessian.assemble_hessian` with ``terms=``) the elastic energy of a small
displacement ``eps h_a`` is ``(eps^2 / 2) h_a^T H h_a``, and its bending part is
``(eps^2 / 2) h_a^T H_bend h_a``. The **bending share**

.. math:: b_a = \\frac{h_a^T H_{bend} h_a}{h_a^T H h_a} \\in [0, 1]

(at a stress-free state both terms are positive semi-definite) is 0 for a mode that only
stretches bonds and 1 for a mode that only bends fibres. It is undefined (NaN) for a floppy
mode (``h^T H h = 0``). "Slow modes are bending modes" is then a measurement: the share of the
modes in each band of tau.

The **kappa = 0 control** is the spectrum of the same network with every bending term switched
off (``bending_scale = 0``), with its floppy modes counted: modes held only by bending become
floppy there (tau = inf) and leave every finite-tau band.

Shares of any subset of bonds (e.g. the crosslink braces of the fibre mapping,
``meta["kind_b"] == 1``) come from :func:`bond_share`.

Letters: d degree of freedom, a mode, b bond.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..model.network import Network
from ..physics.hessian import assemble_hessian
from ..physics.terms import bend, stretch
from ..solvers import modal
from .moduli import relaxation_times


def _quadratic(H, h_da) -> np.ndarray:
    """h_a^T H h_a for every column, (M,)."""
    return np.einsum("da,da->a", h_da, H @ h_da)


def bending_share(net: Network, h_da: np.ndarray, *, r_nc=None) -> np.ndarray:
    """Bending energy over total energy of each mode, (M,); NaN where the total is round-off.

    Parameters
    ----------
    net : Network
    h_da : (dN, M) float
        Mode vectors (any normalisation).
    r_nc : (N, d) float, optional
        Configuration at which H is taken (default the network's own).

    Returns
    -------
    (M,) float in [0, 1] (up to round-off), NaN for modes with ``h^T H h`` below
    ``1e-12 |H| |h|^2`` (floppy).
    """
    h = np.asarray(h_da, float)
    if h.ndim == 1:
        h = h[:, None]
    H_s = assemble_hessian(net, r_nc, terms=(stretch,))
    H_b = assemble_hessian(net, r_nc, terms=(bend,))
    e_b = _quadratic(H_b, h)
    e_t = _quadratic(H_s, h) + e_b
    scale = max(_norm(H_s) + _norm(H_b), np.finfo(float).tiny) * (h * h).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(e_t > 1e-12 * scale, e_b / np.where(e_t > 0, e_t, 1.0), np.nan)


def bond_share(net: Network, h_da: np.ndarray, mask_b: np.ndarray, *, r_nc=None) -> np.ndarray:
    """Energy of the bonds ``mask_b`` (B,) bool over the total energy of each mode, (M,)."""
    h = np.asarray(h_da, float)
    if h.ndim == 1:
        h = h[:, None]
    mask_b = np.asarray(mask_b, bool)
    sub = replace(net, k_b=np.where(mask_b, net.k_b, 0.0))
    e_sub = _quadratic(assemble_hessian(sub, r_nc, terms=(stretch,)), h)
    H = assemble_hessian(net, r_nc)
    e_t = _quadratic(H, h)
    scale = max(_norm(H), np.finfo(float).tiny) * (h * h).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(e_t > 1e-12 * scale, e_sub / np.where(e_t > 0, e_t, 1.0), np.nan)


def _norm(H) -> float:
    return float(abs(H).max()) if H.nnz else 0.0


@dataclass(frozen=True)
class ModeEnergies:
    """All modes of a network with their bending share, and the kappa = 0 control.

    Attributes
    ----------
    tau_a : (dN,) float            relaxation times zeta / lambda_a (inf for floppy modes)
    bending_share_a : (dN,) float  bending energy / total energy (NaN for floppy modes)
    n_floppy : int                 floppy modes with bending (incl. the rigid translations)
    tau0_a : (dN,) float           relaxation times of the same network at kappa = 0
    n_floppy0 : int                floppy modes at kappa = 0
    floppy_tol, floppy_tol0 : float  relative thresholds used
    n_dof : int
    """

    tau_a: np.ndarray
    bending_share_a: np.ndarray
    n_floppy: int
    tau0_a: np.ndarray
    n_floppy0: int
    floppy_tol: float
    floppy_tol0: float
    n_dof: int

    def band_share(self, lo: float, hi: float) -> tuple[int, float]:
        """(modes with lo <= tau < hi, their mean bending share)."""
        sel = (self.tau_a >= lo) & (self.tau_a < hi)
        return int(sel.sum()), float(np.nanmean(self.bending_share_a[sel])) if sel.any() else float("nan")


def mode_energies(net: Network, *, drag: float = 1.0, floppy_tol: float | None = None) -> ModeEnergies:
    """Dense modes of ``net`` with their bending share, and the kappa = 0 spectrum.

    The floppy threshold (None: chosen from each spectrum, docs/conventions.md "Modes") is
    applied to each spectrum on its own. Dense: up to ``modal.MAX_DENSE_DOF`` degrees of freedom.
    """
    H_s = assemble_hessian(net, terms=(stretch,))
    H_b = assemble_hessian(net, terms=(bend,))
    basis = modal.decompose(H_s + H_b, floppy_tol=floppy_tol, vectors=True)
    share = bending_share(net, basis.h_da)
    share = np.where(basis.floppy_a, np.nan, share)
    basis0 = modal.decompose(H_s, floppy_tol=floppy_tol, vectors=False)
    return ModeEnergies(
        tau_a=relaxation_times(basis.lambda_a, drag),
        bending_share_a=share,
        n_floppy=basis.n_floppy,
        tau0_a=relaxation_times(basis0.lambda_a, drag),
        n_floppy0=basis0.n_floppy,
        floppy_tol=basis.floppy_tol,
        floppy_tol0=basis0.floppy_tol,
        n_dof=net.n_dof,
    )
