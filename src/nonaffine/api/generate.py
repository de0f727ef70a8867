"""Network generators (``na.generate``): each returns :class:`Network` values, and writes a file
only when asked (``out=``).

- :func:`triangular`, :func:`fcc`, :func:`mikado3d`: thin wrappers of
  :func:`nonaffine.model.generators.triangular.diluted_triangular`,
  :func:`nonaffine.model.generators.fcc.diluted_fcc` and
  :func:`nonaffine.model.generators.mikado3d.mikado3d`; :func:`connectivity` counts the mean
  connectivity z of a network two ways;
- :func:`peptide`: the peptide self-assembly Monte Carlo and the mapping of its snapshots to
  networks, as ``nonaffine generate peptide`` (:func:`nonaffine.pipeline.generate.generate_peptide`
  composes the same steps and writes the files); :func:`peptide_snapshots` and
  :func:`map_snapshot` are its two halves, for mapping one run several ways.

Lengths in lattice (nearest-neighbour) spacings, moduli in simulation units.
"""

from __future__ import annotations

import functools
import inspect
from pathlib import Path

from ..errors import InputError
from ..model.generators.fcc import diluted_fcc as _diluted_fcc
from ..model.generators.mikado3d import mikado3d as _mikado3d
from ..model.generators.peptide_lattice import DEFAULT_KERNEL, KERNELS, _check_int  # (no numba needed)
from ..model.generators.triangular import diluted_triangular as _diluted_triangular
from ..model.network import Network

#: the fibre mapping's options (:func:`map_snapshot`)
FIBRE_OPTIONS = ("crosslink", "crosslink_bending", "bundle", "dangling", "brace_scale")


def _write(net: Network, out) -> None:
    if out is not None:
        from ..interop.io.lammps_data import write_lammps_data

        write_lammps_data(net, out)


def _with_out(make, name: str, doc: str):
    """The model generator ``make`` as ``na.generate.<name>``: the same parameters (its signature,
    which stays written once, in the model layer) and ``out=`` (also write the network there as a
    LAMMPS data file); ``doc`` is the public docstring."""

    @functools.wraps(make)
    def public(*args, out=None, **kwargs) -> Network:
        net = make(*args, **kwargs)
        _write(net, out)
        return net

    sig = inspect.signature(make)
    out = inspect.Parameter("out", inspect.Parameter.KEYWORD_ONLY, default=None)
    public.__signature__ = sig.replace(parameters=[*sig.parameters.values(), out])  # type: ignore[attr-defined]
    public.__name__ = public.__qualname__ = name
    public.__module__ = __name__
    public.__doc__ = doc
    del public.__wrapped__  # inspect and help() read __signature__ and this docstring, not make's
    return public


triangular = _with_out(
    _diluted_triangular,
    "triangular",
    """A diluted triangular lattice (Broedersz et al. 2011), ``nx`` x ``ny`` nodes.

    Parameters
    ----------
    nx, ny : int
        Nodes per row (x periodic, at least 3) and rows (y free, at least 2; even and at least
        4 when ``periodic``).
    p : float
        Bond probability, 0 < p <= 1.
    mu, kappa : float
        Stretching modulus (k = mu / l0) and bending rigidity (c = kappa / l0, >= 0).
    seed : int
        Seed of the dilution (numpy default_rng), >= 0.
    cut_fibres : bool
        Remove one random bond per straight fibre.
    prune : bool
        Keep the largest connected component.
    intact_boundary : bool
        Never dilute the top and bottom rows.
    periodic : bool
        Periodic in y too (the Lees-Edwards cell of the affine-solvent protocol).
    phantom : bool
        Phantomise first: at every node where three whole fibres cross, one of them (chosen at
        random) is detached and passes through on a new node at the same position (crosslinks
        of 4 bonds, z = 4), then cut and dilute as usual (docs/prestrain.md, "Phantom lattices").
    out : str or Path, optional
        Also write the network there as a LAMMPS data file.

    Returns
    -------
    Network
        Positions (nx ny, 2), spacing 1 (with ``phantom``, the phantom points after them).
    """,
)


