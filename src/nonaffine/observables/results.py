"""The result values of a response computation: small frozen records, in simulation units.

:class:`Spectra` (the boundary drive), :class:`BulkSpectra` (the affine-solvent protocol) and
:class:`Modes`, and :class:`PrestrainResult` (a strain path with the response about each state). Built by :func:`nonaffine.pipeline.analysis.analyse`; read by the writers of
:mod:`nonaffine.outputs` and by users (``to_pandas``, ``to_xarray``: the tables of spectra.csv
and modes.csv, their columns from :mod:`nonaffine.observables.columns`, the writers' own).
pandas and xarray are optional: imported when a table is asked for, never before.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import solvers
from ..model.network import Network
from ..physics.bulk import PROTOCOL, AffineResponse
from ..physics.drive import Drive
from . import moduli as obs
from .columns import long_spectra_columns, modes_columns, spectra_columns, sweep_columns


def _need(module: str):
    """Import the optional ``module`` (pandas, xarray), or ImportError saying how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"this table needs {module}, which is not installed: pip install {module}") from None


def _frame(cols: dict, index: str):
    """A pandas DataFrame of ``cols`` (column order kept), default integer index named ``index``."""
    pd = _need("pandas")
    df = pd.DataFrame({k: np.asarray(v) for k, v in cols.items()})
    df.index.name = index
    return df


def _dataset(cols: dict, dim: str, coord: str | None, attrs: dict):
    """An xarray Dataset of ``cols`` along ``dim`` (``coord``, if given, its coordinate)."""
    xr = _need("xarray")
    coords = {dim: np.asarray(cols[coord])} if coord else {dim: np.arange(len(next(iter(cols.values()))))}
    data = {k: (dim, np.asarray(v)) for k, v in cols.items() if k != coord}
    return xr.Dataset(data, coords=coords, attrs={k: v for k, v in attrs.items() if v is not None})


class _SpectraTables:
    """``to_pandas`` and ``to_xarray`` of a spectra value (the columns of spectra.csv)."""

    def to_pandas(self, units=None):
        """The spectra as a table, one row per frequency: spectra.csv's columns.

        Parameters
        ----------
        units : ExperimentalUnits, optional
            Also the columns in experimental units (``omega_rad_per_s``, ``G_storage_Pa``,
            ``G_loss_Pa``), as spectra.csv has them when the scene asks for experimental units.

        Returns
        -------
        pandas.DataFrame
            (n_omega rows); columns named and ordered exactly as in spectra.csv
            (:func:`nonaffine.observables.columns.spectra_columns`), simulation units.

        Raises
        ------
        ImportError
            When pandas is not installed (``pip install pandas``).
        """
        return _frame(spectra_columns(self, units), "frequency")

    def to_xarray(self, units=None):
        """The spectra as an ``xarray.Dataset`` along the dimension ``omega``.

        Parameters
        ----------
        units : ExperimentalUnits, optional
            As in :meth:`to_pandas`.

        Returns
        -------
        xarray.Dataset
            The coordinate ``omega`` (n_omega,), 1 / time, and one variable per other column of
            spectra.csv; attributes ``G_aff``, ``drag``, ``protocol``, ``solver``.

        Raises
        ------
        ImportError
            When xarray is not installed (``pip install xarray``).
        """
        attrs = {
            "G_aff": float(self.G_aff),
            "drag": float(self.drag),
            "protocol": getattr(self, "protocol", "boundary"),
            "solver": self.info.solver,
        }
        return _dataset(spectra_columns(self, units), "omega", "omega", attrs)


