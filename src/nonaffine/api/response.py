"""The public pipeline: network -> Hessian -> response -> observables.

:func:`spectra` and :func:`modes` (``na.spectra``, ``na.modes``), the static modulus of the bulk
protocol, and the classic entry points ``compute_*`` (kept; they also return the reusable
decomposition). Each is a thin wrapper of :func:`nonaffine.pipeline.analysis.analyse`, which owns
the route; nothing here parses files or options.
"""

from __future__ import annotations

from ..model.network import Network
from ..observables.results import BulkSpectra, Modes, Spectra  # noqa: F401  (public result types)
from ..physics.mobility import DEFAULT_BEAD_RADIUS
from ..solvers import modal, partial
from ..solvers.policy import Needs
from ..util.checks import check_frequencies, check_positive  # noqa: F401


def spectra(
    net: Network,
    omega_w,
    *,
    protocol: str = "boundary",
    drag: float = 1.0,
    f0: float | None = None,
    balance: bool = False,
    hydrodynamics: str = "none",
    bead_radius: float = DEFAULT_BEAD_RADIUS,
    solvent_viscosity: float = 0.0,
    solver: str = "auto",
    rtol: float = 1e-6,
    floppy_tol: float | None = None,
    bending_scale: float = 1.0,
    hessian=None,
    basis=None,
    nonaffinity: bool = True,
    per_node: bool = False,
    keep_displacements: bool = False,
    progress: bool = False,
    accept_inaccurate: bool = False,
) -> Spectra | BulkSpectra:
    """G'(w), G''(w) and the non-affinity of ``net`` under one protocol.

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=True)``), which
    picks the route that meets ``rtol`` (``spectra.info`` reports the route and its error).

    Parameters
    ----------
    net : Network
        The network; fully periodic (``box_y``) for ``protocol="affine-solvent"``.
    omega_w : (n_omega,) array_like of float
        Angular frequencies, 1 / time, positive and finite.
    protocol : {"boundary", "affine-solvent"}
        The paper's drive of the top and bottom rows in a solvent at rest, or a fully periodic
        network in an affinely flowing solvent (docs/bulk.md).
    drag : float
        zeta, force / velocity.
    f0, balance : float or None, bool
        The boundary drive: force amplitude (None: 1) and a balanced drive (zero net force).
        Boundary protocol only.
    hydrodynamics : {"none", "rpy"}
        Free-draining friction, or periodic Rotne-Prager-Yamakawa hydrodynamics (needs
        ``balance=True``; boundary protocol only).
    bead_radius : float
        The RPY bead radius a, lattice spacings.
    solvent_viscosity : float
        eta_s of the affine-solvent protocol (modulus x time; adds i w eta_s to G*); 0: off.
    solver : str
        "auto" (the policy decides), "modal", "direct", "krylov", "pencil" or "hydro-krylov".
    rtol : float
        Requested relative accuracy of G' and G'' at every frequency.
    floppy_tol : float or None
        Relative floppy threshold; None: chosen from the spectrum.
    bending_scale : float
        Multiplies every bending term (0: central forces only).
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian of ``net``.
    basis : ModalBasis or PencilBasis, optional
        A decomposition of this Hessian to reuse (:func:`compute_spectra` returns one).
    nonaffinity, per_node, keep_displacements : bool
        What the spectra keep: Gamma(w), the paper's per-node moduli (boundary only), U_wd.
    progress : bool
        A progress bar on stderr.
    accept_inaccurate : bool
        Keep spectra whose achieved error estimate is above ``rtol``, marked
        (``info.extra["accept_inaccurate"]``, written to the CSV header and results.h5); False:
        such a result is refused with AccuracyError.

    Returns
    -------
    Spectra or BulkSpectra
        :class:`Spectra` under the boundary drive, :class:`BulkSpectra` under the affine
        solvent; arrays of shape (n_omega,), simulation units. Bit for bit the numbers of
        :func:`compute_spectra` / :func:`compute_bulk_spectra` with the same arguments.

    Raises
    ------
    InputError
        For an argument the protocol cannot mean (e.g. ``balance`` under the affine solvent).
    AccuracyError
        A SolverError: the achieved error estimate is above ``rtol`` (and ``accept_inaccurate``
        is False); its ``estimate``, ``rtol`` and ``route`` say by how much, on which route.
    """
    params = dict(locals())  # the parameters, as given: forwarded to analyse by name
    a = _analysed(net, omega_w, Needs(spectra=True), params)
    assert a.spectra is not None  # needs.spectra: analyse computed them
    return a.spectra


