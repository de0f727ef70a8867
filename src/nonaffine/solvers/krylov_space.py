"""The rational Krylov subspace of the krylov route (:mod:`.krylov`): its orthonormal basis and
the projection of H onto it, whose Ritz pairs give U(w) at every frequency.

Letters as in :mod:`.krylov`: d degree of freedom, m basis vector, j Ritz pair, w frequency.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .floppy import resolve as resolve_floppy_tol
from .modal import floppy_bound, floppy_error, moduli_error

SAFETY = 0.5  # stop when the error estimate is below SAFETY * rtol
RHO_MAX = 0.9  # the contraction per step assumed at most (error estimate <= 9 x the change)
RHO_MIN = 0.75  # and at least (estimate >= 3 x the change: at 1/2 it was 1.5x below the true
# error at some frequencies, tests/test_defaults_extremes.py)


class Basis:
    """An orthonormal basis V and H V, grown by blocks: block Gram-Schmidt twice, dependent
    vectors dropped (deflation). Column-major, so that every column is contiguous."""

    def __init__(self, H, capacity: int):
        self.H = H
        n = H.shape[0]
        self.V = np.empty((n, capacity), order="F")
        self.HV = np.empty((n, capacity), order="F")
        self.m = 0

    def add(self, X) -> np.ndarray:
        """Orthogonalise the columns of X (n, b) against the basis and each other; return the
        new orthonormal columns (n, b') with b' <= b."""
        X = np.array(X, dtype=float, order="F", ndmin=2, copy=True)
        norms0 = np.linalg.norm(X, axis=0)
        for _ in range(2):
            if self.m:
                Vm = self.V[:, : self.m]
                X -= Vm @ (Vm.T @ X)
        first = self.m
        for c in range(X.shape[1]):
            x = X[:, c]
            for _ in range(2):
                for j in range(first, self.m):
                    x -= (self.V[:, j] @ x) * self.V[:, j]
            nx = np.linalg.norm(x)
            if norms0[c] == 0 or nx <= 1e-10 * norms0[c]:
                continue  # deflation: already in the span
            if self.m == self.V.shape[1]:
                self.V = np.asfortranarray(np.concatenate([self.V, np.empty_like(self.V)], axis=1))
                self.HV = np.asfortranarray(np.concatenate([self.HV, np.empty_like(self.HV)], axis=1))
            self.V[:, self.m] = x / nx
            self.m += 1
        if self.m > first:
            self.HV[:, first : self.m] = self.H @ self.V[:, first : self.m]
        return self.V[:, first : self.m]

    @property
    def active(self):
        return self.V[:, : self.m]


def ritz_lambda_max(H, w_top, theta_top) -> float:
    """lambda_max from the top Ritz pair: theta + ||H w - theta w|| (some eigenvalue lies within
    the residual of theta; that it is the largest is what the series' guard checks)."""
    return float(theta_top + np.linalg.norm(H @ w_top - theta_top * w_top)) * (1 + 1e-8)


class Projection:
    """T = V^T H V = Q Theta Q^T; the Ritz coefficients of U(w), cancellation-free."""

    def __init__(self, basis: Basis, f_d, r_d, floppy_tol, lam_top):
        V, HV = basis.active, basis.HV[:, : basis.m]
        T = V.T @ HV
        T = 0.5 * (T + T.T)
        self.theta_j, self.Q = sla.eigh(T)
        scale = max(float(np.abs(self.theta_j).max()), np.finfo(float).tiny)
        self.floppy_tol = resolve_floppy_tol(floppy_tol, self.theta_j, scale, V.shape[0])
        self.lam_scale = scale
        self.floppy_j = np.abs(self.theta_j) <= self.floppy_tol * scale
        self.theta_used_j = np.where(self.floppy_j, 0.0, self.theta_j)
        self.g_j = self.Q.T @ (V.T @ f_d)
        self.r_j = self.Q.T @ (V.T @ r_d)
        self.basis = basis

    def floppy_error(self, omega_w, drag, gamma_w, drop_floppy: bool):
        """Relative errors of G' and G'' (each (n_omega,)) that counting the floppy Ritz values as
        zero may cause if their true eigenvalue is up to |theta| + n eps lambda_max
        (modal.floppy_bound, modal.floppy_error),
        or, where they are dropped (a round-off drive), their whole terms |r_j g_j| / (w zeta)."""
        fl = self.floppy_j
        wz = np.asarray(omega_w, float) * drag
        if drop_floppy:
            d1 = np.zeros(wz.size)
            d2 = float(np.sum(np.abs(self.r_j[fl] * self.g_j[fl]))) / wz
        else:
            d1, d2 = floppy_error(
                floppy_bound(self.theta_j[fl], self.lam_scale, self.basis.H.shape[0]),
                self.r_j[fl],
                self.g_j[fl],
                omega_w,
                drag,
            )
        C = self.coefficients(omega_w, drag, False)
        eps = np.finfo(float).eps
        d1 = d1 + eps * (np.abs(C.real) @ np.abs(self.r_j))
        d2 = d2 + eps * (np.abs(C.imag) @ np.abs(self.r_j))
        return moduli_error(gamma_w, d1, d2)

    def floppy_force(self, norm_f) -> float:
        return float(np.linalg.norm(self.g_j[self.floppy_j]) / norm_f)

    def coefficients(self, omega_w, drag, drop_floppy: bool):
        """c_wj = g_j / (theta_j + i w zeta): real part theta g / (theta^2 + (w zeta)^2), etc."""
        lam = self.theta_used_j[None, :]
        wz = (np.asarray(omega_w, float) * drag)[:, None]
        g = np.where(self.floppy_j, 0.0, self.g_j) if drop_floppy else self.g_j
        return g[None, :] * (lam - 1j * wz) / (lam * lam + wz * wz)

    def displacements(self, C_wj):
        """U_wd = C_wj W^T, W = V Q, in two real products written into one complex array."""
        W = self.basis.active @ self.Q
        U_wd = np.empty((C_wj.shape[0], W.shape[0]), complex)
        U_wd.real = np.ascontiguousarray(C_wj.real) @ W.T
        U_wd.imag = np.ascontiguousarray(C_wj.imag) @ W.T
        return U_wd

    def residual_norms(self, C_wj, omega_w, drag, f_d):
        """||(H + i w zeta) U - f|| for U = W c, W = V Q, without forming it per frequency.

        (H + i w zeta) W c - f = E c + W [(Theta + i w zeta) c - W^T f] - (f - V V^T f) with
        E = H W - W Theta orthogonal to V (Galerkin); with E = Q_E R_E (thin QR, n m^2) the three
        parts are orthogonal and ||E c|| = ||R_E c||, so the norm is exact to rounding, also
        where it is 1e-12 (tests compare it with H @ U). H W = (H V) Q: the sparse products made
        as the basis grew.
        """
        V = self.basis.active
        W = V @ self.Q
        E = self.basis.HV[:, : self.basis.m] @ self.Q - W * self.theta_j[None, :]
        R_E = np.linalg.qr(E, mode="r")
        wz = (np.asarray(omega_w, float) * drag)[:, None]
        inside = C_wj * (self.theta_j[None, :] + 1j * wz) - self.g_j[None, :]
        outside2 = max(float(f_d @ f_d - self.g_j @ self.g_j), 0.0)
        er = C_wj @ R_E.T
        return np.sqrt(np.sum(np.abs(er) ** 2, axis=1) + np.sum(np.abs(inside) ** 2, axis=1) + outside2)


class FieldWatch:
    """The field's absolute error estimate for ``field_error`` (:func:`solve_arrays`): the 2-norm
    change of U between the last two subspaces (in the basis' coordinates, V orthonormal and
    nested), times rho / (1 - rho) as for G' and G'', over SAFETY. It bounds every node's error
    as the change of G* bounds G*'s; a few (n_omega, m) products per step."""

    def __init__(self, field_error, n_omega: int, max_steps: int):
        self.on = field_error is not None
        self.check = field_error
        self.e_s = np.full(n_omega, np.inf)
        self.est_s = None  # field_error with e_s, once G' and G'' have converged
        self.prev = None
        self.change = np.full(n_omega, np.nan)
        self.steps = 0
        self.max_steps = max_steps

    def done(self, proj, C_sj, rtol: float, full: bool) -> bool:
        """Whether the subspace may stop (G' and G'' have converged): the field's read-out is
        within ``rtol`` at every frequency, or ``max_steps`` more steps did not get it there (the
        remaining frequencies are then solved exactly), or the subspace is full."""
        if not self.on:
            return True
        self.est_s = np.asarray(self.check(proj.displacements(C_sj), self.e_s), float)
        self.steps += 1
        return bool(self.est_s.max() <= rtol) or self.steps > self.max_steps or full

    def step(self, proj, C_sj):
        if not self.on:
            return
        y = C_sj @ proj.Q.T  # U = V y: coordinates in the basis
        if self.prev is not None:
            old = np.zeros_like(y)
            old[:, : self.prev.shape[1]] = self.prev
            ch = np.linalg.norm(y - old, axis=1)
            if ch.max() > 0:  # an unchanged subspace (a pole whose directions all deflated) says nothing
                with np.errstate(divide="ignore", invalid="ignore"):
                    rho = np.clip(ch / self.change, RHO_MIN, RHO_MAX)
                    rho = np.where(np.isfinite(rho), rho, RHO_MAX)
                self.e_s = ch * rho / (1 - rho) / SAFETY
                self.change = ch
        self.prev = y

    def invariant(self, proj, C_sj, n: int):
        """Every direction deflated: exact up to round-off only when the subspace is the whole space."""
        if self.on and proj.Q.shape[0] >= n:
            self.e_s = 10 * np.finfo(float).eps * n * np.linalg.norm(C_sj @ proj.Q.T, axis=1)
