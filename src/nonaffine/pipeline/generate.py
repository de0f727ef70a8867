"""Generate networks and write them: the model's generators composed with the rigid part and the writer.

:func:`generate_peptide` runs the peptide Monte Carlo (:mod:`nonaffine.model.generators.peptide`),
maps each snapshot to a network, keeps the rigid part if asked
(:mod:`nonaffine.physics.rigidity`) and writes one LAMMPS data file per snapshot
(:mod:`nonaffine.interop.io.lammps_data`).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..interop.io.lammps_data import write_lammps_data
from ..model.generators.peptide import (
    DEFAULT_KERNEL,
    MAPPINGS,
    _check_int,
    map_snapshot,
    run_peptide_mc,
    snapshot_paths,
    snapshot_to_network,
)
from ..physics.rigidity import periodic_rigid_part, rigid_part


def generate_peptide(
    size: int,
    coverage: float,
    xi: float,
    mcs: int,
    snapshots=None,
    seed: int = 0,
    out="peptide.data",
    *,
    psi_h: float = 1.0,
    E_f: float = 1.0,
    prune: bool = False,
    rigid: bool = False,
    progress: bool = False,
    kernel: str = DEFAULT_KERNEL,
    mapping: str = "contact",
    fibre=None,
    periodic: bool = False,
) -> list[Path]:
    """Run the model, map each snapshot to a network, write one LAMMPS data file per snapshot.

    The snapshot times are ``snapshots`` (each at most ``mcs``) together with ``mcs``. Nothing
    is written unless every snapshot has a spanning cluster. ``mapping``, ``E_f``, ``prune`` and
    ``fibre`` (a dict of the fibre mapping's parameters: crosslink, crosslink_bending, bundle,
    dangling, brace_scale) are passed to :func:`map_snapshot`; ``rigid`` then keeps only the rigid part of
    each network (:func:`nonaffine.physics.rigidity.rigid_part`: no floppy mode but the two translations).
    ``periodic``: the gel without the cut across y (:func:`snapshot_to_network`, contact mapping
    only), for the affine-solvent protocol; ``rigid`` then keeps the rigid part that still winds
    around the cell in y (:func:`nonaffine.physics.rigidity.periodic_rigid_part`).

    Returns
    -------
    list of Path, the files written, in time order.
    """
    if mapping not in MAPPINGS:
        raise InputError(f"mapping must be one of {', '.join(MAPPINGS)}, got {mapping!r}")
    fibre = dict(fibre or {})
    unknown = set(fibre) - {"crosslink", "crosslink_bending", "bundle", "dangling", "brace_scale"}
    if unknown:
        raise InputError(f"unknown fibre mapping parameters: {', '.join(sorted(unknown))}")
    mcs = _check_int("mcs", mcs)
    extra = [] if snapshots is None else [_check_int("snapshot time", t) for t in snapshots]
    late = [t for t in extra if t > mcs]
    if late:
        raise InputError(f"snapshot times {late} are after the end of the run (mcs={mcs})")
    times = sorted(set(extra) | {mcs})
    snaps = run_peptide_mc(size, coverage, xi, times, seed, psi_h=psi_h, progress=progress, kernel=kernel)
    if periodic and mapping != "contact":
        raise InputError("periodic applies to the contact mapping only (a periodic fibre mapping is not implemented)")
    nets = (
        [snapshot_to_network(s, E_f=E_f, prune=prune, periodic=True) for s in snaps]
        if periodic
        else [map_snapshot(s, mapping, E_f=E_f, prune=prune, **fibre) for s in snaps]
    )
    if rigid and periodic:
        nets = [periodic_rigid_part(net)[0] for net in nets]
    elif rigid:
        nets = [rigid_part(net)[0] for net in nets]
    paths = snapshot_paths(out, times)
    for net, path in zip(nets, paths):
        write_lammps_data(net, path)
    return paths


__all__ = ["generate_peptide"]
