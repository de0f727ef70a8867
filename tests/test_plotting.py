"""Figures by content, not pixels: log axes, mathtext labels, tau_m drawn iff the density has an
interior maximum, the fit over its window, excluded nodes, network at size and in 3D, ensembles.

And the definition of tau_m (observables.main_peak) on synthetic densities.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from nonaffine.observables import moduli as obs
from nonaffine.outputs import figures as plotting


def density(values, lo=-1.0, width=0.1):
    v = np.asarray(values, float)
    edges = 10 ** (lo + width * np.arange(v.size + 1))
    return obs.Histogram(edges, np.sqrt(edges[1:] * edges[:-1]), v, "fraction of modes per decade of tau")


def gauss(x, mu, s):
    return np.exp(-0.5 * ((x - mu) / s) ** 2)


X = np.arange(60)
MONOTONE = 2.0 * np.exp(-X / 8.0)
BIMODAL = gauss(X, 10, 3) + 0.15 * gauss(X, 40, 4)  # fast peak at bin 10, slow at 40
EDGE_MAX = 2.0 * np.exp(-X / 4.0) + 0.1 * gauss(X, 35, 3)  # band-edge maximum and a lower slow bump


def test_main_peak_synthetic_densities():
    assert obs.main_peak(density(MONOTONE)) is None
    assert obs.main_peak(density(MONOTONE[::-1])) is None  # rising to the slow edge
    h = density(BIMODAL)
    assert obs.main_peak(h) == pytest.approx(h.centres[10])  # the fast peak
    assert obs.main_peak(density(EDGE_MAX)) is None  # dominant maximum at the band edge: none
    assert obs.main_peak(density(np.r_[0.2, np.ones(20), 0.2])) is None  # a plateau is no peak
    assert obs.main_peak(density(np.zeros(30))) is None


def test_main_peak_ignores_a_partly_filled_edge_bin():
    # common bins: the first non-empty bin is partly covered, so a falling density looks like a
    # rise into its second bin; that is still the band edge
    v = np.r_[np.zeros(5), 0.3, MONOTONE[1:40]]
    assert np.argmax(v) == 6 and obs.main_peak(density(v)) is None
    # a rise across whole bins is a peak
    v = np.r_[np.zeros(5), 0.3, 0.6, 1.0, 2.0, MONOTONE[1:40]]
    h = density(v)
    assert obs.main_peak(h) == pytest.approx(h.centres[8])


def test_main_peak_on_sampled_times_finds_the_fast_peak():
    rng = np.random.default_rng(1)
    tau = np.r_[10 ** rng.normal(0.0, 0.3, 4000), 10 ** rng.normal(4.0, 0.4, 800), [np.inf] * 3]
    tm = obs.main_peak(obs.relaxation_time_distribution(tau, 40))
    assert tm is not None and abs(np.log10(tm)) < 0.25
    fast_edge_only = 10 ** (-rng.exponential(1.0, 4000))  # density highest at the fast edge
    assert obs.main_peak(obs.relaxation_time_distribution(1 / fast_edge_only, 40)) is None


@pytest.fixture
def figs(monkeypatch):
    """The figures the plotting functions would save, kept open for inspection."""
    kept = []
    monkeypatch.setattr(plotting, "_save", lambda fig, path: kept.append(fig))
    yield kept
    import matplotlib.pyplot as plt

    for f in kept:
        plt.close(f)


def _tau_m_lines(ax):
    return [ln for ln in ax.get_lines() if (ln.get_label() or "").startswith(r"$\tau_m$")]


def _texts(fig):
    out = []
    for ax in fig.axes:
        out += [t.get_text() for t in ax.texts]
    return out


@pytest.mark.parametrize("values, peaked", [(MONOTONE, False), (BIMODAL, True), (EDGE_MAX, False)])
def test_relaxation_figure_marks_tau_m_iff_interior_peak(figs, values, peaked):
    from nonaffine.outputs.common import ExperimentalUnits

    h = density(values)
    plotting.plot_relaxation("x.png", h, obs.main_peak(h), n_floppy=3, units=ExperimentalUnits())
    ax = figs[-1].axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert "$" in ax.get_xlabel() and r"\tau" in ax.get_xlabel()
    assert len(_tau_m_lines(ax)) == (1 if peaked else 0)
    text = " ".join(_texts(figs[-1]))
    assert "3 floppy modes" in text
    assert ("no interior peak" in text) == (not peaked)
    assert ax.child_axes and "(s)" in ax.child_axes[0].get_xlabel()  # seconds on top
    if peaked:
        assert _tau_m_lines(ax)[0].get_xdata()[0] == pytest.approx(h.centres[10])


def _spectra():
    w = np.logspace(-6, 2, 50)
    G0, ws, d = 1e-3, 1e-4, 0.7
    Gp = G0 * (1 + (w / ws) ** d)
    excl = np.where(w > 1, 100 * np.log10(w + 1), 0).astype(int)
    return SimpleNamespace(
        omega_w=w,
        G_storage_w=Gp,
        G_loss_w=0.5 * Gp * (w / ws) ** 0.3,
        G_aff=0.4,
        nonaffinity_w=0.8 - 0.3 * (w > ws),
        nonaffinity_weighted_w=0.7 - 0.5 * (w > ws),
        n_excluded_w=excl,
        drive=SimpleNamespace(r_d=np.zeros(2 * 300)),
    )


def test_moduli_figure_symbols_units_and_fit_window(figs):
    from nonaffine.outputs.common import ExperimentalUnits

    s = _spectra()
    fit = obs.fit_spectrum(s.omega_w, s.G_storage_w)
    u = ExperimentalUnits()
    plotting.plot_moduli("m.png", s, fit, units=u)
    ax = figs[-1].axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert r"\omega" in ax.get_xlabel() and r"G_\mathrm{aff}" in ax.get_ylabel()
    labels = {ln.get_label(): ln for ln in ax.get_lines()}
    assert any(r"G'/G_\mathrm{aff}" in k for k in labels) and any(r"G''/G_\mathrm{aff}" in k for k in labels)
    assert any(k.startswith(r"$G_\mathrm{aff}$") for k in labels)  # the affine line is labelled
    (fit_line,) = [ln for k, ln in labels.items() if k.startswith("fit")]
    x = fit_line.get_xdata()
    assert x.min() == pytest.approx(fit.fit_omega_min) and x.max() == pytest.approx(fit.fit_omega_max)
    sec = {a.get_xlabel() or a.get_ylabel() for a in ax.child_axes}
    assert sec == {r"$\omega$ (rad/s)", r"$G$ (Pa)"}
    # the Pa axis is G/G_aff * G_aff * E_f
    pa = [a for a in ax.child_axes if a.get_ylabel()][0]
    assert pa._functions[0](1.0) == pytest.approx(s.G_aff * u.modulus_unit)


def test_moduli_without_units_has_no_secondary_axes(figs):
    s = _spectra()
    plotting.plot_moduli("m.png", s, None)
    assert not figs[-1].axes[0].child_axes


def test_nonaffinity_figure_shows_the_excluded_nodes(figs):
    s = _spectra()
    plotting.plot_nonaffinity("n.png", s, n_nodes=300)
    top, bottom = figs[-1].axes[:2]
    assert r"\Gamma" in top.get_ylabel() and top.get_xscale() == "log"
    np.testing.assert_array_equal(bottom.get_lines()[0].get_ydata(), s.n_excluded_w)
    assert "300" in bottom.get_ylabel()


def _lattice(nx, ny, dim=2):
    """A triangular patch as a duck-typed network (positions, bonds, boundary sets)."""
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    xy = np.c_[(ii + 0.5 * (jj % 2)).ravel(), (jj * np.sqrt(3) / 2).ravel()]
    r = np.c_[xy, 0.1 * np.sin(xy[:, 0])] if dim == 3 else xy
    idx = np.arange(nx * ny).reshape(nx, ny)
    i_b = np.r_[idx[:-1].ravel(), idx[:, :-1].ravel()]
    j_b = np.r_[idx[1:].ravel(), idx[:, 1:].ravel()]
    y = r[:, 1]
    net = SimpleNamespace(
        r_nc=r,
        i_b=i_b,
        j_b=j_b,
        top_n=np.flatnonzero(y == y.max()),
        bottom_n=np.flatnonzero(y == y.min()),
        n_nodes=len(r),
    )
    net.bond_vectors = lambda: r[j_b] - r[i_b]
    return net


@pytest.mark.parametrize("dim", [2, 3])
def test_network_figure_axes_colour_scale_key_and_3d(figs, dim):
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.quiver import QuiverKey

    net = _lattice(12, 10, dim)
    U = np.c_[net.r_nc[:, 1], 0.1 * np.cos(net.r_nc[:, 0]), *([0.05 * net.r_nc[:, 0]] if dim == 3 else [])]
    plotting.plot_network("net.png", net, (U * (1 - 0.2j)).ravel(), 1e-3)
    fig = figs[-1]
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("$x$") and ax.get_ylabel().startswith("$y$")
    assert len(fig.axes) == 2 and r"|U_y|^2" in fig.axes[1].get_ylabel()  # the colour bar
    assert any(isinstance(a, QuiverKey) for a in ax.artists)
    lc = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert lc and all(c.get_rasterized() for c in lc)
    assert any(isinstance(c, PathCollection) for c in ax.collections)  # node markers at this size
    assert ("projected onto x-y" in ax.get_title()) == (dim == 3)


def test_network_figure_at_size_skips_markers_and_thins_arrows(figs):
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.quiver import Quiver

    net = _lattice(60, 50)
    U = np.c_[net.r_nc[:, 1], np.sin(net.r_nc[:, 0])]
    plotting.plot_network("net.png", net, U.ravel().astype(complex), 1e-3, max_markers=1000, max_arrows=200)
    ax = figs[-1].axes[0]
    assert not any(isinstance(c, PathCollection) for c in ax.collections)
    (lc,) = [c for c in ax.collections if isinstance(c, LineCollection) and not isinstance(c, Quiver)]
    assert lc.get_array() is not None and lc.get_linewidths()[0] < 0.8  # bonds carry the colour, thinner
    (q,) = [c for c in ax.collections if isinstance(c, Quiver)]
    assert q.N <= 2 * 200


def _curves(n_ok=5, n_failed=2):
    rng = np.random.default_rng(3)
    w = np.logspace(-3, 3, 20)
    G1 = np.exp(rng.normal(0, 0.5, (n_ok, w.size))) * (1e-3 + w)
    G1[0, :5] = np.nan  # one member lacks the lowest points
    tau = np.logspace(-2, 4, 30)
    rel = np.abs(rng.normal(1, 0.3, (n_ok, tau.size))) * np.exp(-np.log10(tau))
    c = {"omega_rad_per_s": w, "tau_s": tau, "n_members": n_ok, "n_failed": n_failed}
    for name, a in (
        ("G_storage_over_G_aff", G1),
        ("G_loss_over_G_aff", 0.3 * G1),
        ("nonaffinity", rng.uniform(0.2, 0.8, (n_ok, w.size))),
        ("relaxation", rel),
        ("relaxation_kappa0", rel * 0.5),
        ("participation", rel),
    ):
        c[f"{name}_mean"], c[f"{name}_std"], c[f"{name}_members"] = np.nanmean(a, 0), np.nanstd(a, 0), a
    return [((10.0, 4**6), c)]


def test_ensemble_figures_quantile_bands_and_member_counts(figs):
    from matplotlib.collections import PolyCollection

    curves = _curves()
    plotting.plot_ensemble_moduli("e.png", curves, None)
    ax = figs[-1].axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert bands  # shaded quantiles, positive on log axes
    assert all((p.vertices[:, 1][np.isfinite(p.vertices[:, 1])] > 0).all() for b in bands for p in b.get_paths())
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert any(r"$\xi$ = 10" in s and "4^{6}" in s and "5 of 7, 2 failed" in s for s in labels)
    m = curves[0][1]["G_storage_over_G_aff_members"]
    line = [ln for ln in ax.get_lines() if ln.get_label().startswith(r"$\xi$")][0]
    np.testing.assert_allclose(line.get_ydata(), np.nanmedian(m, axis=0))
    assert "4" in [t.get_text() for t in ax.texts]  # 4 of 5 members at the lowest points
    for fn in (plotting.plot_ensemble_nonaffinity, plotting.plot_ensemble_relaxation, plotting.plot_ensemble_ipr):
        fn("e.png", curves, None)
        a = figs[-1].axes[0]
        assert a.get_xscale() == "log" and "$" in a.get_xlabel() and a.get_title()
