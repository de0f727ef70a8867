"""PNG figures of a run: moduli, non-affinity, relaxation times, IPR, and the network itself.

Matplotlib with the Agg backend, so figures are made without a screen. Symbols are mathtext
($\\omega$, $G'$, $G_\\mathrm{aff}$, $\\Gamma$, $\\tau$); where experimental units are given
(:class:`nonaffine.outputs.common.ExperimentalUnits`) a secondary axis shows rad/s, s or Pa.
Plots work for 2D and 3D networks (``r_nc`` of shape (N, 2) or (N, 3)); 3D is projected onto x-y.
"""

from __future__ import annotations

import numpy as np

from ..observables.moduli import NONAFFINITY_FLOOR
from ..util.atomic import atomic_path

GAFF = r"$G_\mathrm{aff}$"
MAX_MARKERS = 4000  # network.png: above this many nodes the bonds carry the colour, no markers
MAX_ARROWS = 1200  # network.png: at most this many arrows (a regular subsample of the nodes)
MIN_BIN_MODES = 5  # ipr_vs_tau.png: the mean line only through bins holding at least this many modes
ARROW_CLIP = 1.5  # network.png: arrows longer than this many key lengths are drawn at that length


def _figure(**kw):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt.subplots(**kw)


def _save(fig, path):
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _scaled_axis(ax, which, factor, label):
    """A secondary log axis on top (``which = "x"``) or right (``"y"``) equal to ``factor`` x value."""
    f = (lambda v: v * factor, lambda v: v / factor)
    sec = ax.secondary_xaxis("top", functions=f) if which == "x" else ax.secondary_yaxis("right", functions=f)
    (sec.set_xlabel if which == "x" else sec.set_ylabel)(label)
    return sec


def _power_of_ten(x: float) -> str:
    """``10^{k}`` (TeX) for an exact power of ten, else the number."""
    k = np.log10(x)
    return f"10^{{{int(round(k))}}}" if abs(k - round(k)) < 1e-12 else f"{x:g}"


def _omega_label(units):
    return r"$\omega$ (simulation units, $k/\zeta$)" if units is not None else r"$\omega$ (simulation units)"


# ------------------------------------------------------------------------------------ run
def plot_moduli(path, spectra, fit=None, title="", units=None):
    """G'/G_aff and G''/G_aff against omega, the affine line, the plateau G0, w* and the delta
    fit over its own window; right and top axes in Pa and rad/s when ``units`` are given."""
    fig, ax = _figure(figsize=(5.6, 4.3))
    w, Ga = spectra.omega_w, spectra.G_aff
    bulk = getattr(spectra, "nonaffinity_bulk_w", None) is not None  # the affine-solvent protocol's G_A
    name, sub = (r"$G_A$", "A") if bulk else (GAFF, r"\mathrm{aff}")
    ax.loglog(w, spectra.G_storage_w / Ga, "o-", ms=3, zorder=3, label=rf"$G'/G_{sub}$")
    ax.loglog(w, spectra.G_loss_w / Ga, "s--", ms=3, mfc="none", zorder=3, label=rf"$G''/G_{sub}$")
    ax.axhline(
        1.0,
        color="grey",
        lw=0.8,
        label=name + (" (affine modulus of the bulk protocol)" if bulk else " (affine modulus)"),
    )
    if fit is not None and np.isfinite(fit.delta):
        ws = np.logspace(np.log10(fit.fit_omega_min), np.log10(fit.fit_omega_max), 30)
        ax.loglog(
            ws,
            fit.G0 / Ga * (ws / fit.omega_star) ** fit.delta,
            "k-",
            lw=0.9,
            zorder=4,  # a thin line over the markers, which stay visible around it
            label=rf"fit $\propto\omega^{{{fit.delta:.2f}}}$ (over its window)",
        )
        ax.hlines(
            fit.G0 / Ga, w.min(), fit.omega_star, color="k", ls=":", lw=1, label=rf"$G_0$ = {fit.G0 / Ga:.2g} {name}"
        )
        ax.axvline(fit.omega_star, color="grey", lw=0.8, ls=":")
        ax.annotate(r" $\omega^*$", (fit.omega_star, 0.05), xycoords=("data", "axes fraction"), color="0.3")
    ax.set_xlabel(_omega_label(units))
    ax.set_ylabel(rf"$G/G_{sub}$")
    if units is not None:
        _scaled_axis(ax, "x", 1 / units.time_unit, r"$\omega$ (rad/s)")
        _scaled_axis(ax, "y", Ga * units.modulus_unit, r"$G$ (Pa)")
    ax.set_title(title or "storage and loss moduli", pad=26 if units is not None else 6)
    ax.legend(frameon=False, fontsize=8.5)
    _save(fig, path)