def modes(
    net: Network,
    *,
    slowest: int | None = None,
    drag: float = 1.0,
    vectors: bool = True,
    floppy_tol: float | None = None,
    bending_scale: float = 1.0,
    protocol: str = "boundary",
    hydrodynamics: str = "none",
    bead_radius: float = DEFAULT_BEAD_RADIUS,
    balance: bool = False,
    hessian=None,
    basis=None,
    progress: bool = False,
) -> Modes:
    """The normal modes of ``net``: all of them, or the ``slowest`` k.

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse`: all modes by dense
    eigen-decomposition (``Needs(modes="all")``, as :func:`compute_modes`), or the k slowest
    non-floppy modes (and every floppy one) by shift-invert block Krylov
    (``Needs(modes="slowest")``, as :func:`compute_slow_modes`).

    Parameters
    ----------
    net : Network
    slowest : int, optional
        Only the k slowest non-floppy modes (for sizes where the dense decomposition does not
        fit); None: all modes.
    drag : float
        zeta, force / velocity: tau = zeta / lambda.
    vectors : bool
        Compute eigenvectors (then IPR and participation); always True with ``slowest``.
    floppy_tol : float or None
        Relative floppy threshold; None: chosen from the spectrum.
    bending_scale : float
        Multiplies every bending term (0: central forces only).
    protocol : {"boundary", "affine-solvent"}
        How the network is read (fully periodic for "affine-solvent"); the modes are H's.
    hydrodynamics, bead_radius, balance : str, float, bool
        With ``hydrodynamics="rpy"`` (and ``balance=True``) the modes of the pencil (H, Z):
        eigenvalue = zeta / tau (``Modes.note`` says so). All modes only.
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian of ``net``.
    basis : ModalBasis or PencilBasis, optional
        A decomposition to read the modes from (no new one is made).
    progress : bool
        A progress bar on stderr (``slowest``).

    Returns
    -------
    Modes
        Arrays of shape (n_modes,): eigenvalues (energy / length^2), tau (time), IPR, floppy.
        ``Modes.distribution`` of the slowest k is the distribution of those modes only.
    """
    params = dict(locals())  # the parameters, as given: forwarded to analyse by name
    if slowest is None:
        needs = Needs(spectra=False, modes="all", vectors=vectors)
    else:
        needs = Needs(spectra=False, modes="slowest", vectors=True, slowest=int(slowest))
    a = _analysed(net, None, needs, {k: v for k, v in params.items() if k not in ("slowest", "vectors")})
    assert a.modes is not None  # needs.modes: analyse computed them
    return a.modes


def static_modulus(
    net: Network,
    *,
    solver: str = "auto",
    rtol: float = 1e-10,
    bending_scale: float = 1.0,
    floppy_tol: float | None = None,
    hessian=None,
):
    """The static non-affine shear modulus G(0) of a fully periodic network (no frequency sweep).

    The affine-solvent protocol's G(0) = E_2(u*) / V by the relaxed-energy route
    (:func:`nonaffine.physics.bulk.static_modulus`): modal for small networks, one sparse
    factorisation above.

    Parameters
    ----------
    net : Network
        Fully periodic (``box_y``).
    solver : {"auto", "modal", "direct", "krylov"}
    rtol : float
        Requested relative accuracy (at least 1e-10 is used for the route choice).
    bending_scale : float
        Multiplies every bending term.
    floppy_tol : float or None
        Relative floppy threshold of the modal route; None: chosen from the spectrum.
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian of ``net``.

    Returns
    -------
    StaticModulus
        ``G_static`` (G(0), modulus units), ``error_abs`` (its estimated absolute error),
        ``G_A`` (the Born term), ``G_naive``, ``u_d`` and ``du_d`` ((d N,), u* and its last
        correction), ``backend``.
    """
    from ..physics.bulk import static_modulus as _static_modulus

    return _static_modulus(
        net, solver=solver, rtol=rtol, bending_scale=bending_scale, floppy_tol=floppy_tol, hessian=hessian
    )


