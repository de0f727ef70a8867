"""Output files: CSV tables with commented headers, and one HDF5 results file with provenance.

The layout of every CSV table and the schema of results.h5 (groups, datasets, attributes,
dtypes, units) are docs/outputs.md; tests/test_outputs_schema.py holds the files to it.

Every file is written to a temporary file and renamed, so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import io
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..util.version import __version__
from ..util.atomic import atomic_path, atomic_write_text

CONVENTION_LINES = (
    "conventions: docs/conventions.md of nonaffine; (H + i w zeta) U = f, u(t) = Re[U exp(i w t)]",
    "drive: +f0 x on each top node, -f0 x on each bottom node; stress sigma = f0 n_top / L_x",
    "strain: gamma* = mean over boundary nodes of U_ix / (y_i - Y_M); G' + i G'' = sigma / gamma*",
    "nonaffinity: mean over nodes of |U_iy|^2 / |U_i|^2 (complex amplitudes; round-off nodes excluded)",
    "nonaffinity_weighted: sum_i |U_iy|^2 / sum_i |U_i|^2",
)
CONVENTION_LINES_3D = (
    CONVENTION_LINES[0],
    "dimension = 3 (x and z periodic, y free); drive: +f0 x on each top node, -f0 x on each bottom "
    "node; stress sigma = f0 n_top / (L_x L_z)",
    CONVENTION_LINES[2],
    "nonaffinity: mean over nodes of (|U_iy|^2 + |U_iz|^2) / |U_i|^2 (complex amplitudes; round-off "
    "nodes excluded)",
    "nonaffinity_weighted: sum_i (|U_iy|^2 + |U_iz|^2) / sum_i |U_i|^2",
)


@dataclass(frozen=True)
class UnitSpec:
    """The scene's ``[units]`` table: experimental units of the outputs (SI) and its defaults."""

    experimental: bool = False
    young_modulus: float = 1e9
    bead_radius: float = 1e-8
    viscosity: float = 1e-3


@dataclass(frozen=True)
class ExperimentalUnits:
    """Conversion to experimental units (docs/conventions.md "Units").

    The lattice spacing and the slab thickness are both taken equal to the bead diameter 2a, so
    k = E_f 2a and the time unit is zeta / k = 6 pi a nu / (E_f 2a) = 3 pi nu / E_f; a 2D
    modulus in units of k (force / length) spread over the slab thickness 2a is G k / (2a) = G E_f.

    With simulation units l0 = 1, k = 1, zeta = 1: omega [rad/s] = omega_sim E_f / (3 pi nu),
    tau [s] = tau_sim 3 pi nu / E_f, G [Pa] = G_sim E_f. The paper prints tau = tau_sim / E_f
    and omega = omega_sim E_f, which leaves the length 2a and the factor 3 pi nu implicit.
    """

    young_modulus: float = 1e9
    bead_radius: float = 1e-8
    viscosity: float = 1e-3

    @property
    def time_unit(self) -> float:
        """zeta / k in seconds."""
        return 3 * np.pi * self.viscosity / self.young_modulus

    @property
    def modulus_unit(self) -> float:
        """Pa per simulation modulus unit (k / l0 over a slab of thickness l0 = 2a)."""
        return self.young_modulus

    def describe(self) -> str:
        return (f"experimental units: E_f = {self.young_modulus:g} Pa, a = {self.bead_radius:g} m, "
                f"nu = {self.viscosity:g} Pa s; l0 = slab thickness = 2a, k = E_f 2a; "
                f"time unit zeta/k = 3 pi nu / E_f = {self.time_unit:.6g} s; modulus unit E_f")


CSV_READ_HINT = ('read with pandas.read_csv(path, comment="#") or numpy.genfromtxt(path, '
                 'delimiter=",", names=True, comments="#")')


def _column_strings(col: np.ndarray) -> list[str]:
    """One column as text: integers and booleans as integers (booleans 0/1), floats by repr
    (round-trip exact; nan where a value does not apply, inf for the tau of a floppy mode)."""
    if col.dtype.kind in "biu":
        return [str(int(v)) for v in col]
    return [repr(float(v)) for v in col]


