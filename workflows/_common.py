"""Shared pieces of the figure workflows: sizes per mode, the peptide scene, the ensemble run,
the uniform-strip control, CSV writing, and experimental units.

Every workflow calls the public API only (``import nonaffine as na``: ``na.ensemble``,
``na.spectra``, ``na.analysis``; docs/api.md), as a script a user copies would.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import nonaffine as na

DEFAULT_KERNEL, KERNELS = na.generate.DEFAULT_KERNEL, na.generate.KERNELS
run_ensemble = na.ensemble  # a module attribute: the tests put a stand-in here

UNITS = na.ExperimentalUnits()  # E_f = 1e9 Pa, a = 10 nm, nu = 1e-3 Pa s (docs/conventions.md)
PAPER_TIMES = (4**6, 4**7, 4**8, 4**9)
KERNEL_SUFFIX = {"rejection-free": "_rf", "metropolis": ""}  # ensemble folder names (scene_text)
TAU_SPLIT = 10.0  # simulation time: below, stretching-dominated (fast); above, bending (slow)


class _Parser(argparse.ArgumentParser):
    """Checks ``--out`` before any work: exit 2 and one line if it cannot be an output folder."""

    def parse_args(self, *a, **k):
        args = super().parse_args(*a, **k)
        try:
            na.files.check_output_dir(args.out)  # created by the workflow if missing (not its parents)
        except na.InputError as exc:
            self.exit(2, f"nonaffine: error: {exc}\n")
        return args


def parser(description: str) -> argparse.ArgumentParser:
    p = _Parser(description=description)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="small lattices, few seeds (minutes here)")
    g.add_argument("--smoke", action="store_true", help="smallest sizes, for the test suite")
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder (default: %(default)s)")
    p.add_argument("--workers", type=int, help="dask LocalCluster workers (default: one per core)")
    p.add_argument("--scheduler", help="address of a running dask scheduler")
    p.add_argument("--serial", action="store_true", help="no dask: compute in this process")
    p.add_argument("--size", type=int, metavar="L", help="lattice size, overriding the mode's (own ensemble folder)")
    p.add_argument(
        "--seeds",
        type=int,
        metavar="N",
        help="seeds per point, overriding the mode's (the store resumes: raising N computes only the new seeds)",
    )
    m = p.add_argument_group("peptide mapping (docs/peptide_model.md, 'Mappings')")
    m.add_argument(
        "--mapping",
        choices=("contact", "fibre"),
        default="contact",
        help="contact: every contact a spring (default); fibre: bundles as beams",
    )
    m.add_argument("--crosslink", choices=("hinged", "welded", "elastic"), help="fibre mapping [hinged]")
    m.add_argument("--crosslink-bending", type=float, metavar="C_X", help="fibre mapping, elastic crosslinks")
    m.add_argument("--bundle", choices=("coupled", "decoupled"), help="fibre mapping [coupled]")
    m.add_argument("--dangling", choices=("keep", "trim"), help="fibre mapping [keep]")
    p.add_argument(
        "--kernel",
        choices=KERNELS,
        default=DEFAULT_KERNEL,
        help="peptide Monte Carlo kernel (docs/peptide_model.md, 4b): the same process in "
        "distribution, other snapshots per seed; rejection-free is ~4x faster at "
        "t >= 4^8 (ensemble folder suffix _rf; metropolis: no suffix, the stores "
        f"of before) [{DEFAULT_KERNEL}]",
    )
    return p


def mapping_lines(args) -> tuple[str, str]:
    """(scene [network] lines, folder suffix) of the mapping options; ("", "") for the contact
    mapping with no fibre option (the scenes and member stores of before stay as they were).
    The scene's own validation refuses fibre options with the contact mapping."""
    keys = {k: getattr(args, k, None) for k in ("crosslink", "crosslink_bending", "bundle", "dangling")}
    keys = {k: v for k, v in keys.items() if v is not None}
    mapping = getattr(args, "mapping", "contact")
    if mapping == "contact" and not keys:
        return "", ""
    lines = f'mapping = "{mapping}"\n' + "".join(
        f'{k} = "{v}"\n' if isinstance(v, str) else f"{k} = {v!r}\n" for k, v in keys.items()
    )
    tag = "_" + "_".join([mapping, *(str(v) for v in keys.values())])
    return lines, tag


