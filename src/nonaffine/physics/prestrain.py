"""Strained states of a periodic network: the quasi-static simple-shear path and the linear
response about each state (docs/conventions.md, "Prestrain").

Path. Strains 0 = gamma_0 < gamma_1 < ... (0 prepended if absent). State 0 is the input network
minimised at its own tilt; state n + 1 starts from state n sheared affinely by gamma_{n+1} -
gamma_n (:func:`.bulk.sheared`: x += d gamma y, tilt += d gamma L_y, so the tilt of state n is
tilt_0 + gamma_n L_y) and is minimised at that box (:func:`.minimise.minimise`). With
``predictor="tangent"`` the start adds the linear non-affine response d gamma u*_n.

Per state (:class:`StrainState`):

* sigma = (1/V) dE/dgamma, the xy component of the stress tensor sigma_ab = (1/V) dE/dF_ab
  = (1/V) sum_groups sum_m g_{m,a} d_{m,b} (g the gradient of a group's energy on its node m,
  d_m the minimum-image vector from the group's reference node to m; LAMMPS: sigma_ab = -p_ab,
  so sigma = -pxy). ``stress_error`` = |u* . g| / V, the first-order change of sigma if the
  remaining gradient g were relaxed (u* = H^+ Xi).
* normal stress: sigma_yy of the same tensor (-pyy in LAMMPS), tension positive: a sheared
  network that pulls the boundaries along y together (the negative normal stress of rheology)
  has sigma_yy > 0. The box is not relaxed (simple shear at constant box).
* K = (1/V)(d^2E/dgamma^2 - Xi . H^+ Xi), H, Xi and the Born term at the state (prestress
  included), computed as the relaxed energy of :func:`.bulk.static_modulus`:
  K = (1/V) sum_g v_g . H_g v_g, v_g the group's affine-plus-relaxed deformation, each block's
  form summed over its eigenpairs mu_k (q_k . v_g)^2. At a strained state compressed bonds make
  some blocks indefinite (mu_k < 0), so the terms are no longer all non-negative; the sum is
  still exact, stationary in u* (a solve error du enters as du . H du) and its round-off is
  bounded by eps sum_g max_k |mu_k| |v_g|^2, which counts the negative parts at their full size:
  ``modulus_error`` is that bound (x16) plus G0_SAFETY times the next refinement correction.
  The plain G_A - Xi . u* / V is reported beside it (``modulus_naive``); it loses
  log10(G_A / K) digits, which the relaxed form does not as long as the negative parts stay
  of the order of K (tests/test_prestrain_physics.py checks both at kappa = 1e-6 near gamma_c).
* spectrum: the floppy modes by the spectrum rule (docs/conventions.md "Modes"; the d
  translations included in ``n_floppy``), ``lowest_eigenvalue`` the lowest other eigenvalue
  (dense up to solvers.AUTO_MODAL_MAX_DOF dof, else the inertia of H + tol I and the slowest
  mode by :func:`nonaffine.solvers.partial.slowest_modes`).

Failures are values (``status``): "not-converged" (the minimiser's rule failed), "saddle" (an
eigenvalue below -tol_floppy lambda_max: no response is computed about it, K is NaN; the
minimiser, which converges to any stationary point near its start, is first restarted up to
ESCAPES times from the point moved off the saddle along its most negative eigenvector, so what
is reported is a saddle it could not leave); either ends the path, the state being its last row. A state that is not the smooth continuation of
the previous one is a jump: the energy change must equal the corrected trapezoid rule
V dg (sigma_0 + sigma_1) / 2 + V dg^2 (K_0 - K_1) / 12 (error O(dg^5)) to ``jump_rtol`` of
V dg max |sigma|; otherwise the interval is halved (an "inserted" state) down to ``min_step``,
below which the state is accepted and flagged "jump". A state whose K estimate exceeds
``rtol`` |K| is flagged "response-error". ``status`` is "ok" or a failure, then ";"-joined flags.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import InputError
from ..model.network import Network
from ..solvers import AUTO_MODAL_MAX_DOF, modal, partial
from ..solvers.floppy import roundoff_level
from . import bulk
from .hessian import assemble_hessian, energy, gradient
from .minimise import GTOL, MAX_ITER, Minimum, gauge, minimise
from .terms import TERMS

JUMP_RTOL = 1e-2
ESCAPES = 3  # tries to leave a saddle along its negative curvature before reporting it
MIN_STEP = 1e-5
RTOL = 1e-6
PREDICTORS = ("affine", "tangent")


def strain_list(strains) -> np.ndarray:
    """The states' strains: finite, non-negative, strictly increasing, 0 prepended if absent."""
    g = np.atleast_1d(np.asarray(strains, dtype=float)).reshape(-1)
    if g.size == 0:
        raise InputError("the strain list is empty")
    if not np.all(np.isfinite(g)):
        raise InputError(f"strains must be finite, got {g.tolist()}")
    if np.any(g < 0):
        raise InputError(f"strains must be non-negative, got {g.tolist()}")
    if np.any(np.diff(g) <= 0):
        raise InputError(f"strains must be strictly increasing, got {g.tolist()}")
    return g if g[0] == 0 else np.concatenate([[0.0], g])


