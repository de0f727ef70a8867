"""The files of a prestrain sweep: strain_sweep.csv, spectra.csv in long form and results.h5
(docs/prestrain.md). They take a :class:`~nonaffine.observables.results.PrestrainResult` and
text, never a plan; the figures are :mod:`.figures_prestrain`.
"""

from __future__ import annotations

import numpy as np

from ..observables.columns import SWEEP_COLUMNS
from ..util.atomic import atomic_path, atomic_write_text
from ..util.version import __version__
from .hdf5 import RESULTS_SCHEMA_VERSION, _attrs, _ds, _units_strings, _write_network, _write_spectra
from .tables import format_csv

STATUS_LINE = (
    "status: ok, or the failure that ended the sweep (not-converged: the convergence rule failed; saddle: "
    "a negative eigenvalue beyond round-off, no response computed), then ';'-joined flags: inserted (a state "
    "added by the jump refinement), jump (a snap-through below the smallest step), response-error (an error "
    "estimate of K or of the spectra above rtol)"
)


AFFINE_LINES = (
    "protocol = affine-solvent: the fully periodic cell in simple shear at constant box (Lees-Edwards "
    "tilt xy = tilt_0 + strain L_y), each state minimised from the previous one (a quasi-static path; "
    'docs/conventions.md "Prestrain", docs/prestrain.md)',
    "shear_stress = sigma_xy = (1/V) dE/dgamma (-pxy in LAMMPS); normal_stress = sigma_yy (-pyy, tension "
    "positive); differential_modulus K = d sigma / d gamma = (1/V)(d2E/dgamma2 - Xi . H^+ Xi) at the state "
    "(= G'(w -> 0) about it); energy_density = E / V",
    "nonaffinity_differential = |u*|^2 / (N lbar^2), u* = H^+ Xi the non-affine displacement per unit "
    "strain, lbar the mean bond length at the state; excess_viscosity = (zeta / V) |u*|^2 = the w -> 0 "
    "limit of G''/w - eta_s (Shivers, Sharma, MacKintosh, arXiv:2203.04891); both NaN at a failed state",
)
AFFINE_SPECTRA_LINES = (
    "protocol = affine-solvent about each state: u_i = gamma y_i x + dU_i, (H + i w zeta) dU = Xi gamma, "
    "G* = G_A - (1/V) Xi . (H + i w zeta)^-1 Xi + i w eta_s, with H, Xi and G_A at the state "
    '(docs/conventions.md "Bulk protocol", "Prestrain")',
    "nonaffinity_bulk: (1/N) sum_i |dU_i|^2 / (|gamma|^2 lbar^2), lbar the mean bond length at the state",
)
BOUNDARY_SPECTRA_LINES = (
    "protocol = boundary about each state: the balanced boundary drive (docs/outputs.md spectra.csv) with H "
    "at the state and the strain read-out of the reference heights (the state files carry them: nonaffine "
    "spectra states/state_NNN.data --balance gives the same block)",
)
BOUNDARY_LINES = (
    "protocol = boundary: the strip (periodic in x, L_x fixed, no tilt) under a dead shear load along x on "
    "its boundary rows in the drive's balanced pattern, sigma_0 = prestress = f_s n_top / L_x; each state "
    "minimises E - f . u from the previous one (a quasi-static, stress-controlled path; docs/prestrain.md)",
    "strain = the drive's read-out r_d . u with the reference state's heights (u the displacement from the "
    "reference, translations gauged out); shear_stress = prestress; differential_modulus K = d sigma / d gamma "
    "= 1 / (r_d . H^+ f^) at the state (= G'(w -> 0) of the balanced boundary drive about it, same read-out); "
    "normal_stress NaN (the rows are free along y); energy_density = E / V, E the elastic energy, V = L_x "
    "(y_top - y_bot) of the reference",
    "nonaffinity_differential and excess_viscosity: NaN in this protocol (they are defined by the bulk u* = "
    "H^+ Xi of the periodic cell, which the strip has not)",
)


def _modulus(result) -> str:
    return "force/area (the 3D modulus)" if result.reference.dimension == 3 else "force/length (the 2D modulus)"


def sweep_comments(result, source: str, extra=()) -> list[str]:
    """The header of strain_sweep.csv: units, definitions, the sweep's numbers."""
    net = result.reference
    return [
        f"nonaffine {__version__} prestrain sweep of {source}",
        f"units: simulation units of the input; prestress (boundary protocol), shear_stress, normal_stress, differential_modulus and "
        f"energy_density in {_modulus(result)}; lowest_eigenvalue in energy/length^2; excess_viscosity in "
        "modulus x time; gradient_norm in force; strain and nonaffinity_differential dimensionless; "
        "n_floppy and minimiser_iterations counts",
        *(BOUNDARY_LINES if result.protocol == "boundary" else AFFINE_LINES),
        "n_floppy counts the d rigid translations; lowest_eigenvalue is the lowest eigenvalue above the "
        "floppy threshold; gradient_norm = max_i |dE/dr_i| at the state (translations gauged out)",
        STATUS_LINE,
        f"minimiser = {result.minimiser}; drag zeta = {result.drag!r}; solvent_viscosity = "
        f"{result.solvent_viscosity!r}; volume V = {result.volume!r}; N = {net.n_nodes}; rtol = {result.rtol:g}; "
        f"complete = {str(result.complete).lower()} ({len(result.states)} states)",
        *extra,
    ]


