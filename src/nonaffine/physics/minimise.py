"""In-process energy minimisation of a network at fixed box: trust-region (Levenberg-Marquardt)
Newton on the analytic gradient and Hessian.

A step solves (H + mu I) p = -g (:func:`.hessian.gradient`, :func:`.hessian.assemble_hessian`,
prestress terms included; the factorisation through :func:`nonaffine.solvers.factorization.
factorize_symmetric`, which takes indefinite matrices), with the rigid translations gauged out
of g and p (they are exact null modes of a periodic network: the mean over nodes of each
component is removed). The shift mu is the trust-region parameter: it starts at the round-off
level n eps ||H|| (the Newton step itself), and a step is taken only when it is a descent
direction of the quadratic model (g . p < 0 and a positive predicted decrease, which an
indefinite H + mu I fails along its negative directions); it is shortened so that no node moves
by more than ``max_step`` (the trust radius), then backtracked (halved up to BACKTRACK - 1
times) until the energy falls by at least RHO_ACCEPT of the model's prediction; if no length
does, mu grows by MU_GROW and the step is solved again. After a full step mu shrinks by
MU_GROW, back towards Newton, so the convergence near a minimum is quadratic. The backtracking
matters for nearly floppy networks: a Newton step along a soft bending mode rotates bonds,
which stretches them at second order in the step, so full steps overshoot by far.

Round-off regime: once the predicted decrease is below the round-off of the energy, the energy
cannot judge a step and the largest gradient component does instead (the step is taken if it
lowers it). That round-off is ENERGY_NOISE eps (|E| + sum_t c_t): a bend's c (1 + cos theta)
is computed with an error eps c however straight the triplet (measured: a periodic FCC stuck
at max |g| = 6e-11 when the noise was taken as eps |E| alone).

Convergence rule (docs/conventions.md "Prestrain"): max_i |dE/dr_i| <= gtol k l0, k and l0 the
median bond stiffness and rest length; the default gtol is 1e-10.

Dead load (the strip under prestress, :mod:`.prestress`): with ``load`` f (N, d) the function
minimised is E(r) - f . (r - r_net), r_net the positions of the network passed (its work term
measured from them), gradient dE/dr - f, the same Hessian; the convergence rule applies to that
gradient, and ``Minimum.energy`` includes the work term. The translations stay gauged out, so a
load must have no net force (the balanced drive has none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import NetworkError, SolverError
from ..model.network import Network
from ..solvers import factorization
from ..solvers.floppy import roundoff_level
from ..solvers.krylov import gershgorin_bound
from .hessian import assemble_hessian, energy, gradient

GTOL = 1e-10  # max |grad| <= GTOL k l0
MAX_ITER = 200
MAX_STEP = 0.25  # the largest node displacement of one step, in units of l0
MU_GROW = 10.0
MU_MAX = 1e8  # relative to ||H||: beyond it no step helps (a stalled minimisation)
RHO_ACCEPT = 1e-4
BACKTRACK = 6  # step halvings along one direction before the shift grows
ENERGY_NOISE = 1e3


def force_scale(net: Network) -> float:
    """k l0: the median bond stiffness times the median rest length (a force)."""
    if net.n_bonds == 0:
        raise NetworkError("the network has no bonds: nothing to minimise")
    return float(np.median(net.k_b) * np.median(net.l0_b))


def gauge(v_nc: np.ndarray) -> np.ndarray:
    """``v_nc`` (N, d) without its rigid translation (the mean of each component)."""
    return v_nc - v_nc.mean(axis=0)


@dataclass(frozen=True)
class Minimum:
    """The outcome of :func:`minimise`.

    Attributes
    ----------
    r_nc : (N, d) float     the positions reached
    energy : float          E there
    gradient_max : float    max |dE/dr| there (translations gauged out; force units)
    iterations : int        Newton steps taken
    converged : bool        gradient_max <= gtol k l0
    status : str            "converged", "max-iterations" or "stalled" (no step lowers E)
    """

    r_nc: np.ndarray
    energy: float
    gradient_max: float
    iterations: int
    converged: bool
    status: str


def minimise(
    net: Network,
    r_nc=None,
    *,
    gtol: float = GTOL,
    max_iter: int = MAX_ITER,
    max_step: float = MAX_STEP,
    backend: str | None = None,
    load=None,
) -> Minimum:
    """Minimise the energy of ``net`` over its node positions at fixed box (module docstring),
    from ``r_nc`` (default: the network's own positions); ``load``: a dead load (N, d), its work
    term included (module docstring)."""
    r = np.array(net.r_nc if r_nc is None else r_nc, dtype=float)
    n, d = r.size, r.shape[1]
    l0 = float(np.median(net.l0_b)) if net.n_bonds else 1.0
    g_abs = gtol * force_scale(net)
    step_max = max_step * l0
    model = _Plain(net) if load is None else _Loaded(net, load)
    E = model.energy(r)
    g = gauge(model.gradient(r))
    mu = None
    eye = sp.identity(n, format="csr")
    for it in range(max_iter + 1):
        g_max = float(np.abs(g).max())
        if g_max <= g_abs:
            return Minimum(r, E, g_max, it, True, "converged")
        if it == max_iter:
            break
        H = assemble_hessian(net, r)
        top = gershgorin_bound(H)
        mu_min = roundoff_level(n) * top
        mu = mu_min if mu is None else max(mu, mu_min)
        while True:
            step = _step(H, g, mu, eye, backend, d)
            if step is not None:
                step *= min(1.0, step_max / np.abs(step).max())  # the trust radius
                found = _line_search(model, r, E, g, H, step)
                if found is not None:
                    r, E, g, full = found
                    if full:
                        mu = max(mu / MU_GROW, mu_min)
                    break
            mu = max(mu, mu_min) * MU_GROW
            if mu > MU_MAX * top:
                return Minimum(r, E, g_max, it, False, "stalled")
    return Minimum(r, E, float(np.abs(g).max()), max_iter, False, "max-iterations")


def _line_search(model, r, E, g, H, step):
    """Backtracking along ``step``: the first of alpha = 1, 1/2, ... 2^-(BACKTRACK - 1) whose
    energy decrease is at least RHO_ACCEPT of the quadratic model's (in the round-off regime:
    which lowers max |g|). Returns (r, E, g, alpha == 1) or None."""
    gs = float(g.ravel() @ step.ravel())
    sHs = float(step.ravel() @ (H @ step.ravel()))
    g_max = np.abs(g).max()
    noise = ENERGY_NOISE * np.finfo(float).eps * (abs(E) + model.noise(r))
    for k in range(BACKTRACK):
        alpha = 0.5**k
        r_new = r + alpha * step
        E_new = model.energy(r_new)
        pred = -(alpha * gs + 0.5 * alpha**2 * sHs)
        if pred <= noise:  # the round-off regime: the gradient judges
            g_new = gauge(model.gradient(r_new))
            if np.abs(g_new).max() < g_max:
                return r_new, E_new, g_new, k == 0
        elif (E - E_new) >= RHO_ACCEPT * pred:
            return r_new, E_new, gauge(model.gradient(r_new)), k == 0
    return None


class _Plain:
    """The energy, gradient and energy round-off scale of ``net`` (no load)."""

    def __init__(self, net: Network):
        self.net = net

    def energy(self, r):
        return energy(self.net, r)

    def gradient(self, r):
        return gradient(self.net, r)

    def noise(self, r) -> float:
        return float(np.sum(self.net.c_t))


class _Loaded(_Plain):
    """E(r) - f . (r - r_net) and its gradient (module docstring, "Dead load"); its round-off
    adds sum |f| |r| (the difference r - r_net loses eps |r| per component)."""

    def __init__(self, net: Network, load):
        super().__init__(net)
        self.f = np.asarray(load, dtype=float).reshape(net.r_nc.shape)
        self.r0 = np.asarray(net.r_nc)

    def energy(self, r):
        return energy(self.net, r) - float(np.sum(self.f * (r - self.r0)))

    def gradient(self, r):
        return gradient(self.net, r) - self.f

    def noise(self, r) -> float:
        return super().noise(r) + float(np.sum(np.abs(self.f) * np.abs(r)))


def _step(H, g_nc, mu, eye, backend, d):
    """p = -(H + mu I)^-1 g (translations gauged out), or None when it is no descent direction
    of the quadratic model or the factorisation fails."""
    try:
        lu = factorization.factorize_symmetric((H + mu * eye).tocsc(), backend=backend, dimension=d)
    except SolverError:
        return None
    p = gauge(-lu.solve(g_nc.ravel()).reshape(g_nc.shape))
    if not np.all(np.isfinite(p)):
        return None
    gp = float(g_nc.ravel() @ p.ravel())
    pred = -(gp + 0.5 * float(p.ravel() @ (H @ p.ravel())))
    return p if gp < 0 and pred > 0 else None


__all__ = ["GTOL", "Minimum", "force_scale", "gauge", "minimise"]