def stress_tensor(net: Network) -> np.ndarray:
    """sigma_ab = (1/V) sum_groups sum_m g_{m,a} d_{m,b} of a fully periodic ``net`` (d x d;
    module docstring): sigma_xy is :attr:`.bulk.AffineResponse.stress_xy`."""
    bulk.check_periodic(net)
    d = net.dimension
    s = np.zeros((d, d))
    for term in TERMS:
        idx = term.nodes(net)
        if idx.size == 0:
            continue
        ref = bulk._reference_node(term)
        rel = net.minimum_image(net.r_nc[idx] - net.r_nc[idx[:, ref]][:, None, :])
        g = term.gradient(net, net.r_nc).reshape(rel.shape)
        s += np.einsum("gma,gmb->ab", g, rel)
    return s / net.volume


@dataclass(frozen=True)
class StrainState:
    """One state of a strain path (module docstring; moduli and stresses in energy / volume).

    Attributes
    ----------
    strain, energy, energy_density (E / V), shear_stress (sigma_xy), stress_error,
    normal_stress (sigma_yy), differential_modulus (K), modulus_error (absolute),
    modulus_naive (G_A - Xi . u* / V), born (G_A at the state), nonaffine_norm2 (|u*|^2, u* =
    H^+ Xi: length^2 per strain^2), mean_bond_length, n_floppy, lowest_eigenvalue, iterations,
    gradient_norm (max |dE/dr|, force), status.
    """

    strain: float
    energy: float
    energy_density: float
    shear_stress: float
    stress_error: float
    normal_stress: float
    differential_modulus: float
    modulus_error: float
    modulus_naive: float
    born: float
    nonaffine_norm2: float
    mean_bond_length: float
    n_floppy: int
    lowest_eigenvalue: float
    iterations: int
    gradient_norm: float
    status: str

    @property
    def ok(self) -> bool:
        """Neither a failure (not converged, saddle) nor flagged."""
        return self.status == "ok"

    @property
    def failed(self) -> bool:
        return self.status.split(";")[0] != "ok"


@dataclass(frozen=True)
class StrainPath:
    """A followed strain path: ``states`` (StrainState) and ``networks`` (each state's minimised
    network, with its tilt), one per row; ``complete`` when no failure ended it; ``minima`` the
    minimiser's outcome of each state (a :class:`.minimise.Minimum`, or what the ``minimiser``
    of :func:`follow_strain_path` returned)."""

    states: tuple
    networks: tuple
    complete: bool
    minima: tuple = ()

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(s, name) for s in self.states])

    @property
    def nonaffinity(self) -> np.ndarray:
        """|u*|^2 / (N lbar^2) per state (docs/conventions.md, Head-Levine-MacKintosh)."""
        n = self.networks[0].n_nodes
        return self.column("nonaffine_norm2") / (n * self.column("mean_bond_length") ** 2)


