"""Every key of a scene: its type, default, units and meaning, in ONE table.

The rows derive from the spec dataclasses (:mod:`.scene_specs`: one per TOML table, the fields of
:class:`~.scene_specs.Scene`): the table and key names, the types and the defaults are read off
the fields, and :data:`DOCS` adds the units and the meaning (and, where the dataclass holds a
sentinel, the words of the default). A field may carry its own row instead, in its metadata:
``field(default=..., metadata={"units": ..., "meaning": ..., "default": ...})``; another module
may add a table's rows with :func:`register`. ``nonaffine scene keys`` prints :func:`keys_text`;
docs/scene.md is :func:`markdown` (``python docs/gen_scene.py``), and tests/test_scene_keys.py
checks that it is current and that every field has a row (:func:`missing`) and every row a
field (:func:`stale`).
"""

from __future__ import annotations

import types
import typing
from dataclasses import MISSING, dataclass, fields
from typing import cast, get_type_hints

from .scene_specs import Scene


@dataclass(frozen=True)
class KeyDoc:
    """The words of one key: ``units`` ("-" for none), ``meaning``, and ``default`` when the
    dataclass default is a sentinel or a rule (None: the dataclass default, as TOML)."""

    units: str
    meaning: str
    default: str | None = None


def _d(units: str, meaning: str, default: str | None = None) -> KeyDoc:
    return KeyDoc(units, meaning, default)


