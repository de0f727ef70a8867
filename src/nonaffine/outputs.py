"""Output files: CSV tables with commented headers, and one HDF5 results file with provenance.

Every file is written to a temporary file and renamed, so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import io
import json
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .io.atomic import atomic_path, atomic_write_text

CONVENTION_LINES = (
    "conventions: shared/CONVENTIONS.md of nonaffine; (H + i w zeta) U = f, u(t) = Re[U exp(i w t)]",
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
class ExperimentalUnits:
    """Conversion to experimental units (CONVENTIONS.md "Units").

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


def _fmt(x) -> str:
    return repr(float(x))


def format_csv(columns: dict[str, np.ndarray], comments: list[str]) -> str:
    out = io.StringIO()
    for line in comments:
        out.write(f"# {line}\n")
    names = list(columns)
    out.write(",".join(names) + "\n")
    cols = [np.asarray(columns[n]) for n in names]
    for row in zip(*cols):
        out.write(",".join(_fmt(v) for v in row) + "\n")
    return out.getvalue()


def spectra_columns(spectra, units: ExperimentalUnits | None = None) -> dict[str, np.ndarray]:
    s = spectra
    cols = {
        "omega": s.omega_w,
        "G_storage": s.G_storage_w,
        "G_loss": s.G_loss_w,
        "nonaffinity": s.nonaffinity_w if s.nonaffinity_w is not None else np.full(s.omega_w.size, np.nan),
        "G_storage_over_G_aff": s.G_storage_w / s.G_aff,
        "G_loss_over_G_aff": s.G_loss_w / s.G_aff,
    }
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


def spectra_comments(spectra, source: str, units: ExperimentalUnits | None = None, *,
                     rtol: float | None = None, extra=()) -> list[str]:
    s, i = spectra, spectra.info
    three = getattr(s.drive, "dimension", 2) == 3
    lines = [f"nonaffine {__version__} spectra of {source}",
             "units: simulation units of the input (omega in 1/time, moduli in force/length, "
             "i.e. the 2D modulus); *_over_G_aff are dimensionless" if not three else
             "units: simulation units of the input (omega in 1/time, moduli in force/area, "
             "the 3D modulus); *_over_G_aff are dimensionless",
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


def write_modes_csv(path, modes, source: str) -> None:
    n = modes.lambda_a.size
    nan = np.full(n, np.nan)
    cols = {
        "eigenvalue": modes.lambda_a,
        "tau": modes.tau_a,
        "ipr": modes.ipr_a if modes.ipr_a is not None else nan,
        "participation": modes.participation_a if modes.participation_a is not None else nan,
        "floppy": modes.floppy_a.astype(int),
    }
    comments = [f"nonaffine {__version__} modes of {source}",
                "units: eigenvalue in energy/length^2 (simulation units), tau = zeta / eigenvalue in "
                "simulation time units (inf for floppy modes)",
                "ipr = sum_i |h_ai|^4 / (sum_i |h_ai|^2)^2 (1: one node, 1/N: uniform); "
                "participation = 1 / (N ipr) (high for delocalised modes)",
                f"drag zeta = {modes.drag!r}; n_floppy = {modes.n_floppy}; floppy_tol = {modes.floppy_tol:g} "
                "(relative to the largest eigenvalue); floppy eigenvalues are reported as 0"]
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
        **{k: (json.dumps(v) if isinstance(v, (dict, list, tuple)) else v) for k, v in extra.items()},
    }


def write_results_h5(path, *, spectra=None, modes=None, fit=None, network=None, prov: dict,
                     distribution=None, ipr_binned=None) -> None:
    """One HDF5 file holding everything of a run: spectra, modes, fits, network, provenance."""
    import h5py

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        for k, v in prov.items():
            h5.attrs[k] = v if v is not None else ""
        if network is not None:
            g = h5.create_group("network")
            for name in ("r_nc", "i_b", "j_b", "k_b", "l0_b", "i_t", "j_t", "k_t", "c_t", "top_n",
                         "bottom_n", "atom_id_n"):
                g.create_dataset(name, data=getattr(network, name))
            g.attrs["box_x"] = network.box_x if network.box_x is not None else np.nan
            g.attrs["meta"] = json.dumps(network.meta, default=str)
        if spectra is not None:
            g = h5.create_group("spectra")
            for name, col in spectra_columns(spectra).items():
                g.create_dataset(name, data=col)
            g.create_dataset("gamma_complex", data=spectra.gamma_w)
            g.attrs["G_aff"] = spectra.G_aff
            g.attrs.update({f"info_{k}": v for k, v in asdict(spectra.info).items() if not isinstance(v, dict)})
            g.attrs.update({f"seconds_{k}": v for k, v in spectra.timings.items()})
            g.attrs["sigma"] = spectra.drive.sigma
        if modes is not None:
            g = h5.create_group("modes")
            g.create_dataset("eigenvalue", data=modes.lambda_a)
            g.create_dataset("tau", data=modes.tau_a)
            g.create_dataset("floppy", data=modes.floppy_a)
            if modes.ipr_a is not None:
                g.create_dataset("ipr", data=modes.ipr_a)
                g.create_dataset("participation", data=modes.participation_a)
            g.attrs["floppy_tol"] = modes.floppy_tol
            g.attrs["n_floppy"] = modes.n_floppy
        for name, hist in (("relaxation_time_distribution", distribution), ("ipr_vs_tau", ipr_binned)):
            if hist is not None:
                g = h5.create_group(name)
                g.create_dataset("edges", data=hist.edges)
                g.create_dataset("centres", data=hist.centres)
                g.create_dataset("values", data=hist.values)
                g.attrs["label"] = hist.label
        if fit is not None:
            g = h5.create_group("fit")
            for k, v in asdict(fit).items():
                g.attrs[k] = v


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
