"""The column names and values of the result tables: one definition for the CSV files and for
``to_pandas`` / ``to_xarray`` of the result values.

:func:`spectra_columns` is the body of spectra.csv (docs/outputs.md) and :func:`modes_columns`
that of modes.csv; the writers of :mod:`nonaffine.outputs.tables` and the methods of
:mod:`nonaffine.observables.results` both build their tables from here, so the names cannot
drift apart. Pure: numpy only, no file and no optional dependency.
"""

from __future__ import annotations

import numpy as np


def spectra_columns(spectra, units=None) -> dict[str, np.ndarray]:
    """The columns of spectra.csv, in file order.

    Parameters
    ----------
    spectra : Spectra or BulkSpectra
        The response of one network; arrays of shape (n_omega,).
    units : ExperimentalUnits, optional
        Also the columns in experimental units (``omega_rad_per_s``, ``G_storage_Pa``,
        ``G_loss_Pa``); anything with ``time_unit`` (s) and ``modulus_unit`` (Pa) serves.

    Returns
    -------
    dict of str to (n_omega,) ndarray
        ``omega`` (1 / time), ``G_storage`` and ``G_loss`` (simulation modulus units), then the
        columns that were computed: ``nonaffinity`` (boundary drive), ``nonaffinity_bulk``
        (affine-solvent protocol), ``G_storage_over_G_aff``, ``G_loss_over_G_aff``,
        ``nonaffinity_weighted`` and ``n_excluded_nodes``, ``G_storage_per_node`` and
        ``G_loss_per_node``. A quantity that was not computed is left out, never NaN.
    """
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


def modes_columns(modes) -> dict[str, np.ndarray]:
    """The columns of modes.csv, in file order.

    Parameters
    ----------
    modes : Modes
        Modes of one network; arrays of shape (n_modes,).

    Returns
    -------
    dict of str to (n_modes,) ndarray
        ``eigenvalue`` (energy / length^2), ``tau`` (= zeta / eigenvalue, time; inf for floppy
        modes), ``ipr`` and ``participation`` (only with eigenvectors), ``floppy`` (bool; the
        CSV writes it as 0 / 1).
    """
    cols = {"eigenvalue": modes.lambda_a, "tau": modes.tau_a}
    if modes.ipr_a is not None:  # left out, not NaN, without eigenvectors
        cols |= {"ipr": modes.ipr_a, "participation": modes.participation_a}
    cols["floppy"] = np.asarray(modes.floppy_a, bool)
    return cols


#: strain_sweep.csv's columns, in file order (docs/prestrain.md), and the kind of unit of each
SWEEP_COLUMNS = (
    ("strain", "one"),
    ("shear_stress", "modulus"),
    ("normal_stress", "modulus"),
    ("differential_modulus", "modulus"),
    ("energy_density", "modulus"),
    ("n_floppy", "count"),
    ("lowest_eigenvalue", "stiffness"),
    ("nonaffinity_differential", "one"),
    ("excess_viscosity", "viscosity"),
    ("minimiser_iterations", "count"),
    ("gradient_norm", "force"),
    ("status", "text"),
)


def sweep_columns(states, *, n_nodes: int, volume: float, drag: float) -> dict[str, np.ndarray]:
    """The columns of strain_sweep.csv, in file order (:data:`SWEEP_COLUMNS`).

    Parameters
    ----------
    states : sequence of StrainState
        The states of a strain path (:class:`nonaffine.physics.prestrain.StrainState`), one row each.
    n_nodes, volume, drag : int, float, float
        N, the cell's volume V (area in 2D) and zeta.

    Returns
    -------
    dict of str to (n_states,) ndarray
        As the state's fields, with ``differential_modulus`` K, ``minimiser_iterations`` and
        ``nonaffinity_differential`` = |u*|^2 / (N lbar^2) (lbar the mean bond length at the
        state), ``excess_viscosity`` = (zeta / V) |u*|^2 (the w -> 0 limit of G''/w - eta_s);
        both NaN at a failed state (not converged, saddle: no u* is computed about it).
    """
    cols: dict[str, np.ndarray] = {}
    failed = np.array([s.status.split(";")[0] != "ok" for s in states], bool)
    u2 = np.array([s.nonaffine_norm2 for s in states], float)
    lbar = np.array([s.mean_bond_length for s in states], float)
    derived = {
        "nonaffinity_differential": np.where(failed, np.nan, u2 / (n_nodes * lbar**2)),
        "excess_viscosity": np.where(failed, np.nan, drag * u2 / volume),
    }
    field = {"minimiser_iterations": "iterations"}
    for name, kind in SWEEP_COLUMNS:
        if name in derived:
            cols[name] = derived[name]
            continue
        values = [getattr(s, field.get(name, name)) for s in states]
        cols[name] = np.array(values, dtype=object if kind == "text" else int if kind == "count" else float)
    return cols


def long_spectra_columns(name: str, values, spectra) -> dict[str, np.ndarray]:
    """spectra.csv in long form: the column ``name`` (e.g. "strain", one value per spectra
    value, repeated over its frequencies) then the :func:`spectra_columns` of each, one block
    after the other. Every block must have the same columns."""
    blocks = [spectra_columns(s) for s in spectra]
    if not blocks:
        return {name: np.zeros(0)}
    keys = list(blocks[0])
    if any(list(b) != keys for b in blocks):
        raise ValueError("spectra with different columns cannot share one long table")
    cols = {name: np.concatenate([np.full(b["omega"].size, float(v)) for v, b in zip(values, blocks)])}
    for k in keys:
        cols[k] = np.concatenate([b[k] for b in blocks])
    return cols


__all__ = ["SWEEP_COLUMNS", "long_spectra_columns", "modes_columns", "spectra_columns", "sweep_columns"]