def mode_of(args) -> str:
    return "smoke" if args.smoke else "quick" if args.quick else "full"


def sized(args, cfg: dict) -> tuple[dict, str]:
    """(cfg with --size / --seeds applied, ensemble-name suffix): a size of its own gets its own
    folder (``_L<size>``); the seed count does not change the name, so more seeds resume a store."""
    cfg = dict(cfg)
    if getattr(args, "seeds", None):
        cfg["seeds"] = args.seeds
    tag = ""
    if getattr(args, "size", None) and args.size != cfg["size"]:
        cfg["size"], tag = args.size, f"_L{args.size}"
    return cfg, tag


def peptide_scene(
    size, xis, times, n_seeds, *, kappa0=False, n_omega=41, omega_min=1e-9, omega_max=1e2, bins=100
) -> str:
    """TOML of a peptide-gel ensemble: rigid part, balanced drive, experimental units."""
    return f"""# written by workflows/_common.py
[network]
source = "peptide"
size = {size}
coverage = 0.525
prune = true
rigid = true
[drive]
balance = true
[frequencies]
min = {omega_min:g}
max = {omega_max:g}
n = {n_omega}
[solver]
rtol = 1e-6
[outputs]
figures = []
[units]
experimental = true
[ensemble]
seeds = {n_seeds}
xi = [{", ".join(f"{x:.1f}" for x in xis)}]
mcs = [{", ".join(str(int(t)) for t in times)}]
kappa0 = {"true" if kappa0 else "false"}
tau_min = 1e-2
tau_max = 1e8
bins = {bins}
"""


def scene_text(args, name: str, text: str) -> tuple[str, str]:
    """(scene text, ensemble name) with the Monte Carlo kernel and the mapping options of
    ``args`` applied (``--kernel``, ``--mapping`` ...; attributes that are absent keep the
    defaults); each choice gets its own name, so stores never mix.

    The kernel is always written into the scene (so the text means the same whatever the
    package default) and named by a suffix of its own, not by being the default: ``_rf`` for
    the rejection-free kernel, none for Metropolis (the stores grown before the default changed,
    docs/peptide_model.md 4b), so ``--kernel rejection-free`` and ``--kernel metropolis`` find
    the same folders as before."""
    kernel = getattr(args, "kernel", None) or DEFAULT_KERNEL
    if 'source = "peptide"\n' in text:
        text = text.replace('source = "peptide"\n', f'source = "peptide"\nkernel = "{kernel}"\n', 1)
        name += KERNEL_SUFFIX[kernel]
    lines, tag = mapping_lines(args)
    if lines:  # the mapping replaces the contact mapping's pruning (the fibre mapping has none)
        text = text.replace("prune = true\n", lines if "fibre" in lines else "prune = true\n" + lines, 1)
        name += tag
    return text, name


