"""Observables and verdicts (``na.analysis``): what the workflows measure on responses, modes
and ensembles.

Thin wrappers of :mod:`nonaffine.observables.moduli`, :mod:`nonaffine.observables.mode_energy`,
:mod:`nonaffine.observables.verdicts` and :mod:`nonaffine.pipeline.aggregate`; the numbers are
theirs. Shapes: w frequency, d degree of freedom (d N), a mode.
"""

from __future__ import annotations

import numpy as np

from ..pipeline.aggregate import FIT_NAMES  # noqa: F401  (the per-member fit numbers: ensemble_fits.csv's columns)


def moduli(drive, U_wd) -> tuple[np.ndarray, np.ndarray]:
    """G'(w) and G''(w) of boundary-drive responses.

    Parameters
    ----------
    drive : Drive
        The boundary drive the responses answer (:func:`nonaffine.api.numerics.shear_drive`).
    U_wd : (n_omega, d N) complex
        Displacements per unit force amplitude, one row per frequency.

    Returns
    -------
    (G_storage_w, G_loss_w) : two (n_omega,) float
        From the complex strain gamma* = U . r read out at the boundary rows (docs/conventions.md):
        G' = sigma gamma' / |gamma|^2, G'' = sigma gamma'' / |gamma|^2; modulus units.
    """
    from ..observables import moduli as obs

    return obs.moduli(drive, obs.complex_strain(drive, U_wd))


def nonaffinity(U_wd, dimension: int = 2):
    """Gamma(w): the mean over nodes of |U_perp|^2 / |U|^2, and its weighted form.

    Parameters
    ----------
    U_wd : (n_omega, d N) complex
        Displacements, one row per frequency.
    dimension : int
        d, the components per node (2 or 3); U_perp is U_y (and U_z).

    Returns
    -------
    NonAffinity
        ``mean_w`` (n_omega,) the paper's Gamma (nodes weighted by |U_i|^2 / (|U_i|^2 +
        (1e-6 max |U|)^2), docs/conventions.md), ``weighted_w`` (n_omega,) sum |U_perp|^2 /
        sum |U|^2, ``n_excluded_w`` (n_omega,) nodes below 1e-6 max |U|; dimensionless.
    """
    from ..observables.moduli import nonaffinity as _nonaffinity

    return _nonaffinity(U_wd, dimension)


def relaxation_times(lambda_a, drag: float) -> np.ndarray:
    """tau_a = zeta / lambda_a.

    Parameters
    ----------
    lambda_a : (n_modes,) float
        Eigenvalues, energy / length^2.
    drag : float
        zeta, force / velocity.

    Returns
    -------
    (n_modes,) float
        Relaxation times (time); inf where lambda_a <= 0 (floppy modes).
    """
    from ..observables.moduli import relaxation_times as _relaxation_times

    return _relaxation_times(lambda_a, drag)


def inverse_participation(h_da, dimension: int = 2) -> np.ndarray:
    """IPR_a = sum_i |h_ai|^4 / (sum_i |h_ai|^2)^2, |h_ai|^2 node i's squared length in mode a.

    Parameters
    ----------
    h_da : (d N, n_modes) float
        Mode vectors (any normalisation).
    dimension : int
        d, the components per node.

    Returns
    -------
    (n_modes,) float
        1 for a mode on one node, 1/N for a uniform one.
    """
    from ..observables.moduli import inverse_participation as _ipr

    return _ipr(h_da, dimension)


def participation_ratio(ipr_a, n_nodes: int) -> np.ndarray:
    """PR_a = 1 / (N IPR_a).

    Parameters
    ----------
    ipr_a : (n_modes,) float
        Inverse participation ratios (:func:`inverse_participation`).
    n_nodes : int
        N.

    Returns
    -------
    (n_modes,) float
        1 for a uniform (delocalised) mode, 1/N for a mode on one node.
    """
    from ..observables.moduli import participation_ratio as _pr

    return _pr(ipr_a, n_nodes)


def main_peak(hist) -> float | None:
    """tau_m: the fast interior maximum of a relaxation-time density (the paper's fast peak).

    Parameters
    ----------
    hist : Histogram
        A density per decade of tau (``Modes.distribution()``, a KPM density's ``histogram``).

    Returns
    -------
    float or None
        The bin centre of the peak (time), or None when the density has no interior maximum
        (:func:`nonaffine.observables.moduli.main_peak` states the rule).
    """
    from ..observables.moduli import main_peak as _main_peak

    return _main_peak(hist)


def bending_share(net, h_da) -> np.ndarray:
    """The bending energy over the total energy of each mode, h^T H_bend h / h^T H h.

    Parameters
    ----------
    net : Network
    h_da : (d N, n_modes) float
        Mode vectors (any normalisation).

    Returns
    -------
    (n_modes,) float
        In [0, 1] (up to round-off); NaN where h^T H h is round-off (floppy modes).
    """
    from ..observables.mode_energy import bending_share as _bending_share

    return _bending_share(net, h_da)


def mode_energies(net, *, drag: float = 1.0, floppy_tol: float | None = None):
    """All modes of ``net`` (dense) with their bending share, and the kappa = 0 spectrum.

    Parameters
    ----------
    net : Network
    drag : float
        zeta, force / velocity.
    floppy_tol : float or None
        Relative floppy threshold of each spectrum; None: chosen from it.

    Returns
    -------
    ModeEnergies
        ``tau_a`` and ``bending_share_a`` (n_modes,), ``n_floppy``, ``tau0_a`` (n_modes,, bending
        off), ``n_floppy0``; ``band_share(lo, hi)`` gives (count, median share) of modes with
        lo <= tau < hi. (:func:`nonaffine.observables.mode_energy.mode_energies`.)
    """
    from ..observables.mode_energy import mode_energies as _mode_energies

    return _mode_energies(net, drag=drag, floppy_tol=floppy_tol)