def format_csv(columns: dict[str, np.ndarray], comments: list[str]) -> str:
    """CSV text: one line of column names, then ``# `` comment lines (units, conventions, the
    run's numbers; the last one says how to read the file), then the rows. The names come
    first because ``numpy.genfromtxt(names=True)`` takes them from the first line even when it
    is a comment; every comment line starts with ``#`` and no name or value holds one, so
    ``pandas.read_csv(path, comment="#")`` and
    ``numpy.genfromtxt(path, delimiter=",", names=True, comments="#")`` read it in one call."""
    out = io.StringIO()
    names = list(columns)
    if any("#" in n or "," in n for n in names):
        raise ValueError(f"a CSV column name holds '#' or ',': {names}")
    out.write(",".join(names) + "\n")
    for line in [*comments, CSV_READ_HINT]:
        for part in str(line).splitlines() or [""]:
            out.write(f"# {part}\n")
    cols = [_column_strings(np.asarray(columns[n]).ravel()) for n in names]
    if len({len(c) for c in cols}) > 1:
        raise ValueError("CSV columns of different lengths")
    for row in zip(*cols):
        out.write(",".join(row) + "\n")
    return out.getvalue()


def protocol_of(spectra) -> str:
    """The protocol of a spectra value: "affine-solvent" (bulk.BulkSpectra) or "boundary"."""
    return getattr(spectra, "protocol", "boundary")


def spectra_columns(spectra, units: ExperimentalUnits | None = None) -> dict[str, np.ndarray]:
    """The columns of spectra.csv (docs/outputs.md); under the affine-solvent protocol the
    boundary non-affinity columns are left out (not computed) and ``nonaffinity_bulk`` added."""
    s = spectra
    cols = {"omega": s.omega_w, "G_storage": s.G_storage_w, "G_loss": s.G_loss_w}
    if s.nonaffinity_w is not None:  # left out, not NaN, where it was not computed
        cols["nonaffinity"] = s.nonaffinity_w
    if getattr(s, "nonaffinity_bulk_w", None) is not None:
        cols["nonaffinity_bulk"] = s.nonaffinity_bulk_w
    cols["G_storage_over_G_aff"] = s.G_storage_w / s.G_aff
    cols["G_loss_over_G_aff"] = s.G_loss_w / s.G_aff
    if s.nonaffinity_weighted_w is not None:
        cols["nonaffinity_weighted"] = s.nonaffinity_weighted_w
        cols["n_excluded_nodes"] = s.n_excluded_w
    if s.G_storage_per_node_w is not None:
        cols["G_storage_per_node"] = s.G_storage_per_node_w
        cols["G_loss_per_node"] = s.G_loss_per_node_w
    if units is not None:
        cols["omega_rad_per_s"] = s.omega_w / units.time_unit
        cols["G_storage_Pa"] = s.G_storage_w * units.modulus_unit
        cols["G_loss_Pa"] = s.G_loss_w * units.modulus_unit
    return cols


def floppy_count_text(info) -> str:
    """The floppy count as far as the route knows it: all of H's (modal), or only those the
    drive's Krylov subspace reaches (krylov; the whole count is `nonaffine modes --slowest`'s)."""
    if info.solver == "krylov":
        return f"n_floppy_reached = {info.n_floppy} (floppy modes in the drive's subspace, not all of H's)"
    return f"n_floppy = {info.n_floppy}"


PROTOCOL_BOUNDARY_LINE = ("protocol = boundary: the paper's drive of the top and bottom rows in a "
                          "solvent at rest (docs/conventions.md)")