def plot_nonaffinity(path, spectra, title="", units=None, n_nodes=None):
    """Gamma(omega) (mean of ratios, and the weighted form) and, below, the nodes left out; for
    the affine-solvent protocol its Gamma_bulk (docs/conventions.md "Bulk protocol")."""
    if getattr(spectra, "nonaffinity_bulk_w", None) is not None:
        fig, ax = _figure(figsize=(5.6, 4.2))
        ax.loglog(
            spectra.omega_w,
            spectra.nonaffinity_bulk_w,
            "o-",
            ms=3,
            label=r"$\Gamma_\mathrm{bulk} = \sum_i |\delta U_i|^2 / (N \bar l^2)$ per unit strain",
        )
        ax.set_ylabel(r"non-affinity $\Gamma_\mathrm{bulk}$")
        ax.set_xlabel(_omega_label(units))
        ax.set_title(title or "non-affinity (affine-solvent protocol)")
        ax.legend(frameon=False, fontsize=7)
        return _save(fig, path)
    excl = spectra.n_excluded_w
    if excl is not None:
        fig, (ax, bx) = _figure(
            nrows=2, figsize=(5.6, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1.3], "hspace": 0.08}
        )
    else:
        fig, ax = _figure(figsize=(5.6, 4.2))
    w = spectra.omega_w
    ax.semilogx(w, spectra.nonaffinity_w, "o-", ms=3, label=r"$\Gamma$ = mean$_i\,|U_{iy}|^2/|U_i|^2$")
    if spectra.nonaffinity_weighted_w is not None:
        ax.semilogx(w, spectra.nonaffinity_weighted_w, "--", label=r"$\sum_i |U_{iy}|^2 / \sum_i |U_i|^2$")
    ax.set_ylabel(r"non-affinity $\Gamma$")
    ax.set_ylim(0, 1.02)
    if units is not None:
        _scaled_axis(ax, "x", 1 / units.time_unit, r"$\omega$ (rad/s)")
    ax.set_title(title or "non-affinity", pad=26 if units is not None else 6)
    ax.legend(frameon=False, fontsize=7)
    if excl is None:
        ax.set_xlabel(_omega_label(units))
    else:
        n = n_nodes if n_nodes is not None else spectra.drive.r_d.size // 2
        bx.semilogx(w, excl, "o-", ms=3, color="C3")
        bx.set_ylim(0, n * 1.05)
        bx.axhline(n, color="grey", lw=0.6)
        bx.annotate(
            f"all {n} nodes",
            (0.6, n),
            xycoords=("axes fraction", "data"),
            ha="center",
            va="top",
            fontsize=7,
            color="0.4",
        )
        bx.set_ylabel(f"nodes below\nthe cut (of {n})", fontsize=8)
        bx.set_xlabel(_omega_label(units))
        bx.text(
            0.02,
            0.9,
            rf"$|U_i| < {_power_of_ten(NONAFFINITY_FLOOR)}\,\max_j |U_j|$: weight below 1/2 in $\Gamma$",
            transform=bx.transAxes,
            fontsize=7,
            va="top",
        )
    _save(fig, path)


