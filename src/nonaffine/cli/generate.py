"""``generate triangular | fcc | mikado3d | peptide``: a network -> LAMMPS data file."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from ..errors import InputError
from .common import HelpFormatter, Parser, add_command, progress_enabled, say
from .numbers import finite, integer, integer_list, non_negative, positive, real


def register(sub) -> None:
    gen = sub.add_parser(
        "generate",
        help="generate a network -> LAMMPS data file",
        description="Generate a network and write it as a LAMMPS data file.",
        epilog="example:\n  nonaffine generate triangular --nx 24 --ny 24 --out net.data\n"
        "'nonaffine generate KIND --help' shows a generator's options and defaults.",
        formatter_class=HelpFormatter,
    )
    gsub = gen.add_subparsers(dest="generator", required=True, parser_class=Parser)

    t = add_command(
        gsub,
        "triangular",
        help="diluted triangular lattice (Broedersz et al. 2011)",
        func=cmd_generate_triangular,
        example="nonaffine generate triangular --nx 24 --ny 24 --p 0.75 --seed 1 --out net.data",
    )
    t.add_argument("--nx", type=integer(3), default=24, help="nodes per row (x periodic), at least 3")
    t.add_argument("--ny", type=integer(2), default=24, help="rows (y free), at least 2")
    t.add_argument("--p", type=real(0.0, 1.0, high_open=False), default=0.75, help="bond probability, 0 < p <= 1")
    t.add_argument("--mu", type=positive, default=1.0, help="stretching modulus, k = mu / l0 (> 0)")
    t.add_argument(
        "--kappa",
        type=non_negative,
        default=1e-3,
        help="bending rigidity, c = kappa / l0 (>= 0: kappa = 0 is central forces only)",
    )
    t.add_argument("--seed", type=integer(0), default=1, help="random seed, >= 0")
    t.add_argument("--cut-fibres", action="store_true", help="remove one random bond per fibre")
    t.add_argument("--prune", action="store_true", help="keep the largest connected component")
    t.add_argument("--intact-boundary", action="store_true", help="never dilute the boundary rows")
    t.add_argument(
        "--periodic",
        action="store_true",
        help="periodic in y too (Lees-Edwards cell for the affine-solvent protocol; --ny even)",
    )
    t.add_argument(
        "--phantom",
        action="store_true",
        help="phantomise first: at each node of three crossing fibres one random fibre passes through "
        "unconnected (z = 4 at the crosslinks), then cut and dilute",
    )
    t.add_argument("-o", "--out", required=True, help="output LAMMPS data file")

    f = add_command(
        gsub,
        "fcc",
        help="diluted FCC lattice, 3D (Broedersz et al. 2011)",
        func=cmd_generate_fcc,
        example="nonaffine generate fcc --nx 4 --ny 8 --nz 4 --p 0.75 --seed 1 --out fcc.data",
    )
    f.add_argument("--nx", type=integer(), default=4, help="cubic cells along x (periodic)")
    f.add_argument("--ny", type=integer(), default=8, help="(010) atomic layers along y (free)")
    f.add_argument("--nz", type=integer(), default=4, help="cubic cells along z (periodic)")
    f.add_argument("--p", type=finite, default=0.75, help="bond probability")
    f.add_argument("--mu", type=finite, default=1.0, help="stretching modulus, k = mu / l0")
    f.add_argument("--kappa", type=finite, default=1e-3, help="bending rigidity, c = kappa / l0")
    f.add_argument("--seed", type=integer(), default=1, help="random seed")
    f.add_argument("--prune", action="store_true", help="keep the largest connected component")
    f.add_argument("--intact-boundary", action="store_true", help="never dilute the boundary layers")
    f.add_argument("-o", "--out", required=True, help="output LAMMPS data file")

    k = add_command(
        gsub,
        "mikado3d",
        help="random rods crosslinked at close approaches, 3D",
        func=cmd_generate_mikado3d,
        example="nonaffine generate mikado3d --box 10 10 10 --length 4 --density 0.5 --out rods.data",
    )
    k.add_argument(
        "--box",
        type=finite,
        nargs=3,
        required=True,
        metavar=("LX", "LY", "LZ"),
        help="box lengths (x, z periodic; y free)",
    )
    k.add_argument("--length", type=finite, required=True, help="rod length L")
    k.add_argument("--density", type=finite, required=True, help="rods per unit volume")
    k.add_argument("--capture", type=finite, default=None, help="crosslink capture distance (default L/20)")
    k.add_argument("--mu", type=finite, default=1.0, help="stretching modulus, k = mu / l")
    k.add_argument(
        "--kappa", type=non_negative, default=0.0, help="bending rigidity along each rod (>= 0; generators/mikado3d.py)"
    )
    k.add_argument("--seed", type=integer(), default=1, help="random seed")
    k.add_argument("--prune", action="store_true", help="keep the largest connected component")
    k.add_argument("-o", "--out", required=True, help="output LAMMPS data file")

    _register_peptide(gsub)


def _register_peptide(gsub) -> None:
    from ..api.tools import peptide_choices  # (no numba needed)

    KERNELS, DEFAULT_KERNEL, MIN_SIZE = peptide_choices()

    p = add_command(
        gsub,
        "peptide",
        help="peptide gel network from the self-assembly lattice Monte Carlo",
        func=cmd_generate_peptide,
        description="Grow a peptide gel on an L x L triangular lattice by Monte Carlo and write "
        "the spanning cluster of each snapshot as a LAMMPS data file.",
        example="nonaffine generate peptide --size 64 --coverage 0.525 --xi 10 --mcs 4096 --out pep.data",
    )
    p.add_argument("--size", required=True, type=integer(MIN_SIZE, 4096), metavar="L", help="lattice side L")
    p.add_argument(
        "--coverage",
        required=True,
        type=real(0.0, 1.0, high_open=False),
        metavar="THETA",
        help="fraction of occupied sites, 0 < THETA <= 1",
    )
    p.add_argument("--xi", required=True, type=real(0.0), metavar="XI", help="anisotropy psi / psi_h, > 0")
    p.add_argument("--mcs", required=True, type=integer(0), metavar="T", help="run length in Monte Carlo steps")
    p.add_argument(
        "--snapshots",
        type=integer_list(0, what="snapshot times"),
        metavar="T1,T2,...",
        help="further snapshot times (each <= T); files get a _t{T} suffix (default: none, T only)",
    )
    p.add_argument("--seed", type=integer(0, 2**63 - 1), default=0, metavar="S", help="random seed")
    p.add_argument("-o", "--out", required=True, metavar="FILE.data", help="output LAMMPS data file")
    p.add_argument("--psi-h", type=real(0.0), default=1.0, metavar="PSI_H", help="hydrophobic bond strength in kT")
    p.add_argument(
        "--young", type=real(0.0), default=1.0, metavar="E_F", help="fibre Young's modulus in simulation units"
    )
    p.add_argument(
        "--prune-dangling",
        action="store_true",
        help="keep only the largest biconnected block (drops parts hanging by one node)",
    )
    p.add_argument(
        "--rigid",
        action="store_true",
        help="keep only the rigid part: drop every node that moves in a floppy mode other "
        "than the translations (G' then has a plateau with a balanced drive)",
    )
    p.add_argument(
        "--periodic",
        action="store_true",
        help="the gel without the cut across y: periodic in x and y, a rhombic cell "
        "(tilt xy = L/2), for the affine-solvent protocol (with --rigid: the rigid part "
        "that still winds around the cell in y)",
    )
    p.add_argument(
        "--kernel",
        default=DEFAULT_KERNEL,
        choices=KERNELS,
        help="Monte Carlo kernel: the rejection-free n-fold way (faster once few moves are "
        "accepted), or Metropolis attempts throughout (the default before): the same "
        "process in distribution, other snapshots for one seed",
    )
    p.add_argument(
        "--mapping",
        default="contact",
        choices=("contact", "fibre"),
        help="contact: every contact a spring; fibre: bundles as beams, crosslinks as shared "
        "nodes (docs/peptide_model.md, 'Mappings')",
    )
    p.add_argument(
        "--crosslink",
        choices=("hinged", "welded", "elastic"),
        help="fibre mapping: angular constraint at a crosslink (default: hinged with --mapping fibre)",
    )
    p.add_argument(
        "--crosslink-bending",
        type=non_negative,
        metavar="C_X",
        help="fibre mapping, --crosslink elastic (required there): crosslink bending c_x (default: none)",
    )
    p.add_argument(
        "--bundle",
        choices=("coupled", "decoupled"),
        help="fibre mapping: bundle bending n^3 E_f / 12 (coupled) or n E_f / 12 (default: coupled with --mapping fibre)",
    )
    p.add_argument(
        "--dangling",
        choices=("keep", "trim"),
        help="fibre mapping: keep or trim the fibre ends beyond the outer crosslinks (default: keep with --mapping fibre)",
    )
    p.add_argument(
        "--brace-scale",
        type=positive,
        metavar="S",
        help="fibre mapping, welded or elastic crosslinks: multiplier of the braces' stiffness (default: 1)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


# ---------------------------------------------------------------------------------- commands
def _generated(args, make, positional: tuple[str, ...], keywords: tuple[str, ...], check=None):
    """``make`` called with the options named (positional ones first), ``check(net)`` (it may
    refuse), then the network written to --out."""
    from ..api.tools import write_network_file

    net = make(*(getattr(args, n) for n in positional), **{n: getattr(args, n) for n in keywords})
    if check is not None:
        check(net)
    write_network_file(net, args.out)
    return net


def _check_bonds(net, p: float, n_sites: int) -> None:
    """A lattice diluted to no bond at all, or to no path of bonds from the bottom to the top
    boundary, is no network to shear: refused, naming --p (nothing written)."""
    from ..api.tools import connects_boundaries

    if net.n_bonds == 0:
        raise InputError(
            f"--p {p:g}: the diluted lattice kept no bond (of about {n_sites} bond sites, {p * n_sites:.2g} "
            "expected): nothing to shear; raise --p"
        )
    if not connects_boundaries(net):
        raise InputError(
            f"--p {p:g}: no path of the {net.n_bonds} bonds kept joins the bottom and top boundaries "
            "(below percolation: no rigid part to shear); raise --p"
        )


def cmd_generate_triangular(args) -> int:
    from ..api.tools import generate_triangular, lattice_memory_problem

    problem = lattice_memory_problem(args.nx * args.ny, f"a {args.nx} x {args.ny} lattice")
    if problem:
        raise InputError(f"--nx {args.nx} --ny {args.ny}: {problem}")
    if args.periodic and args.intact_boundary:
        raise InputError("--intact-boundary means nothing for a --periodic lattice (it has no boundary rows)")
    keywords = ("mu", "kappa", "seed", "cut_fibres", "prune", "intact_boundary", "periodic", "phantom")
    check = partial(_check_bonds, p=args.p, n_sites=3 * args.nx * args.ny)
    net = _generated(args, generate_triangular, ("nx", "ny", "p"), keywords, check)
    say(f"{args.out}: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} triplets")
    return 0


def cmd_generate_fcc(args) -> int:
    from ..api.tools import generate_fcc

    keywords = ("mu", "kappa", "seed", "prune", "intact_boundary")
    check = partial(_check_bonds, p=args.p, n_sites=6 * 4 * args.nx * args.nz * args.ny // 2)
    net = _generated(args, generate_fcc, ("nx", "ny", "nz", "p"), keywords, check)
    say(f"{args.out}: 3D, {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} triplets")
    return 0


def cmd_generate_mikado3d(args) -> int:
    from ..api.tools import generate_mikado3d

    keywords = ("mu", "kappa", "seed", "capture", "prune")
    net = _generated(args, generate_mikado3d, ("box", "length", "density"), keywords)
    say(
        f"{args.out}: 3D, {net.n_nodes} nodes, {net.n_bonds} bonds, {net.meta['n_rods']} rods, "
        f"{net.meta['crosslinks_per_rod']:.3g} crosslinks per rod"
    )
    return 0


def cmd_generate_peptide(args) -> int:
    """Run the peptide model and write one data file per snapshot; print the files' names."""
    from ..api.tools import generate_peptide_files, lattice_memory_problem

    out = Path(args.out)
    if out.suffix == "":
        raise InputError(f"option --out must name a file such as pep.data, got {args.out!r}")
    size = args.size
    problem = lattice_memory_problem(size * size * args.coverage, f"a gel of {size} x {size} sites")
    if problem:
        raise InputError(f"--size {size}: {problem}")
    fibre = _fibre_options(args)
    paths = generate_peptide_files(
        size,
        args.coverage,
        args.xi,
        args.mcs,
        args.snapshots,
        args.seed,
        out,
        psi_h=args.psi_h,
        E_f=args.young,
        prune=args.prune_dangling,
        rigid=args.rigid,
        progress=not args.no_progress and progress_enabled(args),
        kernel=args.kernel,
        mapping=args.mapping,
        fibre=fibre,
        periodic=args.periodic,
    )
    for p in paths:
        print(p)  # the command's result: the files written, one per line on stdout
    return 0


def _fibre_options(args) -> dict:
    """The fibre mapping's options given (checked before any work: each means nothing for the
    contact mapping, and an elastic crosslink needs its bending stiffness)."""
    given = {
        k: getattr(args, k)
        for k in ("crosslink", "crosslink_bending", "bundle", "dangling", "brace_scale")
        if getattr(args, k) is not None
    }
    if args.mapping == "contact":
        if given:
            opt = "--" + next(iter(given)).replace("_", "-")
            raise InputError(f"{opt} means nothing for --mapping contact (a fibre mapping option)")
        return {}
    if args.prune_dangling:
        raise InputError("--prune-dangling means nothing for --mapping fibre (use --dangling trim)")
    if given.get("crosslink") == "elastic" and "crosslink_bending" not in given:
        raise InputError("--crosslink elastic needs --crosslink-bending C_X")
    if "crosslink_bending" in given and given.get("crosslink") != "elastic":
        raise InputError("--crosslink-bending means nothing without --crosslink elastic")
    if "brace_scale" in given and given.get("crosslink", "hinged") == "hinged":
        raise InputError(
            "--brace-scale means nothing for hinged crosslinks (no braces): use --crosslink welded or elastic"
        )
    return given
