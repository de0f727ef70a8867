"""Output files: CSV tables with commented headers (results.h5 is :mod:`.hdf5`).

The layout of every CSV table is docs/outputs.md; tests/test_outputs_schema.py holds the files
to it. Every file is written to a temporary file and renamed, so a failed run leaves nothing
half-written.
"""

from __future__ import annotations

import io
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..observables.columns import modes_columns, spectra_columns
from ..util.atomic import atomic_write_text
from ..util.version import __version__
from .common import ExperimentalUnits, protocol_of
from .provenance import Provenance, provenance_of, units_text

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
    "nonaffinity: mean over nodes of (|U_iy|^2 + |U_iz|^2) / |U_i|^2 (complex amplitudes; round-off nodes excluded)",
    "nonaffinity_weighted: sum_i (|U_iy|^2 + |U_iz|^2) / sum_i |U_i|^2",
)

CSV_READ_HINT = (
    'read with pandas.read_csv(path, comment="#") or numpy.genfromtxt(path, delimiter=",", names=True, comments="#")'
)


def _column_strings(col: np.ndarray) -> list[str]:
    """One column as text: integers and booleans as integers (booleans 0/1), floats by repr
    (round-trip exact; nan where a value does not apply, inf for the tau of a floppy mode);
    text (a ``status`` column) as it is, without ',', '#' or a line break."""
    if col.dtype.kind in "OUS":
        words = [str(v) for v in col]
        if any(set(w) & set(",#\n\r") for w in words):
            raise ValueError(f"a CSV text value holds ',', '#' or a line break: {words}")
        return words
    if col.dtype.kind in "biu":
        return [str(int(v)) for v in col]
    return [repr(float(v)) for v in col]


def format_csv(columns: Mapping[str, ArrayLike], comments: list[str]) -> str:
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


def floppy_count_text(info) -> str:
    """The floppy count as far as the route knows it: all of H's (modal), or only those the
    drive's Krylov subspace reaches (krylov; the whole count is `nonaffine modes --slowest`'s)."""
    if info.solver == "krylov":
        return f"n_floppy_reached = {info.n_floppy} (floppy modes in the drive's subspace, not all of H's)"
    return f"n_floppy = {info.n_floppy}"


PROTOCOL_BOUNDARY_LINE = (
    "protocol = boundary: the paper's drive of the top and bottom rows in a solvent at rest (docs/conventions.md)"
)


def _bulk_comments(s, source: str, units, rtol, extra) -> list[str]:
    """The header of an affine-solvent spectra.csv (docs/outputs.md)."""
    i, a = s.info, s.affine
    three = s.dimension == 3
    eta = s.solvent_viscosity
    lines = [
        f"nonaffine {__version__} spectra of {source}",
        "units: simulation units of the input (omega in 1/time, moduli in "
        + ("force/area, the 3D modulus" if three else "force/length, i.e. the 2D modulus")
        + "); *_over_G_aff are dimensionless, G_aff read as G_A (the Born term)",
        "protocol = affine-solvent: a fully periodic network (Lees-Edwards shear across y) in a solvent "
        'flowing affinely (docs/conventions.md "Bulk protocol")',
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
        f"floppy_force_fraction = {i.floppy_force_fraction:.3e}",
        *accept_lines(s, rtol),
    ]
    lines.extend(extra)
    if units is not None:
        lines.append(units.describe())
    return lines


def result_provenance(result, source: str, rtol: float | None = None) -> Provenance:
    """What a result value knows of its options (protocol, drag, route): the provenance of a table
    written without one from the request (a user's own call of the writers)."""
    info = getattr(result, "info", None)
    return provenance_of(
        source=source,
        protocol=protocol_of(result),
        drag=float(result.drag),
        route=info.solver if info is not None else None,
        rtol=rtol,
    )


def accept_lines(spectra, rtol: float | None) -> list[str]:
    """The header line of spectra kept above their rtol on request (none otherwise)."""
    if not spectra.info.extra.get("accept_inaccurate", False):
        return []
    est = spectra.info.error_estimate if protocol_of(spectra) == "boundary" else float(np.max(spectra.error_w))
    asked = f" is above the requested rtol = {rtol:g}" if rtol is not None else " is above the requested rtol"
    return [
        f"accept_inaccurate = true: the achieved error estimate {est:.3e}{asked}; kept on request "
        "(--accept-inaccurate or [solver] accept_inaccurate = true), not to the accuracy asked for"
    ]