def plot_relaxation(path, hist, tau_m="auto", extra=(), title="", n_floppy=None, units=None):
    """The density of relaxation times in log tau on log-log axes, the floppy count stated, and
    tau_m (:func:`observables.main_peak`) marked where the density has an interior maximum."""
    from ..observables import moduli as obs

    if isinstance(tau_m, str):
        tau_m = obs.main_peak(hist)
    fig, ax = _figure(figsize=(5.6, 4.3))
    pos = lambda v: np.where(np.asarray(v) > 0, v, np.nan)  # noqa: E731  (empty bins: no line on log axes)
    ax.stairs(pos(hist.values), hist.edges, baseline=None, lw=1.4, label="modes")
    for i, (label, h) in enumerate(extra):
        ax.stairs(pos(h.values), h.edges, baseline=None, lw=1, ls="--", color=f"C{i + 1}", label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    if tau_m is not None:
        ax.axvline(tau_m, color="k", ls=":", lw=1, label=rf"$\tau_m$ = {tau_m:.3g} (interior maximum)")
    note = []
    if tau_m is None:
        note.append(r"no interior peak: the density is highest at the band edge")
    if n_floppy is not None:
        note.append(rf"{n_floppy} floppy modes ($\lambda = 0$, $\tau = \infty$) not shown")
    if note:
        ax.text(0.98, 0.97, "\n".join(note), transform=ax.transAxes, ha="right", va="top", fontsize=7)
    ax.set_xlabel(r"relaxation time $\tau = \zeta/\lambda$ (simulation units)")
    ax.set_ylabel(r"$P(\log_{10}\tau)$: " + (hist.label or "modes per decade").replace("tau", r"$\tau$"), fontsize=8)
    if units is not None:
        _scaled_axis(ax, "x", units.time_unit, r"$\tau$ (s)")
    ax.set_title(title or "distribution of relaxation times", pad=26 if units is not None else 6)
    ax.legend(frameon=False, fontsize=7, loc="lower left")
    _save(fig, path)


def plot_ipr(path, modes, binned, title="", units=None):
    fig, ax = _figure(figsize=(5.6, 4.3))
    ok = np.isfinite(modes.tau_a)
    ax.loglog(modes.tau_a[ok], modes.ipr_a[ok], ".", ms=2, alpha=0.4, label="modes", rasterized=True)
    counts = np.histogram(modes.tau_a[ok], bins=binned.edges)[0]
    mean = np.where(counts >= MIN_BIN_MODES, binned.values, np.nan)  # a mean of 1-4 modes is noise
    ax.loglog(binned.centres, mean, "k-", label=f"mean per bin (bins of at least {MIN_BIN_MODES} modes)")
    ax.axhline(1.0 / modes.n_nodes, color="grey", lw=0.6, ls=":", label=r"$1/N$ (uniform)")
    ax.set_xlabel(r"relaxation time $\tau$ (simulation units)")
    ax.set_ylabel(r"IPR $= \sum_i |h_i|^4$, $\sum_i |h_i|^2 = 1$ ($h_i$: node $i$'s part)", fontsize=8)
    if units is not None:
        _scaled_axis(ax, "x", units.time_unit, r"$\tau$ (s)")
    ax.set_title(title or "localisation of modes", pad=26 if units is not None else 6)
    ax.legend(frameon=False, fontsize=7)
    _save(fig, path)


def network_picture(net, U_d):
    """Positions (N, 2), bond segments (B, 2, 2), |U_y|^2/|U|^2 (N,) and the non-affine part
    of Re U (N, 2), all projected onto x-y for 3D networks."""
    r_full = np.asarray(net.r_nc, float)
    dim = r_full.shape[1]
    r = r_full[:, :2]
    d = np.asarray(net.bond_vectors())[:, :2]
    seg = np.stack([r[net.i_b], r[net.i_b] + d], axis=1)
    U = np.asarray(U_d).reshape(-1, dim)
    mag2 = (np.abs(U) ** 2).sum(axis=1)
    perp2 = (np.abs(U[:, 1:]) ** 2).sum(axis=1)  # transverse to the drive: y (and z in 3D)
    ratio = np.where(mag2 > 0, perp2 / np.where(mag2 > 0, mag2, 1), 0.0)
    # non-affine part of the in-phase displacement: subtract the affine shear gamma' (y - Y_M)
    y_mid = 0.5 * (r[net.top_n, 1].mean() + r[net.bottom_n, 1].mean())
    top = net.top_n
    g = np.mean(U[top, 0].real / (r[top, 1] - y_mid))
    na = U.real[:, :2].copy()
    na[:, 0] -= g * (r[:, 1] - y_mid)
    return r, seg, ratio, na


def _one_per_cell(r, cell):
    """Indices of one node per square cell of side ``cell`` (a spatially even subsample)."""
    ij = np.floor((r - r.min(axis=0)) / cell).astype(np.int64)
    key = ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]
    return np.sort(np.unique(key, return_index=True)[1])


