"""One analysis: what a request needs, by which route, computed once.

:func:`analyse` is the only place that wires network -> problem -> route -> response -> modes ->
relaxation-time distribution. ``run``, ``ensemble`` and the ``api`` functions (``compute_spectra``,
``compute_modes``, ``compute_slow_modes``) call it; none of them decides dense or sparse itself:
the route comes from :func:`nonaffine.solvers.policy.choose_route`.

    a = analyse(net, omega_w, needs=Needs(spectra=True, modes="all", vectors=True), rtol=1e-6)
    a.spectra.G_storage_w, a.modes.tau_a, a.distribution, a.route.reason

Shapes: w frequency, d degree of freedom, a mode, b histogram bin, e bin edge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..model.network import Network
from ..observables import moduli as obs
from ..observables.results import BulkSpectra, Modes, Spectra, check_finite
from ..physics.drive import shear_drive
from ..physics.hessian import assemble_hessian, check_bending_resolved
from ..physics.mobility import DEFAULT_BEAD_RADIUS, friction_for
from ..physics.problem import ResponseProblem, boundary_problem, bulk_problem, check_frequency_group
from ..solvers import modal, partial, pencil
from ..solvers.policy import Needs, Route, choose_route
from ..solvers.spectral_density import Density, count_floppy, relaxation_time_density
from ..util.checks import check_frequencies, check_positive
from ..util.limits import memory_problem, response_bytes
from . import contract
from .boundary_spectra import boundary_spectra

PENCIL_NOTE = "pencil (H, Z), eigenvalue = zeta / tau"


@dataclass(frozen=True, eq=False)
class Analysis:
    """Everything one request computed, and how.

    Attributes
    ----------
    problem : ResponseProblem        the linear problem solved
    route : Route                    the policy's decision (solver, modes, memory, reason)
    spectra : Spectra, BulkSpectra or None   G', G'', Gamma over the frequencies (``needs.spectra``)
    modes : Modes or None            all modes (``modes_complete``), or the slowest K
    modes_complete : bool            True when ``modes`` holds every mode
    slow : PartialModes or None      the slowest-K decomposition (route.modes == "slowest")
    density : Density or None        the KPM relaxation-time density (slowest route)
    distribution : Histogram or None P(log10 tau), fraction of non-floppy modes per decade
    kappa0_tau_a : (M,) or None      relaxation times with bending off (dense kappa = 0 control)
    kappa0_density : Density or None the same by KPM (sparse control): its floppy modes counted
                                     exactly (``kappa0_density.floppy_count``, inertia) and
                                     removed from the moments, so it holds the non-floppy ones
    basis : ModalBasis, PencilBasis or None   the dense decomposition, reusable
    U_picture_d : (n,) complex or None        U at ``picture_omega`` (not in the spectra)
    timings : dict                   seconds per stage
    """

    problem: ResponseProblem
    route: Route
    spectra: Spectra | BulkSpectra | None = None
    modes: Modes | None = None
    modes_complete: bool = False
    slow: partial.PartialModes | None = None
    density: Density | None = None
    distribution: obs.Histogram | None = None
    kappa0_tau_a: np.ndarray | None = None
    kappa0_density: Density | None = None
    basis: modal.ModalBasis | pencil.PencilBasis | None = None
    U_picture_d: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    def per_decade(self, edges, kappa0: bool = False) -> np.ndarray | None:
        """Fraction of all n modes per decade of tau in the bins ``edges`` (the ensemble's
        normalisation: floppy modes count in n), from the modes or the KPM density (which must
        have been made on the same ``edges``: ``analyse(..., tau_edges=edges)``)."""
        edges = np.asarray(edges, float)
        n = self.problem.n_dof
        width = np.diff(np.log10(edges))
        tau = self.kappa0_tau_a if kappa0 else (self.modes.tau_a if self.modes_complete and self.modes else None)
        dens = self.kappa0_density if kappa0 else self.density
        if tau is not None:
            counts, _ = np.histogram(tau[np.isfinite(tau)], bins=edges)
            return counts / max(n, 1) / width
        if dens is not None:
            return dens.counts_b / n / width
        return None


def _say(report, msg):
    if report is not None:
        report(msg)


def make_friction(
    net: Network,
    *,
    drag: float,
    hydrodynamics: str = "none",
    bead_radius: float = DEFAULT_BEAD_RADIUS,
    balance: bool = True,
):
    """The friction operator of ``[physics]`` for ``net`` (:func:`mobility.friction_for`).

    ``"rpy"`` needs a balanced drive (the periodic image sum defines M only on zero-net-force
    distributions) and is not available for networks periodic in z: InputError otherwise.
    """
    if hydrodynamics == "rpy":
        if not balance:
            raise InputError(
                'hydrodynamics = "rpy" needs a balanced drive (zero net force): '
                "set [drive] balance = true (CLI --balance)"
            )
        if getattr(net, "box_z", None) is not None:
            raise InputError(
                'hydrodynamics = "rpy" supports networks periodic in x only, this one is also periodic in z'
            )
    return friction_for(net.r_nc, drag=drag, hydrodynamics=hydrodynamics, bead_radius=bead_radius, box_x=net.box_x)


def _modes_of(net: Network, basis, drag: float, vectors: bool) -> Modes:
    """Modes from a ModalBasis or a PencilBasis (eigenvalue = zeta / tau for the pencil)."""
    h = basis.h_da if vectors else None
    ipr = pr = None
    if h is not None:
        ipr = obs.inverse_participation(h, net.dimension)
        pr = obs.participation_ratio(ipr, net.n_nodes)
    note = PENCIL_NOTE if isinstance(basis, pencil.PencilBasis) else ""
    return Modes(
        lambda_a=basis.lambda_a,
        tau_a=obs.relaxation_times(basis.lambda_a, drag),
        ipr_a=ipr,
        participation_a=pr,
        floppy_a=basis.floppy_a,
        floppy_tol=basis.floppy_tol,
        drag=drag,
        n_nodes=net.n_nodes,
        note=note,
    )


def _decompose(problem: ResponseProblem, H, route: Route, balanced: bool):
    if route.solver == "pencil" or route.modes == "pencil":
        tol = pencil.DEFAULT_FLOPPY_TOL if problem.floppy_tol is None else problem.floppy_tol
        return pencil.decompose(
            H, problem.friction, dimension=problem.dimension, floppy_tol=tol, reduce=None if balanced else False
        )
    return modal.decompose(H, floppy_tol=problem.floppy_tol, vectors=route.vectors)


def _is_balanced(f_d, d: int) -> bool:
    try:
        pencil.check_balanced(f_d, d)
    except InputError:
        return False
    return True


def analyse(
    net: Network,
    omega_w=None,
    *,
    needs: Needs = Needs(),
    rtol: float = 1e-6,
    solver: str = "auto",
    drag: float = 1.0,
    hydrodynamics: str = "none",
    bead_radius: float = DEFAULT_BEAD_RADIUS,
    friction=None,
    f0: float | None = None,
    balance: bool = False,
    bending_scale: float = 1.0,
    floppy_tol: float | None = None,
    hessian=None,
    basis=None,
    nonaffinity: bool = True,
    per_node: bool = False,
    keep_displacements: bool = False,
    picture_omega: float | None = None,
    tau_edges=None,
    n_bins: int = 40,
    distribution: bool = False,
    progress: bool = False,
    report=None,
    protocol: str = "boundary",
    solvent_viscosity: float = 0.0,
    floppy_space=None,
    accept_inaccurate: bool = False,
) -> Analysis:
    """Compute what ``needs`` asks for ``net`` under ``protocol``, by the policy's route.

    Parameters
    ----------
    net : Network
    omega_w : (W,) float or None
        Frequencies (time^-1), needed when ``needs.spectra``.
    needs : Needs
        spectra, modes ("none", "free", "all", "slowest", "auto"), vectors, slowest K, kappa0.
    rtol : float
        Requested relative accuracy of G' and G'' (the route's contract).
    solver : str
        "auto" (the policy decides) or a route name of :data:`solvers.SOLVERS`.
    drag, hydrodynamics, bead_radius : the friction (``[physics]``); ``friction`` overrides them
        with a ready operator.
    f0, balance : the boundary drive (:func:`drive.shear_drive`; f0 None: 1).
    protocol : "boundary" (the paper's boundary drive) or "affine-solvent" (a fully periodic
        network in an affinely flowing solvent, :mod:`nonaffine.physics.bulk`: the spectra are then a
        :class:`~nonaffine.observables.results.BulkSpectra`; the boundary-drive arguments f0, balance, per_node, a
        non-scalar friction and the network picture are refused).
    solvent_viscosity : eta_s of the affine-solvent protocol (adds i w eta_s to G*; 0: off);
        refused under the boundary drive (its solvent is at rest).
    bending_scale, floppy_tol, hessian : the Hessian (assembled when ``hessian`` is None).
    basis : a ModalBasis / PencilBasis of this Hessian to reuse (then no decomposition is made).
    nonaffinity, per_node, keep_displacements : what the spectra keep.
    picture_omega : also U at this frequency (``Analysis.U_picture_d``; solved in the same sweep).
    tau_edges, n_bins : bins of the relaxation-time distribution (KPM is made on them).
    distribution : also the relaxation-time distribution (``Analysis.distribution``).
    report : callable(str) receiving one line per stage.
    floppy_space : the rigid part's floppy space (``RigidityReport.floppy_space``): the slowest
        modes take it where it is that of this very H (:func:`partial.slowest_modes` checks;
        never the kappa = 0 control's, whose H differs), instead of finding it again.
    accept_inaccurate : keep spectra whose achieved error estimate is above ``rtol``, marked
        (``info.extra["accept_inaccurate"]``); False (default): :class:`~nonaffine.errors.AccuracyError`
        (:mod:`.contract`, checked once, right after the solve).

    The CLI calls it as e.g. ``analyse(net, omega, needs=Needs(spectra=True), rtol=args.rtol,
    solver=args.solver, drag=args.drag, hydrodynamics=args.hydrodynamics,
    bead_radius=args.bead_radius, f0=args.f0, balance=args.balance, floppy_tol=args.floppy_tol,
    hessian=H, per_node=args.per_node)``.
    """
    drag = check_positive("drag", drag)
    if not (np.isfinite(rtol) and rtol > 0):
        raise InputError(f"rtol must be positive and finite, got {rtol}")
    bulk_ = protocol == "affine-solvent"
    _check_protocol(
        net,
        protocol,
        solvent_viscosity,
        f0=f0,
        balance=balance,
        per_node=per_node,
        hydrodynamics=hydrodynamics,
        friction=friction,
        solver=solver,
        picture_omega=picture_omega,
    )
    if needs.spectra:
        omega_w = check_frequencies(omega_w)
    timings: dict = {}
    t = time.perf_counter()
    if hessian is None:
        check_bending_resolved(net, bending_scale)
    H = assemble_hessian(net, bending_scale=bending_scale) if hessian is None else hessian
    if H.shape != (net.n_dof, net.n_dof):
        raise InputError(f"Hessian has shape {H.shape}, the network needs {(net.n_dof, net.n_dof)}")
    if bulk_:
        from ..physics import bulk

        aff = bulk.affine_response(net, bending_scale=bending_scale)
        drive = None
        problem = bulk_problem(H, aff.xi_d, drag=drag, dimension=net.dimension, floppy_tol=floppy_tol)
    else:
        drive = shear_drive(net, 1.0 if f0 is None else f0, balance=balance)
        if friction is None:
            friction = make_friction(
                net, drag=drag, hydrodynamics=hydrodynamics, bead_radius=bead_radius, balance=balance
            )
        problem = boundary_problem(net, drive, H=H, drag=drag, floppy_tol=floppy_tol, friction=friction)
    scaled, scaling = problem.scaled()  # solved in its own units, reported in the user's
    if needs.spectra:
        check_frequency_group(scaled, scaling.omega(omega_w))
    t_hessian = time.perf_counter() - t
    if basis is not None:
        name = "pencil" if isinstance(basis, pencil.PencilBasis) else "modal"
        route = choose_route(problem, rtol, needs, solver=name if needs.spectra else "auto")
        route = replace(route, dense=False)  # the given basis serves: no decomposition
    else:
        route = choose_route(problem, rtol, needs, solver=solver)
    if needs.spectra:  # every allocation that grows with the frequencies, before any is made
        modal_ = route.solver in ("modal", "pencil")
        problem_ = memory_problem(
            response_bytes(omega_w.size, net.n_dof, modal=modal_),
            f"the response at {omega_w.size} frequencies of {net.n_dof} degrees of freedom ({route.solver} route)",
        )
        if problem_:
            raise InputError(f"{problem_}: use fewer frequencies")
    balanced = True if drive is None else _is_balanced(drive.f_d, problem.dimension)  # None: bulk_
    if route.dense:
        what = (
            "pencil (H, Z)"
            if route.modes == "pencil" or route.solver == "pencil"
            else f"{net.n_dof} x {net.n_dof} Hessian (dense, {'with' if route.vectors else 'no'} vectors)"
        )
        _say(report, f"eigen-decomposition of the {what}" if "Hessian" in what else f"decomposition of the {what}")
        t = time.perf_counter()
        basis = scaling.basis(_decompose(scaled, scaled.H, route, balanced))
        timings["eigen"] = time.perf_counter() - t
    spectra = U_picture = None
    with contract.watching() as caught:  # the solvers' warnings, settled by the contract below
        if needs.spectra and bulk_:
            _say(report, f"affine-solvent response at {omega_w.size} frequencies by the {route.solver} solver")
            from .bulk_sweep import sweep

            spectra, problem = sweep(
                net,
                H,
                aff,
                omega_w,
                solver=route.solver,
                drag=drag,
                solvent_viscosity=solvent_viscosity,
                rtol=rtol,
                floppy_tol=floppy_tol,
                bending_scale=bending_scale,
                basis=basis,
                keep_displacements=keep_displacements,
                progress=progress,
            )
            spectra = replace(spectra, timings={"hessian": t_hessian, **spectra.timings})
            _say(
                report,
                f"{spectra.info.solver} solver: achieved error estimate {spectra.error_w.max():.2e} of "
                f"|G*| (requested rtol {rtol:g})",
            )
            timings["spectra"] = spectra.timings["static"] + spectra.timings["solve"]
        elif needs.spectra:
            kept = (nonaffinity, per_node, keep_displacements)
            spectra, U_picture = boundary_spectra(
                net,
                scaled,
                drive,
                omega_w,
                route,
                scaling.basis(basis, to_user=False),
                rtol,
                kept,
                picture_omega,
                progress,
                report,
                t_hessian,
                scaling,
            )
            timings["spectra"] = spectra.timings["solve"]
    spectra = contract.settle(spectra, rtol, accept_inaccurate, caught)  # AccuracyError above rtol
    modes, complete, slow, dens = None, False, None, None
    uses_basis = route.solver in ("modal", "pencil") or route.modes in ("dense", "pencil")
    if route.modes in ("dense", "pencil") and basis is not None:
        modes, complete = _modes_of(net, basis, drag, route.vectors or needs.vectors), True
    elif route.modes == "slowest":
        k = route.slowest
        _say(report, f"the {k} slowest modes by shift-invert block Krylov, the relaxation-time distribution by KPM")
        t = time.perf_counter()
        slow = partial.slowest_modes(
            H, int(k), floppy_tol=floppy_tol, vectors=True, progress=progress, floppy=floppy_space
        )
        ipr = obs.inverse_participation(slow.h_da, net.dimension)
        modes = Modes(
            lambda_a=slow.lambda_a,
            tau_a=obs.relaxation_times(slow.lambda_a, drag),
            ipr_a=ipr,
            participation_a=obs.participation_ratio(ipr, net.n_nodes),
            floppy_a=slow.floppy_a,
            floppy_tol=slow.floppy_tol,
            drag=drag,
            n_nodes=net.n_nodes,
        )
        if distribution or tau_edges is not None:
            dens = relaxation_time_density(H, drag, slow=slow, edges=tau_edges, n_bins=n_bins)
        timings["slow_modes"] = time.perf_counter() - t
    hist = None
    if distribution:
        if complete and modes is not None and np.isfinite(modes.tau_a).any():  # complete: modes set
            hist = obs.relaxation_time_distribution(modes.tau_a, n_bins, edges=tau_edges)
        elif dens is not None:
            hist = dens.histogram
    tau0, dens0 = None, None
    if needs.kappa0:
        t = time.perf_counter()
        H0 = assemble_hessian(net, bending_scale=0.0)
        if route.modes in ("dense", "pencil"):
            p0, s0 = replace(problem, H=H0).scaled()
            b0 = s0.basis(_decompose(p0, p0.H, replace(route, vectors=False), balanced))
            tau0 = obs.relaxation_times(b0.lambda_a, drag)
        else:  # floppy modes counted by inertia, their delta at lambda = 0 removed before the kernel
            dens0 = relaxation_time_density(
                H0, drag, edges=tau_edges, n_bins=n_bins, floppy=count_floppy(H0, floppy_tol=floppy_tol)
            )
        timings["kappa0"] = time.perf_counter() - t
    check_finite(spectra, modes)
    return Analysis(
        problem=problem,
        route=route,
        spectra=spectra,
        modes=modes,
        modes_complete=complete,
        slow=slow,
        density=dens,
        distribution=hist,
        kappa0_tau_a=tau0,
        kappa0_density=dens0,
        basis=basis if uses_basis else None,
        U_picture_d=U_picture,
        timings=timings,
    )


def _check_protocol(
    net, protocol, solvent_viscosity, *, f0, balance, per_node, hydrodynamics, friction, solver, picture_omega
) -> None:
    """InputError for what ``protocol`` cannot mean (docs/bulk.md): under the affine solvent
    every boundary-drive argument; under the boundary drive a solvent viscosity."""
    from ..physics.problem import PROTOCOLS

    if protocol not in PROTOCOLS:
        raise InputError(f"unknown protocol {protocol!r}; choose from {', '.join(PROTOCOLS)}")
    from ..physics.bulk import check_solvent_viscosity

    eta = check_solvent_viscosity(solvent_viscosity)
    if protocol == "boundary":
        if eta != 0:
            raise InputError(
                "a solvent viscosity is only defined under the affine-solvent protocol "
                "(the boundary drive's solvent is at rest)"
            )
        return
    bad = [
        name
        for name, on in (
            ("f0", f0 is not None),
            ("balance", balance),
            ("per_node", per_node),
            ("the network picture", picture_omega is not None),
        )
        if on
    ]
    if bad:
        raise InputError(
            f"{bad[0]} belongs to the boundary drive and means nothing under the "
            "affine-solvent protocol (there are no boundary nodes)"
        )
    if hydrodynamics != "none" or (friction is not None and not friction.is_scalar):
        raise InputError(
            "the affine-solvent protocol supports only free-draining friction "
            '(hydrodynamics = "none"): RPY is not implemented for it'
        )
    if solver == "pencil":
        raise InputError(
            "the pencil route is for non-scalar friction; the affine-solvent protocol "
            "takes auto, modal, direct or krylov"
        )
    from ..physics.bulk import check_spans

    check_spans(net)


def analyse_request(request, net: Network, *, report=None, progress: bool = False, **options) -> Analysis:
    """:func:`analyse` of ``net`` with a resolved request (:class:`~nonaffine.pipeline.plan.AnalysisRequest`:
    a scene's ``[physics]``, ``[drive]``, ``[solver]``, ``[frequencies]`` and ``[outputs]`` as values);
    ``options`` the arguments a request does not hold (``floppy_space``, ``hessian``, ...)."""
    return analyse(net, **request.kwargs(), report=report, progress=progress, **options)


def needs_of_scene(scene) -> tuple[Needs, bool]:
    """Deprecated here: :func:`nonaffine.pipeline.resolve.needs_of_scene`."""
    from . import resolve

    return resolve.needs_of_scene(scene)


def analyse_scene(
    scene, net: Network, *, omega_w=None, needs: Needs | None = None, report=None, progress: bool = False, **options
) -> Analysis:
    """The scene's entry into :func:`analyse` (benchmarks/bench_member.py): the scene resolved
    (:func:`nonaffine.pipeline.resolve.analysis_request`), then ``options`` override."""
    from .resolve import analysis_request

    kw = {**analysis_request(scene, omega_w=omega_w, needs=needs).kwargs(), **options}
    return analyse(net, **kw, report=report, progress=progress)
