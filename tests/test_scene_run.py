"""Scene keys owned by run.py: solver.rtol reaches compute_spectra, network.rigid the network."""

import pytest

from nonaffine.errors import SceneError
from nonaffine.pipeline.scene import parse_scene

SCENE = """
[network]
nx = 16
ny = 14
p = 0.62
prune = true
seed = 3
intact_boundary = false
{extra}
[drive]
balance = true
[solver]
name = "{solver}"
rtol = {rtol}
[frequencies]
n = 7
[outputs]
modes = false
results = false
figures = []
"""


def test_rtol_is_passed_and_reported(tmp_path, monkeypatch):
    import nonaffine.pipeline.analysis as analysis
    import nonaffine.pipeline.run as run

    seen = {}
    real = analysis.analyse  # the scene's keys reach the one analysis

    def spy(*a, **k):
        seen["rtol"] = k["rtol"]
        return real(*a, **k)

    monkeypatch.setattr(analysis, "analyse", spy)
    with pytest.warns(RuntimeWarning, match="floppy"):  # the raw network flows (expected)
        res = run.run_scene(parse_scene(SCENE.format(extra="", solver="krylov", rtol="1e-4")), tmp_path)
    assert seen["rtol"] == 1e-4 and res.spectra.info.solver == "krylov"
    head = (tmp_path / "spectra.csv").read_text()
    assert "requested rtol = 0.0001" in head and "error_estimate = " in head


def test_rigid_key_removes_floppy_parts(tmp_path):
    from nonaffine.pipeline.run import run_scene

    with pytest.warns(RuntimeWarning, match="floppy"):
        # the raw network flows: its G' at the lowest w is above rtol, kept on request
        flowing = SCENE.format(extra="", solver="modal", rtol="1e-6").replace(
            "[solver]\n", "[solver]\naccept_inaccurate = true\n"
        )
        plain = run_scene(parse_scene(flowing), tmp_path / "a")
    rigid = run_scene(parse_scene(SCENE.format(extra="rigid = true", solver="modal", rtol="1e-6")), tmp_path / "b")
    assert plain.spectra.info.floppy_force_fraction > 1e-3
    assert rigid.spectra.info.floppy_force_fraction < 1e-10
    assert rigid.network.n_nodes < plain.network.n_nodes
    assert "rigid part:" in (tmp_path / "b" / "spectra.csv").read_text()


@pytest.mark.parametrize(
    "text, field", [("[solver]\nrtol = 0\n", "solver.rtol"), ("[network]\nrigid = 1\n", "network.rigid")]
)
def test_bad_keys(text, field):
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        parse_scene(text)
