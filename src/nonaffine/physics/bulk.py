"""The bulk protocol: a fully periodic network in an affinely flowing solvent (Lees-Edwards).

Definitions (docs/conventions.md, "Bulk protocol"): a node moves by u_i = gamma y_i x + du_i, the
image across y is shifted by gamma L_y in x, the solvent flows affinely and the drag acts on the
non-affine part, zeta d(du)/dt + H du = gamma Xi. In the steady state dU = (H + i w zeta)^-1 Xi
gamma and

    G*(w) = G_A - (1/V) Xi . (H + i w zeta)^-1 Xi  (+ i w eta_s, the solvent, when asked).

Affine shear of every group. Every energy term depends only on the minimum-image vectors inside
its group (bond: r_j - r_i; bend: r_i - r_j, r_k - r_j), and under the shear (positions AND the
Lees-Edwards image shift) each such vector maps exactly as d -> d + gamma d_y x: linear in gamma.
So with a_g the affine displacement of group g's nodes relative to its reference node (the
first node of a bond, the centre of a triplet), a_g = (d_y x) node by node, and H_g the group's
analytic Hessian block (with prestress),

    Xi = -sum_g P_g^T H_g a_g,    V G_A = d^2 E / d gamma^2 = sum_g a_g . H_g a_g

exactly (no second derivative of the vectors: they are linear in gamma). Both are tested
against finite differences of the gradient and of the energy of the sheared network.

No cancellation. Near the rigidity threshold G(0) << G_A, and G_A - Xi . H^+ Xi / V loses
log10(G_A / G(0)) digits. Instead:

* G(0) = (1/V) min_u E_2(u), E_2(u) = sum_g v_g . H_g v_g, v_g = (u_g - u_ref) + a_g the total
  (affine plus relaxed) deformation of each group: the energy of the relaxed sheared network.
  Each group's form is evaluated as a sum mu_k (q_k . v_g)^2 over the eigenpairs of its small
  block, non-negative for every group whose block is positive semi-definite (every group
  without compressive prestress, every bend at a straight fibre), and E_2 is stationary at
  u* = H^+ Xi, so an error du of the solve enters only as du . H du (second order). This is the
  self-stress picture: the relaxed residual deformation is what the states of self-stress hold.
* G*(w) - G(0) = (1/V) sum_a (Xi . h_a)^2 i w zeta / (lambda_a (lambda_a + i w zeta)), a sum of
  terms with positive real and imaginary parts (modal), and for the sparse routes the same in
  resolvent form i w zeta (1/V) u* . (H + i w zeta)^-1 Xi with u* = H^+ Xi from one sparse
  solve (a shifted factorisation and refinement on the non-floppy space).

So G'(w) = G(0) + Delta G'(w) is a sum of positive parts and its relative error is that of the
worse part: rtol applies to |G*| itself.

Non-affinity (Head, Levine, MacKintosh): Gamma_bulk(w) = (1/N) sum_i |dU_i|^2 / (|gamma|^2 lbar^2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .. import solvers
from ..errors import InputError, NetworkError
from ..model.network import Network
from ..solvers import factorization, krylov, modal
from ..solvers.floppy import roundoff_level
from .hessian import assemble_hessian
from .terms import TERMS

PROTOCOL = "affine-solvent"
G0_SAFETY = 10.0  # the next refinement correction of the relaxed energy, times this, bounds what is left
MAX_REFINE = 10  # refinement steps of u* = H^+ Xi (sparse routes)
# the shift of the factorised H + s: the round-off level n eps of the Gershgorin bound of H, the
# solvers' own floppy level (solvers.floppy.roundoff_level), so every mode above it is resolved


def _reference_node(term) -> int:
    """The node of a group the others are measured from: the centre of a triplet, else the first."""
    return 1 if term.NAME == "bend" else 0


def check_periodic(net: Network) -> None:
    """NetworkError unless ``net`` is periodic in every direction (the bulk protocol's networks)."""
    if not net.fully_periodic:
        raise NetworkError(
            "the affine-solvent protocol needs a network periodic in every direction "
            "(box_y; generate triangular --periodic, or read the data file as periodic)"
        )


def check_spans(net: Network) -> None:
    """NetworkError unless some bond of the fully periodic ``net`` crosses the cell boundary in y.

    A strip (a boundary-protocol data file: free in y, its box padded) read as periodic has none:
    nothing connects it to its images across y, so it is a strip in a periodic box, not a bulk
    sample, and its bulk G' would be zero at w -> 0 for want of a network, not of rigidity."""
    check_periodic(net)
    if net.n_bonds == 0:
        raise NetworkError("the affine-solvent protocol needs a network with bonds")
    d = net.r_nc[net.j_b] - net.r_nc[net.i_b]
    if not np.any(np.abs(d[:, 1] - net.minimum_image(d)[:, 1]) > 0.5 * net.box_y):
        raise NetworkError(
            "the affine-solvent protocol needs a network periodic in every direction, "
            "and no bond of this one crosses the cell boundary in y: it is a strip in a "
            "periodic box (a boundary-drive data file?); generate triangular --periodic, "
            "or a data file of a periodic cell"
        )


def sheared(net: Network, gamma: float) -> Network:
    """``net`` under the affine simple shear gamma: x_i + gamma y_i and tilt_xy + gamma L_y."""
    check_periodic(net)
    r = np.array(net.r_nc, float)
    r[:, 0] += gamma * r[:, 1]
    return replace(net, r_nc=r, tilt_xy=net.tilt_xy + gamma * net.box_y)


def _group_data(net: Network, term, bending_scale: float):
    """Per group of ``term``: node indices (G, m), Hessian blocks (G, dm, dm) and the affine
    displacements a_g (G, dm) of its nodes relative to its reference node."""
    idx = term.nodes(net)
    d = net.dimension
    if idx.size == 0:
        return idx, np.zeros((0, 0, 0)), np.zeros((0, 0))
    H_g = term.hessian_blocks(net, net.r_nc)
    if term.NAME == "bend" and bending_scale != 1.0:
        H_g = H_g * bending_scale
    ref = _reference_node(term)
    rel = net.minimum_image(net.r_nc[idx] - net.r_nc[idx[:, ref]][:, None, :])  # (G, m, d)
    a = np.zeros_like(rel)
    a[:, :, 0] = rel[:, :, 1]
    return idx, H_g, a.reshape(idx.shape[0], -1) if d else a


@dataclass(frozen=True)
class AffineResponse:
    """The affine part of the bulk response of one network (per unit strain).

    Attributes
    ----------
    xi_d : (dN,) float      Xi = -d^2 E / du dgamma (force / strain)
    G_A : float             Born term (1/V) d^2 E / dgamma^2 with prestress (modulus)
    stress_xy : float       (1/V) dE/dgamma at gamma = 0: the prestress shear stress
    volume : float          V = L_x L_y (2D, per unit depth) or L_x L_y L_z (3D)
    """

    xi_d: np.ndarray
    G_A: float
    stress_xy: float
    volume: float


def affine_response(net: Network, *, bending_scale: float = 1.0, terms=TERMS) -> AffineResponse:
    """Xi, G_A and the prestress shear stress of a fully periodic ``net`` (module docstring)."""
    check_periodic(net)
    d = net.dimension
    xi = np.zeros(net.n_dof)
    born = 0.0
    stress = 0.0
    for term in terms:
        idx, H_g, a_g = _group_data(net, term, bending_scale)
        if idx.size == 0:
            continue
        f_g = np.einsum("gkl,gl->gk", H_g, a_g)
        dof = (d * idx[:, :, None] + np.arange(d)).reshape(idx.shape[0], -1)
        np.add.at(xi, dof.reshape(-1), -f_g.reshape(-1))
        born += float(np.einsum("gk,gk->", a_g, f_g))
        g = term.gradient(net, net.r_nc).reshape(idx.shape[0], -1)
        if term.NAME == "bend" and bending_scale != 1.0:
            g = g * bending_scale
        stress += float(np.einsum("gk,gk->", g, a_g))
    # no net force (each group's block annihilates translations): remove the round-off left on
    # the d exact translations, which the solvers would otherwise let flow
    xi = (xi.reshape(-1, d) - xi.reshape(-1, d).mean(axis=0)).reshape(-1)
    V = net.volume
    return AffineResponse(xi_d=xi, G_A=born / V, stress_xy=stress / V, volume=V)


def _exponent(x) -> int:
    m = float(np.max(np.abs(x))) if np.size(x) else 0.0
    return int(np.frexp(m)[1]) if np.isfinite(m) and m > 0 else 0


def scaled_dot(x, y, per: float = 1.0) -> float:
    """x . y / per with x, y and per first brought to [1/2, 1) by powers of two (exact), so no
    intermediate over- or underflows where the answer is a normal double."""
    ex, ey, ep = _exponent(x), _exponent(y), _exponent(per)
    dot = float(np.dot(np.ldexp(x, -ex), np.ldexp(y, -ey)))
    return float(np.ldexp(dot / np.ldexp(per, -ep), ex + ey - ep))


def scaled_norm(x) -> float:
    """||x||, with x first brought to [1/2, 1) by a power of two (its squares may not underflow)."""
    e = _exponent(x)
    return float(np.ldexp(np.linalg.norm(np.ldexp(np.asarray(x, float), -e)), e))


def relaxed_energy(
    net: Network, u_d: np.ndarray, *, bending_scale: float = 1.0, terms=TERMS, per: float = 1.0
) -> tuple[float, float]:
    """E_2 = sum_g v_g . H_g v_g of the deformation gamma = 1 plus non-affine u (dN,), group by
    group as sums of mu_k (q_k . v_g)^2 (module docstring); eigenvalues at the round-off level
    of their block (|mu| <= 8 eps max |mu|: the exact zeros of translations, rotations of an
    unstressed bond) are set to zero. Returns (E_2, bound) / ``per`` (the volume, for G(0)):
    ``bound`` = sum_g max|mu_g| |v_g|^2 sets the round-off of E_2 (eps times it: the
    eigen-decompositions are backward stable). Each term is summed with its stiffnesses and
    deformations brought to [1/2, 1) by powers of two and scaled back once (exact), so neither
    k l^2 nor the division by ``per`` leaves the doubles on the way."""
    d = net.dimension
    eps = np.finfo(float).eps
    u_nc = np.asarray(u_d, float).reshape(-1, d)
    e_per = _exponent(per)
    per_s = float(np.ldexp(per, -e_per))
    total, bound = 0.0, 0.0
    for term in terms:
        idx, H_g, a_g = _group_data(net, term, bending_scale)
        if idx.size == 0:
            continue
        ref = _reference_node(term)
        du = (u_nc[idx] - u_nc[idx[:, ref]][:, None, :]).reshape(idx.shape[0], -1)
        v = du + a_g
        e_v, e_k = _exponent(v), _exponent(H_g)
        v = np.ldexp(v, -e_v)
        mu, q = np.linalg.eigh(np.ldexp(H_g, -e_k))
        top = np.abs(mu).max(axis=1, keepdims=True)
        mu = np.where(np.abs(mu) <= 8 * eps * top, 0.0, mu)
        e = e_k + 2 * e_v - e_per
        total += float(np.ldexp((mu * np.einsum("gkl,gk->gl", q, v) ** 2).sum() / per_s, e))
        bound += float(np.ldexp((top[:, 0] * np.einsum("gk,gk->g", v, v)).sum() / per_s, e))
    return total, bound


# ------------------------------------------------------------------------------------ solvers
def _solve(problem, name, omega_w, *, rtol, basis, progress):
    """The one place this module calls the solvers: ``solvers.SOLVERS[name]`` on the
    affine-solvent ResponseProblem (drive Xi, read-out u*). Returns (U_wd, SolveInfo, basis)."""
    res = solvers.SOLVERS[name](
        problem, omega_w, rtol=rtol, progress=progress, basis=basis if name == "modal" else None
    )
    return res.U_wd, res.info, res.basis


def pseudo_solve_modal(basis: modal.ModalBasis, H, xi_d):
    """u* = H^+ Xi on the non-floppy modes, with one refinement step; and its correction's size."""
    live = ~basis.floppy_a
    h = basis.h_da[:, live]
    lam = basis.lambda_a[live]

    def apply(x):
        return h @ ((h.T @ x) / lam)

    u = apply(xi_d)
    r = xi_d - H @ u
    du = apply(r)
    u = u + du
    r = xi_d - H @ u
    return u, apply(r), r


def _remove_null(lu, s: float, x, *, max_steps: int = 8):
    """``x`` without its part on the (near-)null space of H: z = lim (s (H + s)^-1)^m x
    (factor s / (lambda + s) per step: 1 on floppy modes, -> 0 on the others), x - z. At most
    ``max_steps`` (8: a mode ten times above the shift keeps 1e-8 of itself in z)."""
    z = np.array(x, float)
    scale = scaled_norm(x)
    for _ in range(max_steps):
        z_new = s * lu.solve(z)
        change = scaled_norm(z_new - z)
        z = z_new
        # converged: to 1e-6 of itself (each solve adds round-off, so the change stalls there)
        if change <= max(1e-15 * scale, 1e-6 * scaled_norm(z)):
            break
    return x - z


def pseudo_solve_sparse(H, xi_d, *, rtol: float, max_refine: int = MAX_REFINE, dimension: int | None = None):
    """u* = H^+ Xi from one real factorisation of H + s (s = n eps times the Gershgorin bound;
    :func:`.solvers.factorization.factorize_symmetric`, its backend chosen by ``dimension``),
    refined until the relaxed energy's correction r . (H + s)^-1 r is below rtol / 1000 of
    Xi . u. Every shifted solve puts round-off / s on the floppy modes (Xi has no part there
    but round-off); that part, which carries no energy but would enter u* . U, is removed
    (:func:`_remove_null`). Returns (u, the last correction, the last residual, the backend)."""
    n = H.shape[0]
    s = roundoff_level(n) * krylov.gershgorin_bound(H)
    lu = factorization.factorize_symmetric(H + s * sp.identity(n, format="csc"), dimension=dimension)
    u = lu.solve(xi_d)
    for _ in range(max_refine):
        r = xi_d - H @ u
        du = lu.solve(r)
        u = u + du
        if abs(r @ du) <= max(1e-3 * rtol, 100 * np.finfo(float).eps) * abs(xi_d @ u):
            break
    u = _remove_null(lu, s, u)
    r = xi_d - H @ u
    return u, _remove_null(lu, s, lu.solve(r)), r, lu.backend


@dataclass(frozen=True)
class StaticModulus:
    """G(0) of the bulk protocol by the relaxed-energy route (module docstring).

    Attributes
    ----------
    G_static : float        G(0) = E_2(u*) / V
    error_abs : float       its estimated absolute error (modulus): the next refinement
                            correction of E_2 times G0_SAFETY plus the round-off of the group sums
    G_naive : float         G_A - Xi . u* / V in plain arithmetic (cancels near the threshold)
    G_A : float             the Born term
    u_d, du_d : (dN,) float u* = H^+ Xi and its last correction
    backend : str           what solved for u*: "modal", or the factorisation's backend
                            ("superlu", "pardiso")
    """

    G_static: float
    error_abs: float
    G_naive: float
    G_A: float
    u_d: np.ndarray
    du_d: np.ndarray
    backend: str = "modal"


def _static(net, H, aff, basis, rtol, bending_scale) -> StaticModulus:
    xi, V = aff.xi_d, aff.volume
    if basis is not None:
        u, du, _ = pseudo_solve_modal(basis, H, xi)
        backend = "modal"
    else:
        u, du, _, backend = pseudo_solve_sparse(H, xi, rtol=rtol, dimension=net.dimension)
    if not np.abs(xi).max() > 0:  # an affine network (a perfect lattice): nothing relaxes
        u, du = np.zeros_like(xi), np.zeros_like(xi)
    G0, G0_abs = relaxed_energy(net, u, bending_scale=bending_scale, per=V)
    eps = np.finfo(float).eps
    err = G0_SAFETY * abs(scaled_dot(du, xi - H @ u, V)) + 16 * eps * G0_abs
    return StaticModulus(
        G_static=G0,
        error_abs=err,
        G_naive=aff.G_A - scaled_dot(xi, u, V),
        G_A=aff.G_A,
        u_d=u,
        du_d=du,
        backend=backend,
    )


def static_modulus(
    net: Network,
    *,
    solver: str = "auto",
    rtol: float = 1e-10,
    bending_scale: float = 1.0,
    floppy_tol: float | None = None,
    hessian=None,
    basis: modal.ModalBasis | None = None,
    affine: AffineResponse | None = None,
) -> StaticModulus:
    """The static non-affine shear modulus G(0) of a fully periodic ``net`` (no sweep):
    modal (dense, small networks) or one sparse factorisation ("direct"/"krylov"/"auto" above
    solvers.AUTO_MODAL_MAX_DOF). ``hessian``, ``basis`` (the modal decomposition of that H,
    with vectors) and ``affine`` may be passed when the caller has them already."""
    check_periodic(net)
    H = assemble_hessian(net, bending_scale=bending_scale) if hessian is None else hessian
    aff = affine_response(net, bending_scale=bending_scale) if affine is None else affine
    if basis is None:
        name = solvers.choose_solver(solver, net.n_dof, rtol=max(rtol, 1e-10))
        basis = modal.decompose(H, floppy_tol=floppy_tol, vectors=True) if name == "modal" else None
    return _static(net, H, aff, basis, rtol, bending_scale)


# ------------------------------------------------------------------ the sweep's pieces
def mean_bond_length(net: Network) -> float:
    return float(np.mean(net.bond_lengths()))


def nonaffinity_bulk(net: Network, U_wd: np.ndarray) -> np.ndarray:
    """Gamma_bulk(w) = (1/N) sum_i |dU_i|^2 / lbar^2 for responses per unit strain (n_omega, dN)."""
    return np.sum(np.abs(U_wd) ** 2, axis=1) / (net.n_nodes * mean_bond_length(net) ** 2)


def check_solvent_viscosity(eta_s: float) -> float:
    if not (np.isfinite(eta_s) and eta_s >= 0):
        raise InputError(f"solvent viscosity must be >= 0 and finite, got {eta_s}")
    return float(eta_s)


__all__ = [
    "AffineResponse",
    "PROTOCOL",
    "affine_response",
    "check_periodic",
    "nonaffinity_bulk",
    "relaxed_energy",
    "sheared",
    "static_modulus",
    "StaticModulus",
    "check_solvent_viscosity",
    "check_spans",
]
