"""The strip under prestress: the boundary protocol's quasi-static path at increasing static
shear stress, and the linear response about each state (docs/conventions.md, "Prestrain").

Load. The reference state is the input strip minimised with no load (state 0, positions r_ref).
A prestress sigma_0 is a dead load along x on the boundary rows in the drive's pattern
(:func:`.drive.shear_drive` with ``balance=True``): +f_s x on each top node, -f_s n_top /
n_bottom x on each bottom node, sigma_0 = f_s n_top / L_x (2D; / (L_x L_z) in 3D). Per unit
stress the load is f^ = f_d / sigma_d (f_d, sigma_d of the unit drive), so the load of a state
is sigma_0 f^. L_x is fixed, there is no tilt; the load has no net force, and the rigid
translations are gauged out (every displacement is taken with its mean over nodes removed).

Path. Prestresses 0 = s_0 < s_1 < ... (0 prepended if absent). State n + 1 minimises
Pi(r) = E(r) - s_{n+1} f^ . (r - r_ref) (:func:`.minimise.minimise` with ``load``) from state n,
plus d s u^_n with ``predictor="tangent"`` (u^ = H^+ f^, the linear response per unit stress).

Per state (:class:`PrestressState`, a :class:`.prestrain.StrainState` with ``prestress``):

* strain gamma = r_d . gauge(r - r_ref): the paper's read-out with the reference state's heights
  (r_d of the reference drive; :func:`.drive.readout_heights`; an input that carries heights
  of an earlier path starts a new one: its state 0's own heights are the reference), so that
* K = d sigma_0 / d gamma = 1 / (r_d . u^), H at the state (prestress terms included; the load
  is dead, so it adds nothing to H). The state's network carries the reference heights in its
  ``meta`` (:data:`.drive.READOUT_KEY`), so the usual balanced boundary drive about it has the
  same read-out and its G'(w -> 0) is this K. ``modulus_error``: K^2 |r_d . du| (du the last
  refinement correction of u^) plus the solve's residual on the floppy space.
* shear_stress = sigma_0 (the input); normal_stress NaN (the rows are free along y: no normal
  load); energy the elastic energy E at the state, energy_density E / V with V = L_x (y_top -
  y_bot) of the reference (L_x L_z (...) in 3D); nonaffine_norm2 NaN (no bulk u* =
  H^+ Xi here: ``nonaffinity_differential`` and ``excess_viscosity`` are NaN).
* the spectrum of H as for the periodic path (n_floppy counts the d translations).

Refusal: a load with a component on an exact floppy mode of the reference has no equilibrium:
:class:`~nonaffine.errors.InputError` before the path starts (the floppy space by the
spectrum rule of docs/conventions.md "Modes" for a dense H, else the residual of the
shifted solve, above FLOPPY_LOAD |f^|).

Failures end the path as for the periodic one ("not-converged", "saddle"; no saddle escapes
here). A jump is judged on Pi(s), whose derivatives are known (Pi' = -f^ . u, u = gauge(r -
r_ref); Pi'' = -f^ . u^): the corrected trapezoid rule as :func:`.prestrain.is_jump`, with the
interval halved down to ``min_step`` (relative to the largest prestress), flags "inserted",
"jump", "response-error" as there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np

from ..errors import InputError
from ..model.network import Network
from ..solvers import AUTO_MODAL_MAX_DOF
from . import bulk
from .drive import READOUT_KEY, shear_drive
from .hessian import assemble_hessian, energy
from .minimise import GTOL, MAX_ITER, gauge, minimise
from .prestrain import JUMP_RTOL, MIN_STEP, RTOL, StrainPath, StrainState, _spectrum, check_start, is_jump

FLOPPY_LOAD = 1e-6  # a load whose floppy part exceeds this fraction of it has no equilibrium


@dataclass(frozen=True)
class PrestressState(StrainState):
    """A state of the strip under prestress (module docstring); ``prestress`` is sigma_0."""

    prestress: float = 0.0
    work_displacement: float = 0.0  # f^ . u: -dPi/ds
    compliance: float = 0.0  # f^ . u^: -d2Pi/ds2


def prestress_list(values) -> np.ndarray:
    """The states' prestresses: finite, non-negative, strictly increasing, 0 prepended."""
    s = np.atleast_1d(np.asarray(values, dtype=float)).reshape(-1)
    if s.size == 0:
        raise InputError("the prestress list is empty")
    if not np.all(np.isfinite(s)):
        raise InputError(f"prestresses must be finite, got {s.tolist()}")
    if np.any(s < 0):
        raise InputError(f"prestresses must be non-negative, got {s.tolist()}")
    if np.any(np.diff(s) <= 0):
        raise InputError(f"prestresses must be strictly increasing, got {s.tolist()}")
    return s if s[0] == 0 else np.concatenate([[0.0], s])


