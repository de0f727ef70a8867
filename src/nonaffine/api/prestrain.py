"""Strained networks: the quasi-static shear path and the linear response about each state
(``na.prestrain``; docs/prestrain.md). A thin wrapper of :mod:`nonaffine.pipeline.prestrain`."""

from __future__ import annotations

from ..model.network import Network
from ..observables.results import PrestrainResult


def prestrain(
    net: Network,
    strains=None,
    *,
    prestress=None,
    protocol: str = "affine-solvent",
    minimiser: str = "newton",
    omega=None,
    drag: float = 1.0,
    solvent_viscosity: float = 0.0,
    solver: str = "auto",
    rtol: float = 1e-6,
    gtol: float = 1e-10,
    max_iter: int = 200,
    predictor: str = "tangent",
    perturbation: float = 1e-6,
    seed: int = 0,
    jump_rtol: float = 1e-2,
    min_step: float = 1e-5,
    out=None,
    source: str | None = None,
    inputs=(),
    figures: bool = True,
    report=None,
) -> PrestrainResult:
    """Follow a simple-shear strain path of a fully periodic network (or a prestress path of a
    strip, ``protocol="boundary"``) and compute the response about each state.

    Each state is the energy minimum reached from the previous one sheared affinely to the next
    strain (Lees-Edwards tilt xy = tilt_0 + gamma L_y, constant box); about each state that is a
    minimum, the affine-solvent spectra (``na.spectra(state, omega, protocol="affine-solvent")``)
    at ``omega``. docs/prestrain.md defines every column.

    Parameters
    ----------
    net : Network
        Fully periodic (``box_y``; ``generate ... periodic=True`` or a data file read as periodic).
    strains : sequence of float
        Non-negative, strictly increasing and finite; 0 is prepended if absent. The
        affine-solvent protocol only.
    prestress : sequence of float or None
        The boundary protocol's static shear stresses sigma_0 (non-negative, strictly
        increasing, finite; 0 prepended): a dead load along x on the strip's boundary rows in
        the balanced drive's pattern, sigma_0 = f_s n_top / L_x. Each state's strain is the
        drive's read-out with the reference heights, K = d sigma / d gamma, and the response
        about it is the balanced boundary drive's (docs/prestrain.md).
    protocol : {"affine-solvent", "boundary"}
        The strain-controlled periodic cell (``strains``), or the stress-controlled strip
        (``prestress``; refused when the load has a part on a floppy mode).
    minimiser : {"newton", "lammps"}
        The minimiser, by name: the in-process trust-region Newton, or the in-process LAMMPS
        session.
    omega : sequence of float or None
        Frequencies (1 / time) of the response about each state; None: no spectra (the static
        quantities of each state only).
    drag : float
        zeta, force / velocity.
    solvent_viscosity : float
        eta_s of the affine solvent (adds i w eta_s to G*); 0: off.
    solver : str
        The response route ("auto": the policy decides; "modal", "direct", "krylov").
    rtol : float
        Requested relative accuracy of K and of the spectra; a state above it is flagged
        ``response-error`` in its status.
    gtol : float
        The convergence rule max_i |dE/dr_i| <= gtol k l0 (k, l0 the median bond stiffness and
        rest length).
    max_iter : int
        The minimiser's iteration limit per state.
    predictor : {"tangent", "affine"}
        Start of each state: the previous one sheared affinely, plus d gamma u* ("tangent").
    perturbation, seed : float, int
        Every start gets a random displacement of rms ``perturbation`` median rest lengths
        (numpy default_rng(seed)), so that each state is a real minimisation.
    jump_rtol, min_step : float
        The jump rule (energy change against the corrected trapezoid rule) and the smallest
        refined step below which a state is accepted and flagged ``jump``.
    out : path or None
        Also write the output set there (strain_sweep.csv, spectra.csv, results.h5, figures,
        states/state_NNN.data; whole or not at all, checked and locked before any work).
    source : str or None
        The network's name in the files' headers (default "<network>").
    inputs : sequence of path
        Files the run read, which the output set must not replace.
    figures : bool
        Write the figures with ``out``.
    report : callable(str) or None
        Receives one line per state.

    Returns
    -------
    PrestrainResult
        The states, their networks and spectra; ``complete`` is False when a failure (not
        converged, saddle) ended the path (its last row), and ``exit_status`` is then 3.
    """
    import numpy as np

    from ..pipeline.prestrain import PrestrainPlan, execute, run_prestrain

    def values(v):
        return () if v is None else tuple(float(g) for g in np.atleast_1d(np.asarray(v, dtype=float)).reshape(-1))

    plan = PrestrainPlan(
        network=net,
        strains=values(strains),
        prestresses=values(prestress),
        protocol=protocol,
        minimiser=minimiser,
        gtol=gtol,
        max_iter=max_iter,
        jump_rtol=jump_rtol,
        min_step=min_step,
        predictor=predictor,
        perturbation=perturbation,
        seed=seed,
        omega=None if omega is None else tuple(float(w) for w in np.atleast_1d(np.asarray(omega, dtype=float))),
        drag=drag,
        solvent_viscosity=solvent_viscosity,
        solver=solver,
        rtol=rtol,
    )
    if out is None:
        return execute(plan, report=report)
    return run_prestrain(plan, out, source=source or "<network>", inputs=inputs, report=report, figures=figures)


__all__ = ["prestrain"]
