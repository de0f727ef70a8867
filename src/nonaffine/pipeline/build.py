"""A network from its recipe (:class:`~nonaffine.pipeline.plan.NetworkRecipe`): the generator or
the data file, the named boundary, and with ``rigid`` the rigid part."""

from __future__ import annotations

from typing import Any

from ..errors import InputError, NetworkError, SceneError
from ..model.generators import diluted_triangular
from ..model.network import Network
from .plan import NetworkRecipe


def make_network(recipe: NetworkRecipe):
    """(network, RigidityReport or None): the recipe's network (its source, named boundary and,
    with ``rigid``, its rigid part) and what ``rigid`` removed."""
    net = source_network(recipe)
    if recipe.top:
        try:
            net = net.with_boundary_ids(recipe.top, recipe.bottom)
        except NetworkError as exc:
            raise SceneError(recipe.origin, "network.top/bottom", str(exc)) from None
    _refuse_unloadable(recipe, net, "kept no bond")
    report = None
    if recipe.rigid:
        from ..physics.rigidity import rigid_part

        net, report = rigid_part(net, floppy_tol=recipe.floppy_tol)
        _refuse_unloadable(recipe, net, "has no rigid part (rigid = true removed every bond)")
    return net, report


def _refuse_unloadable(recipe: NetworkRecipe, net: Network, what: str) -> None:
    """A generated lattice without bonds, or with no path of bonds from the bottom to the top
    boundary, has no modulus to compute (G' = 0, an infinite error estimate): SceneError
    naming network.p (a network of other sources: 'network')."""
    from ..model.network import connects_boundaries

    p = dict(recipe.generator).get("p") if recipe.source in ("triangular", "fcc") else None
    key = "network.p" if p is not None else "network"
    at = f" at p = {p:g}" if p is not None else ""
    if net.n_bonds == 0:
        raise SceneError(recipe.origin, key, f"the {recipe.source} network {what}{at}")
    if p is not None and not connects_boundaries(net):
        raise SceneError(
            recipe.origin,
            key,
            f"no path of bonds joins the bottom and top boundaries of the {recipe.source} network{at} "
            "(below percolation: no rigid part to shear); raise p",
        )


def source_network(recipe: NetworkRecipe) -> Network:
    """The network of the recipe's source, before the named boundary and the rigid part."""
    # the generator's parameters, of the types the scene checked (NetworkRecipe's docstring names them)
    g: dict[str, Any] = dict(recipe.generator)
    tol, periodic = recipe.boundary_tol, recipe.periodic
    if recipe.source == "triangular":
        try:
            net = diluted_triangular(
                g["nx"],
                g["ny"],
                g["p"],
                mu=g["mu"],
                kappa=g["kappa"],
                seed=g["seed"],
                cut_fibres=g["cut_fibres"],
                prune=recipe.prune,
                intact_boundary=g["intact_boundary"],
                **({"periodic": True} if periodic else {}),
            )
        except InputError as exc:
            if not periodic:
                raise
            raise SceneError(recipe.origin, "network.ny", str(exc)) from None
        if periodic:
            return net
        return net.with_boundary(tol=tol) if tol is not None else net
    if recipe.source == "fcc":
        from ..model.generators.fcc import diluted_fcc

        net = diluted_fcc(
            g["nx"],
            g["ny"],
            g["nz"],
            g["p"],
            mu=g["mu"],
            kappa=g["kappa"],
            seed=g["seed"],
            prune=recipe.prune,
            intact_boundary=g["intact_boundary"],
        )
        return net.with_boundary(tol=tol) if tol is not None else net
    if recipe.source == "peptide":
        from ..model.generators.peptide import map_snapshot, run_peptide_mc

        snap = run_peptide_mc(
            g["size"], g["coverage"], g["xi"], [g["mcs"]], g["seed"], psi_h=g["psi_h"], kernel=g["kernel"]
        )[-1]
        mapping: dict[str, Any] = dict(recipe.mapping)  # map_snapshot's keyword arguments, scene-checked
        net = map_snapshot(snap, **mapping)  # contact or fibre (scene [network] mapping)
        return net.largest_component() if recipe.prune else net
    from ..interop.io.lammps_data import read_coefficients, read_lammps_data

    coeffs = read_coefficients(g["coeffs"]) if g["coeffs"] is not None else None
    net = read_lammps_data(g["path"], coeffs=coeffs, boundary_tol=tol, dimension=g["dimension"], periodic=periodic)
    return net.largest_component() if recipe.prune else net
