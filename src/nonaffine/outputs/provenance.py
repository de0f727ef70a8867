"""The provenance of an output: every option that changed one of its numbers, in ONE table.

Every CSV table the tool writes carries it as ``# provenance: KEY = VALUE`` header lines (one
key a line), and results.h5 as the attributes of its ``/provenance`` group, under the same keys
and the same values (docs/outputs.md "Provenance"). :func:`provenance_of` is the one place that
turns options into it: the pipeline calls it from a resolved request
(:meth:`nonaffine.pipeline.plan.AnalysisRequest.provenance`), the command line from its
arguments (:func:`nonaffine.api.tools.response_provenance`), the prestrain sweep from its plan;
:func:`read_provenance` reads it back (``nonaffine info FILE``).

Which keys apply follows from the options: ``bead_radius`` and ``viscosity`` only with RPY
friction, ``f0`` and ``balance`` only under the boundary protocol, ``solvent_viscosity`` only
under the affine-solvent one. A key whose option was not given is left out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

PREFIX = "provenance: "

#: key -> meaning, in header order (docs/outputs.md "Provenance" lists the same).
KEYS: dict[str, str] = {
    "source": "the input: a data file, or a scene (its path, or <embedded default scene>)",
    "scene_sha256": "sha256 of the scene's TOML text (it fixes the network and every option of a run)",
    "protocol": "boundary (the paper's drive of the boundary rows) or affine-solvent (docs/bulk.md)",
    "friction": "free-draining (zeta I) or rpy (Rotne-Prager-Yamakawa hydrodynamics)",
    "drag": "zeta, force x time / length",
    "bead_radius": "RPY bead radius a, length (rpy only)",
    "viscosity": "RPY solvent viscosity eta = zeta / (6 pi a) (rpy only)",
    "solvent_viscosity": "eta_s of the affine solvent, modulus x time (affine-solvent only; 0: off)",
    "f0": "force on each boundary node (boundary only)",
    "balance": "bottom nodes carry -f0 n_top / n_bottom (boundary only)",
    "bending_scale": "multiplier of every bending constant (1: the network's own)",
    "floppy_tol": "floppy threshold |lambda| <= tol lambda_max, or 'from the spectrum'",
    "solver": "the route asked for (auto: the policy chooses)",
    "route": "the route that computed the numbers",
    "rtol": "requested relative accuracy",
    "modes": "which modes: all (dense), the slowest K, or those of the pencil (H, Z)",
    "vectors": "eigenvectors computed (IPR and participation)",
    "coefficients": "where the bond and angle coefficients came from",
    "hessian": "analytic (assembled here) or the Hessian file used",
    "dimension": "2 or 3, or 'from the data'",
    "prune": "only the largest connected component kept",
    "boundary": "how the boundary rows were found (the height rule, its tolerance, or atom IDs)",
    "experimental_units": "the unit scales of the *_rad_per_s, *_s and *_Pa columns, or off",
    "minimiser": "prestrain: the minimiser of each state",
    "gtol": "prestrain: convergence max |grad| <= gtol k l0",
    "max_iter": "prestrain: minimiser iterations per state",
    "predictor": "prestrain: the start of each state (tangent or affine)",
    "perturbation": "prestrain: rms random displacement of each start, in median rest lengths",
    "seed": "prestrain: seed of the random starts",
    "jump_rtol": "prestrain: the jump rule's tolerance",
    "min_step": "prestrain: the smallest refined step",
    "strains": "prestrain: the strains asked for (affine-solvent)",
    "prestresses": "prestrain: the prestresses asked for (boundary)",
    "states": "prestrain: the states reached and whether the sweep completed",
}

FRICTION = {"none": "free-draining", "rpy": "rpy"}


def format_value(v) -> str:
    """One value as the header writes it: floats by repr (round-trip), booleans true/false,
    sequences comma-joined, text as it is."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return ",".join(format_value(x) for x in v)
    return str(v)


@dataclass(frozen=True)
class Provenance:
    """Ordered (key, value) pairs of :data:`KEYS`; values are numbers, booleans, text or tuples."""

    items: tuple[tuple[str, object], ...] = ()

    def as_dict(self) -> dict:
        return dict(self.items)

    def merged(self, **more) -> Provenance:
        """These keys and ``more`` (None: left out), in :data:`KEYS` order."""
        return provenance_of(**{**self.as_dict(), **more})

    def lines(self) -> list[str]:
        """The CSV header lines, one key a line."""
        return [f"{PREFIX}{k} = {format_value(v)}" for k, v in self.items]

    def attrs(self) -> dict:
        """The ``/provenance`` attributes of results.h5: the same keys, every value as its text
        (so the file and the CSV headers agree character for character)."""
        return {k: format_value(v) for k, v in self.items}


