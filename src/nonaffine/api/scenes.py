"""Scenes: a whole computation described in TOML (docs/scenes.md), loaded, built and run.

``na.load_scene`` reads one (:mod:`nonaffine.pipeline.scene`), ``na.build_network`` makes its
network, ``na.run`` runs it into an output folder (:func:`nonaffine.pipeline.run.run_scene`, as
``nonaffine run``) and ``na.ensemble`` runs its ensemble of members
(:func:`nonaffine.pipeline.ensemble.run_ensemble`, as ``nonaffine ensemble``).
"""

from __future__ import annotations

from pathlib import Path

from ..pipeline.scene import Scene


def load_scene(scene=None, *, source: str | None = None, base_dir: str | None = None) -> Scene:
    """A scene from a file, from TOML text, or the embedded default scene.

    Parameters
    ----------
    scene : str, Path, Scene or None
        None: the embedded default scene (that of ``nonaffine run`` without a file). A
        :class:`Scene`: returned as it is. A ``Path``, or a ``str`` without a line break: the
        path of a scene file (relative paths in it are read from its folder). A ``str`` with
        a line break: the TOML text itself.
    source : str, optional
        For text: the name the error messages give it (default ``"<string>"``).
    base_dir : str, optional
        For text: the folder its relative paths are read from (default ``"."``).

    Returns
    -------
    Scene
        The frozen, validated scene.

    Raises
    ------
    SceneError
        For a file that cannot be read or a scene that is not valid, naming the file and key.
    """
    from ..pipeline.scene import load_scene as _load
    from ..pipeline.scene import parse_scene

    if scene is None or isinstance(scene, Scene):
        return _load() if scene is None else scene
    if isinstance(scene, str) and "\n" in scene:
        return parse_scene(scene, source=source or "<string>", base_dir=base_dir or ".")
    return _load(Path(scene))


def member_scene(scene: Scene, xi: float, mcs: int, seed: int) -> Scene:
    """The scene of one member of an ensemble: its network at (xi, mcs, seed).

    Parameters
    ----------
    scene : Scene
        A peptide-gel scene (``[network] source = "peptide"``).
    xi : float
        Anisotropy psi / psi_h.
    mcs : int
        Age, Monte Carlo steps.
    seed : int
        The Monte Carlo seed.

    Returns
    -------
    Scene
        ``scene`` with ``network.xi``, ``network.mcs`` and ``network.seed`` replaced (as
        ``nonaffine ensemble`` computes each member).
    """
    from ..pipeline.ensemble import Member
    from ..pipeline.ensemble import member_scene as _member_scene

    return _member_scene(scene, Member(float(xi), int(mcs), int(seed)))


def build_network(scene=None):
    """The network a scene describes: its source, its named boundary and, with
    ``[network] rigid = true``, its rigid part.

    Parameters
    ----------
    scene : Scene, str, Path or None
        Anything :func:`load_scene` takes (None: the embedded default scene).

    Returns
    -------
    Network
        The network ``nonaffine run`` would analyse.
    """
    from ..pipeline.run import build_network_with_report

    net, _ = build_network_with_report(load_scene(scene))
    return net


def run(scene, out, *, report=None, progress: bool = False):
    """Run a scene and write its outputs into the folder ``out``, whole or not at all (as ``nonaffine run``).

    A thin wrapper of :func:`nonaffine.pipeline.run.run_scene`.

    Parameters
    ----------
    scene : Scene, str, Path or None
        Anything :func:`load_scene` takes.
    out : str or Path
        The output folder (created if missing; its parent must exist). Checked and locked before
        any work; the files are committed together with a manifest.
    report : callable(str), optional
        Receives one progress line per stage.
    progress : bool
        Progress bars on stderr.

    Returns
    -------
    RunResult or PrestrainResult
        ``network``, ``spectra`` (:class:`Spectra` or :class:`BulkSpectra`), ``modes``,
        ``fit``, ``files`` (the paths written) and ``timings``; for a scene with ``[prestrain]``
        the sweep's :class:`PrestrainResult` (its output set as ``nonaffine prestrain`` writes it).
    """
    from ..pipeline.run import run_scene

    return run_scene(load_scene(scene), out, report=report, progress=progress)


def ensemble(
    scene,
    out,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    report=None,
    progress: bool = False,
):
    """Compute the unfinished members of a scene's ensemble into ``out``, then aggregate (as ``nonaffine ensemble``).

    A thin wrapper of :func:`nonaffine.pipeline.ensemble.run_ensemble`. Members are stored in
    ``out/members/`` as they finish, so an interrupted run resumes.

    Parameters
    ----------
    scene : Scene, str, Path or None
        Anything :func:`load_scene` takes; its ``[ensemble]`` table gives the grid (xi, mcs, seeds).
    out : str or Path
        The output folder, locked for the whole run.
    scheduler : str, optional
        Address of a running dask scheduler.
    workers : int, optional
        Workers of a local dask cluster (default: one per core).
    serial : bool
        No dask: compute the members in this process.
    report : callable(str), optional
        Receives progress lines.
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    EnsembleRun
        ``results`` (one MemberResult per member, grid order), ``computed`` and ``reused``
        (member keys), ``files`` (the aggregates written) and ``seconds``; for a scene with
        ``[prestrain]`` the same fields with one static sweep per member (docs/prestrain.md).
    """
    from ..pipeline.ensemble import run_ensemble

    return run_ensemble(
        load_scene(scene), out, scheduler=scheduler, workers=workers, serial=serial, report=report, progress=progress
    )


__all__ = ["Scene", "build_network", "ensemble", "load_scene", "member_scene", "run"]
