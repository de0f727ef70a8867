"""results.h5: one HDF5 file holding everything of a run, with its provenance.

The schema (groups, datasets, attributes, dtypes, units) is docs/outputs.md;
tests/test_outputs_schema.py holds the file to it. The file is written to a temporary file and
renamed, so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import platform
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..util.atomic import atomic_path
from ..util.version import __version__
from .common import ExperimentalUnits, UnitSpec, protocol_of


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
    return {
        "omega": "1/time",
        "modulus": "force/area" if three else "force/length",
        "time": "time",
        "length": "length",
        "stiffness": "energy/length^2",
        "energy": "energy",
        "mass": "mass",
        "drag": "force*time/length",
        "force": "force",
        "one": "1",
        "s": "s",
        "rad/s": "rad/s",
        "Pa": "Pa",
    }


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


def write_results_h5(
    path,
    *,
    spectra=None,
    modes=None,
    fit=None,
    network=None,
    prov: dict,
    distribution=None,
    ipr_binned=None,
    units: ExperimentalUnits | None = None,
) -> None:
    """One HDF5 file holding everything of a run: spectra, modes, fits, network, provenance.

    The schema (every group, dataset, attribute, dtype and unit) is docs/outputs.md; every
    dataset has a ``units`` attribute. ``units``: experimental units for the ``*_rad_per_s``
    and ``*_Pa`` datasets; by default those of the scene text in ``prov["scene"]``.
    """
    import h5py

    if units is None:
        units = _units_from_scene(prov.get("scene"))
    three = (network is not None and network.dimension == 3) or (
        spectra is not None and (getattr(spectra.drive, "dimension", 2) == 3 or getattr(spectra, "dimension", 2) == 3)
    )
    U = _units_strings(three)
    # through a Python file object: a write error (a full disk, a size limit) is then an OSError
    # that leaves HDF5 no half-open file to flush at exit (with a path, h5py crashes later)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh, h5py.File(fh, "w") as h5:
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
            _attrs(
                g, {"floppy_tol": float(modes.floppy_tol), "n_floppy": int(modes.n_floppy), "drag": float(modes.drag)}
            )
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
            _attrs(
                g,
                {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in asdict(fit).items()},
                "the sweep shows no rise (fewer than 3 points in the fit window)",
            )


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
    items = {
        "dimension": int(net.dimension),
        "n_nodes": int(net.n_nodes),
        "n_bonds": int(net.n_bonds),
        "n_triplets": int(net.n_triplets),
        "box_x": net.box_x,
    }
    if net.dimension == 3:
        items["box_z"] = net.box_z
    if getattr(net, "box_y", None) is not None:  # fully periodic (the affine-solvent protocol)
        items["box_y"], items["tilt_xy"] = net.box_y, net.tilt_xy
    _attrs(g, items, "not periodic in that direction")
    _write_meta(g.create_group("meta"), dict(net.meta))


def _info_attrs(i) -> dict:
    """``info_*`` attributes of ``/spectra`` from a SolveInfo (None where the route does not know)."""
    info = {
        "solver": i.solver,
        "error_estimate": i.error_estimate,
        "n_factorizations": int(i.n_factorizations),
        "floppy_tol": i.floppy_tol,
        "floppy_force_fraction": i.floppy_force_fraction,
        "seconds": float(i.seconds),
        # True: the estimate is above the requested rtol and the result was kept on request
        "accept_inaccurate": bool(i.extra.get("accept_inaccurate", False)),
    }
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


def _write_si_moduli(g, s, U, units) -> None:
    """omega in rad/s, G' and G'' in Pa (both protocols), with experimental units only."""
    if units is not None:
        _ds(g, "omega_rad_per_s", s.omega_w / units.time_unit, U["rad/s"], float)
        _ds(g, "G_storage_Pa", s.G_storage_w * units.modulus_unit, U["Pa"], float)
        _ds(g, "G_loss_Pa", s.G_loss_w * units.modulus_unit, U["Pa"], float)


def _write_bulk_spectra(g, s, U, units) -> None:
    """``/spectra`` of the affine-solvent protocol (docs/outputs.md)."""
    mod, one = _write_moduli(g, s, U)
    _ds(g, "nonaffinity_bulk", s.nonaffinity_bulk_w, one, float)
    _ds(g, "error_estimate", s.error_w, one, float)
    _write_si_moduli(g, s, U, units)
    _ds(g, "G_aff", float(s.G_aff), mod, float)
    _ds(g, "G_static", float(s.G_static), mod, float)
    _ds(g, "G_static_naive", float(s.G_static_naive), mod, float)
    _ds(g, "stress_xy", float(s.affine.stress_xy), mod, float)
    _ds(g, "volume", float(s.affine.volume), "length^3" if s.dimension == 3 else "length^2", float)
    i = s.info
    # info_error_estimate: the contract's number, of G' and G'' relative to |G*| (the solver's own,
    # on u* . dU, beside it), as the CSV header says
    _attrs(
        g,
        {
            **_info_attrs(i),
            "info_error_estimate": float(np.max(s.error_w)),
            "info_solver_error_estimate": i.error_estimate,
            **{f"seconds_{k}": float(v) for k, v in s.timings.items()},
            "protocol": s.protocol,
            "drag": float(s.drag),
            "solvent_viscosity": float(s.solvent_viscosity),
            "G_static_error": float(i.extra.get("G_static_error", float("nan"))),
        },
        "not known to this route",
    )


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
    _write_si_moduli(g, s, U, units)
    _ds(g, "G_aff", float(s.G_aff), mod, float)
    _ds(g, "sigma", float(s.drive.sigma), mod, float)  # stress: force / length (2D), force / area (3D)
    i = s.info
    _attrs(
        g,
        {
            **_info_attrs(i),
            **{f"seconds_{k}": float(v) for k, v in s.timings.items()},
            "protocol": "boundary",
            "drag": float(s.drag),
            "f0": float(s.drive.f0),
            "n_top": int(s.drive.n_top),
            "n_bottom": int(s.drive.n_bottom),
            "balanced": bool(s.drive.balanced),
        },
        "not known to this route",
    )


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