def run(args, name: str, text: str):
    """Run (or resume) the ensemble ``name`` under ``args.out``; returns (scene, EnsembleRun)."""
    text, name = scene_text(args, name, text)
    try:
        scene = na.load_scene(text, source=f"{name}.toml")
    except na.SceneError as exc:  # e.g. a fibre option with the contact mapping: before any file
        print(f"nonaffine: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    out = Path(args.out) / f"ensemble_{name}"
    out.mkdir(parents=True, exist_ok=True)
    path = out.parent / f"{name}.toml"
    na.files.atomic_write_text(path, text)
    scene = na.load_scene(text, source=str(path))
    say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    res = run_ensemble(
        scene,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        serial=args.serial,
        report=say,
        progress=sys.stderr.isatty(),
    )
    return scene, res


def curves_by_group(results):
    """{(xi, mcs): curves} over the successful members of each group."""
    out = {}
    for key, members in na.analysis.groups(results).items():
        ok = [r for r in members if r.ok]
        if ok:
            out[key] = {**na.analysis.group_curves(ok, UNITS), "n_failed": len(members) - len(ok)}
    return out


def quantiles(v) -> tuple[float, float, float]:
    """(16 %, 50 %, 84 %) of the finite values of ``v``: a spread that stays positive on log axes."""
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return tuple(float(x) for x in np.percentile(v, [16, 50, 84])) if v.size else (np.nan,) * 3


def asym_err(cols, name):
    """Median and (lower, upper) error bars from the ``{name}_q16/_q50/_q84`` columns."""
    mid = cols[f"{name}_q50"]
    return mid, np.vstack([mid - cols[f"{name}_q16"], cols[f"{name}_q84"] - mid])


def panel(ax, letter, title):
    """Panel letter in bold at the top left, outside the axes, and the panel's title."""
    ax.set_title(title, fontsize=9)
    ax.text(-0.12, 1.04, f"({letter})", transform=ax.transAxes, fontweight="bold", fontsize=10, va="bottom")


def age_label(mcs) -> str:
    return na.figures.time_label(mcs)


def write_csv(path, columns: dict, comments: list[str]) -> Path:
    path = Path(path)
    na.files.atomic_write_text(
        path, na.files.format_csv({k: np.asarray(v, float) for k, v in columns.items()}, comments)
    )
    return path


def units_line() -> str:
    return UNITS.describe()


def uniform_strip_control(nx: int, ny: int, omega_w, *, drag: float = 1.0) -> dict:
    """A perfect triangular strip (k = 1, no disorder) under the same boundary drive, and the
    continuum prediction G* = mu x coth x, x = (h/2) sqrt(i w zeta_A / mu).

    mu = G_aff = sqrt(3)/4 k, zeta_A = zeta times the node density 2/sqrt(3), h the height.
    At intermediate w (|x| >> 1, below the lattice cut-off) G* -> mu x, so G' ~ w^(1/2) with no
    disorder at all: shear diffuses in from the driven boundaries over a depth sqrt(mu / w zeta_A).
    The response is uniform in x, so a narrow periodic strip (``nx`` = 8) is exact and cheap.
    """
    net = na.generate.triangular(nx, ny, 1.0, kappa=0.0, seed=1)
    s = na.spectra(net, omega_w, drag=drag, solver="modal", nonaffinity=False)
    mu = s.G_aff
    h = s.drive.height
    x = 0.5 * h * np.sqrt(1j * np.asarray(omega_w) * drag * (2 / np.sqrt(3)) / mu)
    with np.errstate(over="ignore", invalid="ignore"):
        G = mu * x / np.tanh(x)
    return {
        "omega": np.asarray(omega_w),
        "G_storage_over_G_aff": s.G_storage_w / mu,
        "G_loss_over_G_aff": s.G_loss_w / mu,
        "continuum_G_storage_over_G_aff": G.real / mu,
        "continuum_G_loss_over_G_aff": G.imag / mu,
        "height": h,
        "G_aff": mu,
    }


def binned_taus(edges_e, density_b, n_dof: int) -> np.ndarray:
    """Pseudo relaxation times from a stored histogram (modes per decade / 2N on ``edges_e``):
    each bin's modes at the bin centre (the ensembles keep the 0.1-decade histogram, not the
    times; the bimodality verdict's kernel is 0.2 decades wide, so the binning shifts no peak by
    more than half a bin)."""
    e = np.asarray(edges_e, float)
    counts = np.rint(np.nan_to_num(np.asarray(density_b, float)) * np.diff(np.log10(e)) * n_dof).astype(int)
    return np.repeat(np.sqrt(e[1:] * e[:-1]), np.maximum(counts, 0))


def loglog_slope(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return float("nan"), float("nan")
    b, a = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
    return float(b), float(a)


def figure(nrows, ncols, **kw):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, constrained_layout=True, **kw)


def save(fig, path) -> Path:
    import matplotlib.pyplot as plt

    with na.files.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