def connectivity(net: Network) -> dict:
    """The mean connectivity z of ``net``, counted as it is (after pruning if it was pruned).

    Parameters
    ----------
    net : Network
        Any network.

    Returns
    -------
    dict
        ``z_nodes`` = 2 N_b / N over every node; ``z_crosslinks`` = 2 (N_b - N_2) / (N - N_2),
        the N_2 degree-2 nodes that are the centre of a bending triplet (points inside one fibre,
        phantom points among them) not counted as crosslinks and their two bonds as one
        segment; ``n_nodes``, ``n_bonds``, ``n_fibre_points`` (N_2). A whole phantom triangular
        lattice has z_nodes = 3, z_crosslinks = 4.
    """
    from ..model.generators.triangular import connectivity as _connectivity

    return _connectivity(net)


fcc = _with_out(
    _diluted_fcc,
    "fcc",
    """A diluted face-centred cubic lattice, 3D (Broedersz et al. 2011).

    Parameters
    ----------
    nx, nz : int
        Conventional cubic cells along the periodic x and z (at least 2).
    ny : int
        Atomic (010) layers along the free y (at least 2).
    p : float
        Bond probability, 0 < p <= 1.
    mu, kappa : float
        Stretching modulus (k = mu / l0) and bending rigidity (c = kappa / l0).
    seed : int
        Seed of the dilution.
    prune : bool
        Keep the largest connected component.
    intact_boundary : bool
        Never dilute the boundary layers.
    periodic : bool
        Periodic in y too (``ny`` even, at least 4): the Lees-Edwards cell of the
        affine-solvent protocol.
    out : str or Path, optional
        Also write the network there as a LAMMPS data file.

    Returns
    -------
    Network
        Positions (N, 3), nearest-neighbour spacing 1.
    """,
)


mikado3d = _with_out(
    _mikado3d,
    "mikado3d",
    """Random straight rods in a box, crosslinked at their close approaches, 3D.

    Parameters
    ----------
    box : (3,) float
        LX, LY, LZ (x and z periodic, y free), length units.
    length : float
        Rod length L, below half of LX and of LZ.
    density : float
        Rods per unit volume.
    mu, kappa : float
        Stretching modulus (k = mu / l) and bending rigidity along each rod.
    seed : int
        Seed of numpy's default_rng.
    capture : float, optional
        Capture distance of a crosslink (default L / 20).
    prune : bool
        Keep the largest connected component.
    periodic : bool
        Periodic in y too (L below half of LY as well): the Lees-Edwards cell of the
        affine-solvent protocol.
    out : str or Path, optional
        Also write the network there as a LAMMPS data file.

    Returns
    -------
    Network
        Positions (N, 3); ``meta`` holds ``n_rods`` and ``crosslinks_per_rod``.
    """,
)


def peptide_snapshots(
    size: int,
    coverage: float,
    xi: float,
    times,
    seed: int = 0,
    *,
    psi_h: float = 1.0,
    kernel: str = DEFAULT_KERNEL,
    progress: bool = False,
) -> list:
    """Run the peptide self-assembly lattice Monte Carlo; the lattice at each of ``times``.

    Wraps :func:`nonaffine.model.generators.peptide.run_peptide_mc`.

    Parameters
    ----------
    size : int
        Lattice side L (periodic L x L triangular lattice).
    coverage : float
        Fraction of occupied sites, 0 < coverage <= 1.
    xi : float
        Anisotropy psi / psi_h > 0.
    times : sequence of int
        Strictly increasing snapshot times, Monte Carlo steps (MCS).
    seed : int
        0 <= seed < 2**63; the same seed gives the same snapshots bit for bit.
    psi_h : float
        Hydrophobic bond strength, kT.
    kernel : {"rejection-free", "metropolis"}
        The Monte Carlo kernel: the same process in distribution, other snapshots per seed.
    progress : bool
        A progress bar (MCS) on stderr.

    Returns
    -------
    list of LatticeSnapshot
        One per time, in time order (``mcs``, ``seed``, ``orient_yx`` (L, L) int8, counts).
    """
    from ..model.generators.peptide import run_peptide_mc

    return run_peptide_mc(size, coverage, xi, list(times), seed, psi_h=psi_h, progress=progress, kernel=kernel)