@dataclass(frozen=True)
class Spectra(_SpectraTables):
    """The frequency response of one network under the boundary drive, in simulation units.

    Arrays have shape (n_omega,), in the order the frequencies were given.

    Attributes
    ----------
    omega_w : (n_omega,) float
        Angular frequencies, 1 / time.
    G_storage_w, G_loss_w : (n_omega,) float
        G'(w) and G''(w): force / length in 2D (the 2D modulus), force / area in 3D.
    G_aff : float
        The affine modulus of the drive, in the units of G'.
    gamma_w : (n_omega,) complex
        The complex strain per unit stress read out at the boundary rows.
    nonaffinity_w, nonaffinity_weighted_w : (n_omega,) float or None
        Gamma(w), the mean over nodes of |U_perp|^2 / |U|^2, and its |U|^2-weighted form
        (dimensionless; None when not computed).
    n_excluded_w : (n_omega,) int or None
        Nodes left out of Gamma as round-off.
    G_storage_per_node_w, G_loss_per_node_w : (n_omega,) float or None
        The paper's per-node moduli (``per_node``), else None.
    drive : Drive
        The boundary drive (forces, read-out, stress).
    drag : float
        zeta, force / velocity.
    info : SolveInfo
        The route taken and its error estimate.
    U_wd : (n_omega, d N) complex or None
        Displacements per unit drive, kept only with ``keep_displacements``.
    timings : dict
        Seconds per stage.
    """

    omega_w: np.ndarray
    G_storage_w: np.ndarray
    G_loss_w: np.ndarray
    G_aff: float
    gamma_w: np.ndarray
    nonaffinity_w: np.ndarray | None
    nonaffinity_weighted_w: np.ndarray | None
    n_excluded_w: np.ndarray | None
    G_storage_per_node_w: np.ndarray | None
    G_loss_per_node_w: np.ndarray | None
    drive: Drive
    drag: float
    info: solvers.SolveInfo
    U_wd: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    def fit(self, window=(0.2, 0.8)) -> obs.SpectrumFit:
        """The plateau G0, the threshold w* and the exponent of G' over its rise.

        Parameters
        ----------
        window : (float, float)
            The fraction of the rise of ln G' that the power-law fit uses.

        Returns
        -------
        SpectrumFit
            :func:`nonaffine.observables.moduli.fit_spectrum` of these spectra.
        """
        return obs.fit_spectrum(self.omega_w, self.G_storage_w, self.nonaffinity_w, window=window)


@dataclass(frozen=True)
class Modes:
    """Normal modes of H: eigenvalues, relaxation times and (if computed) localisation.

    Attributes
    ----------
    lambda_a : (n_modes,) float
        Eigenvalues, energy / length^2, ascending; floppy ones reported as 0.
    tau_a : (n_modes,) float
        Relaxation times zeta / lambda (time; inf for floppy modes).
    ipr_a, participation_a : (n_modes,) float or None
        Inverse participation ratio and PR = 1 / (N IPR); None without eigenvectors.
    floppy_a : (n_modes,) bool
        The floppy modes (eigenvalue at most ``floppy_tol`` times the largest).
    floppy_tol : float
        The relative floppy threshold used.
    drag : float
        zeta, force / velocity.
    n_nodes : int
        Nodes of the network.
    note : str
        What the eigenvalues are when they are not H's (the pencil (H, Z) of a non-scalar
        friction: eigenvalue = zeta / tau); empty for H's own.
    """

    lambda_a: np.ndarray
    tau_a: np.ndarray
    ipr_a: np.ndarray | None
    participation_a: np.ndarray | None
    floppy_a: np.ndarray
    floppy_tol: float
    drag: float
    n_nodes: int
    note: str = ""

    @property
    def n_floppy(self) -> int:
        """The number of floppy modes."""
        return int(self.floppy_a.sum())

    def distribution(self, n_bins: int = 40) -> obs.Histogram:
        """The relaxation-time distribution P(log10 tau) of the non-floppy modes.

        Parameters
        ----------
        n_bins : int
            Log-spaced bins between the shortest and the longest finite tau.

        Returns
        -------
        Histogram
            ``edges`` (n_bins + 1,), ``centres`` and ``values`` (n_bins,): fraction per decade.
        """
        return obs.relaxation_time_distribution(self.tau_a, n_bins)

    def tau_m(self, n_bins: int = 40) -> float | None:
        """tau_m, the fast peak: the interior maximum of the density in log tau (observables.main_peak).

        Parameters
        ----------
        n_bins : int
            Bins of :meth:`distribution`.

        Returns
        -------
        float or None
            tau_m (time), or None when the density has no interior maximum.
        """
        return obs.main_peak(self.distribution(n_bins))

    def to_pandas(self):
        """The modes as a table, one row per mode: modes.csv's columns.

        Returns
        -------
        pandas.DataFrame
            (n_modes rows); columns named and ordered exactly as in modes.csv
            (:func:`nonaffine.observables.columns.modes_columns`): ``eigenvalue``, ``tau``,
            ``ipr`` and ``participation`` (with eigenvectors), ``floppy`` (bool).

        Raises
        ------
        ImportError
            When pandas is not installed (``pip install pandas``).
        """
        return _frame(modes_columns(self), "mode")

    def to_xarray(self):
        """The modes as an ``xarray.Dataset`` along the dimension ``mode`` (0, 1, ...).

        Returns
        -------
        xarray.Dataset
            One variable per column of modes.csv; attributes ``floppy_tol``, ``drag``,
            ``n_nodes`` and ``note``.

        Raises
        ------
        ImportError
            When xarray is not installed (``pip install xarray``).
        """
        attrs = {
            "floppy_tol": float(self.floppy_tol),
            "drag": float(self.drag),
            "n_nodes": int(self.n_nodes),
            "note": self.note,
        }
        return _dataset(modes_columns(self), "mode", None, attrs)


