"""The boundary protocol's spectra from a solved response: G'(w), G''(w), Gamma(w) and the
per-node moduli by :mod:`nonaffine.observables.moduli`, with the frequency of the network
picture solved alongside and split off (:func:`drop_last`). Called by
:func:`nonaffine.pipeline.analysis.analyse`, which has chosen the route.

Letters: w frequency, d degree of freedom.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..observables import moduli as obs
from ..observables.results import Spectra
from ..physics.drive import affine_modulus
from ..solvers import SOLVERS


def _say(report, msg):
    if report is not None:
        report(msg)


def boundary_spectra(
    net, problem, drive, omega_w, route, basis, rtol, kept, picture_omega, progress, report, t_hessian, scaling
):
    """(Spectra, U at picture_omega or None) by the route's solver; ``kept`` = (nonaffinity,
    per_node, keep_displacements): what the spectra keep besides G' and G''.

    ``problem`` and ``basis`` are in the scaled units of ``scaling`` (:meth:`ResponseProblem.scaled`),
    ``drive`` and ``omega_w`` in the user's: the solve and every observable are formed in the
    scaled units, and only the reported numbers are scaled back (exactly: powers of two)."""
    nonaffinity, per_node, keep_displacements = kept
    omega_all = np.append(omega_w, picture_omega) if picture_omega is not None else omega_w
    _say(report, f"response at {omega_w.size} frequencies by the {route.solver} solver")
    t = time.perf_counter()
    reuse = basis if route.solver in ("modal", "pencil") else None
    # krylov's subspace gives the field only an absolute accuracy: asked for Gamma, it also
    # converges (or solves exactly) what the per-node non-affinity reads off it (issue 21)
    opts = (
        {"field_error": obs.nonaffinity_field_check(net.dimension)} if nonaffinity and route.solver == "krylov" else {}
    )
    res = SOLVERS[route.solver](problem, scaling.omega(omega_all), rtol=rtol, progress=progress, basis=reuse, **opts)
    t_solve = time.perf_counter() - t
    _say(
        report,
        f"{res.info.solver} solver: achieved error estimate {res.info.error_estimate:.2e} (requested rtol {rtol:g})",
    )
    U_wd = res.U_wd  # scaled units
    if not problem.friction.is_scalar:  # hydrodynamics: the rigid drift is no strain (conventions)
        U_wd = without_translation(U_wd, net.dimension)
    unit = scaling.drive(drive)
    gamma_w = obs.complex_strain(unit, U_wd)
    G1, G2 = (scaling.modulus(G) for G in obs.moduli(unit, gamma_w))
    na = obs.nonaffinity(U_wd, net.dimension) if nonaffinity else None
    pn = obs.per_node_moduli(net, unit, U_wd) if per_node else (None, None)
    pn = tuple(None if G is None else scaling.modulus(G, read_out=False) for G in pn)
    keep = keep_displacements or picture_omega is not None
    spectra = Spectra(
        omega_w=omega_all,
        G_storage_w=G1,
        G_loss_w=G2,
        G_aff=affine_modulus(net, drive),
        gamma_w=scaling.strain(gamma_w),
        nonaffinity_w=na.mean_w if na else None,
        nonaffinity_weighted_w=na.weighted_w if na else None,
        n_excluded_w=na.n_excluded_w if na else None,
        G_storage_per_node_w=pn[0],
        G_loss_per_node_w=pn[1],
        drive=drive,
        drag=_user_drag(problem, scaling),
        info=res.info,
        U_wd=scaling.displacement(U_wd) if keep else None,
        timings={"hessian": t_hessian, "solve": t_solve},
    )
    if picture_omega is None:
        return spectra, None
    U_picture = spectra.U_wd[-1]
    spectra = drop_last(spectra)
    return (replace(spectra, U_wd=U_wd[:-1]) if keep_displacements else spectra), U_picture


def _user_drag(problem, scaling) -> float:
    """zeta in the user's units (the reference drag of a friction operator, which is not scaled)."""
    fr = problem.friction
    return float(np.ldexp(fr.zeta, scaling.e_Z)) if fr.is_scalar else fr.drag


def drop_last(s: Spectra) -> Spectra:
    """The spectra without their last frequency (the network picture's)."""
    cut = lambda a: None if a is None else a[:-1]  # noqa: E731
    return replace(
        s,
        omega_w=s.omega_w[:-1],
        G_storage_w=s.G_storage_w[:-1],
        G_loss_w=s.G_loss_w[:-1],
        gamma_w=s.gamma_w[:-1],
        nonaffinity_w=cut(s.nonaffinity_w),
        nonaffinity_weighted_w=cut(s.nonaffinity_weighted_w),
        n_excluded_w=cut(s.n_excluded_w),
        G_storage_per_node_w=cut(s.G_storage_per_node_w),
        G_loss_per_node_w=cut(s.G_loss_per_node_w),
        U_wd=None,
    )


def without_translation(U_wd: np.ndarray, d: int) -> np.ndarray:
    """U with each frequency's rigid translation (the mean displacement of all nodes, per
    direction) removed. Under a friction operator (RPY) the exact response to a balanced drive
    translates rigidly (M f has a mean velocity; H sees no translation), and the boundary
    read-out would count it as strain when n_top != n_bottom (docs/conventions.md, "Strain")."""
    U = U_wd.reshape(U_wd.shape[0], -1, d)
    return (U - U.mean(axis=1, keepdims=True)).reshape(U_wd.shape)