def provenance_of(**options) -> Provenance:
    """The provenance of these options (keys of :data:`KEYS`, plus ``hydrodynamics`` which
    gives ``friction``); None values and keys that do not apply are left out.

    Raises
    ------
    ValueError : an option that is not a key of :data:`KEYS` (the table is the one list).
    """
    o = dict(options)
    hydro = o.pop("hydrodynamics", None)
    if hydro is not None:
        o["friction"] = FRICTION.get(hydro, hydro)
    unknown = set(o) - set(KEYS)
    if unknown:
        raise ValueError(f"provenance keys not in outputs.provenance.KEYS: {', '.join(sorted(unknown))}")
    if o.get("friction") == "rpy":
        a, zeta = o.get("bead_radius"), o.get("drag")
        if a is not None and zeta is not None and o.get("viscosity") is None:
            o["viscosity"] = float(zeta) / (6 * math.pi * float(a))
    else:
        o.pop("bead_radius", None)
        o.pop("viscosity", None)
    protocol = o.get("protocol")
    if protocol == "affine-solvent":
        o.pop("f0", None)
        o.pop("balance", None)
    elif protocol == "boundary":
        o.pop("solvent_viscosity", None)
    if "floppy_tol" in o and o["floppy_tol"] is None:
        o["floppy_tol"] = "from the spectrum"
    items = tuple((k, _plain(o[k])) for k in KEYS if o.get(k) is not None)
    return Provenance(items)


def _plain(v):
    """Numbers as Python floats and ints (numpy scalars too), sequences as tuples."""
    if isinstance(v, bool) or isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        return tuple(_plain(x) for x in v)
    if hasattr(v, "item") and not hasattr(v, "__len__"):  # a numpy scalar
        v = v.item()
    if isinstance(v, float):
        return float(v)
    return v


def units_text(units) -> str:
    """``experimental_units``: the scales of an :class:`~nonaffine.outputs.common.ExperimentalUnits`, or off."""
    if units is None:
        return "off"
    return f"E_f = {units.young_modulus!r} Pa; a = {units.bead_radius!r} m; nu = {units.viscosity!r} Pa s"


# --------------------------------------------------------------------------------- reading
def read_provenance(path) -> tuple[str, dict[str, str]]:
    """(what the file is, its provenance as text) of a CSV table or a results.h5 the tool wrote.

    Raises
    ------
    InputError : a file that cannot be read, or one this tool did not write (one line).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    with open(p, "rb") as fh:
        head = fh.read(8)
    if head.startswith(b"\x89HDF\r\n\x1a\n"):
        return _read_h5(p)
    return _read_csv(p)


def _read_csv(p: Path) -> tuple[str, dict[str, str]]:
    try:
        with open(p, encoding="utf-8") as fh:
            names = fh.readline()
            comments = []
            for line in fh:
                if not line.startswith("# "):
                    break
                comments.append(line[2:].rstrip("\n"))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a CSV table or results.h5 written by nonaffine (not UTF-8 text)") from None
    if not names.strip() or not comments or not comments[0].startswith("nonaffine "):
        raise InputError(f"{p}: not a CSV table or results.h5 written by nonaffine (no 'nonaffine' header line)")
    prov = {}
    for line in comments:
        if line.startswith(PREFIX):
            key, _, value = line[len(PREFIX) :].partition(" = ")
            prov[key] = value
    if not prov:
        raise InputError(f"{p}: written by {comments[0].split(' of ')[0]}, which wrote no provenance lines")
    return comments[0], prov


def _read_h5(p: Path) -> tuple[str, dict[str, str]]:
    import h5py

    try:
        with h5py.File(p, "r") as h5:
            version = h5.attrs.get("nonaffine_version")
            group = h5.get("provenance")
            if version is None or group is None:
                raise InputError(f"{p}: an HDF5 file without nonaffine's /provenance group")
            prov = {k: _text(v) for k, v in group.attrs.items()}
            kind = _text(h5.attrs.get("kind", "run"))
    except OSError as exc:
        raise InputError(f"{p}: cannot read as HDF5: {exc}") from None
    return f"nonaffine {_text(version)} results.h5 ({kind})", prov


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def describe(path) -> list[str]:
    """``nonaffine info FILE``: the file's first header line, then ``KEY = VALUE`` lines."""
    what, prov = read_provenance(path)
    return [what, *(f"{k} = {v}" for k, v in _ordered(prov).items())]


def _ordered(prov: Mapping[str, str]) -> dict[str, str]:
    known = {k: prov[k] for k in KEYS if k in prov}
    return {**known, **{k: v for k, v in prov.items() if k not in known}}