def plot_network(path, net, U_d, omega, title="", max_markers=MAX_MARKERS, max_arrows=MAX_ARROWS):
    """Bonds thin (coloured by the mean |U_y|^2/|U|^2 of their nodes above ``max_markers``
    nodes, else grey with coloured node markers), arrows Re U minus the affine shear (a regular
    subsample of at most ``max_arrows``), a colour bar and an arrow key. Rasterised."""
    from matplotlib.collections import LineCollection

    r, seg, ratio, na = network_picture(net, U_d)
    n = r.shape[0]
    fig, ax = _figure(figsize=(6.4, 6))
    many = n > max_markers
    lw = float(np.clip(60.0 / np.sqrt(max(len(seg), 1)), 0.15, 0.8))
    if many:
        lc = LineCollection(
            seg, array=0.5 * (ratio[net.i_b] + ratio[net.j_b]), cmap="viridis", linewidths=lw, rasterized=True
        )
        lc.set_clim(0, 1)
        ax.add_collection(lc)
        mappable, what = lc, "bond colour: mean over its two nodes"
    else:
        ax.add_collection(LineCollection(seg, colors="0.75", linewidths=lw, rasterized=True))
        mappable = ax.scatter(
            r[:, 0],
            r[:, 1],
            c=ratio,
            s=float(np.clip(4000 / n, 1, 12)),
            cmap="viridis",
            vmin=0,
            vmax=1,
            zorder=3,
            linewidths=0,
            rasterized=True,
        )
        what = "node colour"
    extent = float(max(np.ptp(r[:, 0]), np.ptp(r[:, 1]), 1e-300))
    sel = _one_per_cell(r, extent / np.sqrt(max_arrows)) if n > max_arrows else np.arange(n)
    mag = np.hypot(na[:, 0], na[:, 1])
    ref = float(np.percentile(mag, 95)) or float(mag.max()) or 1.0
    key = float(f"{ref:.1g}")
    scale = ref / (extent / np.sqrt(sel.size))  # the 95th percentile arrow: the arrows' mean spacing
    clip = np.minimum(1.0, ARROW_CLIP * ref / np.where(mag > 0, mag, 1.0))[sel, None]  # outliers: capped
    n_clipped = int((clip < 1).sum())
    q = ax.quiver(
        r[sel, 0],
        r[sel, 1],
        na[sel, 0] * clip[:, 0],
        na[sel, 1] * clip[:, 0],
        angles="xy",
        scale_units="xy",
        scale=scale,
        width=0.0022,
        color="crimson",
        zorder=4,
    )
    ax.quiverkey(
        q,
        0.80,
        1.015,
        key,
        f"key: {key:g} length units",
        labelpos="W",
        coordinates="axes",
        fontproperties={"size": 7},
    )
    fig.colorbar(
        mappable,
        ax=ax,
        shrink=0.75,
        label=(r"$|U_y|^2/|U|^2$" if np.asarray(net.r_nc).shape[1] == 2 else r"$(|U_y|^2+|U_z|^2)/|U|^2$")
        + " ("
        + what
        + ")",
    )
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_xlabel(r"$x$ (length units)")
    ax.set_ylabel(r"$y$ (length units)")
    proj = ", projected onto x-y" if np.asarray(net.r_nc).shape[1] == 3 else ""
    arrows = f"on {sel.size} of the nodes (one per cell)" if sel.size < n else "on every node"
    arrows = "Re U minus the affine shear, " + arrows
    if n_clipped:
        arrows += f", {n_clipped} longer than {ARROW_CLIP:g} keys drawn at that length"
    head = rf"in-phase displacement at $\omega$ = {omega:.3g} ({n} nodes{proj})"
    ax.set_title(title or f"{head}\narrows: {arrows}", fontsize=9, pad=22)
    _save(fig, path)


# ------------------------------------------------------------------------------ ensembles
def time_label(mcs) -> str:
    k = np.log(mcs) / np.log(4) if mcs > 0 else 0.0
    return rf"$t = 4^{{{int(round(k))}}}$ MCS" if mcs > 0 and abs(k - round(k)) < 1e-9 else f"t = {mcs} MCS"


def _group_label(key, c=None):
    xi, mcs = key
    s = rf"$\xi$ = {xi:g}, {time_label(mcs)}"
    if c is not None:
        nf = int(c.get("n_failed", 0))
        s += f" (n = {c['n_members']}" + (f" of {c['n_members'] + nf}, {nf} failed)" if nf else ")")
    return s


def band(ax, x, c, name, color, *, log=True, label=None, fmt="o-", fill=True, **kw):
    """Median over members and the shaded 16-84 % quantile band (log axes stay meaningful);
    falls back to mean and std where the members are not given. Where fewer members than the
    group's count have a value at a point, that count is written next to it."""
    m = c.get(f"{name}_members")
    if m is None or len(m) == 0:
        mid = np.asarray(c[f"{name}_mean"], float)
        sd = np.asarray(c[f"{name}_std"], float)
        lo, hi = (
            (mid / np.exp(sd / np.where(mid > 0, mid, np.nan)), mid * np.exp(sd / np.where(mid > 0, mid, np.nan)))
            if log
            else (mid - sd, mid + sd)
        )
        n = None
    else:
        m = np.asarray(m, float)  # zeros (an empty bin of a density) are data; NaN is "no value"
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lo, mid, hi = np.nanpercentile(m, [16, 50, 84], axis=0)
        n = np.isfinite(m).sum(axis=0)
    if log:  # non-positive values have no place on a log axis: left out of the line and the band
        lo, mid, hi = (np.where(v > 0, v, np.nan) for v in (lo, mid, hi))
    line = ax.plot(x, mid, fmt, color=color, label=label, **kw)[0]
    if fill:
        ax.fill_between(x, lo, hi, color=color, alpha=0.18, lw=0)
    if n is not None:
        few = (n < c["n_members"]) & (n > 0)
        for xi, yi, ni in zip(np.asarray(x)[few][::3], mid[few][::3], n[few][::3]):
            if np.isfinite(yi):
                ax.annotate(str(ni), (xi, yi), fontsize=5, color=color, xytext=(2, 2), textcoords="offset points")
    return line