@dataclass(frozen=True)
class BulkSpectra(_SpectraTables):
    """The bulk (affine-solvent) frequency response of one network, simulation units.

    Arrays have shape (n_omega,); moduli in force / length (2D) or force / area (3D),
    ``omega_w`` in 1 / time, ``drag`` zeta in force / velocity, ``solvent_viscosity`` eta_s in
    modulus x time, ``U_wd`` (n_omega, d N) complex or None. The fields of :class:`Spectra`
    that mean nothing here (strain read-out, boundary per-node moduli, the boundary
    non-affinity) are None;
    ``G_aff`` is G_A, the Born term (the modulus of an affine deformation, with prestress).
    ``G_static`` is G(0), the static non-affine modulus, and ``G_static_naive`` the same as
    G_A - Xi . u* / V in plain arithmetic (for comparison only: it cancels).
    ``error_w`` is the estimated error of G' and of G'' relative to |G*| (the larger), per
    frequency: the static part's, plus the solver's estimate on u* . U and u*'s last correction
    on the part that varies with w.
    """

    omega_w: np.ndarray
    G_storage_w: np.ndarray
    G_loss_w: np.ndarray
    G_aff: float
    G_static: float
    G_static_naive: float
    nonaffinity_bulk_w: np.ndarray
    error_w: np.ndarray
    drag: float
    solvent_viscosity: float
    info: solvers.SolveInfo
    affine: AffineResponse
    protocol: str = PROTOCOL
    dimension: int = 2
    gamma_w: None = None
    nonaffinity_w: None = None
    nonaffinity_weighted_w: None = None
    n_excluded_w: None = None
    G_storage_per_node_w: None = None
    G_loss_per_node_w: None = None
    drive: None = None
    U_wd: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    @property
    def G_A(self) -> float:
        """G_A, the Born term (the same number as ``G_aff``)."""
        return self.G_aff

    def fit(self, window=(0.2, 0.8)) -> obs.SpectrumFit:
        """As :meth:`Spectra.fit`, with the bulk non-affinity as Gamma."""
        return obs.fit_spectrum(self.omega_w, self.G_storage_w, self.nonaffinity_bulk_w, window=window)


#: exit status of a prestrain run whose path a failure ended (docs/prestrain.md)
EXIT_FAILED_STATE = 3


