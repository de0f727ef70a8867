"""One contract for the error estimate (issue 21 §2): a result whose achieved estimate is above
rtol is refused (AccuracyError, exit 2, one line, nothing written) unless the user opts in
(--accept-inaccurate, [solver] accept_inaccurate = true, accept_inaccurate=True), and then the CSV
header and results.h5 say so. The estimate itself is checked on a flowing network against an
exact solve of the same H (LU in double, refined with exactly computed residuals)."""

from __future__ import annotations

import math
import warnings
from importlib.resources import files

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import nonaffine as na
from nonaffine.cli import main
from nonaffine.errors import AccuracyError, SolverError
from nonaffine.model.generators.triangular import diluted_triangular
from nonaffine.physics.drive import shear_drive
from nonaffine.physics.hessian import assemble_hessian

RTOL = 1e-6


def _flowing_scene(tmp_path, extra: str = "") -> str:
    """The default scene without its rigid-part cut (the network flows), no figures."""
    text = files("nonaffine").joinpath("data/default_scene.toml").read_text()
    text = text.replace("rigid = true", "rigid = false").replace("n = 81", "n = 11")
    text = text.replace('figures = ["moduli", "nonaffinity", "relaxation", "ipr", "network"]', "figures = []")
    text = text.replace("[solver]\n", "[solver]\n" + extra)
    path = tmp_path / "flow.toml"
    path.write_text(text)
    return str(path)


