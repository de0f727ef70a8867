"""Scenes: a TOML file -> validated frozen dataclasses (:mod:`nonaffine.pipeline.scene_specs`).

What a scene asks for, resolved once into plain values (the network recipe, the analysis
request, the output plan), is :func:`nonaffine.pipeline.resolve.resolve`'s.

Every table and key is optional. Unknown or ill-typed keys are errors naming the key; so are
numbers that are not finite or out of range, and sizes whose memory (a lower estimate,
:mod:`nonaffine.util.limits`) exceeds the machine's. The keys themselves (type, default, units,
meaning) are ONE table, :mod:`nonaffine.pipeline.scene_keys`, derived from the specs' fields:
``nonaffine scene keys`` prints it and docs/scene.md is generated from it.
"""

from __future__ import annotations

import tomllib
from dataclasses import fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np

from ..errors import SceneError
from ..model.generators.peptide_lattice import KERNELS
from ..util.limits import (
    bins_bytes,
    frequencies_bytes,
    lattice_bytes,
    memory_problem,
    seeds_bytes,
    slow_modes_bytes,
)
from .scene_prestrain import validate_prestrain
from .scene_specs import (  # noqa: F401  (re-exported: ``from nonaffine.pipeline.scene import Scene, ...``)
    FIGURES,
    DriveSpec,
    EnsembleSpec,
    FrequencySpec,
    NetworkSpec,
    OutputSpec,
    PhysicsSpec,
    PrestrainSpec,
    Scene,
    SolverSpec,
    UnitSpec,
)

_TABLES = {f.name: f for f in fields(Scene) if f.name not in ("source", "text", "base_dir")}


