"""The quasi-static strain path minimised by LAMMPS (the ``lammps`` minimiser of the prestrain
protocol, docs/conventions.md "Prestrain"), beside the in-process Newton one.

The path is :func:`nonaffine.physics.prestrain.follow_strain_path` itself, with its energy
minimisations done by one in-process LAMMPS session (:func:`.session.network_session`, the
network read fully periodic, ``boundary p p p``, as a triclinic cell). For each state the
session gets the state's box by ``change_box all xy final TILT remap`` (TILT = tilt_0 + gamma
L_y, exact to the bit: ``repr`` of the float), the path's starting guess (the previous state
sheared affinely, plus the optional random perturbation; the same guess Newton gets) by
``scatter_atoms``, then ``minimize ETOL FTOL MAXITER MAXEVAL`` with ``min_style`` cg (``min_modify
line forcezero``) or fire. Everything else (saddle escapes, jump refinement, inserted states,
the response) is the physics layer's, computed from LAMMPS's positions by
:func:`~nonaffine.physics.prestrain.state_response`, so only the minimisation differs from
``newton``.

Per state LAMMPS reports (:class:`LammpsMinimum`, in ``StrainPath.minima``): the energy pe, the
stress sigma = -pxy and the normal stress -pyy (divided by LAMMPS's ``nktv2p``, 1 in lj
units: the network's energy / length^d; LAMMPS divides the virial by its box volume L_x L_y in
2D, L_x L_y L_z in 3D, which is ``Network.volume``; the velocities are zeroed after each
``minimize``, so no kinetic term enters), the final force 2-norm and largest component, the
iterations and LAMMPS's stopping criterion. The path's rows (:class:`StrainState`) carry
LAMMPS's pe, -pxy, -pyy, iterations and largest force component (``gradient_norm``); their
K, spectrum, non-affinity and stress error are those of the analytic Hessian at LAMMPS's
positions.

Convergence. LAMMPS's FTOL is a force 2-norm; the default is FTOL_REL k l0 = 1e-12 k l0 (k, l0
the median bond stiffness and rest length), 100 times below the Newton rule max |dE/dr_i| <=
GTOL k l0 = 1e-10 k l0, because CG stops just below its tolerance while Newton overshoots it
quadratically (measured, 12 x 12 diluted lattice, kappa 1e-2: with FTOL 1e-10 the central
difference of -pxy at step 1e-5 met K to 1.5e-7, with 1e-12 to 1.6e-9). ETOL = 0: the energy
criterion off. A state is converged when its final force 2-norm is at or below max(FTOL,
GTOL k l0) (so it meets the Newton rule: the 2-norm bounds every component), or when ETOL > 0
and LAMMPS stopped on its energy tolerance; otherwise it is "not-converged", which ends the
path as for Newton, whatever LAMMPS's stopping criterion says (kept in ``stop``). The final
forces decide, not the criterion's name, because (measured, LAMMPS 22 Jul 2025): LAMMPS tests
its force criterion only after an iteration that lowered the energy, so an already relaxed
start (state 0 of a minimised file, forces 2e-14) stops on "linesearch alpha is zero" (cg) or
"quadratic factors are zero"; CG stalls on "linesearch alpha is zero" at its round-off floor
(about 1e-13 on the perfect lattice); and ``min_modify line backtrack`` reported "energy
tolerance" with ETOL = 0 and a force norm of 1e-4 (a diluted lattice). Line search: forcezero
by default (quadratic stalled at a force norm of 7e-9 on that lattice, where forcezero and
fire reached 1e-10).

The strip under prestress (the boundary protocol): :func:`follow_prestress_path_lammps`, the
path of :func:`nonaffine.physics.prestress.follow_prestress_path` with the dead boundary load
as ``fix addforce`` on the top and bottom rows and ``fix_modify ... energy yes`` (so that
``minimize`` minimises E - f . x; :class:`StripLoadMinimiser`); the strip is read ``boundary
p s p``. Its rows' strain, K and energy are computed from LAMMPS's positions (the prestress is
the input there); LAMMPS's -pxy of a shrink-wrapped box means nothing for it and is not used.

Positions: LAMMPS returns them wrapped into its cell; they are unwrapped to the image nearest
the starting guess (``Network.minimum_image`` of the displacement), so a state's network is
its starting network (:func:`~nonaffine.physics.bulk.sheared`) with the relaxed positions
(``Network.with_positions``). Serial sessions only (the stopping criterion is read from rank
0's log).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError
from ...model.network import Network
from ...physics import bulk
from ...physics.minimise import GTOL, Minimum, force_scale
from ...physics.prestrain import JUMP_RTOL, MIN_STEP, RTOL, StrainPath, follow_strain_path, strain_list
from .session import network_session

MIN_STYLES = ("cg", "fire")
LINE_SEARCHES = ("forcezero", "quadratic", "backtrack")
FTOL_REL = 1e-12  # LAMMPS's ftol: 1e-12 k l0 (module docstring)
MAXITER = 200000
MAXEVAL = 2000000
LAMMPS_OPTIONS = ("min_style", "etol", "ftol", "maxiter", "maxeval", "line")  # the minimiser's own
THERMO = "thermo_style custom step pe pxx pyy pzz pxy fnorm fmax"


@dataclass(frozen=True)
class LammpsMinimum(Minimum):
    """A :class:`~nonaffine.physics.minimise.Minimum` from LAMMPS (module docstring).

    Extra attributes
    ----------------
    shear_stress : float    -pxy / nktv2p (energy / volume)
    normal_stress : float   -pyy / nktv2p
    fnorm : float           the final force 2-norm (``gradient_max`` is LAMMPS's fmax)
    tilt : float            LAMMPS's box tilt xy at the state
    stop : str              LAMMPS's stopping criterion (also ``status``)
    """

    shear_stress: float = float("nan")
    normal_stress: float = float("nan")
    fnorm: float = float("nan")
    tilt: float = 0.0
    stop: str = ""


class LammpsMinimiser:
    """``minimiser(start, r_nc) -> LammpsMinimum`` for :func:`follow_strain_path`, on the open
    ``session`` holding ``net`` (module docstring). Options as :func:`follow_strain_path_lammps`."""

    def __init__(
        self,
        session,
        net: Network,
        *,
        min_style="cg",
        etol=0.0,
        ftol=None,
        maxiter=MAXITER,
        maxeval=MAXEVAL,
        line="forcezero",
    ):
        if min_style not in MIN_STYLES:
            raise InputError(
                f"the LAMMPS minimiser's min_style must be one of {', '.join(MIN_STYLES)}, got {min_style!r}"
            )
        self.ftol = FTOL_REL * force_scale(net) if ftol is None else float(ftol)
        self.etol = float(etol)
        for name, v in (("etol", self.etol), ("ftol", self.ftol)):
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"the LAMMPS {name} must be >= 0 and finite, got {v}")
        for name, v in (("maxiter", maxiter), ("maxeval", maxeval)):
            if int(v) != v or v < 1:
                raise InputError(f"the LAMMPS {name} must be a positive integer, got {v}")
        self.maxiter, self.maxeval = int(maxiter), int(maxeval)
        self.accept = max(self.ftol, GTOL * force_scale(net))  # the final 2-norm that passes
        self.min_style = min_style
        if line not in LINE_SEARCHES:
            raise InputError(f"the LAMMPS line search must be one of {', '.join(LINE_SEARCHES)}, got {line!r}")
        self.line = line
        self.session = session
        self.tilt = float(net.tilt_xy)  # the tilt LAMMPS read from the data file
        self.n_calls = 0
        session.command(THERMO)  # pxy and pyy current after every run (thermo_style resets norm)
        session.command("thermo_modify norm no flush yes")
        self.nktv2p = float(session.lmp.extract_global("nktv2p"))

    def __call__(self, start: Network, r_nc) -> LammpsMinimum:
        s = self.session
        if start.tilt_xy != self.tilt:
            s.command(f"change_box all xy final {float(start.tilt_xy)!r} remap")
            self.tilt = float(start.tilt_xy)
        r0 = np.asarray(r_nc, dtype=float)
        s.set_positions(r0)
        m = s.minimize(
            etol=self.etol,
            ftol=self.ftol,
            maxiter=self.maxiter,
            maxeval=self.maxeval,
            min_style=self.min_style,
            line=self.line if self.min_style == "cg" else None,
        )
        self.n_calls += 1
        r = r0 + start.minimum_image(m.r_nc - r0)  # LAMMPS wraps into its cell: the nearest image
        lmp = s.lmp
        return LammpsMinimum(
            r_nc=r,
            energy=m.energy,
            gradient_max=m.fmax,
            iterations=m.iterations,
            converged=bool(m.fnorm <= self.accept or (self.etol > 0 and m.stop == "energy tolerance")),
            status=m.stop or "unknown",
            shear_stress=-float(lmp.get_thermo("pxy")) / self.nktv2p,
            normal_stress=-float(lmp.get_thermo("pyy")) / self.nktv2p,
            fnorm=m.fnorm,
            tilt=float(lmp.extract_box()[2]),
            stop=m.stop,
        )


def follow_strain_path_lammps(
    net: Network,
    strains,
    *,
    min_style: str = "cg",
    etol: float = 0.0,
    ftol: float | None = None,
    maxiter: int = MAXITER,
    maxeval: int = MAXEVAL,
    line: str = "forcezero",
    rtol: float = RTOL,
    perturbation: float = 0.0,
    seed: int = 0,
    predictor: str = "affine",
    jump_rtol: float = JUMP_RTOL,
    min_step: float = MIN_STEP,
    data=None,
    coeffs=None,
) -> StrainPath:
    """The quasi-static simple-shear path of the fully periodic ``net`` with LAMMPS minimising
    each state (module docstring); the other options are those of
    :func:`~nonaffine.physics.prestrain.follow_strain_path`. ``data``, ``coeffs``: the data
    file ``net`` was read from and its coefficients (:func:`.session.network_session`; default
    a data file written from ``net``).

    Returns the :class:`StrainPath` whose rows hold LAMMPS's energy, -pxy and -pyy (and K,
    spectrum, status from the analytic Hessian at LAMMPS's positions); ``minima`` holds each
    state's :class:`LammpsMinimum`."""
    bulk.check_spans(net)
    strain_list(strains)  # refused before LAMMPS starts
    with network_session(net, data=data, coeffs=coeffs) as session:
        run = LammpsMinimiser(
            session, net, min_style=min_style, etol=etol, ftol=ftol, maxiter=maxiter, maxeval=maxeval, line=line
        )
        path = follow_strain_path(
            net,
            strains,
            rtol=rtol,
            perturbation=perturbation,
            seed=seed,
            predictor=predictor,
            jump_rtol=jump_rtol,
            min_step=min_step,
            minimiser=run,
        )
    states = tuple(
        replace(st, shear_stress=m.shear_stress, normal_stress=m.normal_stress)
        for st, m in zip(path.states, path.minima)
    )
    return replace(path, states=states)


class StripLoadMinimiser(LammpsMinimiser):
    """``minimiser(start, r_nc, load)`` for :func:`~nonaffine.physics.prestress.follow_prestress_path`:
    the dead load as two ``fix addforce`` (the top and the bottom rows, each row's force per
    atom), with ``fix_modify ... energy yes`` so that ``minimize`` sees the work term -f . x
    (LAMMPS's unwrapped coordinates: the same function as E - f . (r - r_ref) up to a
    constant). The rows are groups of atom IDs (the session's IDs are 1..N in node order)."""

    def __init__(self, session, net: Network, **options):
        super().__init__(session, net, **options)
        self.rows = {"nonaffine_top": net.top_n, "nonaffine_bottom": net.bottom_n}
        for name, nodes in self.rows.items():
            session.command(f"group {name} id {' '.join(str(int(i) + 1) for i in nodes)}")
        self.fixed = False

    def __call__(self, start: Network, r_nc, load) -> LammpsMinimum:
        f = np.asarray(load, dtype=float).reshape(start.r_nc.shape)
        for name, nodes in self.rows.items():
            row = f[nodes]
            if not np.all(row == row[0]):
                raise InputError("the LAMMPS strip minimiser takes one force per boundary row")
            if self.fixed:
                self.session.command(f"unfix {name}")
            forces = " ".join(repr(float(c)) for c in (*row[0], 0.0)[:3])
            self.session.command(f"fix {name} {name} addforce {forces}")
            self.session.command(f"fix_modify {name} energy yes")
        self.fixed = True
        return super().__call__(start, r_nc)


def follow_prestress_path_lammps(net: Network, prestresses, *, coeffs=None, **options) -> StrainPath:
    """The strip ``net`` under increasing prestress with LAMMPS minimising each state
    (:class:`StripLoadMinimiser`, ``boundary p s p``); ``options``: LAMMPS's (:data:`LAMMPS_OPTIONS`,
    as in :func:`follow_strain_path_lammps`) and the path's (``rtol``, ``perturbation``, ``seed``,
    ``predictor``, ``jump_rtol``, ``min_step`` of
    :func:`~nonaffine.physics.prestress.follow_prestress_path`); the path, strain, K and flags
    are the physics layer's at LAMMPS's positions."""
    from ...physics.prestress import follow_prestress_path, prestress_list

    prestress_list(prestresses)  # refused before LAMMPS starts
    if net.box_y is not None:
        raise InputError("the boundary protocol needs a strip (free in y, with boundary rows), not a periodic cell")
    net.check_boundary()
    with network_session(net, coeffs=coeffs) as session:
        lammps = {k: options.pop(k) for k in LAMMPS_OPTIONS if k in options}
        run = StripLoadMinimiser(session, net, **lammps)
        return follow_prestress_path(net, prestresses, minimiser=run, **options)


__all__ = [
    "LammpsMinimiser",
    "LammpsMinimum",
    "StripLoadMinimiser",
    "follow_prestress_path_lammps",
    "follow_strain_path_lammps",
]
