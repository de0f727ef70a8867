"""PNG figures of a prestrain sweep (docs/prestrain.md): the stiffening K(gamma)/K(0) and
sigma(gamma), G'(w) and G''(w) one curve per state, the non-affinity against strain.

Log axes drop the points where the value is zero, negative or not finite (the strain 0 of
state 0, a zero stress, a failed state's NaN); flagged states (status other than "ok") are
drawn as open markers.
"""

from __future__ import annotations

import numpy as np

from .figures import _figure, _omega_label, _save


def _positive(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    return keep


def _points(ax, x, y, flagged, **kw):
    """A log-log line through the positive points, flagged ones as open markers."""
    keep = _positive(x, y)
    x, y, flagged = np.asarray(x, float)[keep], np.asarray(y, float)[keep], np.asarray(flagged, bool)[keep]
    (line,) = ax.loglog(x, y, "-", **kw)
    ax.tick_params(axis="x", which="minor", labelsize=7, labelrotation=35)  # narrow ranges label minor ticks
    ax.loglog(x[~flagged], y[~flagged], "o", ms=3.5, color=line.get_color())
    if flagged.any():
        ax.loglog(x[flagged], y[flagged], "o", ms=5, mfc="none", color=line.get_color(), label="flagged state")
    return int(keep.sum())


def plot_stiffening(path, result, title: str = "") -> None:
    """K(gamma)/K(0) (left) and sigma(gamma) (right) on log axes."""
    cols = result.columns()
    g, K, sig = cols["strain"], cols["differential_modulus"], cols["shear_stress"]
    flagged = np.array([s != "ok" for s in cols["status"]])
    K0 = K[0] if K.size and np.isfinite(K[0]) and K[0] > 0 else None
    fig, (ax, bx) = _figure(ncols=2, figsize=(10.4, 4.0), gridspec_kw={"wspace": 0.38})
    n = _points(ax, g, K / K0 if K0 else K, flagged, color="C0")
    ax.set_xlabel(r"strain $\gamma$")
    ax.set_ylabel(r"$K(\gamma)/K(0)$" if K0 else r"$K(\gamma)$ (simulation units; $K(0) \leq 0$)")
    ax.set_title(f"differential modulus ({n} states on log axes)")
    if K0:
        ax.axhline(1.0, color="grey", lw=0.8)
    m = _points(bx, g, sig, flagged, color="C3")
    bx.set_xlabel(r"strain $\gamma$")
    bx.set_ylabel(r"shear stress $\sigma$ (simulation units)")
    bx.set_title(f"stress ({m} states with $\\sigma > 0$)")
    for a in (ax, bx):
        if flagged.any():
            a.legend(frameon=False, fontsize=7)
    if title:
        fig.suptitle(title)
    _save(fig, path)


def plot_state_moduli(path, result, title: str = "") -> None:
    """G'(w) (solid) and G''(w) (dashed) about each state with a response, coloured by strain."""
    import matplotlib as mpl

    done = [(st.strain, sp) for st, sp in zip(result.states, result.spectra) if sp is not None]
    fig, ax = _figure(figsize=(6.2, 4.5))
    g = np.array([s for s, _ in done], float)
    norm = mpl.colors.Normalize(vmin=g.min() if g.size else 0.0, vmax=g.max() if g.size and g.max() > 0 else 1.0)
    cmap = mpl.colormaps["viridis"]
    for strain, sp in done:
        c = cmap(norm(strain))
        w = sp.omega_w
        for y, ls in ((sp.G_storage_w, "-"), (sp.G_loss_w, "--")):
            keep = _positive(w, y)
            ax.loglog(w[keep], y[keep], ls, color=c, lw=1.2)
    ax.plot([], [], "k-", label="$G'$")
    ax.plot([], [], "k--", label="$G''$")
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    sm = mpl.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label=r"strain $\gamma$ of the state")
    ax.set_xlabel(_omega_label(None))
    ax.set_ylabel(r"$G', G''$ (simulation units)")
    ax.set_title(title or f"moduli about each strained state ({len(done)} states)")
    _save(fig, path)


def plot_sweep_nonaffinity(path, result, title: str = "") -> None:
    """The differential non-affinity |u*|^2 / (N lbar^2) against strain, log axes."""
    cols = result.columns()
    flagged = np.array([s != "ok" for s in cols["status"]])
    fig, ax = _figure(figsize=(5.6, 4.2))
    y = cols["nonaffinity_differential"]
    n = _points(ax, cols["strain"], y, flagged, color="C2")
    if y.size and np.isfinite(y[0]) and y[0] > 0:
        ax.axhline(y[0], color="grey", lw=0.8, ls=":", label=f"strain 0: {y[0]:.3g}")
        ax.legend(frameon=False, fontsize=7)
    ax.set_xlabel(r"strain $\gamma$")
    ax.set_ylabel(r"non-affinity $|u^*|^2 / (N \bar l^2)$")
    ax.set_title(title or f"differential non-affinity ({n} states on log axes)")
    _save(fig, path)


__all__ = ["plot_state_moduli", "plot_stiffening", "plot_sweep_nonaffinity"]
