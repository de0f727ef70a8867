"""The rigid translations, taken out exactly: every route solves on their complement.

Every energy term depends only on differences of node positions, so the d uniform translations
t_c (c = x, y[, z]) are exact null vectors of H, and with a scalar friction zeta I they are
eigenvectors of H + i w zeta with eigenvalue i w zeta. A drive without net force (the balanced
drive, the bulk protocol's Xi) has no component on them, so the exact response has none either.

The numerical response does: a solve's round-off puts a component of the order of eps ||H|| ||U||
on them, amplified by 1 / (w zeta) at low frequency, and the paper's strain read-out
(docs/conventions.md: the mean of U_ix / (y_i - Y_M) over the boundary nodes) is not blind to a
translation when the top and bottom counts differ (r . t_x = sum_i 1/(y_i - Y_M) / N_b != 0).
Measured on a fibre-mapped peptide gel (L = 40, welded, rigid part, 932 dof, balanced drive):
G'' at w = 1e-9 was off by 2.9e-4 (direct, whose residual said 7.8e-12) and 3.3e-4 (modal),
against 1e-12 after the projection, both checked by refinement with residuals in long double.

So for a drive with zero net force (to its own round-off) and a scalar friction the route gets
the problem with the read-out r projected on the complement of the translations (where it has a
part on them), and its response is projected, U = P U_route with P = 1 - T T^T, at the frequencies where its component on
the translations is above U's own round-off (:func:`remove_drift`). This is exact (the exact U
is in the complement) and changes nothing else. It is applied only where the translations are null vectors of H to
round-off (``||H T|| <= NULL_TOL n eps ||H||``): a Hessian by finite differences (LAMMPS,
phonopy) is not exactly translation invariant, and is solved as given.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

NULL_TOL = 64.0  # ||H t|| / (n eps ||H||_max-row) below this: t is a null vector of H to round-off
NET_FORCE_TOL = 64.0  # |sum_i f_ic| / (n eps sum_i |f_ic|) below this: no net force, to round-off


def translations(n_dof: int, d: int) -> np.ndarray:
    """The d uniform translations as orthonormal columns, shape (n_dof, d)."""
    T = np.zeros((n_dof, d))
    for c in range(d):
        T[c::d, c] = 1.0
    return T / np.sqrt(n_dof // d)


def _row_norm(H) -> float:
    return float(abs(H).sum(axis=1).max()) if H.nnz else 0.0


def exact_translations(problem) -> np.ndarray | None:
    """T when the translations can be taken out exactly for ``problem``, else None.

    Needs: a scalar friction, H T = 0 to round-off, and a drive with no net force to round-off.
    """
    if not problem.friction.is_scalar:
        return None  # Z T is not along T: the response to a balanced drive may translate
    n, d = problem.n_dof, problem.dimension
    eps = np.finfo(float).eps
    H = problem.H
    if not hasattr(H, "nnz"):
        return None  # an operator: no cheap check
    T = translations(n, d)
    scale = _row_norm(H)
    if scale == 0 or np.linalg.norm(H @ T, axis=0).max() > NULL_TOL * n * eps * scale:
        return None
    f = np.asarray(problem.f_d, float).reshape(-1, d)
    net, gross = np.abs(f.sum(axis=0)), np.abs(f).sum(axis=0)
    if (net > NET_FORCE_TOL * n * eps * np.maximum(gross, np.finfo(float).tiny)).any():
        return None  # a net force: the drift is part of the answer
    return T


def project(X, T):
    """X without its components on the columns of T (X of shape (n,) or (W, n))."""
    X = np.asarray(X)
    return X - (X @ T) @ T.T


def _significant(c, x) -> bool:
    """Components c of x on T above x's round-off (NULL_TOL n eps ||x||)."""
    return bool(np.linalg.norm(c) > NULL_TOL * x.size * np.finfo(float).eps * np.linalg.norm(x))


def remove_drift(U_wd, T):
    """U_wd (W, n) without its components on T at the frequencies where they are above the
    round-off of U (NULL_TOL n eps ||U||): below it the subtraction would only add round-off to
    every node (the non-affinity of nodes far below the largest amplitude would feel it)."""
    U_wd = np.array(U_wd, copy=True)
    C_wt = U_wd @ T
    n = U_wd.shape[1]
    big = np.linalg.norm(C_wt, axis=1) > NULL_TOL * n * np.finfo(float).eps * np.linalg.norm(U_wd, axis=1)
    U_wd[big] -= C_wt[big] @ T.T
    return U_wd, int(big.sum())


def deflating(route):
    """``route`` (a solve(problem, omega_w, *, rtol, progress, basis)) on the complement of the
    translations when :func:`exact_translations` allows, else ``route`` unchanged."""

    def solve(problem, omega_w, *, rtol=1e-6, progress=False, basis=None, **options):
        T = exact_translations(problem)
        if T is None:
            return route(problem, omega_w, rtol=rtol, progress=progress, basis=basis, **options)
        # f has no net force to round-off (the condition); a read-out that sees the translations
        # is projected, so the route's error estimate judges what the output keeps
        inner = problem
        if problem.r_d is not None and _significant(problem.r_d @ T, problem.r_d):
            inner = replace(problem, r_d=project(problem.r_d, T))
        res = route(inner, omega_w, rtol=rtol, progress=progress, basis=basis, **options)
        U_wd, n_fixed = remove_drift(res.U_wd, T)
        info = replace(res.info, extra={**res.info.extra, "translations_removed": n_fixed})
        return replace(res, U_wd=U_wd, info=info)

    solve.__name__ = getattr(route, "__name__", "solve")
    solve.__doc__ = route.__doc__
    solve.__wrapped__ = route
    return solve