def test_default_scene_without_rigid_cut_is_refused_with_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["-q", "run", _flowing_scene(tmp_path), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "above the requested rtol 1e-06" in err[0] and "--accept-inaccurate" in err[0]
    assert "flows" in err[0]  # the reason is in the one line, not in a warning before it
    assert not out.exists() or not any(p for p in out.iterdir() if not p.name.startswith("."))


def test_accept_inaccurate_keeps_it_marked_in_the_header_and_results(tmp_path, capsys):
    import h5py

    out = tmp_path / "out"
    assert main(["-q", "run", _flowing_scene(tmp_path), "-o", str(out), "--accept-inaccurate"]) == 0
    header = [ln for ln in (out / "spectra.csv").read_text().splitlines() if ln.startswith("#")]
    (line,) = [ln for ln in header if "accept_inaccurate = true" in ln]
    est = float(line.split("estimate ")[1].split(" ")[0])
    assert est > RTOL and "rtol = 1e-06" in line
    with h5py.File(out / "results.h5") as f:
        a = f["spectra"].attrs
        assert bool(a["info_accept_inaccurate"]) and a["info_error_estimate"] == pytest.approx(est, rel=1e-3)


def test_scene_key_opts_in_too(tmp_path):
    out = tmp_path / "out"
    assert main(["-q", "run", _flowing_scene(tmp_path, "accept_inaccurate = true\n"), "-o", str(out)]) == 0
    assert "accept_inaccurate = true" in (out / "spectra.csv").read_text()


def test_a_result_within_rtol_is_not_marked(tmp_path):
    net = diluted_triangular(8, 8, 0.9, kappa=1e-2, seed=1, prune=True)
    s = na.spectra(net, np.logspace(-3, 1, 5), accept_inaccurate=True)
    assert s.info.error_estimate <= RTOL and "accept_inaccurate" not in s.info.extra


def _floppy_net():
    """Dangling floppy parts the drive pushes: G' -> 0 as w -> 0 (the network flows)."""
    return diluted_triangular(16, 14, 0.62, kappa=1e-3, seed=3, prune=True)  # conftest's flowing_network


def test_python_api_raises_the_typed_error_unless_accepted():
    net = _floppy_net()
    w = np.logspace(-9, 0, 10)
    with pytest.raises(AccuracyError) as exc:
        na.spectra(net, w, solver="modal", balance=True)
    assert isinstance(exc.value, SolverError) and exc.value.estimate > exc.value.rtol == RTOL
    assert exc.value.route == "modal"
    with pytest.warns(RuntimeWarning, match="above the requested rtol"):
        s = na.spectra(net, w, solver="modal", balance=True, accept_inaccurate=True)
    assert s.info.extra["accept_inaccurate"] and s.info.error_estimate == exc.value.estimate


def test_spectra_command_refuses_and_accepts(tmp_path, capsys):
    data = tmp_path / "net.data"
    from nonaffine.api.tools import write_network_file

    write_network_file(_floppy_net(), data)
    out = tmp_path / "s.csv"
    args = ["-q", "spectra", str(data), "--balance", "--solver", "modal", "--omega-range", "1e-9", "1", "10"]
    assert main([*args, "--out", str(out)]) == 2 and not out.exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main([*args, "--out", str(out), "--accept-inaccurate"]) == 0
    assert "accept_inaccurate = true" in out.read_text()


# ------------------------------------------------------------- the estimate against an exact solve
_SPLIT = 134217729.0  # 2^27 + 1 (Veltkamp)


def _two_prod(a, b):
    """a * b = p + e exactly (Dekker), elementwise."""
    p = a * b

    def split(x):
        c = _SPLIT * x
        hi = c - (c - x)
        return hi, x - hi

    ah, al = split(a)
    bh, bl = split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _row_sums(rows, terms, n):
    order = np.argsort(rows, kind="stable")
    bounds = np.searchsorted(rows[order], np.arange(n + 1))
    t = terms[order]
    return np.array([math.fsum(t[bounds[i] : bounds[i + 1]]) for i in range(n)])


def exact_strain(H, f, r, wz, steps=8):
    """r . (H + i wz)^-1 f for the H as given: sparse LU in double, refined with residuals summed
    exactly (Dekker products, math.fsum); the solution kept as an unevaluated sum of doubles."""
    H = sp.coo_matrix(H)
    n = H.shape[0]
    lu = spla.splu((sp.csc_matrix(H) + 1j * wz * sp.identity(n, format="csc")).tocsc())
    parts, res = [], f.astype(complex)
    for _ in range(steps):
        parts.append(lu.solve(res))
        k = len(parts)
        Ure = np.concatenate([p.real for p in parts])
        Uim = np.concatenate([p.imag for p in parts])
        idx = np.tile(H.col, k) + np.repeat(np.arange(k) * n, H.nnz)
        vals, rows, diag = np.tile(H.data, k), np.tile(H.row, k), np.tile(np.arange(n), k)
        p1, e1 = _two_prod(vals, Ure[idx])
        p2, e2 = _two_prod(np.full(k * n, wz), Uim)
        q1, g1 = _two_prod(vals, Uim[idx])
        q2, g2 = _two_prod(np.full(k * n, wz), Ure)
        re = _row_sums(np.concatenate([rows, rows, diag, diag, np.arange(n)]), np.concatenate([-p1, -e1, p2, e2, f]), n)
        im = _row_sums(np.concatenate([rows, rows, diag, diag]), np.concatenate([-q1, -g1, -q2, -g2]), n)
        res = re + 1j * im
        if not np.any(res):
            break
    re, im = [], []
    for p in parts:
        re += list(_two_prod(r, p.real))
        im += list(_two_prod(r, p.imag))
    return complex(math.fsum(np.concatenate(re)), math.fsum(np.concatenate(im)))


DIRECT_UNDERESTIMATES = pytest.mark.xfail(
    strict=True,
    reason="direct's estimate is its relative residual (1.3e-8 here), not an error of G': against the "
    "exact solve its G' is off by 1.5e-4 at w = 1e-9 (the LU's backward error moves the floppy "
    "eigenvalues); not fixed on this branch (one refinement solve per w would estimate it)",
)


@pytest.mark.parametrize("route", ["modal", pytest.param("direct", marks=DIRECT_UNDERESTIMATES)])
def test_flowing_network_estimate_covers_the_error_against_an_exact_solve(route):
    """Where G' -> 0 because the drive acts on floppy modes, G' at low w is set by the floppy
    eigenvalues' round-off (direct keeps them, modal sets them to 0): the true error of G' itself
    is above rtol there, and the estimate is never below it, frequency by frequency."""
    net = _floppy_net()
    H = assemble_hessian(net)
    d = shear_drive(net, 1.0, balance=True)
    w = np.logspace(-9, 2, 12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        s = na.spectra(net, w, solver=route, balance=True, accept_inaccurate=True, nonaffinity=False)
    g = np.array([exact_strain(H, d.f_d, d.r_d, wi) for wi in w])  # zeta = 1
    G1, G2 = d.sigma * g.real / np.abs(g) ** 2, -d.sigma * g.imag / np.abs(g) ** 2
    true_w = np.maximum(np.abs(s.G_storage_w / G1 - 1), np.abs(s.G_loss_w / G2 - 1))
    est_w = np.asarray(s.info.extra.get("error_w", np.full(w.size, s.info.error_estimate)))
    assert (est_w >= true_w).all(), np.c_[w, est_w, true_w]
    if route == "modal":  # it flows, and the case is real: G' itself is off by more than rtol at low w
        assert s.info.floppy_force_fraction > 1e-3 and true_w.max() > RTOL