@dataclass(frozen=True)
class StripLoad:
    """The reference of a prestress path: ``reference`` (the minimised strip, carrying its
    read-out heights), ``f_nc`` (N, d) the load per unit stress f^, ``r_d`` the read-out and
    ``volume`` V (module docstring)."""

    reference: Network
    f_nc: np.ndarray
    r_d: np.ndarray
    volume: float

    def strain(self, net: Network) -> float:
        return float(self.r_d @ gauge(net.r_nc - self.reference.r_nc).reshape(-1))

    def work_displacement(self, net: Network) -> float:
        return float(np.sum(self.f_nc * (net.r_nc - self.reference.r_nc)))


def carry_readout(net: Network, reference: Network) -> Network:
    """``net`` with the heights of ``reference``'s boundary nodes (their positions' y: the
    reference of a new path, whatever heights it carried) as its read-out heights."""
    y = reference.r_nc[:, 1]
    b = np.concatenate([reference.top_n, reference.bottom_n])
    heights = {int(i): float(v) for i, v in zip(reference.atom_id_n[b], y[b])}
    return replace(net, meta={**net.meta, READOUT_KEY: heights})


def drive_volume(drive) -> float:
    """V = L_x (y_top - y_bot) (2D), L_x L_z (y_top - y_bot) (3D) of a drive."""
    return float(drive.length_x * drive.height * (drive.length_z if drive.dimension == 3 else 1.0))


def strip_volume(net: Network) -> float:
    """V of the strip ``net`` (with its carried read-out heights, if any)."""
    return drive_volume(shear_drive(net, 1.0, balance=True))


def strip_load(reference: Network) -> StripLoad:
    """The load per unit stress and the read-out of the minimised strip ``reference``."""
    ref = carry_readout(reference, reference)
    drive = shear_drive(ref, 1.0, balance=True)
    f_nc = (drive.f_d / drive.sigma).reshape(ref.r_nc.shape)
    return StripLoad(ref, f_nc, drive.r_d, drive_volume(drive))


def unit_response(H, basis, f_d, *, rtol: float, dimension: int):
    """u^ = H^+ f, its last correction and the floppy part of f (f - H u^, relative to |f|)."""
    if basis is not None:
        u, du, r = bulk.pseudo_solve_modal(basis, H, f_d)
    else:
        u, du, r, _ = bulk.pseudo_solve_sparse(H, f_d, rtol=min(rtol, 1e-10), dimension=dimension)
    return u, du, float(np.linalg.norm(r) / np.linalg.norm(f_d))


def check_equilibrium(load: StripLoad) -> None:
    """InputError when the load has a part on an exact floppy mode of the reference."""
    net = load.reference
    H = assemble_hessian(net)
    basis = _spectrum(H)[0] if H.shape[0] <= AUTO_MODAL_MAX_DOF else None
    f = load.f_nc.reshape(-1)
    if basis is not None:
        h = basis.h_da[:, basis.floppy_a]
        part = float(np.linalg.norm(h.T @ f) / np.linalg.norm(f)) if h.size else 0.0
    else:
        part = unit_response(H, None, f, rtol=1e-10, dimension=net.dimension)[2]
    if part > FLOPPY_LOAD:
        raise InputError(
            f"the boundary load has {part:.2g} of its size on floppy modes of the network: a dead shear "
            "load there has no equilibrium (prune the network, add bending or use --protocol affine-solvent)"
        )