def _bulk_comments(s, source: str, units, rtol, extra) -> list[str]:
    """The header of an affine-solvent spectra.csv (docs/outputs.md)."""
    i, a = s.info, s.affine
    three = s.dimension == 3
    eta = s.solvent_viscosity
    lines = [f"nonaffine {__version__} spectra of {source}",
             "units: simulation units of the input (omega in 1/time, moduli in "
             + ("force/area, the 3D modulus" if three else "force/length, i.e. the 2D modulus")
             + "); *_over_G_aff are dimensionless, G_aff read as G_A (the Born term)",
             "protocol = affine-solvent: a fully periodic network (Lees-Edwards shear across y) in a solvent "
             "flowing affinely (docs/conventions.md \"Bulk protocol\")",
             "conventions: docs/conventions.md of nonaffine; u_i = gamma y_i x + dU_i, (H + i w zeta) dU = Xi gamma, "
             "G* = G_A - (1/V) Xi . (H + i w zeta)^-1 Xi + i w eta_s; G' = G(0) + the positive mode sum "
             "(no cancellation)",
             "nonaffinity_bulk: (1/N) sum_i |dU_i|^2 / (|gamma|^2 lbar^2), lbar the mean bond length "
             "(Head, Levine, MacKintosh); 0 for an affine response",
             f"drag zeta = {s.drag!r}; solvent_viscosity = {eta!r}"
             + (" (off)" if eta == 0 else " (adds i w eta_s to G'')")
             + f"; volume V = {a.volume!r}; prestress stress_xy = {a.stress_xy!r}",
             f"G_aff = G_A = {s.G_aff!r}; G_static = G(0) = {s.G_static!r} "
             f"(relaxed-energy route, absolute error {i.extra.get('G_static_error', float('nan')):.3e}); "
             f"G_A - Xi.u*/V = {s.G_static_naive!r} (plain arithmetic, for comparison)",
             f"solver = {i.solver}; error_estimate = {float(np.max(s.error_w)):.3e} of |G*|"
             + (f" (requested rtol = {rtol:g})" if rtol is not None else "")
             + f"; solver_error_estimate = {i.error_estimate:.3e} (on u* . dU); "
             f"n_factorizations = {i.n_factorizations}; {floppy_count_text(i)}; floppy_tol = {i.floppy_tol:g}; "
             f"floppy_force_fraction = {i.floppy_force_fraction:.3e}"]
    lines.extend(extra)
    if units is not None:
        lines.append(units.describe())
    return lines


def spectra_comments(spectra, source: str, units: ExperimentalUnits | None = None, *,
                     rtol: float | None = None, extra=()) -> list[str]:
    if protocol_of(spectra) == "affine-solvent":
        return _bulk_comments(spectra, source, units, rtol, extra)
    s, i = spectra, spectra.info
    three = getattr(s.drive, "dimension", 2) == 3
    lines = [f"nonaffine {__version__} spectra of {source}",
             "units: simulation units of the input (omega in 1/time, moduli in force/length, "
             "i.e. the 2D modulus); *_over_G_aff are dimensionless" if not three else
             "units: simulation units of the input (omega in 1/time, moduli in force/area, "
             "the 3D modulus); *_over_G_aff are dimensionless",
             PROTOCOL_BOUNDARY_LINE,
             *(CONVENTION_LINES_3D if three else CONVENTION_LINES),
             f"drag zeta = {s.drag!r}; f0 = {s.drive.f0!r}; n_top = {s.drive.n_top}; "
             f"n_bottom = {s.drive.n_bottom}; balanced = {s.drive.balanced}; sigma = {s.drive.sigma!r}",
             f"G_aff = {s.G_aff!r}",
             f"solver = {i.solver}; error_estimate = {i.error_estimate:.3e}"
             + (f" (requested rtol = {rtol:g})" if rtol is not None else "") + "; "
             f"n_factorizations = {i.n_factorizations}; {floppy_count_text(i)}; "
             f"floppy_tol = {i.floppy_tol:g}; floppy_force_fraction = {i.floppy_force_fraction:.3e}"]
    lines.extend(extra)
    if units is not None:
        lines.append(units.describe())
    return lines


def write_spectra_csv(path, spectra, source: str, units: ExperimentalUnits | None = None, *,
                      rtol: float | None = None, extra=()) -> None:
    comments = spectra_comments(spectra, source, units, rtol=rtol, extra=extra)
    atomic_write_text(path, format_csv(spectra_columns(spectra, units), comments))