def map_snapshot(
    snap,
    mapping: str = "contact",
    *,
    E_f: float = 1.0,
    prune: bool = False,
    periodic: bool = False,
    rigid: bool = False,
    crosslink: str | None = None,
    crosslink_bending: float | None = None,
    bundle: str | None = None,
    dangling: str | None = None,
    brace_scale: float | None = None,
) -> Network:
    """The elastic network of one peptide snapshot (docs/peptide_model.md, "Mappings").

    As ``nonaffine generate peptide`` maps each snapshot: :func:`nonaffine.model.generators.peptide.map_snapshot`
    (or, ``periodic``, :func:`nonaffine.model.generators.peptide_mapping.snapshot_to_network`
    without the cut across y), then with ``rigid`` the rigid part (:func:`nonaffine.api.rigid_part`).

    Parameters
    ----------
    snap : LatticeSnapshot
        From :func:`peptide_snapshots`.
    mapping : {"contact", "fibre"}
        Every contact a spring, or bundles as beams with crosslinks as shared nodes.
    E_f : float
        Fibre Young's modulus, simulation units.
    prune : bool
        Contact mapping: keep the largest biconnected block.
    periodic : bool
        Contact mapping: the gel without the cut across y, periodic in x and y (rhombic cell),
        for the affine-solvent protocol.
    rigid : bool
        Keep only the rigid part (periodic: the rigid part that still winds around y).
    crosslink, crosslink_bending, bundle, dangling : optional
        The fibre mapping's options ("hinged" / "welded" / "elastic", c_x, "coupled" /
        "decoupled", "keep" / "trim"); None: the mapping's default.
    brace_scale : float, optional
        Fibre mapping: multiplier (> 0) of the crosslink braces' stiffness at assembly (1, the
        default: the mapping's own). With ``rigid``, the rigid part is that of the network at
        this brace_scale; for one node set at several values take the rigid part at 1 and
        rescale it (``nonaffine.model.generators.peptide_fibre_braces.with_brace_scale``).

    Returns
    -------
    Network
        Positions (N, 2), lattice spacing 1.

    Raises
    ------
    InputError
        For an option of the other mapping; NetworkError when nothing spans (or nothing rigid).
    """
    from ..model.generators.peptide import map_snapshot as _map_snapshot
    from ..model.generators.peptide import snapshot_to_network

    fibre = {"crosslink": crosslink, "crosslink_bending": crosslink_bending, "bundle": bundle, "dangling": dangling}
    fibre["brace_scale"] = brace_scale
    if periodic:
        if mapping != "contact":
            raise InputError(
                "periodic applies to the contact mapping only (a periodic fibre mapping is not implemented)"
            )
        given = [k for k, v in fibre.items() if v is not None]
        if given:
            raise InputError(f"{', '.join(given)} apply to the fibre mapping only, not mapping = 'contact'")
        net = snapshot_to_network(snap, E_f=E_f, prune=prune, periodic=True)
    else:
        net = _map_snapshot(
            snap,
            mapping,
            E_f=E_f,
            prune=prune,
            crosslink=crosslink,
            crosslink_bending=crosslink_bending,
            bundle=bundle,
            dangling=dangling,
            brace_scale=brace_scale,
        )
    if rigid:
        from .network import rigid_part

        net = rigid_part(net, periodic=periodic)
    return net


