"""The affine-solvent (bulk) sweep on a route already chosen.

The physics (Xi, G_A, the static solve u* = H^+ Xi, the cancellation-free G(0)) is
:mod:`nonaffine.physics.bulk`; this module runs the frequency sweep on it and builds the
:class:`~nonaffine.observables.results.BulkSpectra` value.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..model.network import Network
from ..observables.results import BulkSpectra
from ..physics.bulk import PROTOCOL, AffineResponse, _solve, _static, nonaffinity_bulk, scaled_norm
from ..physics.problem import ldexp
from ..solvers import modal


def sweep(
    net: Network,
    H,
    aff: AffineResponse,
    omega_w: np.ndarray,
    *,
    solver: str,
    drag: float,
    solvent_viscosity: float = 0.0,
    rtol: float = 1e-6,
    floppy_tol: float | None = None,
    bending_scale: float = 1.0,
    basis: modal.ModalBasis | None = None,
    keep_displacements: bool = False,
    progress: bool = False,
):
    """The bulk sweep on a route already chosen (``solver``: "modal" with its ``basis`` of H,
    with vectors; "direct" or "krylov"): the static part u*, G(0), then the response to Xi read
    out on u*. Called by :func:`nonaffine.pipeline.analysis.analyse`. Returns (BulkSpectra, the
    ResponseProblem solved: drive Xi, read-out u*)."""
    from ..physics.problem import bulk_problem

    timings = {}
    V, xi = aff.volume, aff.xi_d
    name = solver
    if name == "modal" and basis is None:
        raise InputError("the modal route of the affine-solvent sweep needs the eigen-decomposition of H")
    t = time.perf_counter()
    st = _static(net, H, aff, basis if name == "modal" else None, rtol, bending_scale)
    u, du, G0, g0_err_abs = st.u_d, st.du_d, st.G_static, st.error_abs
    eps = np.finfo(float).eps
    timings["static"] = time.perf_counter() - t
    t = time.perf_counter()
    problem = bulk_problem(H, xi, drag=drag, u_d=u, dimension=net.dimension, floppy_tol=floppy_tol)
    # solved and read out in the problem's own units (ResponseProblem.scaled), scaled back once
    scaled, sc = problem.scaled()
    basis_s = sc.basis(basis, to_user=False)
    U_wd, info, basis_out = _solve(scaled, name, sc.omega(omega_w), rtol=rtol, basis=basis_s, progress=progress)
    timings["solve"] = time.perf_counter() - t
    wz = sc.omega(omega_w) * scaled.friction.zeta  # w' zeta' = w zeta / 2^e_H
    if name == "modal":
        # refused above without a basis; the modal solve refused one without vectors (SolverError)
        assert basis_s is not None and basis_s.h_da is not None
        live = ~basis_s.floppy_a
        lam = basis_s.lambda_a[live]
        x2 = (basis_s.h_da[:, live].T @ scaled.f_d) ** 2
        den = lam[None, :] ** 2 + wz[:, None] ** 2
        dG1 = (x2[None, :] * wz[:, None] ** 2 / (lam[None, :] * den)).sum(axis=1)
        dG2 = (x2[None, :] * wz[:, None] / den).sum(axis=1)
        e = 2 * sc.e_f - sc.e_H  # Xi . (H + i w zeta)^-1 Xi = 2^(2 e_f - e_H) of the scaled one
    else:
        c = U_wd @ scaled.r_d  # u*' . (H' + i w' zeta')^-1 Xi'
        dG1, dG2 = -wz * c.imag, wz * c.real
        e = sc.e_f + sc.e_r  # w zeta u* . U = 2^(e_H + e_f - e_H + e_r) of the scaled one
    dG1, dG2 = ldexp(dG1, e) / V, ldexp(dG2, e) / V
    # |dU|^2 = 2^(2 (e_f - e_H)) |dU'|^2, scaled back on its square root (no overflow on the way)
    gamma_bulk = ldexp(np.sqrt(nonaffinity_bulk(net, U_wd)), sc.e_f - sc.e_H) ** 2
    U_wd = sc.displacement(U_wd)
    G1 = G0 + dG1
    G2 = dG2 + omega_w * solvent_viscosity
    # relative errors: the static part, the solver's (on u* . U, module docstring) and u*'s own
    rel_u = float(scaled_norm(du) / max(scaled_norm(u), np.finfo(float).tiny))
    sol_err = info.extra.get("error_w", np.full(omega_w.size, info.error_estimate))
    sol_err = np.broadcast_to(np.asarray(sol_err, float), omega_w.shape)
    # absolute error bounds of G' and G'', relative to |G*| (the contract: rtol of |G*| itself)
    a1 = g0_err_abs + (sol_err + rel_u) * np.abs(dG1)
    a2 = (sol_err + rel_u) * np.abs(dG2)
    if not np.abs(xi).max() > 0:
        a1, a2 = np.full(omega_w.size, 10 * eps * abs(G0 or aff.G_A)), np.zeros(omega_w.size)
    mag = np.hypot(G1, G2)
    with np.errstate(divide="ignore", invalid="ignore"):
        error_w = np.where(mag > 0, np.maximum(a1, a2) / mag, np.inf)
    info = replace(
        info,
        extra={
            **info.extra,
            "protocol": PROTOCOL,
            "G_static_error": g0_err_abs,
            "pseudo_inverse_correction": rel_u,
            "static_factorization": st.backend,
        },
    )
    spectra = BulkSpectra(
        omega_w=omega_w,
        G_storage_w=G1,
        G_loss_w=G2,
        G_aff=aff.G_A,
        G_static=G0,
        G_static_naive=st.G_naive,
        nonaffinity_bulk_w=gamma_bulk,
        error_w=error_w,
        drag=drag,
        solvent_viscosity=float(solvent_viscosity),
        info=info,
        affine=aff,
        dimension=net.dimension,
        U_wd=U_wd if keep_displacements else None,
        timings=timings,
    )
    if name != "modal" and error_w.max() > rtol:
        import warnings

        warnings.warn(
            f"affine-solvent: estimated error {error_w.max():.1e} is above rtol {rtol:g}", RuntimeWarning, stacklevel=2
        )
    return spectra, problem


__all__ = ["sweep"]
