"""PNG figures of a run: moduli, non-affinity, relaxation times, IPR, and the network itself.

Matplotlib with the Agg backend, so figures are made without a screen.
"""

from __future__ import annotations

import numpy as np

from .io.atomic import atomic_path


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


def plot_moduli(path, spectra, fit=None, title=""):
    fig, ax = _figure(figsize=(5.2, 4))
    w = spectra.omega_w
    ax.loglog(w, spectra.G_storage_w / spectra.G_aff, "o-", ms=3, label="G'/G_aff")
    ax.loglog(w, spectra.G_loss_w / spectra.G_aff, "s--", ms=3, mfc="none", label="G''/G_aff")
    if fit is not None and np.isfinite(fit.delta):
        ws = np.logspace(np.log10(fit.omega_star), np.log10(fit.fit_omega_max), 20)
        ax.loglog(ws, fit.G0 / spectra.G_aff * (ws / fit.omega_star) ** fit.delta, "k:",
                  label=f"fit w^{fit.delta:.2f}")
        ax.axvline(fit.omega_star, color="grey", lw=0.8, ls=":")
        ax.text(fit.omega_star, ax.get_ylim()[0] * 1.5, " w*", color="grey")
    ax.axhline(1.0, color="grey", lw=0.6)
    ax.set_xlabel("omega (simulation units)")
    ax.set_ylabel("modulus / G_aff")
    ax.set_title(title or "storage and loss moduli")
    ax.legend(frameon=False)
    _save(fig, path)


def plot_nonaffinity(path, spectra, title=""):
    fig, ax = _figure(figsize=(5.2, 4))
    ax.semilogx(spectra.omega_w, spectra.nonaffinity_w, "o-", ms=3, label="Gamma (mean of ratios)")
    if spectra.nonaffinity_weighted_w is not None:
        ax.semilogx(spectra.omega_w, spectra.nonaffinity_weighted_w, "--", label="sum |U_y|^2 / sum |U|^2")
    ax.set_xlabel("omega (simulation units)")
    ax.set_ylabel("non-affinity Gamma")
    ax.set_title(title or "non-affinity")
    ax.legend(frameon=False)
    _save(fig, path)


def plot_relaxation(path, hist, tau_m=None, extra=(), title=""):
    fig, ax = _figure(figsize=(5.2, 4))
    ax.step(hist.centres, hist.values, where="mid", label="modes")
    for label, h in extra:
        ax.step(h.centres, h.values, where="mid", label=label)
    if tau_m is not None:
        ax.axvline(tau_m, color="grey", ls=":", label=f"tau_m = {tau_m:.3g}")
    ax.set_xscale("log")
    ax.set_xlabel("relaxation time tau = zeta / lambda (simulation units)")
    ax.set_ylabel(hist.label)
    ax.set_title(title or "distribution of relaxation times")
    ax.legend(frameon=False)
    _save(fig, path)


def plot_ipr(path, modes, binned, title=""):
    fig, ax = _figure(figsize=(5.2, 4))
    ok = np.isfinite(modes.tau_a)
    ax.loglog(modes.tau_a[ok], modes.ipr_a[ok], ".", ms=2, alpha=0.4, label="modes")
    ax.loglog(binned.centres, binned.values, "k-", label="bin mean")
    ax.set_xlabel("relaxation time tau (simulation units)")
    ax.set_ylabel("IPR (1: one node, 1/N: uniform)")
    ax.set_title(title or "localisation of modes")
    ax.legend(frameon=False)
    _save(fig, path)


def plot_network(path, net, U_d, omega, title=""):
    """Bonds in grey, nodes coloured by their non-affine ratio |U_y|^2/|U|^2, arrows Re U.

    A 3D network is drawn projected on the x-y plane (colour: (|U_y|^2 + |U_z|^2) / |U|^2).
    """
    from matplotlib.collections import LineCollection

    fig, ax = _figure(figsize=(6, 6))
    r = net.r_nc[:, :2]
    d = net.bond_vectors()[:, :2]
    seg = np.stack([r[net.i_b], r[net.i_b] + d], axis=1)
    ax.add_collection(LineCollection(seg, colors="0.7", linewidths=0.6))
    U_full = U_d.reshape(-1, net.dimension)
    perp2 = (np.abs(U_full[:, 1:]) ** 2).sum(axis=1)
    mag2 = np.abs(U_full[:, 0]) ** 2 + perp2
    ratio = np.where(mag2 > 0, perp2 / np.where(mag2 > 0, mag2, 1), 0)
    U = U_full[:, :2]
    sc = ax.scatter(r[:, 0], r[:, 1], c=ratio, s=6, cmap="viridis", vmin=0, vmax=1, zorder=3)
    # non-affine part of the in-phase displacement: subtract the affine shear gamma' (y - Y_M)
    y_mid = 0.5 * (r[net.top_n, 1].mean() + r[net.bottom_n, 1].mean())
    top = net.top_n
    g = np.mean(U[top, 0].real / (r[top, 1] - y_mid))
    na = U.real.copy()
    na[:, 0] -= g * (r[:, 1] - y_mid)
    scale = np.abs(na).max() or 1.0
    ax.quiver(r[:, 0], r[:, 1], na[:, 0] / scale, na[:, 1] / scale, angles="xy", scale_units="xy",
              scale=0.5, width=0.002, color="crimson", zorder=4)
    perp = "|U_y|^2" if net.dimension == 2 else "(|U_y|^2 + |U_z|^2)"
    fig.colorbar(sc, ax=ax, shrink=0.7, label=f"{perp} / |U|^2")
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_title(title or f"omega = {omega:.3g}: colour {perp.replace(' ', '')}/|U|^2, arrows Re U minus affine"
                 + (" (x-y projection)" if net.dimension == 3 else ""))
    _save(fig, path)


