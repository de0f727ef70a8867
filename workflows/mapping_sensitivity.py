"""Sensitivity of the fibre mapping to the welded braces' stiffness (issue 25, docs/preregistration.md).

The study fixed in docs/preregistration.md, run as written: per seed one Monte Carlo run
(theta = 0.525, xi = 10, rejection-free kernel) with snapshots at t = 4^6 and 4^9; each snapshot
mapped welded (``dangling = "keep"``, E_f = 1) at ``brace_scale = 1`` with decoupled bundles and
its rigid part taken **once**; the 8 grid points (``brace_scale`` 1, 0.3, 0.1, 0.03 x coupled /
decoupled bundles) are that node set with their own constants (``na.generate.with_brace_scale``;
the coupled bundles by the coupled mapping restricted to the same nodes). Every grid network gets
G'(w), G''(w) (balanced drive, 61 frequencies 1e-9..1e2, rtol 1e-6, the route ``auto`` picks),
the fit (G0, w* two ways, delta) and the relaxation-time histogram (1e-2..1e8, 100 bins: dense
up to 6,000 dof, else KPM with the 300 slowest modes exact, as the ensembles do); beside it
today's kappa = 0 control (bending off, braces kept at their brace_scale) and the pure control
(``na.generate.central_force_control``: bending and braces off, central forces of the segments
only, floppy modes counted exactly by inertia). Both controls do not depend on the bundle law
(bending is off), the pure one not on brace_scale either: each is computed once per snapshot
(and brace_scale) and shared, which changes no number.

Seeds (preregistration section 2): L = 128: 1001.., L = 256: 2001..; a seed counts when both of
its snapshots have a rigid spanning part; the next seeds are added until 10 count (up to
1030 / 2030). The points run in the preregistered order (decoupled 1, 0.1, 0.03, 0.3, then
coupled 1, 0.1, 0.03, 0.3), each whole (all seeds, both ages, both controls) before the next;
after each, the outputs are rewritten for the points done, and a grid with fewer than 8 is named
a reduced grid in every file.

    python workflows/mapping_sensitivity.py --quick --out OUT   # L = 40, 3 seeds (not study data; ~1 min)
    python workflows/mapping_sensitivity.py --out OUT           # the study: L = 128, seeds 1001..
    python workflows/mapping_sensitivity.py --size 256 --points decoupled:0.03 --out OUT   # one point at L = 256

Members are stored in OUT/members_L<size> (one file each; a killed run resumes; a store made with
other settings is refused); ``--stored`` writes the outputs of what is stored. Writes
OUT/mapping_sensitivity[_L<size>].csv (one row per point and age: the preregistered columns),
..._verdicts.csv (t interval, verdict words, significance, secondary numbers, the L = 256
point of section 6) and ....png (each outcome against brace_scale).
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

import nonaffine as na

sys.path.insert(0, str(Path(__file__).parent))
from _mapping_sensitivity_report import write_outputs  # noqa: E402

A, N = na.analysis, na.numerics
THETA, XI, KERNEL = 0.525, 10.0, "rejection-free"
TIMES = (4**6, 4**9)
OMEGA = np.logspace(-9, 2, 61)
RTOL = 1e-6
TAU_EDGES = np.logspace(-2, 8, 101)
DENSE_MAX_DOF, SLOW_MODES = 6000, 300  # the ensembles' rule (docs/solvers.md, ENSEMBLE_DENSE_MAX_DOF)
ORDER = tuple((b, s) for b in ("decoupled", "coupled") for s in (1.0, 0.1, 0.03, 0.3))  # section 8
MODES = {  # first seed, last seed the replacement rule may reach, seeds that must count
    "quick": dict(size=40, first=1, last=8, count=3),
    128: dict(size=128, first=1001, last=1030, count=10),
    256: dict(size=256, first=2001, last=2030, count=10),
}
FORMAT = 1


def settings(size: int) -> dict:
    """Everything that determines a member: a store made with other settings is refused."""
    return dict(
        format=FORMAT,
        size=size,
        theta=THETA,
        xi=XI,
        kernel=KERNEL,
        times=list(TIMES),
        mapping="fibre, crosslink welded, dangling keep, E_f 1; rigid part at brace_scale 1, decoupled",
        omega=[float(OMEGA[0]), float(OMEGA[-1]), int(OMEGA.size)],
        rtol=RTOL,
        tau_edges=[float(TAU_EDGES[0]), float(TAU_EDGES[-1]), int(TAU_EDGES.size - 1)],
        dense_max_dof=DENSE_MAX_DOF,
        slow_modes=SLOW_MODES,
        balance=True,
        solver="auto",
    )


def open_store(out: Path, size: int) -> Path:
    store = out / f"members_L{size}"
    for sub in ("bases", "grid", "controls"):
        (store / sub).mkdir(parents=True, exist_ok=True)
    want = settings(size)
    path = store / "settings.json"
    if path.exists():
        have = json.loads(path.read_text())
        if have != want:
            diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
            raise na.InputError(f"{store}: made with other settings ({', '.join(diff)}); use a fresh --out")
    else:
        na.files.atomic_write_text(path, json.dumps(want, indent=1) + "\n")
    return store


def _save(path: Path, data: dict) -> None:
    with na.files.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **{k: np.asarray(v) for k, v in data.items()})


def _load(path: Path) -> dict:
    with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
        return {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ------------------------------------------------------------------ one node set per snapshot
def base_networks(snap):
    """(decoupled, coupled) welded networks of one snapshot at brace_scale = 1 on one node set:
    the rigid part of the decoupled one (NetworkError when nothing rigid spans), and the coupled
    mapping restricted to those nodes (only the bundles' c differs)."""
    opts = dict(crosslink="welded", dangling="keep", E_f=1.0)
    dec = na.generate.map_snapshot(snap, "fibre", bundle="decoupled", rigid=True, **opts)
    full = na.generate.map_snapshot(snap, "fibre", bundle="coupled", **opts)
    cou = full.subnetwork(np.isin(full.atom_id_n, dec.atom_id_n))
    same = ("atom_id_n", "r_nc", "i_b", "j_b", "k_b", "i_t", "j_t", "k_t", "top_n", "bottom_n")
    if not all(np.array_equal(getattr(dec, f), getattr(cou, f)) for f in same):
        raise RuntimeError(f"seed {snap.seed}, t {snap.mcs}: the coupled network is not on the decoupled node set")
    return dec, cou


def base(store: Path, size: int, seed: int) -> dict:
    """{t: (decoupled, coupled) or the reason it failed} of one seed, from the store or computed."""
    path = store / "bases" / f"s{seed}.pkl"
    if path.exists():
        with open(path, "rb") as fh:
            return pickle.load(fh)
    t0 = time.process_time()
    snaps = na.generate.peptide_snapshots(size, THETA, XI, list(TIMES), seed=seed, kernel=KERNEL)
    rec = {}
    for snap in snaps:
        try:
            rec[int(snap.mcs)] = base_networks(snap)
        except na.NonaffineError as exc:
            rec[int(snap.mcs)] = f"{type(exc).__name__}: {exc}"
    with na.files.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        pickle.dump(rec, fh)
    what = ", ".join(f"t {t}: {v[0].n_nodes} nodes" if isinstance(v, tuple) else f"t {t}: {v}" for t, v in rec.items())
    _say(f"seed {seed}: {what} ({time.process_time() - t0:.0f} CPU s)")
    return rec


def counting_seeds(store: Path, mode: dict, *, compute: bool = True) -> tuple[list, list]:
    """(seeds that count, seeds that do not), by the replacement rule of section 2; without
    ``compute``, from the stored seeds only (up to the first one not stored)."""
    good, bad = [], []
    for seed in range(mode["first"], mode["last"] + 1):
        if len(good) >= mode["count"] or not (compute or (store / "bases" / f"s{seed}.pkl").exists()):
            break
        rec = base(store, mode["size"], seed)
        (good if all(isinstance(v, tuple) for v in rec.values()) else bad).append(seed)
    return good, bad


# --------------------------------------------------------------------------- the analyses
def _per_decade(tau_a, n_dof: int) -> np.ndarray:
    counts, _ = np.histogram(tau_a[np.isfinite(tau_a)], bins=TAU_EDGES)
    return counts / n_dof / np.diff(np.log10(TAU_EDGES))


def grid_member(net, mcs: int) -> dict:
    """Spectra, fit and relaxation-time histogram of one grid network (the ensemble member's numbers)."""
    t0 = time.process_time()
    H = N.assemble_hessian(net)
    sp, basis = na.compute_spectra(net, OMEGA, balance=True, rtol=RTOL, hessian=H)
    n = net.n_dof
    if n <= DENSE_MAX_DOF:
        lam = (basis if basis is not None else N.decompose(H, vectors=False)).lambda_a
        tau = A.relaxation_times(lam, 1.0)
        hist, n_floppy, route = _per_decade(tau, n), int(np.count_nonzero(~np.isfinite(tau))), "dense"
    else:
        _, slow = na.compute_slow_modes(net, min(SLOW_MODES, n // 4), hessian=H)
        d = N.relaxation_time_density(
            H,
            edges=TAU_EDGES,
            slow_lambda_a=slow.lambda_a,
            slow_floppy_a=slow.floppy_a,
            lambda_max=slow.lambda_max,
        )
        hist, n_floppy, route = d.counts_b / n / np.diff(np.log10(TAU_EDGES)), int(slow.floppy_a.sum()), "kpm"
    fit = sp.fit()
    u = A.units_comparison(sp.omega_w, sp.G_storage_w, mcs=mcs)
    return dict(
        n_nodes=net.n_nodes,
        n_dof=n,
        G_aff=sp.G_aff,
        G0=fit.G0,
        omega_star=fit.omega_star,
        omega_star_rise=u.omega_star_rise,
        delta=fit.delta,
        ratio_fit=u.ratio_fit,
        ratio_rise=u.ratio_rise,
        G_storage_w=sp.G_storage_w,
        G_loss_w=sp.G_loss_w,
        nonaffinity_w=sp.nonaffinity_w,
        relaxation_b=hist,
        n_floppy=n_floppy,
        route=route,
        solver=sp.info.solver,
        error_estimate=sp.info.error_estimate,
        cpu_seconds=time.process_time() - t0,
    )


def control_member(H0, n: int, *, exact_count: bool) -> dict:
    """Histogram of a kappa = 0 control (floppy modes left out of every finite-tau band).
    Dense up to DENSE_MAX_DOF, else KPM with the floppy modes counted by inertia and removed;
    ``exact_count`` (the pure control): the inertia count also on the dense route, and the
    lowest that many modes taken as the floppy ones."""
    t0 = time.process_time()
    count = N.count_floppy(H0) if (exact_count or n > DENSE_MAX_DOF) else None
    if n <= DENSE_MAX_DOF:
        b = N.decompose(H0, vectors=False)
        lam = np.sort(b.lambda_a)
        n_dense = int(b.floppy_a.sum())
        nf = count.n_floppy if count is not None else n_dense
        lam[:nf] = 0.0
        tau = A.relaxation_times(lam, 1.0)
        hist, route = _per_decade(tau, n), "dense"
    else:
        d = N.relaxation_time_density(H0, edges=TAU_EDGES, floppy=count)
        hist, nf, n_dense, route = d.counts_b / n / np.diff(np.log10(TAU_EDGES)), count.n_floppy, -1, "kpm"
    return dict(
        relaxation_b=hist,
        n_floppy=nf,
        n_floppy_dense=n_dense,
        n_dof=n,
        route=route,
        cpu_seconds=time.process_time() - t0,
    )


def _cached(path: Path, make) -> dict:
    """The stored member at ``path``, or ``make()`` stored there; a NonaffineError is stored as a
    failed member (``ok`` 0 and its message), left out of the outcomes and counted."""
    if path.exists():
        return _load(path)
    try:
        m = {"ok": 1, **make()}
    except na.NonaffineError as exc:
        m = {"ok": 0, "message": f"{type(exc).__name__}: {exc}"}
        _say(f"{path.name}: failed: {m['message']}")
    _save(path, m)
    return m


def run_point(store: Path, size: int, seeds, point) -> bool:
    """Every member of one grid point (all seeds, both ages, both controls) into the store;
    True when any was computed now."""
    bundle, s = point
    computed = False
    for seed in seeds:
        rec = base(store, size, seed)
        for t in TIMES:
            dec, cou = rec[t]
            key = f"t{t}_s{seed}"
            net = na.generate.with_brace_scale(dec if bundle == "decoupled" else cou, s)
            p = store / "grid" / f"{bundle}_b{s:g}_{key}.npz"
            fresh = not p.exists()
            computed = computed or fresh
            m = _cached(p, lambda: grid_member(net, t))  # noqa: B023
            braces = na.generate.with_brace_scale(dec, s)
            cb = _cached(
                store / "controls" / f"braces_b{s:g}_{key}.npz",
                lambda: control_member(N.assemble_hessian(braces, bending_scale=0.0), dec.n_dof, exact_count=False),  # noqa: B023
            )
            cp = _cached(
                store / "controls" / f"pure_{key}.npz",
                lambda: control_member(
                    N.assemble_hessian(na.generate.central_force_control(dec)), dec.n_dof, exact_count=True
                ),  # noqa: B023
            )
            if fresh and m["ok"] and cb["ok"] and cp["ok"]:
                _say(
                    f"{bundle} x {s:g}, seed {seed}, t {t}: {m['n_dof']} dof ({m['route']}, {m['solver']}), "
                    f"G0/G_aff {m['G0'] / m['G_aff']:.3g}, floppy at kappa = 0: {cb['n_floppy']} braces kept, "
                    f"{cp['n_floppy']} pure; {m['cpu_seconds']:.0f} CPU s"
                )
    return computed


def load_point(store: Path, seeds, point) -> dict | None:
    """{(seed, t): (grid member, braces control, pure control)} of a complete point, else None."""
    bundle, s = point
    out = {}
    for seed in seeds:
        for t in TIMES:
            key = f"t{t}_s{seed}"
            paths = (
                store / "grid" / f"{bundle}_b{s:g}_{key}.npz",
                store / "controls" / f"braces_b{s:g}_{key}.npz",
                store / "controls" / f"pure_{key}.npz",
            )
            if not all(p.exists() for p in paths):
                return None
            out[(seed, t)] = tuple(_load(p) for p in paths)
    return out


def parse_points(text: str | None) -> tuple:
    if not text:
        return ORDER
    want = []
    for item in text.split(","):
        b, _, s = item.partition(":")
        try:
            point = (b.strip(), float(s))
        except ValueError:
            raise na.InputError(f"--points: {item!r} is not bundle:brace_scale") from None
        if point not in ORDER:
            raise na.InputError(
                f"--points: {item!r} is not a grid point (bundle coupled/decoupled, brace_scale 1, 0.3, 0.1, 0.03)"
            )
        want.append(point)
    return tuple(p for p in ORDER if p in want)  # always in the preregistered order


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="L = 40, 3 counting seeds from 1 (not study data)")
    p.add_argument("--size", type=int, choices=(128, 256), default=128, help="lattice size of the study [128]")
    p.add_argument("--points", help="comma-separated bundle:brace_scale (default: all 8, preregistered order)")
    p.add_argument("--stored", action="store_true", help="compute nothing: write the outputs of the stored points")
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output folder")
    args = p.parse_args(argv)
    try:
        na.files.check_output_dir(args.out)
        points = parse_points(args.points)
        mode = MODES["quick" if args.quick else args.size]
        out = Path(args.out)
        out.mkdir(exist_ok=True)
        store = open_store(out, mode["size"])
    except na.InputError as exc:
        p.exit(2, f"nonaffine: error: {exc}\n")
    tag = "" if mode["size"] == 128 and not args.quick else f"_L{mode['size']}"
    seeds, bad = counting_seeds(store, mode, compute=not args.stored)
    _say(f"counting seeds: {seeds}; not counting (no rigid part at one age): {bad or 'none'}")
    done, files, stale = {}, [], False
    for point in points:
        fresh = False if args.stored else run_point(store, mode["size"], seeds, point)
        members = load_point(store, seeds, point)
        if members is None:
            continue
        done[point] = members
        stale = True
        if fresh:  # a point just completed: the outputs of the points done so far, at once
            files, stale = write_outputs(out, tag, mode, seeds, bad, done, TIMES, TAU_EDGES, ORDER), False
            _say(f"point {point[0]} x {point[1]:g} complete; outputs written for {len(done)} points")
    if stale:
        files = write_outputs(out, tag, mode, seeds, bad, done, TIMES, TAU_EDGES, ORDER)
    for f in files:
        print(f, flush=True)
    if not done:
        _say("mapping_sensitivity: no grid point complete")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