def spectra_comments(
    spectra,
    source: str,
    units: ExperimentalUnits | None = None,
    *,
    rtol: float | None = None,
    extra=(),
    provenance: Provenance | None = None,
) -> list[str]:
    """The header of spectra.csv (docs/outputs.md); ``provenance`` (outputs.provenance) closes it,
    by default what the value itself knows (:func:`result_provenance`)."""
    prov = result_provenance(spectra, source, rtol) if provenance is None else provenance
    # the route taken is the value's to say, the unit scales the writer's
    prov = prov.merged(route=spectra.info.solver, experimental_units=units_text(units))
    if protocol_of(spectra) == "affine-solvent":
        return [*_bulk_comments(spectra, source, units, rtol, extra), *prov.lines()]
    s, i = spectra, spectra.info
    three = getattr(s.drive, "dimension", 2) == 3
    lines = [
        f"nonaffine {__version__} spectra of {source}",
        "units: simulation units of the input (omega in 1/time, moduli in force/length, "
        "i.e. the 2D modulus); *_over_G_aff are dimensionless"
        if not three
        else "units: simulation units of the input (omega in 1/time, moduli in force/area, "
        "the 3D modulus); *_over_G_aff are dimensionless",
        PROTOCOL_BOUNDARY_LINE,
        *(CONVENTION_LINES_3D if three else CONVENTION_LINES),
        f"drag zeta = {s.drag!r}; f0 = {s.drive.f0!r}; n_top = {s.drive.n_top}; "
        f"n_bottom = {s.drive.n_bottom}; balanced = {s.drive.balanced}; sigma = {s.drive.sigma!r}",
        f"G_aff = {s.G_aff!r}",
        f"solver = {i.solver}; error_estimate = {i.error_estimate:.3e}"
        + (f" (requested rtol = {rtol:g})" if rtol is not None else "")
        + "; "
        f"n_factorizations = {i.n_factorizations}; {floppy_count_text(i)}; "
        f"floppy_tol = {i.floppy_tol:g}; floppy_force_fraction = {i.floppy_force_fraction:.3e}",
        *accept_lines(s, rtol),
    ]
    lines.extend(extra)
    if units is not None:
        lines.append(units.describe())
    return [*lines, *prov.lines()]


def write_spectra_csv(
    path,
    spectra,
    source: str,
    units: ExperimentalUnits | None = None,
    *,
    rtol: float | None = None,
    extra=(),
    provenance: Provenance | None = None,
) -> None:
    comments = spectra_comments(spectra, source, units, rtol=rtol, extra=extra, provenance=provenance)
    atomic_write_text(path, format_csv(spectra_columns(spectra, units), comments))


def write_modes_csv(
    path,
    modes,
    source: str,
    *,
    dimension: int | None = None,
    protocol: str = "boundary",
    provenance: Provenance | None = None,
) -> None:
    """modes.csv: the modes of H (the same under either protocol; ``protocol`` is named in the
    header because it decides how the network was read: fully periodic for "affine-solvent"), or,
    for a non-scalar friction (``modes.note``), those of the pencil (H, Z)."""
    n = modes.lambda_a.size
    cols = modes_columns(modes)  # the one definition of the names (observables/columns.py)
    comments = [
        f"nonaffine {__version__} modes of {source}",
        "units: eigenvalue in energy/length^2 (simulation units), tau = zeta / eigenvalue in "
        "simulation time units (inf for floppy modes); floppy: 1 floppy, 0 not",
        "ipr = sum_i |h_ai|^4 / (sum_i |h_ai|^2)^2 (1: one node, 1/N: uniform); "
        "participation = 1 / (N ipr) (high for delocalised modes)",
        f"drag zeta = {modes.drag!r}; n_floppy = {modes.n_floppy}; floppy_tol = {modes.floppy_tol:g} "
        "(relative to the largest eigenvalue); floppy eigenvalues are reported as 0",
        (
            f"protocol = {protocol}: the modes are those of the {modes.note}, not of H alone"
            if getattr(modes, "note", "")
            else f"protocol = {protocol}: the modes are those of H, the same under either protocol"
        )
        + ("; the network is fully periodic (its bonds across y in H)" if protocol == "affine-solvent" else ""),
    ]
    d = dimension or (n // modes.n_nodes if modes.n_nodes and n % modes.n_nodes == 0 else None)
    if d in (2, 3):  # known when given, or when every one of the d N modes is listed
        comments.append(f"dimension = {d}: {d} displacement components per node, {d} x {modes.n_nodes} modes in all")
    comments += (
        result_provenance(modes, source).merged(protocol=protocol) if provenance is None else provenance
    ).lines()
    atomic_write_text(path, format_csv(cols, comments))


def write_distribution_csv(path, hist, source: str, notes=(), provenance: Provenance | None = None) -> None:
    """A relaxation-time histogram: bin edges, centre, and the fraction of modes per decade."""
    cols = {
        "tau_lo": hist.edges[:-1],
        "tau_hi": hist.edges[1:],
        "tau": hist.centres,
        "fraction_per_decade": hist.values,
    }
    comments = [
        f"nonaffine {__version__} relaxation-time distribution of {source}",
        "units: tau = zeta / eigenvalue in simulation time units; fraction_per_decade: "
        "fraction of the non-floppy modes per decade of tau (sums to 1 with the log10 bin widths)",
        *notes,
        *(provenance_of(source=source) if provenance is None else provenance).lines(),
    ]
    atomic_write_text(path, format_csv(cols, comments))
