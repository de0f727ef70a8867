"""Scale covariance (issue 21 §1): the response is solved in the problem's own units
(ResponseProblem.scaled) and scaled back, so over the scaling group

* f0 -> a f0                                   (G, Gamma unchanged; gamma* = r . U times a)
* zeta -> b zeta with w -> w / b               (G, Gamma unchanged; tau times b)
* k, c -> c k, c c with w -> c w               (G, G_aff, G(0), eigenvalues times c; tau / c)
* lengths -> s lengths with c_t -> s^2 c_t     (2D: G unchanged; gamma* / s)

(the dimensionless groups c / (k l^2) and w zeta / lambda_max held fixed) every reported number
is covariant to rtol for every factor in 1e-150..1e150 whose answer is a finite normal double,
and the route refuses (RangeError, exit 2) where it is not. The reference is the unscaled direct
solve; each route's error estimate must not be below its true error against it.

Then the concrete command-line cases of the issue, each exit 0 with the right number or exit 2
with one line.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import nonaffine as na  # noqa: E402
from nonaffine.cli import main  # noqa: E402
from nonaffine.errors import RangeError  # noqa: E402
from nonaffine.physics.bulk import static_modulus  # noqa: E402
from nonaffine.physics.hessian import assemble_hessian  # noqa: E402
from nonaffine.pipeline.analysis import analyse  # noqa: E402
from nonaffine.solvers.policy import Needs  # noqa: E402

OMEGA = np.logspace(-3, 1, 5)  # w zeta / lambda_max from 1e-4 to 1: moderate
RTOL = 1e-8  # requested of every route and asked of the covariance
REF_ERR = 1e-12  # what the reference (direct, unscaled) may itself be off by
LOG_MAX, LOG_TINY = math.log10(np.finfo(float).max), math.log10(np.finfo(float).tiny)
MARGIN = 2.0  # decades near the edges of the doubles where either outcome is accepted
SETTINGS = settings(
    derandomize=True, max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

# a decade exponent: often 0 (that generator not used), else anywhere in [-150, 150]
EXPONENT = st.one_of(st.just(0.0), st.floats(-150.0, 150.0))


@pytest.fixture(scope="module")
def lattice():
    return na.generate.triangular(nx=10, ny=10, p=0.8, kappa=1e-2, seed=1)


@pytest.fixture(scope="module")
def periodic():
    return na.generate.triangular(nx=8, ny=8, p=0.8, kappa=1e-2, seed=1, periodic=True)


def transformed(net, c: float, s: float):
    """``net`` with k and c times ``c`` and every length times ``s`` (c_t also times s^2)."""
    opt = lambda x: None if x is None else x * s  # noqa: E731
    return replace(
        net,
        r_nc=net.r_nc * s,
        box_x=opt(net.box_x),
        box_y=opt(net.box_y),
        box_z=opt(net.box_z),
        tilt_xy=net.tilt_xy * s,
        box_lo=net.box_lo * s,
        box_hi=net.box_hi * s,
        k_b=net.k_b * c,
        l0_b=net.l0_b * s,
        c_t=net.c_t * (c * s * s),
    )


def factors(ea, eb, ec, es):
    a, b, c, s = (10.0**e for e in (ea, eb, ec, es))
    # the input itself must be finite and normal (c_t c s^2 is the extreme one)
    top = max(abs(ec + 2 * es - 2), abs(ec), abs(es))
    assume(top < LOG_MAX - MARGIN)
    return a, b, c, s


def outcome(expected_logs) -> str:
    """'ok' when every expected |x| (log10) is a normal double with MARGIN, 'refused' when one is
    beyond the doubles by MARGIN, else 'either'."""
    lo, hi = min(expected_logs), max(expected_logs)
    if hi > LOG_MAX + MARGIN or lo < LOG_TINY - MARGIN:
        return "refused"
    if hi < LOG_MAX - MARGIN and lo > LOG_TINY + MARGIN:
        return "ok"
    return "either"


def logs(x, shift: float):
    x = np.abs(np.asarray(x, complex if np.iscomplexobj(x) else float)).ravel()
    return [float(v) + shift for v in np.log10(x[x > 0])]


def quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fn(*args, **kw)


def run(fn, expect, *args, **kw):
    """fn(*args, **kw), or None where it refused; asserts the refusal agrees with ``expect``."""
    try:
        result = quiet(fn, *args, **kw)
    except RangeError as exc:
        assert expect != "ok", f"refused a finite answer: {exc}"
        assert "\n" not in str(exc)
        hypothesis.event(f"refused (expected {expect})")
        return None
    assert expect != "refused", "an answer beyond the doubles was not refused"
    hypothesis.event(f"answered (expected {expect})")
    return result


def rel(x, ref):
    return float(np.max(np.abs(np.asarray(x) - ref) / np.abs(ref)))


# ------------------------------------------------------------------------- boundary drive
@pytest.fixture(scope="module")
def boundary_ref(lattice):
    """The unscaled spectra by each route (direct: the reference of G' and G'')."""
    return {
        name: quiet(analyse, lattice, OMEGA, needs=Needs(spectra=True), solver=name, rtol=RTOL).spectra
        for name in ("modal", "direct", "krylov")
    }


@SETTINGS
@given(solver=st.sampled_from(["modal", "direct", "krylov"]), ea=EXPONENT, eb=EXPONENT, ec=EXPONENT, es=EXPONENT)
def test_boundary_spectra_are_covariant(lattice, boundary_ref, solver, ea, eb, ec, es):
    a, b, c, s = factors(ea, eb, ec, es)
    ref, own = boundary_ref["direct"], boundary_ref[solver]
    expect = outcome(
        logs(ref.G_storage_w, ec) + logs(ref.G_loss_w, ec) + logs(ref.gamma_w, ea - ec - es) + logs([ref.G_aff], ec)
    )
    net = transformed(lattice, c, s)
    a_ = run(analyse, expect, net, OMEGA * c / b, needs=Needs(spectra=True), solver=solver, rtol=RTOL, drag=b, f0=a)
    if a_ is None:
        return
    sp_ = a_.spectra
    e1, e2 = rel(sp_.G_storage_w / c, ref.G_storage_w), rel(sp_.G_loss_w / c, ref.G_loss_w)
    assert max(e1, e2) <= RTOL
    assert max(e1, e2) <= sp_.info.error_estimate + REF_ERR  # the estimate covers the true error
    assert rel(sp_.G_aff / c, ref.G_aff) <= 1e-12
    # Gamma: krylov's carries no estimate of its own and is off direct's by 4e-6 here unscaled
    # (issue 21 §3), so it is held to that; the exact routes to 1e-8
    tol = 1e-5 if solver == "krylov" else 1e-8
    np.testing.assert_allclose(sp_.nonaffinity_w, ref.nonaffinity_w, rtol=0, atol=tol)
    np.testing.assert_array_equal(sp_.n_excluded_w, own.n_excluded_w)
    # gamma* = r . U: times a / (c s), compared in logs (its value may be near the edges)
    g = np.log(np.abs(sp_.gamma_w)) - np.log(np.abs(ref.gamma_w))
    np.testing.assert_allclose(g, math.log(a / (c * s)), atol=1e-7)


# --------------------------------------------------------------------------------- modes
@pytest.fixture(scope="module")
def modes_ref(lattice):
    return quiet(analyse, lattice, needs=Needs(spectra=False, modes="all", vectors=True)).modes


@SETTINGS
@given(eb=EXPONENT, ec=EXPONENT, es=EXPONENT)
def test_modes_are_covariant(lattice, modes_ref, eb, ec, es):
    _, b, c, s = factors(0.0, eb, ec, es)
    ref = modes_ref
    live = ~ref.floppy_a
    expect = outcome(logs(ref.lambda_a[live], ec) + logs(ref.tau_a[live], eb - ec))
    a_ = run(analyse, expect, transformed(lattice, c, s), needs=Needs(spectra=False, modes="all", vectors=True), drag=b)
    if a_ is None:
        return
    m = a_.modes
    np.testing.assert_array_equal(m.floppy_a, ref.floppy_a)
    lam_max = ref.lambda_a.max()
    assert np.max(np.abs(m.lambda_a / c - ref.lambda_a)) <= 1e-12 * lam_max
    assert rel(m.tau_a[live] * c / b, ref.tau_a[live]) <= 1e-9
    assert m.drag == pytest.approx(b, rel=1e-15)
    np.testing.assert_allclose(m.ipr_a[live], ref.ipr_a[live], rtol=1e-6)


# ----------------------------------------------------------------- bulk (affine solvent)
@pytest.fixture(scope="module")
def bulk_ref(periodic):
    kw = dict(needs=Needs(spectra=True), solver="direct", rtol=RTOL, protocol="affine-solvent", accept_inaccurate=True)
    return quiet(analyse, periodic, OMEGA, **kw).spectra


@SETTINGS
@given(solver=st.sampled_from(["modal", "direct", "krylov"]), eb=EXPONENT, ec=EXPONENT, es=EXPONENT)
def test_bulk_spectra_are_covariant(periodic, bulk_ref, solver, eb, ec, es):
    _, b, c, s = factors(0.0, eb, ec, es)
    ref = bulk_ref
    expect = outcome(logs(ref.G_storage_w, ec) + logs(ref.G_loss_w, ec) + logs([ref.G_static, ref.G_aff], ec))
    net = transformed(periodic, c, s)
    kw = dict(
        needs=Needs(spectra=True), solver=solver, rtol=RTOL, drag=b, protocol="affine-solvent", accept_inaccurate=True
    )
    a_ = run(analyse, expect, net, OMEGA * c / b, **kw)
    if a_ is None:
        return
    bs = a_.spectra
    mag = np.hypot(ref.G_storage_w, ref.G_loss_w)  # the bulk contract: relative to |G*|
    err = np.maximum(np.abs(bs.G_storage_w / c - ref.G_storage_w), np.abs(bs.G_loss_w / c - ref.G_loss_w)) / mag
    assert err.max() <= RTOL
    assert np.all(err <= bs.error_w + REF_ERR)
    assert rel(bs.G_static / c, ref.G_static) <= RTOL
    assert rel(bs.G_aff / c, ref.G_aff) <= 1e-12
    assert rel(bs.nonaffinity_bulk_w, ref.nonaffinity_bulk_w) <= 1e-7


@pytest.fixture(scope="module")
def static_ref(periodic):
    return static_modulus(periodic, solver="direct").G_static


@SETTINGS
@given(solver=st.sampled_from(["modal", "direct"]), ec=EXPONENT, es=EXPONENT)
def test_static_modulus_is_covariant(periodic, static_ref, solver, ec, es):
    _, _, c, s = factors(0.0, 0.0, ec, es)
    assume(abs(ec) < LOG_MAX - MARGIN - 3)  # G(0) ~ 0.1 k: finite
    G0 = quiet(static_modulus, transformed(periodic, c, s), solver=solver).G_static
    assert rel(G0 / c, static_ref) <= 1e-9


# ------------------------------------------------------- the issue's command-line cases
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("scale")
    net = d / "net.data"
    assert main(["generate", "triangular", "--nx", "10", "--ny", "10", "--p", "0.8", "--kappa", "1e-2"]
                + ["--seed", "1", "--out", str(net), "-q"]) == 0  # fmt: skip
    text = net.read_text()
    assert "\n1 0.5 1.0\n" in text and "\n1 0.01\n" in text
    (d / "k300.data").write_text(text.replace("\n1 0.5 1.0\n", "\n1 1e300 1.0\n"))
    (d / "kc300.data").write_text(
        text.replace("\n1 0.5 1.0\n", "\n1 0.5e300 1.0\n").replace("\n1 0.01\n", "\n1 1e298\n")
    )
    H = assemble_hessian(na.read_network(str(net)))
    sp.save_npz(d / "H300.npz", sp.csr_matrix(H * 1e300))
    sp.save_npz(d / "Hm300.npz", sp.csr_matrix(H * 1e-300))
    return d


def spectra_row(path):
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    head, row = lines[0].split(","), lines[1].split(",")
    return dict(zip(head, map(float, row)))


G1, G2 = 1.0051362590567177, 4.404011272863171  # G'(1), G''(1) of the unscaled file, direct

CASES = {
    # name: (file, options, None for exit 2, else the factor on G' and G'' at w = 1 zeta / k)
    "f0 1e-160": ("net.data", ["--omega", "1", "--f0", "1e-160"], 1.0),
    "f0 1e160": ("net.data", ["--omega", "1", "--f0", "1e160"], 1.0),
    "f0 1e300": ("net.data", ["--omega", "1", "--f0", "1e300"], 1.0),
    "drag 1e-100, w 1e100": ("net.data", ["--omega", "1e100", "--drag", "1e-100"], 1.0),
    "drag 1e300, w 1e-300": ("net.data", ["--omega", "1e-300", "--drag", "1e300"], 1.0),
    "drag 1e-100 (w zeta / lambda_max 1e-101)": ("net.data", ["--omega", "1", "--drag", "1e-100"], None),
    "drag 1e300 (w zeta / lambda_max 1e299)": ("net.data", ["--omega", "1", "--drag", "1e300"], None),
    "w 1e308": ("net.data", ["--omega", "1e308"], None),
    "w 1e-320": ("net.data", ["--omega", "1e-320"], None),
    "bond K 1e300 (bending 5e-303 of stretching)": ("k300.data", ["--omega", "1"], None),
    "bond K and angle K 1e300, w 1e300": ("kc300.data", ["--omega", "1e300"], 1e300),
    "bond K and angle K 1e300, w 1 (w zeta / lambda_max 1e-301)": ("kc300.data", ["--omega", "1"], None),
    "Hessian x 1e300, w 1e300": ("net.data", ["--omega", "1e300", "--hessian", "H300.npz"], 1e300),
    "Hessian x 1e-300, w 1e-300": ("net.data", ["--omega", "1e-300", "--hessian", "Hm300.npz"], 1e-300),
    "Hessian x 1e300, w 1": ("net.data", ["--omega", "1", "--hessian", "H300.npz"], None),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_issue_cases(files, case, capsys):
    name, options, factor = CASES[case]
    options = [str(files / o) if o.endswith(".npz") else o for o in options]
    out = files / f"{abs(hash(case))}.csv"
    code = main(["spectra", str(files / name), *options, "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip()
    if factor is None:
        assert code == 2 and err.count("\n") == 0 and "error" in err
        assert not out.exists()
        return
    assert code == 0, err
    row = spectra_row(out)
    assert row["G_storage"] == pytest.approx(G1 * factor, rel=1e-12)
    assert row["G_loss"] == pytest.approx(G2 * factor, rel=1e-12)
    assert all(math.isfinite(v) for v in row.values())


def test_modes_refuse_an_underflowed_time(files, capsys):
    out = files / "modes.csv"
    assert main(["modes", str(files / "kc300.data"), "--drag", "1e-300", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "relaxation time" in err and "\n" not in err


@SETTINGS
@given(
    solver=st.sampled_from(["modal", "direct", "krylov"]),
    ea=st.floats(110.0, 150.0),
    ec=st.floats(-150.0, -110.0),
    es=st.floats(-60.0, -30.0),
)
def test_an_overflowing_strain_is_refused(lattice, boundary_ref, solver, ea, ec, es):
    """f0 up, k and lengths down: gamma* = r . U of order 1e250..1e360 (G itself stays finite)."""
    a, _, c, s = factors(ea, 0.0, ec, es)
    ref = boundary_ref["direct"]
    expect = outcome(logs(ref.G_storage_w, ec) + logs(ref.gamma_w, ea - ec - es))
    net = transformed(lattice, c, s)
    run(analyse, expect, net, OMEGA * c, needs=Needs(spectra=True), solver=solver, rtol=RTOL, f0=a)