def _spectrum(H):
    """(modal basis or None, n_floppy, lowest non-floppy eigenvalue, saddle?)."""
    n = H.shape[0]
    if n <= AUTO_MODAL_MAX_DOF:
        with warnings.catch_warnings():  # a saddle is reported as a value, not a warning
            warnings.simplefilter("ignore", RuntimeWarning)
            basis = modal.decompose(H, vectors=True)
        lam = basis.lambda_raw_a
        tol = basis.floppy_tol * float(np.abs(lam).max())
        live = lam[~basis.floppy_a]
        saddle = bool(lam.min() < -tol)
        return basis, basis.n_floppy, float(live.min()) if live.size else np.nan, saddle
    lam_max = partial.largest_eigenvalue(H)
    tol = roundoff_level(n) * lam_max
    if partial.count_below(H, -tol):  # the inertia of H + tol I: a negative pivot, a saddle
        low = spla.eigsh(H, k=1, which="SA", return_eigenvectors=False)
        return None, -1, float(low[0]), True
    pm = partial.slowest_modes(H, 1, vectors=False)
    live = pm.lambda_raw_a[~pm.floppy_a]
    return None, pm.n_floppy, float(live.min()) if live.size else np.nan, False


def state_response(net: Network, strain: float, found: Minimum, *, rtol: float = RTOL):
    """The StrainState of the minimised ``net`` (positions and tilt of the state), and u*."""
    nan = float("nan")
    H = assemble_hessian(net)
    aff = bulk.affine_response(net)
    V = aff.volume
    sig = stress_tensor(net)
    basis, n_floppy, lowest, saddle = _spectrum(H)
    status = "ok" if found.converged else "not-converged"
    status = "saddle" if status == "ok" and saddle else status
    K = K_err = K_naive = nan
    u = np.zeros(net.n_dof)
    if status == "ok":
        st = bulk.static_modulus(net, solver="direct", hessian=H, basis=basis, affine=aff, rtol=min(rtol, 1e-10))
        K, K_err, K_naive, u = st.G_static, st.error_abs, st.G_naive, st.u_d
        if not K_err <= rtol * abs(K):
            status += ";response-error"
    g = gauge(gradient(net)).reshape(-1)
    state = StrainState(
        strain=float(strain),
        energy=found.energy,
        energy_density=found.energy / V,
        shear_stress=aff.stress_xy,
        stress_error=abs(float(u @ g)) / V,
        normal_stress=float(sig[1, 1]),
        differential_modulus=K,
        modulus_error=K_err,
        modulus_naive=K_naive,
        born=aff.G_A,
        nonaffine_norm2=float(u @ u),
        mean_bond_length=bulk.mean_bond_length(net),
        n_floppy=int(n_floppy),
        lowest_eigenvalue=lowest,
        iterations=found.iterations,
        gradient_norm=found.gradient_max,
        status=status,
    )
    return state, u


def is_jump(a: StrainState, b: StrainState, volume: float, jump_rtol: float = JUMP_RTOL) -> bool:
    """Whether ``b`` is not the smooth continuation of ``a`` (module docstring)."""
    dg = b.strain - a.strain
    if not (np.isfinite(a.differential_modulus) and np.isfinite(b.differential_modulus)):
        return False
    trap = (
        volume
        * dg
        * (0.5 * (a.shear_stress + b.shear_stress) + dg * (a.differential_modulus - b.differential_modulus) / 12)
    )
    mismatch = abs(b.energy - a.energy - trap)
    noise = 1e3 * np.finfo(float).eps * (abs(a.energy) + abs(b.energy))
    return bool(mismatch > jump_rtol * volume * dg * max(abs(a.shear_stress), abs(b.shear_stress)) + noise)


def check_start(predictor: str, perturbation: float) -> None:
    """InputError for an unknown predictor or a bad perturbation of the starts."""
    if predictor not in PREDICTORS:
        raise InputError(f"unknown predictor {predictor!r} ({', '.join(PREDICTORS)})")
    if not (np.isfinite(perturbation) and perturbation >= 0):
        raise InputError(f"perturbation must be >= 0 and finite, got {perturbation}")


