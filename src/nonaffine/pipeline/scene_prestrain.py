"""The ``[prestrain]`` table of a scene, checked (the schema is in :mod:`.scene`'s docstring).

A scene with ``[prestrain]`` runs the quasi-static shear sweep of ``nonaffine prestrain``
(docs/prestrain.md) through ``nonaffine run`` and, per member, through ``nonaffine ensemble``.
"""

from __future__ import annotations

from ..errors import InputError, SceneError
from .scene_specs import Scene


def validate_prestrain(scene: Scene, data: dict) -> Scene:
    """``scene`` when its ``[prestrain]`` table (``data``: the parsed TOML) means one sweep;
    SceneError naming the key otherwise."""
    if "prestrain" not in data:
        return scene
    from ..physics.prestrain import PREDICTORS, strain_list
    from .prestrain import MINIMISERS

    p, ps = scene.source, scene.prestrain
    if ps.prestresses:
        raise SceneError(
            p,
            "prestrain.prestresses",
            "the strip under prestress (the boundary protocol) is not run by scenes yet; "
            "use nonaffine prestrain --protocol boundary --prestress LIST",
        )
    if not ps.strains:
        raise SceneError(p, "prestrain.strains", "is required: the strains of the states, e.g. [0.01, 0.1]")
    try:
        strain_list(ps.strains)
    except InputError as exc:
        raise SceneError(p, "prestrain.strains", str(exc)) from None
    if scene.drive.protocol != "affine-solvent":
        raise SceneError(
            p,
            "drive.protocol",
            "a [prestrain] strain list shears a fully periodic cell: set drive.protocol = 'affine-solvent'",
        )
    if ps.minimiser not in MINIMISERS:
        raise SceneError(p, "prestrain.minimiser", f"must be one of {', '.join(map(repr, MINIMISERS))}")
    if ps.predictor not in PREDICTORS:
        raise SceneError(p, "prestrain.predictor", f"must be one of {', '.join(map(repr, PREDICTORS))}")
    for key in ("gtol", "jump_rtol", "min_step"):
        if not getattr(ps, key) > 0:
            raise SceneError(p, f"prestrain.{key}", f"must be > 0, got {getattr(ps, key):g}")
    if ps.perturbation < 0:
        raise SceneError(p, "prestrain.perturbation", f"must be >= 0, got {ps.perturbation:g}")
    if ps.max_iter < 1:
        raise SceneError(p, "prestrain.max_iter", f"must be at least 1, got {ps.max_iter}")
    if ps.seed < 0:
        raise SceneError(p, "prestrain.seed", f"must be >= 0, got {ps.seed}")
    if scene.physics.bending_scale != 1:
        raise SceneError(
            p,
            "physics.bending_scale",
            "the prestrain sweep takes the network's own bending constants: set network.kappa instead",
        )
    return scene