#: table -> key -> KeyDoc. The reference of every key (docs/scene.md is generated from it).
DOCS: dict[str, dict[str, KeyDoc]] = {
    "network": {
        "source": _d("-", '"triangular" | "peptide" | "fcc" | "file" (a LAMMPS data file)'),
        "path": _d("-", "LAMMPS data file for source = file (relative to the scene's folder)", "none"),
        "coeffs": _d("-", "potentials file with bond_coeff / angle_coeff lines (data files without Coeffs)", "none"),
        "boundary_tol": _d("length", "boundary detection tolerance in y", "1e-3 of the median bond length"),
        "prune": _d("-", "keep only the largest connected component"),
        "nx": _d("-", "triangular: nodes per row; fcc: cubic cells along x"),
        "ny": _d("-", "triangular: rows; fcc: (010) layers"),
        "p": _d("-", "triangular, fcc: bond probability, 0 < p <= 1"),
        "mu": _d("energy/length", "triangular, fcc: stretching modulus, k = mu / l0"),
        "kappa": _d("energy x length", "triangular, fcc: bending rigidity, c = kappa / l0 (0: central forces)"),
        "seed": _d("-", "random seed of the generator"),
        "cut_fibres": _d("-", "triangular: remove one random bond per fibre"),
        "intact_boundary": _d("-", "triangular, fcc: keep the boundary rows whole"),
        "top": _d("-", "atom IDs of the top boundary (both top and bottom, or neither)", "the height rule"),
        "bottom": _d("-", "atom IDs of the bottom boundary", "the height rule"),
        "size": _d("-", "peptide: lattice side L (L x L triangular, periodic)"),
        "coverage": _d("-", "peptide: fraction of occupied sites"),
        "xi": _d("-", "peptide: anisotropy psi / psi_h"),
        "mcs": _d("Monte Carlo steps", "peptide: steps before the snapshot"),
        "psi_h": _d("kT", "peptide: hydrophobic bond strength"),
        "fibre_modulus": _d("simulation units", "peptide: E_f (k = E_f l0)"),
        "lateral_ratio": _d("-", "peptide, contact mapping: hydrophobic-contact spring / hydrogen bond"),
        "kernel": _d("-", 'peptide: Monte Carlo kernel, "rejection-free" | "metropolis" (docs/peptide_model.md)'),
        "rigid": _d("-", "keep only the rigid part: drop every node that moves in a non-trivial floppy mode"),
        "dimension": _d("-", "2 | 3: how a data file is read (checked against the generators' own)", "from the data"),
        "nz": _d("-", "fcc: cubic cells along z"),
        "mapping": _d("-", 'peptide: "contact" (every contact a spring) | "fibre" (bundles as beams)'),
        "crosslink": _d("-", 'fibre mapping: "hinged" | "welded" | "elastic"'),
        "crosslink_bending": _d(
            "energy", "fibre mapping, crosslink = elastic (required there): c_x of (c_x / 2) dphi^2", "none"
        ),
        "bundle": _d("-", 'fibre mapping: bending of n layers n^3 E_f / 12 ("coupled") or n E_f / 12 ("decoupled")'),
        "dangling": _d("-", 'fibre mapping: "keep" | "trim" the ends beyond the outer crosslinks'),
        "brace_scale": _d("-", "fibre mapping, welded / elastic crosslinks: multiplier of the braces' k"),
    },
    "physics": {
        "drag": _d("force x time/length", "zeta = 6 pi a nu"),
        "bending_scale": _d("-", "multiplies every bending constant (0: kappa = 0; 1: the network's own)"),
        "hydrodynamics": _d("-", '"none" (free-draining zeta I) | "rpy" (Rotne-Prager-Yamakawa; needs drive.balance)'),
        "bead_radius": _d("length", "RPY bead radius a (eta = zeta / (6 pi a))"),
        "solvent_viscosity": _d("modulus x time", "eta_s, affine-solvent only: adds i w eta_s to G* (0: off)"),
    },
    "drive": {
        "f0": _d("force", "force on each boundary node (boundary protocol)"),
        "balance": _d("-", "bottom nodes get -f0 n_top / n_bottom (no net force)"),
        "protocol": _d(
            "-",
            '"boundary" (the paper\'s drive of the top and bottom rows) | "affine-solvent" (a fully '
            "periodic network in an affinely flowing solvent, docs/bulk.md; the boundary keys are refused)",
        ),
    },
    "frequencies": {
        "omega": _d("1/time", "explicit list, in the order given (instead of min, max, n)", "the log sweep"),
        "min": _d("1/time", "lowest frequency of the log sweep"),
        "max": _d("1/time", "highest frequency of the log sweep"),
        "n": _d("-", "number of log-spaced frequencies"),
    },
    "solver": {
        "name": _d("-", '"auto" (the cheapest route that meets rtol) | "modal" | "direct" | "krylov" | "pencil" | ...'),
        "floppy_tol": _d("-", "floppy if |lambda| <= floppy_tol lambda_max", "from the spectrum"),
        "rtol": _d("-", "requested relative accuracy of G' and G'', 0 < rtol < 1"),
        "slowest_modes": _d(
            "-", "0: modes by the dense decomposition; K > 0: the K slowest by shift-invert Krylov, the rest by KPM"
        ),
        "accept_inaccurate": _d(
            "-",
            "keep a result whose error estimate is above rtol, marked in its CSV header and results.h5 (else refused)",
        ),
    },
    "outputs": {
        "spectra": _d("-", "write spectra.csv"),
        "modes": _d("-", "write modes.csv (needs eigenvectors)"),
        "results": _d("-", "write results.h5 (everything and its provenance)"),
        "figures": _d("-", 'figures: "moduli", "nonaffinity", "relaxation", "ipr", "network"'),
        "network_omega": _d("1/time", "frequency of the network picture", "the lowest frequency"),
        "per_node": _d("-", "also the paper's literal per-node moduli"),
        "relaxation_bins": _d("-", "bins of the relaxation-time distribution"),
    },
    "units": {
        "experimental": _d("-", "also write omega in rad/s and moduli in Pa"),
        "young_modulus": _d("Pa", "E_f"),
        "bead_radius": _d("m", "a"),
        "viscosity": _d("Pa s", "nu"),
    },
    "ensemble": {
        "seeds": _d("-", "a count n (seeds 1..n) or an explicit list", "[network.seed]"),
        "xi": _d("-", "grid of peptide anisotropies (each x each mcs x seeds)", "[network.xi]"),
        "mcs": _d("Monte Carlo steps", "grid of peptide snapshot times", "[network.mcs]"),
        "kappa0": _d("-", "also the relaxation-time distribution with bending off"),
        "tau_min": _d("time", "lowest edge of the common log bins of the relaxation-time histograms"),
        "tau_max": _d("time", "highest edge of the common log bins"),
        "bins": _d("-", "number of common bins"),
    },
    "prestrain": {  # a quasi-static shear sweep instead of one response (docs/prestrain.md)
        "strains": _d(
            "-",
            "the sweep's strains: non-negative, strictly increasing (0 prepended); needs drive.protocol = "
            '"affine-solvent"; run and ensemble read it',
            "[] (no sweep)",
        ),
        "prestresses": _d("modulus", "the strip under prestress: refused (not run by scenes yet)", "[]"),
        "minimiser": _d("-", '"newton" | "lammps"'),
        "gtol": _d("k l0", "converged when max |grad| <= gtol k l0"),
        "max_iter": _d("-", "minimiser iterations per state"),
        "predictor": _d("-", '"tangent" | "affine": the start of each state'),
        "perturbation": _d("l0", "rms random displacement of each start, in median rest lengths"),
        "seed": _d("-", "seed of the random starts"),
        "jump_rtol": _d("-", "the jump rule's tolerance"),
        "min_step": _d("-", "smallest strain step of the jump refinement"),
        "spectra": _d("-", "the response about each state at [frequencies] (run only)"),
    },
}


def register(table: str, docs: dict[str, KeyDoc]) -> None:
    """Add (or replace) the rows of ``table``: for a table whose spec is a field of
    :class:`~.scene_specs.Scene` (its keys must be that spec's fields: :func:`stale`)."""
    DOCS.setdefault(table, {}).update(docs)