def peptide(
    size: int,
    coverage: float,
    xi: float,
    mcs: int,
    *,
    snapshots=None,
    seed: int = 0,
    psi_h: float = 1.0,
    E_f: float = 1.0,
    prune: bool = False,
    rigid: bool = False,
    kernel: str = DEFAULT_KERNEL,
    mapping: str = "contact",
    periodic: bool = False,
    crosslink: str | None = None,
    crosslink_bending: float | None = None,
    bundle: str | None = None,
    dangling: str | None = None,
    brace_scale: float | None = None,
    progress: bool = False,
    out=None,
):
    """A peptide gel network: the self-assembly Monte Carlo, then its snapshots mapped to networks.

    The steps of ``nonaffine generate peptide`` (:func:`peptide_snapshots`, then
    :func:`map_snapshot` per snapshot), returning the networks; the same arguments give the
    same networks as the command's files.

    Parameters
    ----------
    size, coverage, xi : int, float, float
        Lattice side L, fraction of occupied sites, anisotropy psi / psi_h.
    mcs : int
        Run length, Monte Carlo steps.
    snapshots : sequence of int, optional
        Further snapshot times (each at most ``mcs``); then one network per time is returned.
    seed : int
        The Monte Carlo seed.
    psi_h : float
        Hydrophobic bond strength, kT.
    E_f : float
        Fibre Young's modulus, simulation units.
    prune, rigid, mapping, periodic, crosslink, crosslink_bending, bundle, dangling, brace_scale
        As in :func:`map_snapshot`.
    kernel : {"rejection-free", "metropolis"}
        The Monte Carlo kernel.
    progress : bool
        A progress bar on stderr.
    out : str or Path, optional
        Also write LAMMPS data files: ``out`` itself for one time, ``STEM_t{T}SUFFIX`` per time
        for several (as the command); written only when every snapshot maps.

    Returns
    -------
    Network, or list of Network
        The network at ``mcs``; with ``snapshots``, one per time, in time order.

    Raises
    ------
    InputError
        For a bad argument; NetworkError when a snapshot has no spanning (or rigid) cluster.
    """
    from ..model.generators.peptide import MAPPINGS, snapshot_paths

    if mapping not in MAPPINGS:
        raise InputError(f"mapping must be one of {', '.join(MAPPINGS)}, got {mapping!r}")
    if periodic and mapping != "contact":  # before the Monte Carlo, not after it
        raise InputError("periodic applies to the contact mapping only (a periodic fibre mapping is not implemented)")
    mcs = _check_int("mcs", mcs)
    extra = [] if snapshots is None else [_check_int("snapshot time", t) for t in snapshots]
    late = [t for t in extra if t > mcs]
    if late:
        raise InputError(f"snapshot times {late} are after the end of the run (mcs={mcs})")
    times = sorted(set(extra) | {mcs})
    snaps = peptide_snapshots(size, coverage, xi, times, seed, psi_h=psi_h, kernel=kernel, progress=progress)
    nets = [
        map_snapshot(
            s,
            mapping,
            E_f=E_f,
            prune=prune,
            periodic=periodic,
            rigid=rigid,
            crosslink=crosslink,
            crosslink_bending=crosslink_bending,
            bundle=bundle,
            dangling=dangling,
            brace_scale=brace_scale,
        )
        for s in snaps
    ]
    if out is not None:
        for net, path in zip(nets, snapshot_paths(Path(out), times)):
            _write(net, path)
    return nets if snapshots is not None else nets[0]


def with_brace_scale(net: Network, brace_scale: float) -> Network:
    """A fibre-mapping network (or its rigid part) with the crosslink braces' k at ``brace_scale``
    times the mapping's own (docs/peptide_model.md 2c): the same nodes, bonds and triplets, the
    constants exactly those :func:`map_snapshot` assembles at that ``brace_scale``.

    Parameters
    ----------
    net : Network
        From the fibre mapping (``crosslink = "welded"`` or ``"elastic"``), or a part of one.
    brace_scale : float
        > 0; absolute (relative to the mapping's braces, not to ``net``'s).

    Returns
    -------
    Network

    Raises
    ------
    InputError
        For a bad ``brace_scale``; NetworkError for a network not from the fibre mapping.
    """
    from ..model.generators.peptide_fibre_braces import with_brace_scale as _scale

    return _scale(net, brace_scale)


def central_force_control(net: Network) -> Network:
    """The pure kappa = 0 control of a fibre-mapping network: fibre bending and crosslink braces
    off, central forces of the fibre segments only, on the same nodes (a bond merged from a
    brace and a segment keeps the segment's k exactly). Count its floppy modes with
    :func:`nonaffine.api.numerics.count_floppy`.

    Parameters
    ----------
    net : Network
        From the fibre mapping, or a part of one.

    Returns
    -------
    Network

    Raises
    ------
    NetworkError
        For a network not from the fibre mapping.
    """
    from ..model.generators.peptide_fibre_braces import central_force_control as _control

    return _control(net)


__all__ = [
    "DEFAULT_KERNEL",
    "FIBRE_OPTIONS",
    "KERNELS",
    "central_force_control",
    "fcc",
    "map_snapshot",
    "connectivity",
    "mikado3d",
    "peptide",
    "peptide_snapshots",
    "triangular",
    "with_brace_scale",
]