def bimodal_verdict(tau_a, tau0_a, *, n_modes: int | None = None):
    """Is the relaxation-time density bimodal, with a slow peak that vanishes at kappa = 0? (issue 13)

    Parameters
    ----------
    tau_a : (n_modes,) float
        Relaxation times of every mode with bending (inf for floppy ones).
    tau0_a : (n_modes,) float
        The same network's relaxation times at kappa = 0.
    n_modes : int, optional
        The normaliser of the weights (default ``len(tau_a)``).

    Returns
    -------
    BimodalVerdict
        ``holds``, ``reason``, ``significance``, ``slow_weight``, ``fast_interior``, ...; the
        criterion is :func:`nonaffine.observables.verdicts.bimodal_verdict`'s, fixed before the runs.
    """
    from ..observables.verdicts import bimodal_verdict as _bimodal

    return _bimodal(tau_a, tau0_a, n_modes=n_modes)


def softening_verdict(G0_early, G0_late, *, min_seeds: int | None = None, level: float | None = None):
    """Does G0 fall from the early to the late age? Paired by seed (issue 13).

    Parameters
    ----------
    G0_early, G0_late : (n_seeds,) float
        G0 of the same seeds at the two ages (NaN or <= 0 for a failed member: left out).
    min_seeds : int, optional
        Fewest paired seeds for a verdict (default: the criterion's).
    level : float, optional
        Confidence level of the interval (default: the criterion's 0.95).

    Returns
    -------
    SofteningVerdict
        ``softens``, ``verdict``, ``ratio`` (geometric mean late / early), ``low``, ``high``, ``n``.
    """
    from ..observables import verdicts

    return verdicts.softening_verdict(
        G0_early,
        G0_late,
        min_seeds=verdicts.MIN_SEEDS if min_seeds is None else min_seeds,
        level=verdicts.LEVEL if level is None else level,
    )


def units_comparison(
    omega_w,
    G_w,
    *,
    mcs: int = 4**6,
    drag: float = 1.0,
    E_f_sim: float = 1.0,
    viscosity: float = 1e-3,
    bead_radius: float = 1e-8,
):
    """One G'(w) sweep in simulation units against the paper's plateau and threshold at ``mcs``.

    Parameters
    ----------
    omega_w : (n_omega,) float
        Frequencies, 1 / time.
    G_w : (n_omega,) float
        G'(w), the network's modulus units.
    mcs : int
        The age the paper's numbers are read at.
    drag, E_f_sim : float
        zeta and the fibre modulus the network was built with (simulation units).
    viscosity, bead_radius : float
        nu (Pa s) and a (m) of the experimental units.

    Returns
    -------
    UnitsComparison
        ``G0_sim``, ``omega_star_fit``, ``omega_star_rise``, ``disagree``, ``ratio_fit`` and
        ``ratio_rise`` (G0 / (nu w*), E_f-free), ``E_f_for_G0``, ``E_f_for_omega`` (Pa).
    """
    from ..observables.verdicts import units_comparison as _units

    return _units(omega_w, G_w, mcs=mcs, drag=drag, E_f_sim=E_f_sim, viscosity=viscosity, bead_radius=bead_radius)


def groups(results) -> dict:
    """The members of an ensemble by grid point.

    Parameters
    ----------
    results : sequence of MemberResult
        ``na.ensemble(...).results``.

    Returns
    -------
    dict
        {(xi, mcs): [MemberResult, ...]} in grid order.
    """
    from ..pipeline.aggregate import groups as _groups

    return _groups(results)


def group_curves(members, units) -> dict:
    """Mean and std over ``members`` of every curve of an ensemble group, with experimental-unit axes.

    Parameters
    ----------
    members : sequence of MemberResult
        The successful members of one group (``r.ok``).
    units : ExperimentalUnits

    Returns
    -------
    dict
        ``omega`` and ``omega_rad_per_s`` (n_omega,), ``tau`` and ``tau_s`` (n_bins,), and
        ``{name}_mean`` / ``{name}_std`` / ``{name}_members`` of G'/G_aff, G''/G_aff, Gamma,
        G' in Pa, the relaxation densities, IPR and PR; ``n_members``.
    """
    from ..pipeline.aggregate import group_curves as _group_curves

    return _group_curves(members, units)


def member_fits(member, units, *, drag: float = 1.0, E_f_sim: float = 1.0) -> dict:
    """The fit numbers of one ensemble member (the row of ensemble_fits.csv).

    Parameters
    ----------
    member : MemberResult
    units : ExperimentalUnits
    drag, E_f_sim : float
        The scene's zeta and fibre modulus (for the E_f-free ratio and the calibrated E_f).

    Returns
    -------
    dict
        Every name of :data:`FIT_NAMES` (G0/G_aff, G0 in Pa, w* both ways, delta, Gamma0, tau_m,
        in simulation and experimental units) and the comparison with the paper
        (``G0_over_nu_omega_star``, ``E_f_for_paper_G0_Pa``, ...).
    """
    from ..pipeline.aggregate import member_fits as _member_fits

    return _member_fits(member, units, drag=drag, E_f_sim=E_f_sim)


__all__ = [
    "FIT_NAMES",
    "bending_share",
    "bimodal_verdict",
    "group_curves",
    "groups",
    "inverse_participation",
    "main_peak",
    "member_fits",
    "mode_energies",
    "moduli",
    "nonaffinity",
    "participation_ratio",
    "relaxation_times",
    "softening_verdict",
    "units_comparison",
]