@dataclass(frozen=True)
class Key:
    """One row: ``table.name``, its type, default (TOML or words), units and meaning."""

    table: str
    name: str
    type: str
    default: str
    units: str
    meaning: str

    @property
    def path(self) -> str:
        return f"{self.table}.{self.name}"


def tables(scene_cls: type = Scene) -> dict[str, type]:
    """The scene's tables, in file order: name -> spec dataclass (the fields of :class:`Scene`
    made by a default factory; ``scene_cls`` another such class, for tests)."""
    out: dict[str, type] = {}
    for f in fields(scene_cls):
        if f.default_factory is not MISSING:  # the tables; source, text, base_dir are plain values
            out[f.name] = cast(type, f.default_factory)  # each table's factory is its spec class
    return out


def _type_name(hint) -> str:
    args = typing.get_args(hint)
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        named = [_type_name(a) for a in args if a is not type(None)]
        return " | ".join(named) + " (optional)"
    if typing.get_origin(hint) is tuple:
        return f"list of {_type_name(args[0])}"
    return {bool: "bool", int: "int", float: "float", str: "str"}.get(hint, str(hint))


def toml_value(v) -> str:
    """A default as TOML: true / false, numbers by repr, strings quoted, lists bracketed."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _doc_of(table: str, f) -> KeyDoc | None:
    m = f.metadata
    if "meaning" in m:
        return KeyDoc(m.get("units", "-"), m["meaning"], m.get("default"))
    return DOCS.get(table, {}).get(f.name)


def keys(scene_cls: type = Scene) -> list[Key]:
    """Every key of every table, in the order of the specs' fields.

    Raises
    ------
    KeyError : a field without a row (:func:`missing` lists them all).
    """
    out = []
    for table, cls in tables(scene_cls).items():
        hints = get_type_hints(cls)
        for f in fields(cls):
            doc = _doc_of(table, f)
            if doc is None:
                raise KeyError(f"{table}.{f.name}: no row in nonaffine.pipeline.scene_keys.DOCS")
            factory = f.default_factory
            default = f.default if f.default is not MISSING else (factory() if callable(factory) else None)
            shown = doc.default if doc.default is not None else toml_value(default)
            out.append(Key(table, f.name, _type_name(hints[f.name]), shown, doc.units, doc.meaning))
    return out


def missing(scene_cls: type = Scene) -> list[str]:
    """``table.key`` of every spec field without a row."""
    specs = tables(scene_cls).items()
    return [f"{table}.{f.name}" for table, cls in specs for f in fields(cls) if _doc_of(table, f) is None]


def stale(scene_cls: type = Scene) -> list[str]:
    """``table.key`` of every row without a spec field (a renamed or removed key)."""
    known = {table: {f.name for f in fields(cls)} for table, cls in tables(scene_cls).items()}
    return [f"{t}.{k}" for t, rows in DOCS.items() for k in rows if k not in known.get(t, set())]


def keys_text() -> str:
    """``nonaffine scene keys``: one block per table, one line per key."""
    rows = keys()
    w_key = max(len(k.path) for k in rows)
    w_type = max(len(k.type) for k in rows)
    lines = [
        "every scene key: TABLE.KEY  TYPE  [DEFAULT]  (UNITS)  MEANING; every table and key is optional",
    ]
    table = None
    for k in rows:
        if k.table != table:
            table = k.table
            lines += ["", f"[{table}]"]
        units = f" ({k.units})" if k.units != "-" else ""
        lines.append(f"  {k.path:<{w_key}}  {k.type:<{w_type}}  [{k.default}]{units}  {k.meaning}")
    return "\n".join(lines) + "\n"


def markdown() -> str:
    """docs/scene.md: the keys of every table as Markdown tables."""
    out = [
        "# Scene keys",
        "",
        "<!-- generated by `python docs/gen_scene.py` from nonaffine.pipeline.scene_keys: do not edit -->",
        "",
        "A scene is a TOML file of the tables below; every table and every key is optional and takes",
        "the default shown. Unknown or ill-typed keys are errors naming the key; so are numbers that",
        "are not finite or out of range, and sizes whose memory exceeds the machine's.",
        "`nonaffine scene keys` prints the same table, `nonaffine scene show` the embedded default",
        "scene (that of `nonaffine run` without a file), as TOML that runs:",
        "",
        "```sh",
        "nonaffine scene keys",
        "nonaffine scene show   # saved to a file F: nonaffine run F -o DIR gives the numbers of nonaffine run -o DIR",
        "```",
    ]
    table = None
    for k in keys():
        if k.table != table:
            table = k.table
            out += [
                "",
                f"## [{table}]",
                "",
                "| key | type | default | units | meaning |",
                "| --- | --- | --- | --- | --- |",
            ]
        cells = (k.name, k.type, k.default, k.units, k.meaning)
        out.append("| " + " | ".join(f"`{c}`" if i == 0 else c.replace("|", "\\|") for i, c in enumerate(cells)) + " |")
    return "\n".join(out) + "\n"