def compute_modes(
    net: Network,
    *,
    drag: float = 1.0,
    vectors: bool = True,
    floppy_tol: float | None = None,
    hessian=None,
    basis: modal.ModalBasis | None = None,
    protocol: str = "boundary",
) -> Modes:
    """All modes of the network by dense eigen-decomposition (eigenvalues only if not ``vectors``).

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=False, modes="all")``);
    :func:`modes` is the same with more options.

    Parameters
    ----------
    net : Network
    drag : float
        zeta, force / velocity.
    vectors : bool
        Compute eigenvectors (then IPR and participation).
    floppy_tol : float or None
        Relative floppy threshold; None: chosen from the spectrum.
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian of ``net``.
    basis : ModalBasis, optional
        A decomposition to read the modes from.
    protocol : {"boundary", "affine-solvent"}

    Returns
    -------
    Modes
        Arrays of shape (d N,).
    """
    from ..pipeline.analysis import analyse

    a = analyse(
        net,
        needs=Needs(spectra=False, modes="all", vectors=vectors),
        drag=drag,
        floppy_tol=floppy_tol,
        hessian=hessian,
        basis=basis,
        protocol=protocol,
    )
    assert a.modes is not None  # needs.modes: analyse computed them
    return a.modes


def compute_slow_modes(
    net: Network,
    k: int,
    *,
    drag: float = 1.0,
    floppy_tol: float | None = None,
    hessian=None,
    progress: bool = False,
    protocol: str = "boundary",
) -> tuple[Modes, partial.PartialModes]:
    """The k slowest non-floppy modes (and all floppy ones) by shift-invert block Krylov.

    Relaxation times and IPR at sizes where the dense decomposition does not fit.
    ``Modes.distribution`` is then the distribution of these modes only; the full one is
    :func:`nonaffine.api.numerics.relaxation_time_density`. A thin wrapper of
    :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=False, modes="slowest", slowest=k)``);
    ``modes(net, slowest=k)`` gives the same Modes.

    Parameters
    ----------
    net : Network
    k : int
        Non-floppy modes wanted.
    drag : float
        zeta, force / velocity.
    floppy_tol : float or None
        Relative floppy threshold; None: chosen from the spectrum.
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian of ``net``.
    progress : bool
        A progress bar on stderr.
    protocol : {"boundary", "affine-solvent"}

    Returns
    -------
    (Modes, PartialModes)
        The modes (n_floppy + k of them) and the decomposition (``lambda_max``, ``h_da``
        (d N, n_floppy + k), residual).
    """
    from ..pipeline.analysis import analyse

    a = analyse(
        net,
        needs=Needs(spectra=False, modes="slowest", vectors=True, slowest=int(k)),
        drag=drag,
        floppy_tol=floppy_tol,
        hessian=hessian,
        progress=progress,
        protocol=protocol,
    )
    assert a.modes is not None and a.slow is not None  # needs.modes = "slowest": analyse computed both
    return a.modes, a.slow


def compute_spectra(
    net: Network,
    omega_w,
    *,
    drag: float = 1.0,
    f0: float = 1.0,
    balance: bool = False,
    solver: str = "auto",
    floppy_tol: float | None = None,
    hessian=None,
    nonaffinity: bool = True,
    per_node: bool = False,
    keep_displacements: bool = False,
    basis: modal.ModalBasis | None = None,
    progress: bool = False,
    rtol: float = 1e-6,
    accept_inaccurate: bool = False,
) -> tuple[Spectra, modal.ModalBasis | None]:
    """G'(w), G''(w), Gamma(w) of ``net`` driven by the boundary shear force.

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` (``Needs(spectra=True)``);
    :func:`spectra` gives the same numbers (without the decomposition) and takes every protocol.

    Parameters
    ----------
    net : Network
    omega_w : (n_omega,) array_like of float
        Angular frequencies, 1 / time.
    drag : float
        zeta, force / velocity.
    f0 : float
        Force per boundary node.
    balance : bool
        A balanced drive (zero net force).
    solver : str
        "auto" picks the cheapest route that meets ``rtol`` (:func:`nonaffine.solvers.choose_route`);
        or "modal", "direct", "krylov".
    floppy_tol : float or None
        Relative floppy threshold (None: chosen from the spectrum; ``spectra.info.floppy_tol``
        reports the one used).
    hessian : scipy.sparse matrix, optional
        (d N, d N), a ready Hessian.
    nonaffinity, per_node, keep_displacements : bool
        What the spectra keep.
    basis : ModalBasis, optional
        A decomposition of this Hessian to reuse.
    progress : bool
        A progress bar on stderr.
    rtol : float
        Requested relative accuracy of G' and G'' (each, at every frequency); ``spectra.info``
        reports the route taken and its achieved error estimate.
    accept_inaccurate : bool
        Keep spectra whose achieved error estimate is above ``rtol``, marked
        (``info.extra["accept_inaccurate"]``, written to the CSV header and results.h5); False:
        such a result is refused with AccuracyError.

    Returns
    -------
    (Spectra, ModalBasis or None)
        The spectra (arrays (n_omega,)) and, for the modal route, the eigen-decomposition (so
        that a caller that also wants modes does not decompose twice).
    """
    params = dict(locals())  # the parameters, as given: forwarded to analyse by name
    a = _analysed(net, omega_w, Needs(spectra=True), params)
    assert isinstance(a.spectra, Spectra)  # needs.spectra under the boundary drive
    basis_out = a.basis if a.route.solver == "modal" else None
    assert basis_out is None or isinstance(basis_out, modal.ModalBasis)  # the modal route's: H's
    return a.spectra, basis_out