def state_response(load: StripLoad, net: Network, prestress: float, found, *, rtol: float = RTOL):
    """The PrestressState of the minimised ``net`` at ``prestress``, and u^."""
    nan = float("nan")
    H = assemble_hessian(net)
    basis, n_floppy, lowest, saddle = _spectrum(H)
    status = "ok" if found.converged else "not-converged"
    status = "saddle" if status == "ok" and saddle else status
    K = K_err = c = nan
    u = np.zeros(net.n_dof)
    if status == "ok":
        u, du, floppy = unit_response(H, basis, load.f_nc.reshape(-1), rtol=rtol, dimension=net.dimension)
        dgamma = float(load.r_d @ u)
        K = 1.0 / dgamma
        K_err = K * K * abs(float(load.r_d @ du)) + abs(K) * floppy
        c = float(load.f_nc.reshape(-1) @ u)
        if not K_err <= rtol * abs(K):
            status += ";response-error"
    E = energy(net)
    state = PrestressState(
        strain=load.strain(net),
        energy=E,
        energy_density=E / load.volume,
        shear_stress=float(prestress),
        stress_error=0.0,
        normal_stress=nan,
        differential_modulus=K,
        modulus_error=K_err,
        modulus_naive=K,
        born=nan,
        nonaffine_norm2=nan,
        mean_bond_length=bulk.mean_bond_length(net),
        n_floppy=int(n_floppy),
        lowest_eigenvalue=lowest,
        iterations=found.iterations,
        gradient_norm=found.gradient_max,
        status=status,
        prestress=float(prestress),
        work_displacement=load.work_displacement(net),
        compliance=c,
    )
    return state, u


def _potential(st: PrestressState):
    """Pi(s) and its derivatives in the shape :func:`.prestrain.is_jump` reads (volume 1)."""
    return SimpleNamespace(
        strain=st.prestress,
        energy=st.energy - st.prestress * st.work_displacement,
        shear_stress=-st.work_displacement,
        differential_modulus=-st.compliance,
    )


def follow_prestress_path(
    net: Network,
    prestresses,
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
    """Follow the strip ``net`` (boundary sets, periodic in x only) through increasing prestress
    (module docstring). Options as :func:`.prestrain.follow_strain_path`; ``minimiser(start,
    r_nc, load) -> Minimum`` (``start`` the reference, ``load`` (N, d), its work measured from
    ``start``'s positions) replaces :func:`.minimise.minimise`. InputError when the load has no
    equilibrium. The path's rows are :class:`PrestressState`, its networks carry the
    reference's read-out heights."""
    if net.box_y is not None:
        raise InputError("the boundary protocol needs a strip (free in y, with boundary rows), not a periodic cell")
    net.check_boundary()
    check_start(predictor, perturbation)
    pending = list(prestress_list(prestresses))
    if minimiser is None:

        def minimiser(start, r, load):
            return minimise(start, r, gtol=gtol, max_iter=max_iter, backend=backend, load=load)

    rng = np.random.default_rng(seed)
    l0 = float(np.median(net.l0_b))
    zero = np.zeros_like(net.r_nc)
    r = np.array(net.r_nc) + (perturbation * l0 * rng.standard_normal(net.r_nc.shape) if perturbation else 0)
    found = minimiser(net, r, zero)
    load = strip_load(net.with_positions(found.r_nc))
    check_equilibrium(load)
    ref = load.reference
    state, u = state_response(load, ref, 0.0, found, rtol=rtol)
    states, nets, minima, inserted = [state], [ref], [found], set()
    prev = (state, ref, u)
    pending.pop(0)
    step_floor = min_step * max(pending, default=1.0)
    while pending and not state.failed:
        s = pending[0]
        ds = s - prev[0].prestress
        r = np.array(prev[1].r_nc)
        if predictor == "tangent":
            r += ds * prev[2].reshape(r.shape)
        if perturbation:
            r += perturbation * l0 * rng.standard_normal(r.shape)
        found = minimiser(ref, r, s * load.f_nc)
        state_net = ref.with_positions(found.r_nc)
        state, u = state_response(load, state_net, s, found, rtol=rtol)
        flags = ["inserted"] if s in inserted else []
        if not state.failed and is_jump(_potential(prev[0]), _potential(state), 1.0, jump_rtol):
            if 0.5 * ds >= step_floor:
                pending.insert(0, prev[0].prestress + 0.5 * ds)
                inserted.add(pending[0])
                continue
            flags.append("jump")
        if flags:
            state = replace(state, status=";".join([state.status, *flags]))
        states.append(state)
        nets.append(state_net)
        minima.append(found)
        pending.pop(0)
        prev = (state, state_net, u)
    return StrainPath(tuple(states), tuple(nets), complete=not state.failed, minima=tuple(minima))


__all__ = [
    "FLOPPY_LOAD",
    "PrestressState",
    "StripLoad",
    "check_equilibrium",
    "follow_prestress_path",
    "prestress_list",
    "state_response",
    "strip_load",
    "strip_volume",
]
