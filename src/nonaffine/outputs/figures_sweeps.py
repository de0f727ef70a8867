"""The figure of a prestrain ensemble (docs/prestrain.md, "Ensembles"): the members' K(gamma)
and their mean on log axes (points where K <= 0 or NaN dropped), each member's gamma_c as a tick
and the mean gamma_c as a dashed line; below, d ln K / d ln gamma of the mean curve."""

from __future__ import annotations

import numpy as np

from .figures import _figure, _save


def plot_sweep_ensemble(path, strain, K_members, gamma_c, title: str = "") -> None:
    """``K_members`` (members, strains) with NaN where a member has no value."""
    from ..observables.stiffening import log_slope

    g = np.asarray(strain, float)
    K = np.asarray(K_members, float)
    fig, (ax, bx) = _figure(nrows=2, figsize=(6.4, 7.0), sharex=True, gridspec_kw={"hspace": 0.08})
    for row in K:
        keep = (g > 0) & np.isfinite(row) & (row > 0)
        ax.loglog(g[keep], row[keep], "-", color="0.7", lw=0.7)
    with np.errstate(all="ignore"):
        mean = np.nanmean(np.where(K > 0, K, np.nan), axis=0) if K.size else np.zeros(0)
    keep = (g > 0) & np.isfinite(mean) & (mean > 0)
    ax.loglog(g[keep], mean[keep], "o-", ms=3, color="C0", label=f"mean of {K.shape[0]} members")
    gc = np.asarray(gamma_c, float)
    gc = gc[np.isfinite(gc)]
    for x in gc:
        ax.axvline(x, ymax=0.06, color="C3", lw=1)
    if gc.size:
        ax.axvline(
            gc.mean(), color="C3", ls="--", lw=1, label=rf"mean $\gamma_c$ = {gc.mean():.3g} ({gc.size} members)"
        )
    ax.set_ylabel(r"differential modulus $K$ (simulation units)")
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    x, s = log_slope(g, mean)
    if x.size:
        bx.semilogx(x, s, "o-", ms=3, color="C0")
    from matplotlib.ticker import NullFormatter

    bx.xaxis.set_minor_formatter(NullFormatter())  # narrow ranges would label (and crowd) minor ticks
    bx.set_xlabel(r"strain $\gamma$")
    bx.set_ylabel(r"$d\ln K / d\ln\gamma$ of the mean")
    if title:
        ax.set_title(title)
    _save(fig, path)
