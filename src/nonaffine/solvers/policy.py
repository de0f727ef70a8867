"""The one dense-or-sparse policy: every size limit of the package, and the route a request takes.

Dense work costs memory in (n x n) doubles, 8 n^2 bytes each (n = d N degrees of freedom), and
time in n^3; sparse work costs the nonzeros of factors. The limits below are the only places a
size decides a route; :func:`choose_route` applies them to a :class:`nonaffine.physics.problem.ResponseProblem`
and what the request needs (:class:`Needs`), and returns a :class:`Route`. ``run``, ``ensemble``,
the rigid-part pruning (:mod:`nonaffine.physics.rigidity`) and :func:`nonaffine.pipeline.analysis.analyse` ask here.

Limits (degrees of freedom; memory at the limit from :func:`dense_bytes`):

``RIGIDITY_DENSE_MAX_DOF = 400``
    The floppy subspace of the rigid-part pruning by dense ``eigh`` up to here; above, shift-invert
    block Krylov (measured ~100x faster already at 2,000 dof). 3.8 MB.
``AUTO_MODAL_MAX_DOF = 3000``
    ``solver = "auto"`` takes the modal route (exact, eigenpairs for free) up to here; above,
    krylov (or direct for rtol below KRYLOV_MIN_RTOL). Measured: eigh of 4,000 dof 7 s, one
    sparse solve of 8,000 dof 0.1 s. 216 MB.
``ENSEMBLE_DENSE_MAX_DOF = 6000``
    An ensemble member's modes (IPR, relaxation-time histogram) by one dense decomposition up to
    here; above, the slowest ``ENSEMBLE_SLOW_MODES`` by shift-invert and the rest of the
    distribution by KPM (an L = 96 gel, 8,500 dof, took 5 min dense). 864 MB.
``DENSE_EIGEN_MAX_DOF = 20000``
    The hard limit of any dense eigen-decomposition of H (about 3 n^2 doubles with vectors:
    ~10 GB, the practical limit of this class of machine); above it the request is refused
    with the sparse alternative named.
``PENCIL_MAX_DOF = 12000``
    The dense pencil (H, Z) of a non-scalar friction holds about 6 n x n arrays (M, the reduced
    m and h, L, the pencil, its vectors): 6.9 GB at the limit, the hard memory limit of the
    pencil (named ``pencil``, or modes with a non-scalar friction: refused above it).
``AUTO_PENCIL_MAX_DOF = 2000``
    ``solver = "auto"`` with a non-scalar friction takes the dense pencil (exact, modes for
    free) up to here; above, the matrix-free ``hydro-krylov`` route (spectra only). Measured
    (benchmarks/bench_hydro_scaling.py, one BLAS thread, p = 0.8 lattices, 61 frequencies):
    the pencil is cheaper up to about 500 nodes (400 nodes: pencil 1.5 s, hydro-krylov 2.5 s;
    576: 2.6 s against 1.5 s; 1,024: 10.3 s against 3.0 s; 1,600: 49 s against 2.9 s), and on the
    default peptide gel (697 nodes, a harder subspace) still 1.8x cheaper (9.7 s against 17.7 s).
    The limit, 1,000 nodes in 2D, is about where the two cost the same on the gels; the pencil
    is exact there and its modes come for free. 192 MB.
``KRYLOV_MIN_RTOL = 1e-10``
    The krylov stopping test compares successive subspaces in double precision; below this
    requested tolerance auto takes the direct route instead.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError, SolverError

RIGIDITY_DENSE_MAX_DOF = 400
AUTO_MODAL_MAX_DOF = 3000
ENSEMBLE_DENSE_MAX_DOF = 6000
ENSEMBLE_SLOW_MODES = 300
DENSE_EIGEN_MAX_DOF = 20000
PENCIL_MAX_DOF = 12000
AUTO_PENCIL_MAX_DOF = 2000
KRYLOV_MIN_RTOL = 1e-10

#: (n x n) doubles held at the peak, per kind of dense work (module docstring).
DENSE_ARRAYS = {"eigh": 3, "eigvalsh": 1, "pencil": 6}

ROUTES = ("modal", "direct", "krylov", "pencil", "hydro-krylov")
NON_SCALAR_ROUTES = ("auto", "pencil", "hydro-krylov")
MODE_REQUESTS = ("none", "free", "all", "slowest", "auto")


def dense_bytes(n: int, kind: str = "eigh") -> float:
    """Peak memory (bytes) of the dense ``kind`` ("eigh" with vectors, "eigvalsh", "pencil") for n dof."""
    return DENSE_ARRAYS[kind] * 8.0 * n * n


def _gb(n: int, kind: str) -> str:
    return f"{dense_bytes(n, kind) / 1e9:.1f} GB"


@dataclass(frozen=True)
class Needs:
    """What a request needs computed.

    Attributes
    ----------
    spectra : bool
        G'(w), G''(w), Gamma(w) over the frequencies.
    modes : str
        "none"; "free" (every mode only where the response route decomposes densely anyway:
        the modal route); "all" (every mode, dense); "slowest" (the ``slowest`` slowest by shift-invert, the
        rest of the relaxation-time distribution by KPM); "auto" (all up to
        ENSEMBLE_DENSE_MAX_DOF, slowest above: the ensemble's rule).
    vectors : bool
        Eigenvectors too (IPR, modes.csv); eigenvalues suffice for the relaxation-time distribution.
    slowest : int
        K for ``modes = "slowest"`` ("auto": ENSEMBLE_SLOW_MODES, at most n / 4).
    kappa0 : bool
        Also the relaxation-time distribution of the same network with bending off (the paper's control).
    """

    spectra: bool = True
    modes: str = "none"
    vectors: bool = False
    slowest: int = 0
    kappa0: bool = False

    def __post_init__(self):
        if self.modes not in MODE_REQUESTS:
            raise ValueError(f"unknown modes request {self.modes!r}; choose from {', '.join(MODE_REQUESTS)}")
        if self.modes == "slowest" and self.slowest < 1:
            raise ValueError("modes = 'slowest' needs slowest = K >= 1")


@dataclass(frozen=True)
class Route:
    """How a request is computed.

    Attributes
    ----------
    solver : str        the response route ("modal", "direct", "krylov", "pencil"; "" without spectra)
    modes : str         "none", "dense" (all modes from one dense decomposition), "slowest"
                        (shift-invert + KPM), "pencil" (all modes of the pencil (H, Z))
    slowest : int       K of the "slowest" modes
    dense : bool        one dense decomposition is made (shared by the modal solve and the modes)
    vectors : bool      ... with eigenvectors
    memory_bytes : float  peak dense memory of the route (0 when sparse only)
    reason : str        why, in one line
    """

    solver: str
    modes: str
    slowest: int = 0
    dense: bool = False
    vectors: bool = False
    memory_bytes: float = 0.0
    reason: str = ""


def choose_solver(name: str, n_dof: int, rtol: float = 1e-6) -> str:
    """The response route for a scalar friction: ``name``, or for "auto" the cheapest that meets
    ``rtol``: modal up to AUTO_MODAL_MAX_DOF, then krylov, or direct below KRYLOV_MIN_RTOL."""
    if name != "auto" and name not in ROUTES:
        raise ValueError(f"unknown solver {name!r}; choose from auto, {', '.join(ROUTES)}")
    if not rtol > 0:
        raise ValueError(f"rtol must be positive, got {rtol}")
    if name == "hydro-krylov":
        raise InputError(
            'route hydro-krylov is for a non-scalar friction (hydrodynamics = "rpy"); '
            "with a scalar friction use auto, modal, direct or krylov"
        )
    if name == "auto":
        if n_dof <= AUTO_MODAL_MAX_DOF:
            return "modal"
        return "krylov" if rtol >= KRYLOV_MIN_RTOL else "direct"
    return name


def floppy_method(n_dof: int) -> str:
    """How the rigid-part pruning finds the floppy subspace: "dense" or "shift-invert"."""
    return "dense" if n_dof <= RIGIDITY_DENSE_MAX_DOF else "shift-invert"


def check_dense(n_dof: int, kind: str = "eigh") -> None:
    """SolverError when a dense ``kind`` of ``n_dof`` is above its limit (with the alternative)."""
    if kind == "pencil":
        if n_dof > PENCIL_MAX_DOF:
            raise SolverError(
                f"the dense pencil (H, Z) of {n_dof} degrees of freedom needs about {_gb(n_dof, 'pencil')} "
                f'(limit {PENCIL_MAX_DOF} dof): for spectra use solver = "hydro-krylov" (or "auto"); '
                'modes with hydrodynamics exist only from the pencil: use hydrodynamics = "none" '
                "for modes, or a smaller network"
            )
    elif n_dof > DENSE_EIGEN_MAX_DOF:
        raise SolverError(
            f"a dense eigen-decomposition of {n_dof} degrees of freedom needs about {_gb(n_dof, kind)} "
            f"(limit {DENSE_EIGEN_MAX_DOF} dof): use a sparse solver, and for modes the slowest K "
            "(scene [solver] slowest_modes = K, or nonaffine modes --slowest K)"
        )


def choose_route(problem, rtol: float, needs: Needs = Needs(), *, solver: str = "auto") -> Route:
    """The route for ``problem`` (a ResponseProblem) at tolerance ``rtol`` given ``needs``.

    Non-scalar friction: :func:`_non_scalar_route` (the pencil up to AUTO_PENCIL_MAX_DOF,
    hydro-krylov above for spectra; modes only from the pencil). Scalar friction: the response by
    :func:`choose_solver`; modes dense ("all", or "auto" up to ENSEMBLE_DENSE_MAX_DOF) or
    slowest-K + KPM; one dense decomposition serves both the modal solve and the dense modes,
    with vectors when either needs them.
    """
    n = problem.n_dof
    want_modes = needs.modes not in ("none", "free") or needs.kappa0
    if not problem.friction.is_scalar:
        return _non_scalar_route(problem, rtol, needs, solver, want_modes)
    if solver == "pencil":
        name = "pencil"
    else:
        name = choose_solver(solver, n, rtol) if needs.spectra else ""
    modes, k = "none", 0
    if needs.modes == "all":
        modes = "dense"
    elif needs.modes == "slowest":
        modes, k = "slowest", int(needs.slowest)
    elif needs.modes == "free":
        modes = "dense" if name == "modal" else "none"
    elif needs.modes == "auto":
        if n <= ENSEMBLE_DENSE_MAX_DOF:
            modes = "dense"
        else:
            modes, k = "slowest", min(needs.slowest or ENSEMBLE_SLOW_MODES, n // 4)
    dense = name == "modal" or modes == "dense"
    vectors = name == "modal" or (modes == "dense" and needs.vectors)
    kind = "eigh" if vectors else "eigvalsh"
    if dense:
        check_dense(n, kind)
    why = f"{n} dof, rtol {rtol:g}: solver {name or 'none'}"
    why += {
        "none": "",
        "dense": f", all modes dense ({'with' if vectors else 'no'} vectors)",
        "slowest": f", the {k} slowest modes + KPM",
    }[modes]
    return Route(
        solver=name,
        modes=modes,
        slowest=k,
        dense=dense,
        vectors=vectors,
        memory_bytes=dense_bytes(n, kind) if dense else 0.0,
        reason=why,
    )


def _non_scalar_route(problem, rtol: float, needs: Needs, solver: str, want_modes: bool) -> Route:
    """The route of a non-scalar friction (hydrodynamics, per-node drag).

    ``auto``: the dense pencil up to AUTO_PENCIL_MAX_DOF, or whenever modes are wanted (they
    exist only from the pencil) or ``rtol`` is below KRYLOV_MIN_RTOL; above, hydro-krylov for
    the spectra. ``pencil`` or ``hydro-krylov`` named: that route. Modes above PENCIL_MAX_DOF:
    InputError with what works (the pencil named above it: SolverError, as every dense limit).
    """
    n = problem.n_dof
    kind = problem.friction.kind
    if solver not in NON_SCALAR_ROUTES:  # the request is wrong, not the numerics: InputError
        raise InputError(
            f"route {solver} supports only scalar friction, this problem has "
            f'{problem.friction.describe()}: use solver = "auto", "pencil" or "hydro-krylov"'
        )
    if not rtol > 0:
        raise ValueError(f"rtol must be positive, got {rtol}")
    name = ""
    if needs.spectra:
        if solver != "auto":
            name = solver
        elif want_modes or n <= AUTO_PENCIL_MAX_DOF or rtol < KRYLOV_MIN_RTOL:
            name = "pencil"
        else:
            name = "hydro-krylov"
    if want_modes and n > PENCIL_MAX_DOF:
        raise InputError(  # a request no route serves at this size: exit 2
            f"modes with {kind} friction come only from the dense pencil (H, Z), and {n} degrees of "
            f"freedom need about {_gb(n, 'pencil')} (limit {PENCIL_MAX_DOF} dof): for spectra alone use "
            'solver = "auto" or "hydro-krylov"; for modes, hydrodynamics = "none" or a smaller network'
        )
    if name == "hydro-krylov" and getattr(problem.friction, "matrix_free", True) is False and n > DENSE_EIGEN_MAX_DOF:
        raise InputError(
            f"{problem.friction.describe()} has no matrix-free mobility product here (it needs a 2D "
            f"network periodic in x, one bead radius, beads on lattice sites), and the dense mobility of "
            f"{n} degrees of freedom needs {8.0 * n * n / 1e9:.1f} GB (limit {DENSE_EIGEN_MAX_DOF} dof): "
            'use hydrodynamics = "none" or a smaller network'
        )
    dense = name == "pencil" or want_modes
    if dense:
        check_dense(n, "pencil")
    modes = "pencil" if want_modes else "none"
    if name == "hydro-krylov":
        why = (
            f"{kind} friction, {n} dof: the matrix-free hydro-krylov route"
            + (
                " (named)"
                if solver == "hydro-krylov"
                else f" (above the pencil's auto limit {AUTO_PENCIL_MAX_DOF} dof)"
            )
            + (", modes from the dense pencil" if want_modes else "")
        )
    else:
        why = f"{kind} friction: the dense pencil (H, Z), {n} <= {PENCIL_MAX_DOF} dof"
    return Route(
        solver=name,
        modes=modes,
        dense=dense,
        vectors=dense,
        memory_bytes=dense_bytes(n, "pencil") if dense else 0.0,
        reason=why,
    )