def follow_strain_path(
    net: Network,
    strains,
    *,
    gtol: float = GTOL,
    max_iter: int = MAX_ITER,
    rtol: float = RTOL,
    perturbation: float = 0.0,
    seed: int = 0,
    predictor: str = "affine",
    jump_rtol: float = JUMP_RTOL,
    min_step: float = MIN_STEP,
    backend: str | None = None,
    minimiser=None,
) -> StrainPath:
    """Follow the quasi-static simple-shear path of the fully periodic ``net`` (module docstring).

    ``perturbation``: every state's starting guess gets a random displacement of this rms
    amplitude (in units of the median rest length; numpy default_rng(``seed``)), so that each
    state needs a real minimisation (the tests' non-affine start). ``backend``: the
    factorisation backend of the minimiser (:mod:`nonaffine.solvers.factorization`).
    ``minimiser``: another minimiser, ``minimiser(start, r_nc) -> Minimum`` (``start`` the
    network at the state's box, ``r_nc`` the starting guess; e.g. LAMMPS,
    :mod:`nonaffine.interop.lammps.prestrain`), in place of :func:`.minimise.minimise` with
    ``gtol``, ``max_iter`` and ``backend``; the path, the response and the flags are the same."""
    bulk.check_spans(net)
    check_start(predictor, perturbation)
    if minimiser is None:

        def minimiser(start, r):
            return minimise(start, r, gtol=gtol, max_iter=max_iter, backend=backend)

    pending = list(strain_list(strains))
    rng = np.random.default_rng(seed)
    l0 = float(np.median(net.l0_b))
    states, nets, minima = [], [], []
    prev = None  # (state, network, u*) of the last accepted state
    inserted = set()
    while pending:
        gamma = pending[0]
        if prev is None:
            start, r = net, np.array(net.r_nc)
        else:
            dg = gamma - prev[0].strain
            start = bulk.sheared(prev[1], dg)
            r = np.array(start.r_nc)
            if predictor == "tangent":
                r += dg * prev[2].reshape(r.shape)
        if perturbation:
            r += perturbation * l0 * rng.standard_normal(r.shape)
        found = minimiser(start, r)
        state_net = start.with_positions(found.r_nc)
        state, u = state_response(state_net, gamma, found, rtol=rtol)
        for _ in range(ESCAPES):
            if state.status != "saddle":
                break
            r_off = _off_saddle(state_net, l0)
            if r_off is None:
                break
            found = minimiser(start, r_off)
            state_net = start.with_positions(found.r_nc)
            state, u = state_response(state_net, gamma, found, rtol=rtol)
        flags = ["inserted"] if gamma in inserted else []
        if prev is not None and not state.failed and is_jump(prev[0], state, net.volume, jump_rtol):
            half = 0.5 * (gamma - prev[0].strain)
            if half >= min_step:
                pending.insert(0, prev[0].strain + half)
                inserted.add(pending[0])
                continue
            flags.append("jump")
        if flags:
            state = _with_flags(state, flags)
        states.append(state)
        nets.append(state_net)
        minima.append(found)
        pending.pop(0)
        if state.failed:
            return StrainPath(tuple(states), tuple(nets), complete=False, minima=tuple(minima))
        prev = (state, state_net, u)
    return StrainPath(tuple(states), tuple(nets), complete=True, minima=tuple(minima))


def _off_saddle(net: Network, l0: float):
    """Positions moved off the saddle ``net`` along its most negative eigenvector, by the
    smallest of 1e-3, 1e-2, 1e-1 l0 (largest node move) that lowers the energy; None if none."""
    H = assemble_hessian(net)
    if H.shape[0] <= AUTO_MODAL_MAX_DOF:
        v = np.linalg.eigh(H.toarray())[1][:, 0]
    else:
        v = spla.eigsh(H, k=1, which="SA")[1][:, 0]
    v = gauge(v.reshape(net.r_nc.shape))
    v /= np.abs(v).max()
    E0 = energy(net)
    for a in (1e-3, 1e-2, 1e-1):
        for sign in (1.0, -1.0):
            r = net.r_nc + sign * a * l0 * v
            if energy(net, r) < E0:
                return r
    return None


def _with_flags(state: StrainState, flags) -> StrainState:
    return replace(state, status=";".join([state.status, *flags]))


__all__ = [
    "StrainPath",
    "StrainState",
    "follow_strain_path",
    "is_jump",
    "state_response",
    "strain_list",
    "stress_tensor",
]
