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


__all__ = ["modes_columns", "spectra_columns"]