def compute_bulk_spectra(
    net: Network,
    omega_w,
    *,
    drag: float = 1.0,
    solvent_viscosity: float = 0.0,
    solver: str = "auto",
    rtol: float = 1e-6,
    floppy_tol: float | None = None,
    bending_scale: float = 1.0,
    hessian=None,
    basis: modal.ModalBasis | None = None,
    keep_displacements: bool = False,
    progress: bool = False,
    accept_inaccurate: bool = False,
) -> tuple[BulkSpectra, modal.ModalBasis | None]:
    """G*(w) and Gamma_bulk(w) of a fully periodic ``net`` in an affinely flowing solvent.

    A thin wrapper of :func:`nonaffine.pipeline.analysis.analyse` with ``protocol="affine-solvent"``
    (which owns the route; the numerics are :func:`nonaffine.pipeline.bulk_sweep.sweep`'s);
    ``spectra(net, omega_w, protocol="affine-solvent")`` gives the same numbers.

    Parameters
    ----------
    net : Network, periodic in every direction (``box_y``)
    omega_w : (n_omega,) float, angular frequencies (1 / time)
    drag : zeta (force / velocity)
    solvent_viscosity : eta_s (modulus x time); adds i w eta_s to G* (0, the default: off)
    solver : "auto", "modal", "direct" or "krylov" (:func:`solvers.choose_solver`)
    rtol : requested relative accuracy of G' and G'' (relative to G* itself)
    floppy_tol, bending_scale, hessian, basis : as in :func:`nonaffine.api.compute_spectra`
        (a given ``hessian`` serves the solves; Xi, G_A and G(0) always come from the analytic
        group blocks, so it must be the analytic Hessian's equal)
    keep_displacements : keep U_wd, (n_omega, d N) complex, in the spectra
    progress : a progress bar on stderr
    accept_inaccurate : keep spectra above ``rtol``, marked (False: AccuracyError), as in :func:`spectra`

    Returns
    -------
    (BulkSpectra, ModalBasis or None)
        The spectra (arrays (n_omega,)) and, for the modal route, the eigen-decomposition.
    """
    params = dict(locals())  # the parameters, as given: forwarded to analyse by name
    a = _analysed(net, omega_w, Needs(spectra=True), params, protocol="affine-solvent")
    assert isinstance(a.spectra, BulkSpectra)  # needs.spectra under the affine solvent
    basis_out = a.basis if a.route.solver == "modal" else None
    assert basis_out is None or isinstance(basis_out, modal.ModalBasis)  # the modal route's: H's
    return a.spectra, basis_out


def _analysed(net: Network, omega_w, needs: Needs, params: dict, **fixed):
    """:func:`nonaffine.pipeline.analysis.analyse` called with a wrapper's parameters (its
    ``locals()`` on entry, ``net`` and ``omega_w`` aside) and the ``fixed`` ones: the wrappers'
    parameter names are analyse's, so each passes its own without listing them again."""
    from ..pipeline.analysis import analyse

    options = {k: v for k, v in params.items() if k not in ("net", "omega_w")}
    return analyse(net, omega_w, needs=needs, **options, **fixed)