def _check_type(path, key, value, hint):
    name = f"{key}"
    origin = getattr(hint, "__origin__", None)
    hint = float if hint == (float | None) else hint  # optional numbers: absent is None
    if hint is bool:
        if not isinstance(value, bool):
            raise SceneError(path, name, f"must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(path, name, f"must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(path, name, f"must be a number, got {value!r}")
        if not np.isfinite(value):
            raise SceneError(path, name, f"must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise SceneError(path, name, f"must be a string, got {value!r}")
        return value
    if origin is tuple:
        item = hint.__args__[0]
        if not isinstance(value, list):
            raise SceneError(path, name, f"must be a list, got {value!r}")
        return tuple(_check_type(path, f"{key}[{i}]", v, item) for i, v in enumerate(value))
    raise TypeError(hint)  # pragma: no cover - schema bug


def _build(path, table: str, cls, data) -> object:
    if not isinstance(data, dict):
        raise SceneError(path, table, "must be a table")
    hints = get_type_hints(cls)
    known = {f.name for f in fields(cls)}
    kwargs = {}
    if cls is EnsembleSpec and isinstance(data.get("seeds"), int) and not isinstance(data["seeds"], bool):
        if data["seeds"] < 1:
            raise SceneError(path, "ensemble.seeds", f"must be at least 1, got {data['seeds']}")
        _memory(path, "ensemble.seeds", seeds_bytes(data["seeds"], 1, 1), f"{data['seeds']} seeds")
        data = {**data, "seeds": list(range(1, data["seeds"] + 1))}
    for key, value in data.items():
        if key not in known:
            raise SceneError(path, f"{table}.{key}", f"unknown key (known: {', '.join(sorted(known))})")
        kwargs[key] = _check_type(path, f"{table}.{key}", value, hints[key])
    return cls(**kwargs)


def _memory(path, key: str, nbytes: float, what: str) -> None:
    problem = memory_problem(nbytes, what)
    if problem:
        raise SceneError(path, key, problem)


def _ranges(p, checks) -> None:
    """``checks``: (key, value, low, high, low_open, high_open); None for an open end at infinity.
    Floats are finite already (_check_type)."""
    for key, v, lo, hi, lo_open, hi_open in checks:
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise SceneError(p, key, f"must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise SceneError(p, key, f"must be {'<' if hi_open else '<='} {hi:g}, got {v:g}")


def _validate(scene: Scene) -> Scene:
    p = scene.source
    n, ph, fr, so, out = scene.network, scene.physics, scene.frequencies, scene.solver, scene.outputs
    if n.source not in ("triangular", "peptide", "fcc", "file"):
        raise SceneError(p, "network.source", f"must be 'triangular', 'peptide', 'fcc' or 'file', got {n.source!r}")
    if n.dimension not in (0, 2, 3):
        raise SceneError(p, "network.dimension", f"must be 2 or 3, got {n.dimension}")
    own = {"triangular": 2, "peptide": 2, "fcc": 3}.get(n.source)
    if n.dimension and own and n.dimension != own:
        raise SceneError(p, "network.dimension", f"source = '{n.source}' generates {own}D networks, got {n.dimension}")
    if n.source == "fcc" and n.nz < 2:
        raise SceneError(p, "network.nz", f"must be >= 2, got {n.nz}")
    if ph.hydrodynamics not in ("none", "rpy"):
        raise SceneError(p, "physics.hydrodynamics", f"must be 'none' or 'rpy', got {ph.hydrodynamics!r}")
    if ph.hydrodynamics == "rpy" and not scene.drive.balance:
        raise SceneError(
            p, "physics.hydrodynamics", "'rpy' needs a balanced drive (zero net force): set [drive] balance = true"
        )
    if ph.hydrodynamics == "rpy" and so.name not in ("auto", "pencil"):
        raise SceneError(
            p,
            "solver.name",
            f"route {so.name!r} supports only scalar friction; with "
            "hydrodynamics = 'rpy' use 'auto' or 'pencil' (the dense pencil route)",
        )
    if n.kernel not in KERNELS:
        raise SceneError(p, "network.kernel", f"must be one of {', '.join(map(repr, KERNELS))}, got {n.kernel!r}")
    if n.source == "file" and not n.path:
        raise SceneError(p, "network.path", "is required when network.source = 'file'")
    if n.source == "file" and not scene.resolve(n.path).is_file():
        raise SceneError(p, "network.path", f"no such data file: {scene.resolve(n.path)}")
    if n.coeffs and not scene.resolve(n.coeffs).is_file():
        raise SceneError(p, "network.coeffs", f"no such potentials file: {scene.resolve(n.coeffs)}")
    if bool(n.top) != bool(n.bottom):
        raise SceneError(
            p, "network.top" if not n.top else "network.bottom", "name both the top and the bottom boundary, or neither"
        )
    for key, ids in (("network.top", n.top), ("network.bottom", n.bottom)):
        if any(i < 1 for i in ids):
            raise SceneError(p, key, f"atom IDs are positive, got {min(ids)}")
    _ranges(
        p,
        [  # (key, value, low, high, low_open, high_open)
            ("network.nx", n.nx, 3, None, False, True),
            ("network.ny", n.ny, 2, None, False, True),
            ("network.p", n.p, 0.0, 1.0, True, False),
            ("network.mu", n.mu, 0.0, None, True, True),
            ("network.kappa", n.kappa, 0.0, None, False, True),  # kappa = 0: central forces, legitimate
            ("network.seed", n.seed, 0, 2**63 - 1, False, False),
            ("network.size", n.size, 3, 4096, False, False),
            ("network.coverage", n.coverage, 0.0, 1.0, True, False),
            ("network.xi", n.xi, 0.0, None, True, True),
            ("network.mcs", n.mcs, 0, None, False, True),
            ("network.psi_h", n.psi_h, 0.0, None, True, True),
            ("network.fibre_modulus", n.fibre_modulus, 0.0, None, True, True),
            ("network.lateral_ratio", n.lateral_ratio, 0.0, None, False, True),
            ("physics.drag", ph.drag, 0.0, None, True, True),
            ("drive.f0", scene.drive.f0, 0.0, None, True, True),
            ("physics.bending_scale", ph.bending_scale, 0.0, None, False, True),
            ("physics.bead_radius", ph.bead_radius, 0.0, None, True, True),
            ("solver.rtol", so.rtol, 0.0, 1.0, True, True),
            *(
                [("solver.floppy_tol", so.floppy_tol, 0.0, 1.0, False, True)]  # None: from the spectrum
                if so.floppy_tol is not None
                else []
            ),
            ("units.young_modulus", scene.units.young_modulus, 0.0, None, True, True),
            ("units.bead_radius", scene.units.bead_radius, 0.0, None, True, True),
            ("units.viscosity", scene.units.viscosity, 0.0, None, True, True),
        ],
    )
    for key, v in (("network.boundary_tol", n.boundary_tol), ("outputs.network_omega", out.network_omega)):
        if v < 0 and v != -1.0:  # -1: the default rule
            raise SceneError(p, key, f"must be positive (or left out for the default), got {v:g}")
    if n.source == "triangular":
        _memory(p, "network.nx", lattice_bytes(n.nx * n.ny), f"a {n.nx} x {n.ny} lattice")
    if n.source == "fcc":  # N = 2 nx ny nz nodes, 3 x 3 blocks (9/4 of a 2D node's)
        _memory(
            p, "network.nx", lattice_bytes(2.0 * n.nx * n.ny * n.nz * 9 / 4), f"an fcc slab of {n.nx} x {n.ny} x {n.nz}"
        )
    if n.source == "peptide":
        _memory(
            p,
            "network.size",
            lattice_bytes(n.size * n.size * n.coverage),
            f"a gel of {n.size} x {n.size} sites at coverage {n.coverage:g}",
        )
    if fr.omega:
        bad = [w for w in fr.omega if not (np.isfinite(w) and w > 0)]
        if bad:
            raise SceneError(p, "frequencies.omega", f"frequencies must be positive, got {bad[0]}")
    else:
        if not (0 < fr.min < fr.max and np.isfinite(fr.max)):
            raise SceneError(p, "frequencies.min", f"need 0 < min < max, got min={fr.min}, max={fr.max}")
        if fr.n < 1:
            raise SceneError(p, "frequencies.n", f"must be at least 1, got {fr.n}")
        _memory(p, "frequencies.n", frequencies_bytes(fr.n), f"{fr.n} frequencies")
    from ..solvers import SOLVERS

    if so.name not in SOLVERS:
        raise SceneError(p, "solver.name", f"must be one of {', '.join(SOLVERS)}, got {so.name!r}")
    for fig in out.figures:
        if fig not in FIGURES:
            raise SceneError(p, "outputs.figures", f"unknown figure {fig!r} (known: {', '.join(FIGURES)})")
    if so.slowest_modes < 0:
        raise SceneError(p, "solver.slowest_modes", f"must be >= 0, got {so.slowest_modes}")
    _memory(p, "solver.slowest_modes", slow_modes_bytes(so.slowest_modes), f"{so.slowest_modes} mode vectors")
    if out.relaxation_bins < 1:
        raise SceneError(p, "outputs.relaxation_bins", "must be at least 1")
    _memory(p, "outputs.relaxation_bins", bins_bytes(out.relaxation_bins), f"{out.relaxation_bins} bins")
    e = scene.ensemble
    if len(set(e.seeds)) != len(e.seeds):
        raise SceneError(p, "ensemble.seeds", "seeds must be distinct")
    if any(not 0 <= s < 2**63 for s in e.seeds):
        raise SceneError(p, "ensemble.seeds", f"seeds must be >= 0, got {min(e.seeds)}")
    if (e.xi or e.mcs) and n.source != "peptide":
        raise SceneError(
            p, "ensemble.xi" if e.xi else "ensemble.mcs", "grids of xi and mcs need network.source = 'peptide'"
        )
    if any(not x > 0 for x in e.xi):
        raise SceneError(p, "ensemble.xi", "must be positive")
    if any(t < 0 for t in e.mcs):
        raise SceneError(p, "ensemble.mcs", "must be >= 0")
    if not (0 < e.tau_min < e.tau_max and np.isfinite(e.tau_max)):
        raise SceneError(p, "ensemble.tau_min", f"need 0 < tau_min < tau_max, got {e.tau_min}, {e.tau_max}")
    if e.bins < 1:
        raise SceneError(p, "ensemble.bins", "must be at least 1")
    _memory(p, "ensemble.bins", bins_bytes(e.bins), f"{e.bins} bins")
    return scene


MAPPINGS = ("contact", "fibre")  # generators.peptide.MAPPINGS (that import needs numba)
FIBRE_KEYS = ("crosslink", "crosslink_bending", "bundle", "dangling", "brace_scale")  # fibre mapping only
CONTACT_KEYS = ("lateral_ratio",)  # contact mapping only
FIBRE_CHOICES = {
    "crosslink": ("hinged", "welded", "elastic"),
    "bundle": ("coupled", "decoupled"),
    "dangling": ("keep", "trim"),
}  # generators.peptide_fibre.CROSSLINKS, BUNDLE_LAWS, DANGLING


def _validate_mapping(scene: Scene, given: frozenset) -> Scene:
    """The peptide mapping keys: known values, and no key that means nothing for the chosen
    mapping (``given``: the keys the scene's [network] table names)."""
    p, n = scene.source, scene.network
    if n.mapping not in MAPPINGS:
        raise SceneError(p, "network.mapping", f"must be 'contact' or 'fibre', got {n.mapping!r}")
    if n.source != "peptide":
        for key in ("mapping", *FIBRE_KEYS):
            if key in given:
                raise SceneError(p, f"network.{key}", f"applies to source = 'peptide' only, not {n.source!r}")
        return scene
    for key, choices in FIBRE_CHOICES.items():
        if getattr(n, key) not in choices:
            raise SceneError(
                p, f"network.{key}", f"must be one of {', '.join(map(repr, choices))}, got {getattr(n, key)!r}"
            )
    if n.mapping == "contact":
        for key in FIBRE_KEYS:
            if key in given:
                raise SceneError(
                    p,
                    f"network.{key}",
                    "means nothing for mapping = 'contact' (a fibre mapping key: set mapping = 'fibre')",
                )
        return scene
    for key in CONTACT_KEYS:
        if key in given:
            raise SceneError(
                p,
                f"network.{key}",
                "means nothing for mapping = 'fibre' (a contact "
                "mapping key: bundle stiffness follows from fibre_modulus and bundle)",
            )
    if n.prune:
        raise SceneError(
            p,
            "network.prune",
            "means nothing for mapping = 'fibre' (the fibre mapping keeps one connected spanning part already)",
        )
    if n.crosslink == "elastic":
        if n.crosslink_bending is None:
            raise SceneError(
                p,
                "network.crosslink_bending",
                "is required for crosslink = 'elastic' (c_x, energy of an arm-angle change (c_x / 2) dphi^2)",
            )
        _ranges(p, [("network.crosslink_bending", n.crosslink_bending, 0.0, None, False, True)])
    elif n.crosslink_bending is not None:
        raise SceneError(
            p,
            "network.crosslink_bending",
            f"means nothing for crosslink = {n.crosslink!r} (only an 'elastic' crosslink has a bending stiffness)",
        )
    _ranges(p, [("network.brace_scale", n.brace_scale, 0.0, None, True, False)])
    if n.crosslink == "hinged" and "brace_scale" in given:
        raise SceneError(p, "network.brace_scale", "means nothing for crosslink = 'hinged' (no braces)")
    return scene


def _frequency_keys(source, table) -> None:
    """``[frequencies]``: a list ``omega`` (not empty) or the sweep ``min``, ``max``, ``n``; not
    both (``n`` beside ``omega`` was ignored), and ``omega = []`` is not the default sweep."""
    if not isinstance(table, dict) or "omega" not in table:
        return
    if table["omega"] == []:
        raise SceneError(source, "frequencies.omega", "is empty: list at least one frequency, or leave omega out")
    sweep = [k for k in ("min", "max", "n") if k in table]
    if sweep:
        raise SceneError(
            source,
            "frequencies.omega",
            f"together with {', '.join(f'frequencies.{k}' for k in sweep)}: give the list omega or the "
            "sweep min, max, n, not both",
        )


def parse_scene(text: str, source: str = "<string>", base_dir: str = ".") -> Scene:
    """Parse and validate a scene from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, None, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise SceneError(source, None, "not a scene: arrays or tables nested too deeply") from None
    kwargs: dict[str, Any] = {}  # table name -> that table's spec (NetworkSpec, PhysicsSpec, ...)
    for table, value in data.items():
        if table not in _TABLES:
            raise SceneError(source, table, f"unknown table (known: {', '.join(_TABLES)})")
        cls = _TABLES[table].default_factory
        kwargs[table] = _build(source, table, cls, value)
    _frequency_keys(source, data.get("frequencies"))
    scene = _protocol(Scene(**kwargs, source=source, text=text, base_dir=base_dir), data)
    scene = _validate_mapping(_validate(scene), frozenset(data.get("network", {})))
    return validate_prestrain(scene, data)


#: Keys of the boundary drive: refused under the affine-solvent protocol when a scene names them.
BOUNDARY_KEYS = (
    ("drive", "f0"),
    ("drive", "balance"),
    ("network", "top"),
    ("network", "bottom"),
    ("network", "boundary_tol"),
    ("network", "intact_boundary"),
    ("outputs", "per_node"),
)
#: Network sources that can be made fully periodic (the affine-solvent protocol's networks).
PERIODIC_SOURCES = ("triangular", "file")


def _protocol(scene: Scene, data: dict) -> Scene:
    """``[drive] protocol`` and ``[physics] solvent_viscosity`` against the keys the scene names
    (``data``, the parsed TOML): under "affine-solvent" every boundary-drive key is refused, the
    network figure too (its arrows subtract the boundary drive's affine field), and the default
    figure list drops it; a solvent viscosity is refused under "boundary"."""
    from ..physics.problem import PROTOCOLS

    p, dr, ph = scene.source, scene.drive, scene.physics
    if dr.protocol not in PROTOCOLS:
        raise SceneError(p, "drive.protocol", f"must be {' or '.join(repr(x) for x in PROTOCOLS)}, got {dr.protocol!r}")
    if ph.solvent_viscosity < 0:
        raise SceneError(p, "physics.solvent_viscosity", f"must be >= 0, got {ph.solvent_viscosity:g}")
    if dr.protocol == "boundary":
        if ph.solvent_viscosity != 0:
            raise SceneError(
                p,
                "physics.solvent_viscosity",
                "is only defined under drive.protocol = 'affine-solvent' (the boundary drive's solvent is at rest)",
            )
        return scene
    why = "belongs to the boundary drive and means nothing under drive.protocol = 'affine-solvent'"
    for table, key in BOUNDARY_KEYS:
        if key in data.get(table, {}):
            raise SceneError(p, f"{table}.{key}", why)
    if scene.network.source not in PERIODIC_SOURCES:
        raise SceneError(
            p,
            "network.source",
            f"drive.protocol = 'affine-solvent' needs a fully periodic "
            f"network: source {' or '.join(repr(x) for x in PERIODIC_SOURCES)} (a "
            f"periodic '{scene.network.source}' is not available in scenes yet)",
        )
    if scene.network.rigid:
        raise SceneError(
            p,
            "network.rigid",
            "the rigid-part cut keeps what spans the top and bottom "
            "boundaries; it is not available under drive.protocol = 'affine-solvent' yet",
        )
    if ph.hydrodynamics != "none":
        raise SceneError(
            p,
            "physics.hydrodynamics",
            "drive.protocol = 'affine-solvent' supports only "
            "'none' (free-draining friction): RPY is not implemented for it",
        )
    if scene.solver.name == "pencil":
        raise SceneError(
            p,
            "solver.name",
            "'pencil' is the route of non-scalar friction; "
            "drive.protocol = 'affine-solvent' takes auto, modal, direct or krylov",
        )
    out = scene.outputs
    if "figures" in data.get("outputs", {}):
        if "network" in out.figures:
            raise SceneError(
                p,
                "outputs.figures",
                "the 'network' figure draws the boundary drive's "
                "non-affine field; it is not available under drive.protocol = 'affine-solvent'",
            )
    else:
        out = replace(out, figures=tuple(f for f in out.figures if f != "network"))
    return replace(scene, outputs=out, network=replace(scene.network, intact_boundary=False))


def load_scene(path=None) -> Scene:
    """Load a scene file, or the embedded default scene when ``path`` is None."""
    if path is None:
        text = resources.files("nonaffine").joinpath("data/default_scene.toml").read_text()
        return parse_scene(text, source="<embedded default scene>")
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SceneError(path, None, f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(
            path, None, f"not UTF-8 text (TOML files are UTF-8): byte {exc.start} is {exc.object[exc.start]:#04x}"
        ) from None
    return parse_scene(text, source=str(path), base_dir=str(path.parent))