# ------------------------------------------------------------------------------ ensembles
def _group_label(key):
    xi, mcs = key
    return f"xi = {xi:g}, t = {mcs} MCS"


def plot_ensemble_moduli(path, curves, units, title=""):
    """Mean G'/G_aff (filled) and G''/G_aff (open) against w in rad/s, error bars = std."""
    fig, ax = _figure(figsize=(5.6, 4.2))
    for i, (key, c) in enumerate(curves):
        w = c["omega_rad_per_s"]
        col = f"C{i}"
        ax.errorbar(w, c["G_storage_over_G_aff_mean"], yerr=c["G_storage_over_G_aff_std"], fmt="o-",
                    ms=3, color=col, capsize=1.5, lw=1, label=f"G' ({_group_label(key)}, n={c['n_members']})")
        ax.errorbar(w, c["G_loss_over_G_aff_mean"], yerr=c["G_loss_over_G_aff_std"], fmt="s--",
                    ms=3, mfc="none", color=col, capsize=1.5, lw=0.8, label="G''")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.axhline(1.0, color="grey", lw=0.6)
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("modulus / G_aff")
    ax.set_title(title or "ensemble mean, error bars: std over seeds")
    ax.legend(frameon=False, fontsize=7)
    _save(fig, path)


def plot_ensemble_nonaffinity(path, curves, units, title=""):
    fig, ax = _figure(figsize=(5.6, 4.2))
    for i, (key, c) in enumerate(curves):
        ax.errorbar(c["omega_rad_per_s"], c["nonaffinity_mean"], yerr=c["nonaffinity_std"], fmt="o-",
                    ms=3, capsize=1.5, color=f"C{i}", label=_group_label(key))
    ax.set_xscale("log")
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("non-affinity Gamma")
    ax.set_title(title or "non-affinity, ensemble mean +- std")
    ax.legend(frameon=False, fontsize=7)
    _save(fig, path)


def plot_ensemble_relaxation(path, curves, units, title=""):
    """Relaxation-time histograms (modes per decade / 2N); dashed: bending off (kappa = 0)."""
    fig, ax = _figure(figsize=(5.6, 4.2))
    for i, (key, c) in enumerate(curves):
        t = c["tau_s"]
        ax.errorbar(t, c["relaxation_mean"], yerr=c["relaxation_std"], fmt="-", color=f"C{i}",
                    capsize=1.5, lw=1.2, label=_group_label(key))
        if np.isfinite(c["relaxation_kappa0_mean"]).any():
            ax.plot(t, c["relaxation_kappa0_mean"], "--", color=f"C{i}", lw=1, label="  kappa = 0")
    ax.set_xscale("log")
    ax.set_yscale("log")  # the slow tail is orders of magnitude below the fast peak
    ax.set_ylim(1e-5, 3)
    ax.set_xlabel("relaxation time tau (s)")
    ax.set_ylabel("modes per decade / 2N")
    ax.set_title(title or "distribution of relaxation times")
    ax.legend(frameon=False, fontsize=7)
    _save(fig, path)


def plot_ensemble_ipr(path, curves, units, title=""):
    fig, ax = _figure(figsize=(5.6, 4.2))
    for i, (key, c) in enumerate(curves):
        ax.errorbar(c["tau_s"], c["participation_mean"], yerr=c["participation_std"], fmt="o-", ms=3,
                    capsize=1.5, color=f"C{i}", label=_group_label(key))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("relaxation time tau (s)")
    ax.set_ylabel("participation ratio PR = 1/(N IPR) (high: delocalised)")
    ax.set_title(title or "localisation of modes, mean per tau bin")
    ax.legend(frameon=False, fontsize=7)
    _save(fig, path)