@dataclass(frozen=True, eq=False)
class PrestrainResult:
    """A quasi-static strain path and the linear response about each of its states.

    Made by :func:`nonaffine.pipeline.prestrain.execute` (``na.prestrain``); the tables of
    strain_sweep.csv and spectra.csv are :meth:`to_pandas` and :meth:`spectra_to_pandas`
    (docs/prestrain.md). Simulation units: moduli and stresses in force / length (2D) or
    force / area (3D), like the spectra.

    Attributes
    ----------
    reference : Network            the input network (state 0 is it, minimised)
    states : tuple of StrainState  one per row, in increasing strain (inserted states included)
    networks : tuple of Network    each state's minimised network, with its tilt
    spectra : tuple                each state's BulkSpectra, or None (no frequencies asked for,
                                   or a failed state: no response about a saddle)
    complete : bool                False when a failure (not converged, saddle) ended the path:
                                   the last row is that state
    protocol : str                 "affine-solvent", or "boundary" (the strip under prestress:
                                   the states are PrestressState, ``prestress`` columns beside
                                   ``strain``, the spectra the boundary drive's Spectra)
    minimiser : str                the minimiser's name ("newton", "lammps")
    drag : float                   zeta
    solvent_viscosity : float      eta_s (0: off)
    rtol : float                   the requested accuracy of K and of the spectra
    """

    reference: Network
    states: tuple
    networks: tuple
    spectra: tuple
    complete: bool
    protocol: str = PROTOCOL
    minimiser: str = "newton"
    drag: float = 1.0
    solvent_viscosity: float = 0.0
    rtol: float = 1e-6

    @property
    def strains(self) -> np.ndarray:
        """(n_states,) the states' strains."""
        return np.array([s.strain for s in self.states], float)

    @property
    def volume(self) -> float:
        """V: the periodic cell's volume, or the strip's L_x (y_top - y_bot) (L_z too in 3D) of its
        reference state (the read-out heights)."""
        if self.protocol != "boundary":
            return self.reference.volume
        from ..physics.prestress import strip_volume

        return strip_volume(self.networks[0] if self.networks else self.reference)

    @property
    def exit_status(self) -> int:
        """0 for a whole path, :data:`EXIT_FAILED_STATE` (3) when a failure ended it."""
        return 0 if self.complete else EXIT_FAILED_STATE

    def columns(self) -> dict:
        """strain_sweep.csv's columns.

        Returns
        -------
        dict of str to (n_states,) ndarray
            :func:`nonaffine.observables.columns.sweep_columns`, in file order.
        """
        net = self.reference
        volume = self.volume if self.protocol != "boundary" else float("nan")  # its u* columns are NaN
        cols = sweep_columns(self.states, n_nodes=net.n_nodes, volume=volume, drag=self.drag)
        if self.protocol == "boundary":  # the strip: the prestress (the control) beside the strain
            cols = {"prestress": np.array([s.prestress for s in self.states], float), **cols}
        return cols

    def spectra_columns(self) -> dict:
        """spectra.csv's columns: ``strain``, then the spectra columns, one block per state
        with a response.

        Returns
        -------
        dict of str to (n_rows,) ndarray
            :func:`nonaffine.observables.columns.long_spectra_columns`.
        """
        done = [(st, sp) for st, sp in zip(self.states, self.spectra) if sp is not None]
        cols = long_spectra_columns("strain", [st.strain for st, _ in done], [sp for _, sp in done])
        if self.protocol == "boundary":
            first = long_spectra_columns("prestress", [st.prestress for st, _ in done], [sp for _, sp in done])
            cols = {"prestress": first["prestress"], **cols}
        return cols

    def to_pandas(self):
        """The strain sweep as a table, one row per state: strain_sweep.csv's columns.

        Returns
        -------
        pandas.DataFrame
            (n_states rows) ``strain, shear_stress, normal_stress, differential_modulus,
            energy_density, n_floppy, lowest_eigenvalue, nonaffinity_differential,
            excess_viscosity, minimiser_iterations, gradient_norm, status``.

        Raises
        ------
        ImportError
            When pandas is not installed (``pip install pandas``).
        """
        return _frame(self.columns(), "state")

    def spectra_to_pandas(self):
        """The spectra of every state in long form: spectra.csv's columns.

        Returns
        -------
        pandas.DataFrame
            One row per (state, frequency): ``strain`` then the bulk spectra columns.

        Raises
        ------
        ImportError
            When pandas is not installed (``pip install pandas``).
        """
        return _frame(self.spectra_columns(), "row")


def check_finite(spectra=None, modes: Modes | None = None) -> None:
    """RangeError naming the first reported number that is not a finite double (an overflow in
    the input's units, or a computation that lost it), or that underflowed (G'' and the times
    of non-floppy modes are positive; a non-zero G' or eigenvalue below the smallest normal
    double has lost its digits): no such number is ever written."""
    cols = []  # (name, values, frequencies or None, must be positive)
    if spectra is not None:
        w = spectra.omega_w
        cols += [
            ("G'", spectra.G_storage_w, w, False),
            ("G''", spectra.G_loss_w, w, True),
            ("the complex strain gamma*", spectra.gamma_w, w, False),
            ("the non-affinity Gamma", spectra.nonaffinity_w, w, False),
            ("the weighted non-affinity", spectra.nonaffinity_weighted_w, w, False),
            ("the bulk non-affinity Gamma_bulk", getattr(spectra, "nonaffinity_bulk_w", None), w, False),
            ("the error estimate", getattr(spectra, "error_w", None), w, False),
            ("G_aff", np.array([spectra.G_aff]), None, False),
            ("G(0)", np.array([getattr(spectra, "G_static", 0.0)]), None, False),
        ]
    if modes is not None:
        live = ~np.asarray(modes.floppy_a, bool)
        cols += [
            ("the eigenvalue", modes.lambda_a, None, False),
            ("the relaxation time tau", modes.tau_a[live], None, True),
        ]
    for name, x, w, positive in cols:
        if x is not None:
            _check_column(name, np.asarray(x), w, positive)


def _check_column(name, x, w, positive: bool) -> None:
    from ..errors import RangeError

    tiny = np.finfo(float).tiny
    a = np.abs(x)
    kinds = (
        (~np.isfinite(x), "beyond double precision (|x| <= 1.8e308)"),
        (((a > 0) & (a < tiny)) | ((a == 0) & positive), "below the smallest normal double (2.2e-308): underflowed"),
    )
    for bad, why in kinds:
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            at = f" at w = {w[i]:g}" if w is not None else ""
            raise RangeError(
                f"{name}{at} is {x.flat[i]:.3g} in the units of the input, {why}: choose units that bring it into range"
            )