def write_modes_csv(path, modes, source: str, *, dimension: int | None = None,
                    protocol: str = "boundary") -> None:
    """modes.csv: the modes of H (the same under either protocol; ``protocol`` is named in the
    header because it decides how the network was read: fully periodic for "affine-solvent")."""
    n = modes.lambda_a.size
    cols = {"eigenvalue": modes.lambda_a, "tau": modes.tau_a}
    if modes.ipr_a is not None:  # left out, not NaN, without eigenvectors
        cols |= {"ipr": modes.ipr_a, "participation": modes.participation_a}
    cols["floppy"] = np.asarray(modes.floppy_a, bool)  # written 0/1
    comments = [f"nonaffine {__version__} modes of {source}",
                "units: eigenvalue in energy/length^2 (simulation units), tau = zeta / eigenvalue in "
                "simulation time units (inf for floppy modes); floppy: 1 floppy, 0 not",
                "ipr = sum_i |h_ai|^4 / (sum_i |h_ai|^2)^2 (1: one node, 1/N: uniform); "
                "participation = 1 / (N ipr) (high for delocalised modes)",
                f"drag zeta = {modes.drag!r}; n_floppy = {modes.n_floppy}; floppy_tol = {modes.floppy_tol:g} "
                "(relative to the largest eigenvalue); floppy eigenvalues are reported as 0",
                f"protocol = {protocol}: the modes are those of H, the same under either protocol"
                + ("; the network is fully periodic (its bonds across y in H)" if protocol == "affine-solvent" else "")]
    d = dimension or (n // modes.n_nodes if modes.n_nodes and n % modes.n_nodes == 0 else None)
    if d in (2, 3):  # known when given, or when every one of the d N modes is listed
        comments.append(f"dimension = {d}: {d} displacement components per node, {d} x {modes.n_nodes} modes in all")
    if getattr(modes, "note", ""):  # a non-scalar friction: the modes are those of the pencil (H, Z)
        comments.append(f"modes of the {modes.note}")
    atomic_write_text(path, format_csv(cols, comments))


def write_distribution_csv(path, hist, source: str, notes=()) -> None:
    """A relaxation-time histogram: bin edges, centre, and the fraction of modes per decade."""
    cols = {"tau_lo": hist.edges[:-1], "tau_hi": hist.edges[1:], "tau": hist.centres,
            "fraction_per_decade": hist.values}
    comments = [f"nonaffine {__version__} relaxation-time distribution of {source}",
                "units: tau = zeta / eigenvalue in simulation time units; fraction_per_decade: "
                "fraction of the non-floppy modes per decade of tau (sums to 1 with the log10 bin widths)",
                *notes]
    atomic_write_text(path, format_csv(cols, comments))


def provenance(scene_text: str, extra: dict) -> dict:
    """Root attributes of results.h5: versions, platform, command, scene text, and ``extra``
    (dicts are kept as dicts: the writer stores them as groups, never as JSON text)."""
    import h5py
    import scipy

    return {
        "nonaffine_version": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "h5py": h5py.__version__,
        "platform": platform.platform(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": " ".join(sys.argv),
        "scene": scene_text,
        **extra,
    }


RESULTS_SCHEMA_VERSION = 2  # docs/outputs.md


def _units_strings(three: bool) -> dict:
    """The ``units`` attribute of each kind of quantity (docs/outputs.md, "Units")."""
    return {"omega": "1/time", "modulus": "force/area" if three else "force/length", "time": "time",
            "length": "length", "stiffness": "energy/length^2", "energy": "energy", "mass": "mass",
            "drag": "force*time/length", "force": "force", "one": "1", "s": "s", "rad/s": "rad/s",
            "Pa": "Pa"}


def _skip(v) -> bool:
    """A value that does not apply: None, or a float NaN (the writers' old sentinels)."""
    return v is None or (isinstance(v, (float, np.floating)) and bool(np.isnan(v)))


def _ds(g, name, data, units: str, dtype=None):
    d = g.create_dataset(name, data=np.asarray(data, dtype=dtype))
    d.attrs["units"] = units
    return d


def _attrs(g, items: dict, reason: str = "not applicable") -> None:
    """Attributes of ``g``; values that do not apply are left out and named in ``not_applicable``."""
    missing = []
    for k, v in items.items():
        if _skip(v):
            missing.append(k)
        elif isinstance(v, (bool, np.bool_)):
            g.attrs[k] = np.bool_(v)
        elif isinstance(v, (list, tuple)) and not all(isinstance(x, (int, float, np.number)) for x in v):
            g.attrs[k] = [str(x) for x in v]
        else:
            g.attrs[k] = v
    if missing:
        g.attrs["not_applicable"] = f"{', '.join(missing)}: {reason}"


def _write_meta(g, meta: dict) -> None:
    """``network/meta``: scalars and short lists as attributes, arrays as datasets (units "1":
    the generators' indices and counts), nested dicts as subgroups; None left out."""
    plain = {}
    for k, v in meta.items():
        if isinstance(v, dict):
            _write_meta(g.create_group(str(k)), v)
        elif isinstance(v, np.ndarray) and v.ndim > 0:
            _ds(g, str(k), v, "1")
        elif isinstance(v, (str, bool, int, float, np.number, np.bool_, list, tuple)) or v is None:
            plain[str(k)] = v
        else:
            plain[str(k)] = str(v)
    _attrs(g, plain, "None in the generator's metadata")


def _units_from_scene(scene_text) -> ExperimentalUnits | None:
    """The scene's ``[units]`` table (defaults of :class:`UnitSpec`) when experimental units are on."""
    import tomllib

    try:
        table = tomllib.loads(scene_text).get("units", {}) if scene_text else {}
        spec = UnitSpec(**table)
    except (tomllib.TOMLDecodeError, TypeError):
        return None
    return ExperimentalUnits(spec.young_modulus, spec.bead_radius, spec.viscosity) if spec.experimental else None


def write_results_h5(path, *, spectra=None, modes=None, fit=None, network=None, prov: dict,
                     distribution=None, ipr_binned=None, units: ExperimentalUnits | None = None) -> None:
    """One HDF5 file holding everything of a run: spectra, modes, fits, network, provenance.

    The schema (every group, dataset, attribute, dtype and unit) is docs/outputs.md; every
    dataset has a ``units`` attribute. ``units``: experimental units for the ``*_rad_per_s``
    and ``*_Pa`` datasets; by default those of the scene text in ``prov["scene"]``.
    """
    import h5py

    if units is None:
        units = _units_from_scene(prov.get("scene"))
    three = (network is not None and network.dimension == 3) or \
        (spectra is not None and (getattr(spectra.drive, "dimension", 2) == 3
                                  or getattr(spectra, "dimension", 2) == 3))
    U = _units_strings(three)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        root = {k: v for k, v in prov.items() if not isinstance(v, dict)}
        root["schema_version"] = RESULTS_SCHEMA_VERSION
        if modes is None:
            root["modes"] = "not computed: no output of this run needs the modes"
        if network is not None:
            root["dimension"] = int(network.dimension)
        if spectra is not None:
            root.setdefault("protocol", protocol_of(spectra))
        _attrs(h5, root)
        for k, v in prov.items():
            if k == "timings" and isinstance(v, dict):  # seconds per step: scalar datasets
                g = h5.create_group(k)
                for step, sec in v.items():
                    if not _skip(sec):
                        _ds(g, str(step), float(sec), U["s"])
            elif isinstance(v, dict):
                _attrs(h5.create_group(k), v)
        if network is not None:
            _write_network(h5.create_group("network"), network, U)
        if spectra is not None:
            _write_spectra(h5.create_group("spectra"), spectra, U, units)
        if modes is not None:
            g = h5.create_group("modes")
            _ds(g, "eigenvalue", modes.lambda_a, U["stiffness"], float)
            _ds(g, "tau", modes.tau_a, U["time"], float)
            _ds(g, "floppy", modes.floppy_a, U["one"], bool)
            if modes.ipr_a is not None:
                _ds(g, "ipr", modes.ipr_a, U["one"], float)
                _ds(g, "participation", modes.participation_a, U["one"], float)
            _attrs(g, {"floppy_tol": float(modes.floppy_tol), "n_floppy": int(modes.n_floppy),
                       "drag": float(modes.drag)})
        if distribution is not None:
            g = h5.create_group("relaxation_time_distribution")
            _ds(g, "edges", distribution.edges, U["time"], float)
            _ds(g, "centres", distribution.centres, U["time"], float)
            _ds(g, "values", distribution.values, "1/decade", float)
            _attrs(g, {"label": distribution.label})
            if units is not None:
                _ds(g, "centres_s", distribution.centres * units.time_unit, U["s"], float)
        if ipr_binned is not None:
            g = h5.create_group("ipr_vs_tau")
            filled = np.isfinite(ipr_binned.values)
            _ds(g, "edges", ipr_binned.edges, U["time"], float)
            _ds(g, "centres", ipr_binned.centres, U["time"], float)
            _ds(g, "bin", np.flatnonzero(filled), U["one"], np.int64)
            _ds(g, "values", ipr_binned.values[filled], U["one"], float)
            _attrs(g, {"label": ipr_binned.label})
        if fit is not None:
            g = h5.create_group("fit")
            _attrs(g, {k: (float(v) if isinstance(v, (float, np.floating)) else v)
                       for k, v in asdict(fit).items()},
                   "the sweep shows no rise (fewer than 3 points in the fit window)")


def _write_network(g, net, U) -> None:
    for name in ("i_b", "j_b", "i_t", "j_t", "k_t", "top_n", "bottom_n", "atom_id_n"):
        _ds(g, name, getattr(net, name), U["one"], np.int64)
    _ds(g, "r_nc", net.r_nc, U["length"], float)
    _ds(g, "k_b", net.k_b, U["stiffness"], float)
    _ds(g, "l0_b", net.l0_b, U["length"], float)
    _ds(g, "c_t", net.c_t, U["energy"], float)
    _ds(g, "mass_n", net.mass_n, U["mass"], float)
    _ds(g, "box_lo", net.box_lo, U["length"], float)
    _ds(g, "box_hi", net.box_hi, U["length"], float)
    items = {"dimension": int(net.dimension), "n_nodes": int(net.n_nodes), "n_bonds": int(net.n_bonds),
             "n_triplets": int(net.n_triplets), "box_x": net.box_x}
    if net.dimension == 3:
        items["box_z"] = net.box_z
    if getattr(net, "box_y", None) is not None:  # fully periodic (the affine-solvent protocol)
        items["box_y"], items["tilt_xy"] = net.box_y, net.tilt_xy
    _attrs(g, items, "not periodic in that direction")
    _write_meta(g.create_group("meta"), dict(net.meta))


def _info_attrs(i) -> dict:
    """``info_*`` attributes of ``/spectra`` from a SolveInfo (None where the route does not know)."""
    info = {"solver": i.solver, "error_estimate": i.error_estimate, "n_factorizations": int(i.n_factorizations),
            "floppy_tol": i.floppy_tol, "floppy_force_fraction": i.floppy_force_fraction,
            "seconds": float(i.seconds)}
    info["n_floppy_reached" if i.solver == "krylov" else "n_floppy"] = int(i.n_floppy) if i.n_floppy >= 0 else None
    return {f"info_{k}": v for k, v in info.items()}


def _write_moduli(g, s, U):
    """omega, G', G'' and both over G_aff (G_A under the bulk protocol), common to both protocols;
    returns the (modulus, dimensionless) unit labels."""
    mod, one = U["modulus"], U["one"]
    _ds(g, "omega", s.omega_w, U["omega"], float)
    _ds(g, "G_storage", s.G_storage_w, mod, float)
    _ds(g, "G_loss", s.G_loss_w, mod, float)
    _ds(g, "G_storage_over_G_aff", s.G_storage_w / s.G_aff, one, float)
    _ds(g, "G_loss_over_G_aff", s.G_loss_w / s.G_aff, one, float)
    return mod, one


def _write_bulk_spectra(g, s, U, units) -> None:
    """``/spectra`` of the affine-solvent protocol (docs/outputs.md)."""
    mod, one = _write_moduli(g, s, U)
    _ds(g, "nonaffinity_bulk", s.nonaffinity_bulk_w, one, float)
    _ds(g, "error_estimate", s.error_w, one, float)
    if units is not None:
        _ds(g, "omega_rad_per_s", s.omega_w / units.time_unit, U["rad/s"], float)
        _ds(g, "G_storage_Pa", s.G_storage_w * units.modulus_unit, U["Pa"], float)
        _ds(g, "G_loss_Pa", s.G_loss_w * units.modulus_unit, U["Pa"], float)
    _ds(g, "G_aff", float(s.G_aff), mod, float)
    _ds(g, "G_static", float(s.G_static), mod, float)
    _ds(g, "G_static_naive", float(s.G_static_naive), mod, float)
    _ds(g, "stress_xy", float(s.affine.stress_xy), mod, float)
    _ds(g, "volume", float(s.affine.volume), "length^3" if s.dimension == 3 else "length^2", float)
    i = s.info
    # info_error_estimate: the contract's number, of G' and G'' relative to |G*| (the solver's own,
    # on u* . dU, beside it), as the CSV header says
    _attrs(g, {**_info_attrs(i), "info_error_estimate": float(np.max(s.error_w)),
               "info_solver_error_estimate": i.error_estimate,
               **{f"seconds_{k}": float(v) for k, v in s.timings.items()},
               "protocol": s.protocol, "drag": float(s.drag), "solvent_viscosity": float(s.solvent_viscosity),
               "G_static_error": float(i.extra.get("G_static_error", float("nan")))},
           "not known to this route")


def _write_spectra(g, s, U, units) -> None:
    if protocol_of(s) == "affine-solvent":
        return _write_bulk_spectra(g, s, U, units)
    mod, one = _write_moduli(g, s, U)
    _ds(g, "gamma_complex", s.gamma_w, one, complex)
    if s.nonaffinity_w is not None:
        _ds(g, "nonaffinity", s.nonaffinity_w, one, float)
    if s.nonaffinity_weighted_w is not None:
        _ds(g, "nonaffinity_weighted", s.nonaffinity_weighted_w, one, float)
        _ds(g, "n_excluded_nodes", s.n_excluded_w, one, np.int64)
    if s.G_storage_per_node_w is not None:
        _ds(g, "G_storage_per_node", s.G_storage_per_node_w, mod, float)
        _ds(g, "G_loss_per_node", s.G_loss_per_node_w, mod, float)
    if units is not None:
        _ds(g, "omega_rad_per_s", s.omega_w / units.time_unit, U["rad/s"], float)
        _ds(g, "G_storage_Pa", s.G_storage_w * units.modulus_unit, U["Pa"], float)
        _ds(g, "G_loss_Pa", s.G_loss_w * units.modulus_unit, U["Pa"], float)
    _ds(g, "G_aff", float(s.G_aff), mod, float)
    _ds(g, "sigma", float(s.drive.sigma), mod, float)  # stress: force / length (2D), force / area (3D)
    i = s.info
    _attrs(g, {**_info_attrs(i), **{f"seconds_{k}": float(v) for k, v in s.timings.items()},
               "protocol": "boundary", "drag": float(s.drag), "f0": float(s.drive.f0), "n_top": int(s.drive.n_top),
               "n_bottom": int(s.drive.n_bottom), "balanced": bool(s.drive.balanced)},
           "not known to this route")


def read_results_h5(path) -> dict:
    """Everything in a results file as nested dicts of arrays and attributes (for tests and users)."""
    import h5py

    def load(group):
        out = {"attrs": dict(group.attrs)}
        for k, v in group.items():
            out[k] = load(v) if isinstance(v, h5py.Group) else v[()]
        return out

    with h5py.File(Path(path), "r") as h5:
        return load(h5)