ENSEMBLE_NOTE = "line: median over members; band: 16-84 % of members; small numbers: members with a value"


def _colours(n):
    """Distinct colours for ``n`` groups: the default cycle up to 10, a colour map beyond."""
    if n <= 10:
        return [f"C{i}" for i in range(n)]
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0, 0.92, n)]


def _finish_ensemble(fig, ax, title, note):
    ax.set_title(title, fontsize=10)
    fig.text(0.01, -0.01, ENSEMBLE_NOTE + ("; " + note if note else ""), fontsize=6, va="top")
    ax.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def plot_ensemble_moduli(path, curves, units, title=""):
    """Median G'/G_aff (filled) and G''/G_aff (open) against omega in rad/s, 16-84 % bands."""
    fig, ax = _figure(figsize=(7.2, 4.5))
    for col, (key, c) in zip(_colours(len(curves)), curves):
        w = c["omega_rad_per_s"]
        band(ax, w, c, "G_storage_over_G_aff", col, ms=3, label=_group_label(key, c))
        band(ax, w, c, "G_loss_over_G_aff", col, fmt="s--", ms=3, mfc="none", fill=False)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.axhline(1.0, color="grey", lw=0.6, label=GAFF)
    ax.set_xlabel(r"$\omega$ (rad/s)")
    ax.set_ylabel(r"$G/G_\mathrm{aff}$")
    _finish_ensemble(fig, ax, title or r"ensemble moduli: $G'$ filled, $G''$ open", "")
    _save(fig, path)


def plot_ensemble_nonaffinity(path, curves, units, title=""):
    fig, ax = _figure(figsize=(7.2, 4.5))
    for col, (key, c) in zip(_colours(len(curves)), curves):
        band(ax, c["omega_rad_per_s"], c, "nonaffinity", col, log=False, ms=3, label=_group_label(key, c))
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(r"$\omega$ (rad/s)")
    ax.set_ylabel(r"non-affinity $\Gamma$")
    _finish_ensemble(fig, ax, title or "ensemble non-affinity", "")
    _save(fig, path)


def plot_ensemble_relaxation(path, curves, units, title=""):
    """Relaxation-time densities (modes per decade / 2N); dashed: bending off (kappa = 0)."""
    fig, ax = _figure(figsize=(7.2, 4.5))
    any0 = False
    for col, (key, c) in zip(_colours(len(curves)), curves):
        t = c["tau_s"]
        band(ax, t, c, "relaxation", col, fmt="-", lw=1.2, label=_group_label(key, c))
        if np.isfinite(c["relaxation_kappa0_mean"]).any():
            any0 = True
            band(ax, t, c, "relaxation_kappa0", col, fmt="--", lw=1, fill=False)
    ax.set_xscale("log")
    ax.set_yscale("log")  # the slow tail is orders of magnitude below the fast peak
    ax.set_xlabel(r"relaxation time $\tau$ (s)")
    ax.set_ylabel(r"$P(\log_{10}\tau)$: modes per decade / $2N$")
    _finish_ensemble(
        fig,
        ax,
        title or "ensemble distribution of relaxation times" + (r" (dashed: $\kappa = 0$)" if any0 else ""),
        "floppy modes (tau = inf) not drawn, but counted in 2N",
    )
    _save(fig, path)


def plot_ensemble_ipr(path, curves, units, title=""):
    fig, ax = _figure(figsize=(7.2, 4.5))
    for col, (key, c) in zip(_colours(len(curves)), curves):
        band(ax, c["tau_s"], c, "participation", col, ms=3, label=_group_label(key, c))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"relaxation time $\tau$ (s)")
    ax.set_ylabel(r"participation ratio $1/(N\,\mathrm{IPR})$ (high: delocalised)")
    _finish_ensemble(fig, ax, title or r"ensemble localisation of modes, per $\tau$ bin", "")
    _save(fig, path)