def write_sweep_csv(path, result, source: str, extra=()) -> None:
    """strain_sweep.csv: one row per state (:func:`nonaffine.observables.columns.sweep_columns`)."""
    atomic_write_text(path, format_csv(result.columns(), sweep_comments(result, source, extra)))


def write_long_spectra_csv(path, result, source: str, extra=()) -> None:
    """spectra.csv in long form: ``strain`` then the bulk spectra columns, one block per state
    with a response (:func:`nonaffine.observables.columns.long_spectra_columns`)."""
    boundary = result.protocol == "boundary"
    lines = [
        f"nonaffine {__version__} spectra about the strained states of {source}",
        f"units: simulation units of the input (omega in 1/time, moduli in {_modulus(result)}); strain "
        "dimensionless; *_over_G_aff are dimensionless, "
        + ("G_aff the affine modulus at the state" if boundary else "G_aff read as G_A (the Born term at the state)"),
        "long form: one block of rows per state (the strain column names it), in the order of strain_sweep.csv; "
        "a failed state has no block",
        *(BOUNDARY_SPECTRA_LINES if boundary else AFFINE_SPECTRA_LINES),
        f"drag zeta = {result.drag!r}; solvent_viscosity = {result.solvent_viscosity!r}; "
        f"requested rtol = {result.rtol:g}",
    ]
    for k, (st, sp) in enumerate(zip(result.states, result.spectra)):
        if sp is not None:
            if boundary:
                lines.append(
                    f"state {k}: prestress = {st.prestress!r}; strain = {st.strain!r}; G_aff = {sp.G_aff!r}; "
                    f"solver = {sp.info.solver}; error_estimate = {sp.info.error_estimate:.3e}"
                )
                continue
            lines.append(
                f"state {k}: strain = {st.strain!r}; G_A = {sp.G_aff!r}; G(0) = {sp.G_static!r}; solver = "
                f"{sp.info.solver}; error_estimate = {float(np.max(sp.error_w)):.3e} of |G*|"
            )
    atomic_write_text(path, format_csv(result.spectra_columns(), [*lines, *extra]))


def _sweep_units(three: bool) -> dict:
    U = _units_strings(three)
    return {
        "one": U["one"],
        "modulus": U["modulus"],
        "count": U["one"],
        "stiffness": U["stiffness"],
        "viscosity": f"{U['modulus']}*time",
        "force": U["force"],
        "text": U["one"],
    }


def write_prestrain_h5(path, result, prov: dict, state_files=()) -> None:
    """results.h5 of a prestrain sweep (docs/prestrain.md): root attributes (provenance, the
    sweep's settings), ``/network`` (the input), ``/strain_sweep`` (strain_sweep.csv's columns,
    each with its units) and ``/states/state_NNN`` (strain, status, tilt, positions, the data
    file's name and, for a state with a response, its ``spectra`` group as in a run's file)."""
    import h5py

    net = result.reference
    three = net.dimension == 3
    U = _units_strings(three)
    SU = _sweep_units(three)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        root = {k: v for k, v in prov.items() if not isinstance(v, dict)}
        root |= {
            "schema_version": RESULTS_SCHEMA_VERSION,
            "kind": "prestrain",
            "protocol": result.protocol,
            "minimiser": result.minimiser,
            "drag": float(result.drag),
            "solvent_viscosity": float(result.solvent_viscosity),
            "rtol": float(result.rtol),
            "complete": bool(result.complete),
            "exit_status": int(result.exit_status),
            "dimension": int(net.dimension),
        }
        _attrs(h5, root)
        for k, v in prov.items():
            if isinstance(v, dict):
                _attrs(h5.create_group(k), v)
        _write_network(h5.create_group("network"), net, U)
        g = h5.create_group("strain_sweep")
        cols = result.columns()
        kinds = {"prestress": "modulus", **dict(SWEEP_COLUMNS)}
        for name in cols:
            kind = kinds[name]
            if kind == "text":
                d = g.create_dataset(name, data=[str(v) for v in cols[name]], dtype=h5py.string_dtype())
                d.attrs["units"] = SU[kind]
            else:
                _ds(g, name, cols[name], SU[kind], np.int64 if kind == "count" else float)
        states = h5.create_group("states")
        for k, (st, n, sp) in enumerate(zip(result.states, result.networks, result.spectra)):
            s = states.create_group(f"state_{k:03d}")
            _attrs(
                s,
                {
                    "strain": float(st.strain),
                    **({"prestress": float(st.prestress)} if result.protocol == "boundary" else {}),
                    "status": st.status,
                    "tilt_xy": float(n.tilt_xy),
                    "data_file": state_files[k] if k < len(state_files) else None,
                    "modulus_error": float(st.modulus_error),
                    "modulus_naive": float(st.modulus_naive),
                    "born": float(st.born),
                    "stress_error": float(st.stress_error),
                },
                "not computed at a failed state",
            )
            _ds(s, "r_nc", n.r_nc, U["length"], float)
            if sp is not None:
                _write_spectra(s.create_group("spectra"), sp, U, None)


__all__ = ["sweep_comments", "write_long_spectra_csv", "write_prestrain_h5", "write_sweep_csv"]
