"""The ``nonaffine`` command line: parse, call the public API, report. No physics here.

Bad input gives one line on stderr, ``nonaffine: error: ...``, and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from . import __version__
from .cliargs import (add_data_file_args, coefficients_from_args, floppy_tol_type, integer, non_negative,
                      positive, real, rtol_type)
from .errors import InputError, LammpsError, NonaffineError, missing_extra


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(f"{self.prog}: {message}")


def _float_list(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("empty list of frequencies")
    bad = [v for v in values if not (np.isfinite(v) and v > 0)]
    if bad:
        raise argparse.ArgumentTypeError(f"frequencies must be positive and finite, got {bad[0]}")
    return values


def _int_list(text: str) -> list[int]:
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of atom IDs: {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("empty list of atom IDs")
    return values


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------- arguments
def _add_network_args(p):
    add_data_file_args(p)
    p.add_argument("--drag", type=positive, default=1.0, help="zeta = 6 pi a nu, simulation units (default 1)")
    p.add_argument("--boundary-tol", type=non_negative, help="boundary nodes lie within this distance of the "
                                                        "largest / smallest y (default 1e-3 median bond)")
    p.add_argument("--prune", action="store_true", help="keep only the largest connected component")
    p.add_argument("--top", type=_int_list, help="atom IDs of the top boundary (instead of the height rule)")
    p.add_argument("--bottom", type=_int_list, help="atom IDs of the bottom boundary")
    p.add_argument("--floppy-tol", type=floppy_tol_type, default=None,
                   help="a mode is floppy if |lambda| <= tol * lambda_max, 0 <= tol < 1 "
                        "(default: chosen from the spectrum, docs/solvers.md)")


def _load_network(args):
    from .io.lammps_data import read_lammps_data

    net = read_lammps_data(args.network, coeffs=coefficients_from_args(args), boundary_tol=args.boundary_tol,
                           dimension=args.dimension)
    if (args.top is None) != (args.bottom is None):
        raise InputError("--top and --bottom go together")
    if args.top is not None:
        net = net.with_boundary_ids(args.top, args.bottom)
    return net.largest_component() if args.prune else net


def _omega(args) -> np.ndarray:
    if args.omega is not None:
        return np.array(args.omega)
    lo, hi, n = args.omega_range
    try:
        lo, hi, n = float(lo), float(hi), int(n)
    except ValueError:
        raise InputError(f"--omega-range needs MIN MAX N, got {' '.join(args.omega_range)}") from None
    if not (0 < lo < hi and np.isfinite(hi) and n >= 1):
        raise InputError(f"--omega-range needs 0 < MIN < MAX (finite) and N >= 1, got {lo} {hi} {n}")
    from .limits import frequencies_bytes, memory_problem

    problem = memory_problem(frequencies_bytes(n), f"{n} frequencies")
    if problem:
        raise InputError(f"--omega-range: {problem}")
    return np.logspace(np.log10(lo), np.log10(hi), n)


# ---------------------------------------------------------------------------------- commands
def cmd_spectra(args) -> int:
    from .api import compute_spectra
    from .outputs import ExperimentalUnits, write_spectra_csv

    net = _load_network(args)
    hessian = None
    if args.hessian:
        from .io.lammps_dynmat import load_hessian_file

        hessian = load_hessian_file(args.hessian, net)
    spectra, _ = compute_spectra(net, _omega(args), drag=args.drag, f0=args.f0, balance=args.balance,
                                 solver=args.solver, rtol=args.rtol, floppy_tol=args.floppy_tol, hessian=hessian,
                                 per_node=args.per_node, progress=not args.quiet and sys.stderr.isatty())
    units = ExperimentalUnits() if args.experimental_units else None
    write_spectra_csv(args.out, spectra, args.network, units)
    if not args.quiet:
        i = spectra.info
        floppy = (f"drive share on floppy modes {i.floppy_force_fraction:.1e}" if i.solver == "krylov"
                  else f"{i.n_floppy} floppy modes (drive share {i.floppy_force_fraction:.1e})")
        _stderr(f"{args.out}: {spectra.omega_w.size} frequencies, solver {i.solver}, "
                f"error estimate {i.error_estimate:.1e}, {floppy}")
    return 0


def cmd_modes(args) -> int:
    from .api import compute_modes, compute_slow_modes
    from .outputs import write_distribution_csv, write_modes_csv

    net = _load_network(args)
    if args.slowest is not None:
        k = args.slowest
        if not 1 <= k < net.n_dof - 2:
            raise InputError(f"--slowest needs 1 <= K < {net.n_dof - 2} (the network has {net.n_dof} "
                             f"degrees of freedom), got {k}")
        from .limits import memory_problem, slow_modes_bytes

        problem = memory_problem(slow_modes_bytes(k, net.n_dof), f"{k} mode vectors of {net.n_dof} dof")
        if problem:
            raise InputError(f"--slowest {k}: {problem}")
        from .errors import SolverError
        from .hessian import assemble_hessian
        from .solvers import spectral_density

        H = assemble_hessian(net)
        try:
            modes, pm = compute_slow_modes(net, k, drag=args.drag, floppy_tol=args.floppy_tol, hessian=H,
                                           progress=not args.quiet and sys.stderr.isatty())
        except SolverError as exc:
            if str(exc).startswith("need 0 < k <"):  # K too large once the floppy modes are counted
                raise InputError(f"--slowest {k}: {exc}") from None
            raise
        what = f"the {pm.n_modes} slowest modes and {pm.n_floppy} floppy"
        if args.distribution:
            dens = spectral_density.relaxation_time_density(H, args.drag, slow=pm)
            write_distribution_csv(args.distribution, dens.histogram, args.network, [
                f"all {net.n_dof - pm.n_floppy} non-floppy modes: the {dens.n_exact} slowest exact, the rest by "
                f"the kernel polynomial method ({dens.moments.mu_k.size} moments, "
                f"{dens.moments.n_vectors} random vectors)",
                f"{pm.n_floppy} floppy modes (tau = inf) left out"])
    else:
        modes = compute_modes(net, drag=args.drag, vectors=not args.no_vectors, floppy_tol=args.floppy_tol)
        what = f"{modes.lambda_a.size} modes, {modes.n_floppy} floppy"
        if args.distribution:
            write_distribution_csv(args.distribution, modes.distribution(), args.network, [
                f"all {modes.lambda_a.size - modes.n_floppy} non-floppy modes, exact (dense decomposition)",
                f"{modes.n_floppy} floppy modes (tau = inf) left out"])
    write_modes_csv(args.out, modes, args.network)
    if not args.quiet:
        _stderr(f"{args.out}: {what}" + (f"; distribution in {args.distribution}" if args.distribution else ""))
    return 0


def cmd_generate_triangular(args) -> int:
    from .generators import diluted_triangular
    from .io.lammps_data import write_lammps_data
    from .limits import lattice_bytes, memory_problem

    problem = memory_problem(lattice_bytes(args.nx * args.ny), f"a {args.nx} x {args.ny} lattice")
    if problem:
        raise InputError(f"--nx {args.nx} --ny {args.ny}: {problem}")

    net = diluted_triangular(args.nx, args.ny, args.p, mu=args.mu, kappa=args.kappa, seed=args.seed,
                             cut_fibres=args.cut_fibres, prune=args.prune,
                             intact_boundary=args.intact_boundary)
    write_lammps_data(net, args.out)
    _stderr(f"{args.out}: {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} triplets")
    return 0


def cmd_generate_fcc(args) -> int:
    from .generators.fcc import diluted_fcc
    from .io.lammps_data import write_lammps_data

    net = diluted_fcc(args.nx, args.ny, args.nz, args.p, mu=args.mu, kappa=args.kappa, seed=args.seed,
                      prune=args.prune, intact_boundary=args.intact_boundary)
    write_lammps_data(net, args.out)
    _stderr(f"{args.out}: 3D, {net.n_nodes} nodes, {net.n_bonds} bonds, {net.n_triplets} triplets")
    return 0


def cmd_generate_mikado3d(args) -> int:
    from .generators.mikado3d import mikado3d
    from .io.lammps_data import write_lammps_data

    net = mikado3d(args.box, args.length, args.density, mu=args.mu, kappa=args.kappa, seed=args.seed,
                   capture=args.capture, prune=args.prune)
    write_lammps_data(net, args.out)
    _stderr(f"{args.out}: 3D, {net.n_nodes} nodes, {net.n_bonds} bonds, {net.meta['n_rods']} rods, "
            f"{net.meta['crosslinks_per_rod']:.3g} crosslinks per rod")
    return 0


def cmd_run(args) -> int:
    from .run import run_scene
    from .scene import load_scene

    scene = load_scene(args.scene)
    report = None if args.quiet else _stderr
    run_scene(scene, args.output, report=report, progress=not args.quiet and sys.stderr.isatty())
    return 0


# ------------------------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="nonaffine", description="Linear viscoelastic response of disordered fibre "
                "networks from their normal modes (Rizzi, Auer, Head, arXiv:1512.06738).")
    p.add_argument("--version", action="version", version=f"nonaffine {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("spectra", help="G'(w), G''(w), Gamma(w) of a network -> CSV")
    _add_network_args(s)
    g = s.add_mutually_exclusive_group()
    g.add_argument("--omega", type=_float_list, help="frequencies W1,W2,... (kept in this order)")
    g.add_argument("--omega-range", nargs=3, metavar=("MIN", "MAX", "N"), default=("1e-6", "1e2", "81"),
                   help="N log-spaced frequencies (default 1e-6 1e2 81)")
    from .solvers import SOLVERS

    s.add_argument("--solver", choices=SOLVERS, default="auto",
                   help="auto picks the cheapest route that meets --rtol (default auto)")
    s.add_argument("--rtol", type=rtol_type, default=1e-6,
                   help="requested relative accuracy of G' and G'' at every frequency, 0 < rtol < 1 "
                        "(default 1e-6)")
    s.add_argument("--f0", type=positive, default=1.0, help="force on each boundary node (default 1)")
    s.add_argument("--balance", action="store_true", help="bottom nodes get -f0 n_top/n_bottom (no net force)")
    s.add_argument("--per-node", action="store_true", help="also the paper's literal per-node moduli")
    s.add_argument("--hessian", help="use this Hessian (LAMMPS dynamical matrix, binary or text, or .npz)")
    s.add_argument("--experimental-units", action="store_true", help="add omega in rad/s and G in Pa")
    s.add_argument("--out", required=True, help="output CSV")
    s.add_argument("-q", "--quiet", action="store_true")
    s.set_defaults(func=cmd_spectra)

    m = sub.add_parser("modes", help="normal modes: eigenvalue, tau, IPR, participation -> CSV")
    _add_network_args(m)
    m.add_argument("--no-vectors", action="store_true", help="eigenvalues only (no IPR)")
    m.add_argument("--slowest", type=integer(1), metavar="K",
                   help="only the K slowest modes (and the floppy ones), by shift-invert Krylov: "
                        "for networks too large for the dense decomposition")
    m.add_argument("--distribution", metavar="CSV",
                   help="also the relaxation-time distribution P(log10 tau) of all modes (with "
                        "--slowest: the slow ones exact, the rest by the kernel polynomial method)")
    m.add_argument("--out", required=True)
    m.add_argument("-q", "--quiet", action="store_true")
    m.set_defaults(func=cmd_modes)

    gen = sub.add_parser("generate", help="generate a network -> LAMMPS data file")
    gsub = gen.add_subparsers(dest="generator", required=True, parser_class=_Parser)
    t = gsub.add_parser("triangular", help="diluted triangular lattice (Broedersz et al. 2011)")
    t.add_argument("--nx", type=integer(3), default=24, help="nodes per row (x periodic), at least 3")
    t.add_argument("--ny", type=integer(2), default=24, help="rows (y free), at least 2")
    t.add_argument("--p", type=real(0.0, 1.0, high_open=False), default=0.75, help="bond probability, 0 < p <= 1")
    t.add_argument("--mu", type=positive, default=1.0, help="stretching modulus, k = mu / l0 (> 0)")
    t.add_argument("--kappa", type=non_negative, default=1e-3,
                   help="bending rigidity, c = kappa / l0 (>= 0: kappa = 0 is central forces only)")
    t.add_argument("--seed", type=integer(0), default=1, help="random seed, >= 0")
    t.add_argument("--cut-fibres", action="store_true", help="remove one random bond per fibre")
    t.add_argument("--prune", action="store_true", help="keep the largest connected component")
    t.add_argument("--intact-boundary", action="store_true", help="never dilute the boundary rows")
    t.add_argument("--out", required=True)
    t.set_defaults(func=cmd_generate_triangular)
    f = gsub.add_parser("fcc", help="diluted FCC lattice, 3D (Broedersz et al. 2011)")
    f.add_argument("--nx", type=int, default=4, help="cubic cells along x (periodic)")
    f.add_argument("--ny", type=int, default=8, help="(010) atomic layers along y (free)")
    f.add_argument("--nz", type=int, default=4, help="cubic cells along z (periodic)")
    f.add_argument("--p", type=float, default=0.75, help="bond probability")
    f.add_argument("--mu", type=float, default=1.0, help="stretching modulus, k = mu / l0")
    f.add_argument("--kappa", type=float, default=1e-3, help="bending rigidity, c = kappa / l0")
    f.add_argument("--seed", type=int, default=1)
    f.add_argument("--prune", action="store_true", help="keep the largest connected component")
    f.add_argument("--intact-boundary", action="store_true", help="never dilute the boundary layers")
    f.add_argument("--out", required=True)
    f.set_defaults(func=cmd_generate_fcc)
    k = gsub.add_parser("mikado3d", help="random rods crosslinked at close approaches, 3D")
    k.add_argument("--box", type=float, nargs=3, required=True, metavar=("LX", "LY", "LZ"),
                   help="box lengths (x, z periodic; y free)")
    k.add_argument("--length", type=float, required=True, help="rod length L")
    k.add_argument("--density", type=float, required=True, help="rods per unit volume")
    k.add_argument("--capture", type=float, default=None, help="crosslink capture distance (default L/20)")
    k.add_argument("--mu", type=float, default=1.0, help="stretching modulus, k = mu / l")
    k.add_argument("--kappa", type=float, default=0.0, help="bending rigidity (only 0 is supported yet)")
    k.add_argument("--seed", type=int, default=1)
    k.add_argument("--prune", action="store_true", help="keep the largest connected component")
    k.add_argument("--out", required=True)
    k.set_defaults(func=cmd_generate_mikado3d)
    try:
        from .generators.peptide import add_peptide_parser
    except ImportError:
        pass
    else:
        add_peptide_parser(gsub)

    r = sub.add_parser("run", help="run a TOML scene (or the embedded default) -> CSV, HDF5, PNG")
    r.add_argument("scene", nargs="?", help="scene file (default: the embedded default scene)")
    r.add_argument("-o", "--output", required=True, help="output folder")
    r.add_argument("-q", "--quiet", action="store_true")
    r.set_defaults(func=cmd_run)

    from .ensemble import add_ensemble_parser

    add_ensemble_parser(sub)

    try:
        from .lammps.commands import add_subcommands
    except ImportError:
        pass
    else:
        add_subcommands(sub)
    return p


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        from .outputset import check_cli_paths

        check_cli_paths(args)  # every output path, before any work
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = args.func(args)
        for w in caught:
            _stderr(f"nonaffine: warning: {w.message}")
        return code
    except (InputError, LammpsError) as exc:
        _stderr(f"nonaffine: error: {exc}")
        return 2
    except ImportError as exc:  # an optional dependency that is not installed
        extra = missing_extra(exc)
        if extra is None:
            raise
        _stderr(f"nonaffine: error: {extra}")
        return 2
    except NonaffineError as exc:
        _stderr(f"nonaffine: error: {exc}")
        return 1
    except KeyboardInterrupt:
        _stderr("nonaffine: interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
