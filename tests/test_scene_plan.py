"""A scene is resolved once, at the top, into values (issue 22): nothing below the pipeline
receives a Scene, inside the pipeline only resolve.py (and scene.py) read its fields, and the
resolved analysis request is what the code before the plan passed to ``analyse``."""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import inspect
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from nonaffine.pipeline.analysis import analyse
from nonaffine.pipeline.plan import EnsemblePlan, RunPlan
from nonaffine.pipeline.resolve import (
    fingerprint,
    member_request,
    member_scene,
    members_of,
    needs_of_scene,
    network_recipe,
    resolve,
    resolve_ensemble,
    tau_edges,
)
from nonaffine.pipeline.scene import load_scene
from nonaffine.solvers.policy import Needs

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "nonaffine"
INPUTS = sorted((ROOT / "inputs").glob("*.toml"))
#: the modules that may hold a Scene: the pipeline (its entry points) and the layers above it
ABOVE = ("pipeline", "cli", "api")
#: the pipeline modules that read a Scene's fields
READERS = ("resolve.py", "scene.py", "scene_specs.py", "scene_prestrain.py")  # the last: [prestrain] checks


# ------------------------------------------------------------------------- (i) the AST walk
def scene_arrows(tree: ast.AST) -> list[str]:
    """Every parameter named ``scene`` and every import of ``Scene`` or of the scene modules."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            a = node.args
            params = [*a.posonlyargs, *a.args, *a.kwonlyargs, *(x for x in (a.vararg, a.kwarg) if x)]
            out += [
                f"{node.lineno}: parameter scene of {getattr(node, 'name', 'lambda')}"
                for p in params
                if p.arg == "scene"
            ]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if mod.split(".")[-1] in ("scene", "scene_specs"):
                out.append(f"{node.lineno}: from {mod} import ...")
            out += [
                f"{node.lineno}: import {a.name} from {mod}"
                for a in node.names
                if a.name in ("Scene", "scene", "scene_specs")
            ]
        elif isinstance(node, ast.Import):
            out += [
                f"{node.lineno}: import {a.name}"
                for a in node.names
                if a.name.split(".")[-1] in ("scene", "scene_specs")
            ]
    return out


def _below_the_pipeline():
    for p in sorted(SRC.rglob("*.py")):
        rel = p.relative_to(SRC)
        if rel.parts[0] in ABOVE or rel.parts in (("__init__.py",), ("__main__.py",)):
            continue  # the pipeline, the API (nonaffine/__init__ is its layer) and the command line
        yield rel, p


def test_nothing_below_the_pipeline_receives_a_scene():
    mods = list(_below_the_pipeline())
    assert len(mods) > 50 and any(r.parts[0] == "outputs" for r, _ in mods)  # the walk sees the layers
    bad = [f"{rel}:{x}" for rel, p in mods for x in scene_arrows(ast.parse(p.read_text(encoding="utf-8")))]
    assert not bad, "a Scene below the pipeline:\n" + "\n".join(bad)


def test_the_walk_can_fail():
    code = (
        "from ..pipeline.scene import load_scene\nfrom nonaffine.pipeline.scene_specs import Scene\n"
        "import nonaffine.pipeline.scene\ndef f(net, *, scene=None): pass\ng = lambda scene: 0\n"
    )
    assert {int(x.split(":")[0]) for x in scene_arrows(ast.parse(code))} == {1, 2, 3, 4, 5}
    assert scene_arrows(ast.parse("def f(scene_text, net): return scene_text\n")) == []


RESOLVERS = {
    "resolve",
    "resolve_ensemble",
    "network_recipe",
    "analysis_request",
    "aggregate_plan",
    "member_plan",
    "member_request",
    "needs_of_scene",
    "resolve_prestrain",
    "resolve_prestrain_ensemble",
}


def scene_reads(tree: ast.AST) -> list[str]:
    """Uses of the name ``scene`` other than as an argument of a resolve.py function: after
    resolution the pipeline takes values (the Scene entry points only hand the scene on)."""
    allowed = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if name in RESOLVERS:
                allowed |= {id(a) for a in node.args if isinstance(a, ast.Name) and a.id == "scene"}
    return [
        f"{n.lineno}: scene used outside a resolve call"
        for n in ast.walk(tree)
        if isinstance(n, ast.Name) and n.id == "scene" and id(n) not in allowed and not isinstance(n.ctx, ast.Store)
    ]


def test_inside_the_pipeline_only_resolve_reads_a_scene():
    mods = [p for p in sorted((SRC / "pipeline").glob("*.py")) if p.name not in READERS]
    assert {"run.py", "ensemble.py", "aggregate.py", "analysis.py", "build.py"} <= {p.name for p in mods}
    bad = [f"{p.name}:{x}" for p in mods for x in scene_reads(ast.parse(p.read_text(encoding="utf-8")))]
    assert not bad, "Scene fields read after resolution:\n" + "\n".join(bad)
    assert scene_reads(ast.parse("def f(scene):\n    return g(scene.network)\n"))  # the rule can fail
    assert not scene_reads(ast.parse("def f(scene):\n    return g(resolve(scene))\n"))


# ------------------------------------------------- (ii) the request is what analyse was given
def _scenes(tmp_path):
    """The embedded default scene, loaded as ``nonaffine run`` does (cli/run.py: load_scene(None)),
    and every scene of inputs/ (example_scene.toml beside a placeholder of the data file it names)."""
    out = {"default": load_scene(None)}
    for p in INPUTS:
        q = tmp_path / p.name
        shutil.copy(p, q)
        if p.name == "example_scene.toml":
            (tmp_path / "net.data").write_text("not read: resolving reads no network\n")
        out[p.name] = load_scene(q)
    assert len(out) >= 6
    return out


def _old_analyse_kwargs(scene, *, omega_w=None, needs=None, **options) -> dict:
    """What ``analysis.analyse_scene`` passed to ``analyse`` before the plan (the code of
    commit 9dafee4, copied), every argument it left out at ``analyse``'s default."""
    ph, so, o = scene.physics, scene.solver, scene.outputs
    if needs is None:
        o_ = scene.outputs
        mode_outputs = o_.modes or "relaxation" in o_.figures or "ipr" in o_.figures
        vectors = o_.modes or "ipr" in o_.figures
        k = scene.solver.slowest_modes
        if mode_outputs:
            needs = Needs(spectra=True, modes="slowest" if k else "all", vectors=vectors, slowest=k)
        else:
            needs = Needs(spectra=True, modes="free" if o_.results else "none", vectors=vectors)
        options.setdefault("distribution", mode_outputs or o_.results)
    options.setdefault("n_bins", o.relaxation_bins)
    options.setdefault("per_node", o.per_node)
    protocol = getattr(scene.drive, "protocol", "boundary")
    if protocol == "boundary":
        drive = {"f0": scene.drive.f0, "balance": scene.drive.balance}
    else:
        drive = {"protocol": protocol, "solvent_viscosity": getattr(ph, "solvent_viscosity", 0.0)}
    kw = dict(
        omega_w=scene.frequencies.values() if omega_w is None else omega_w,
        needs=needs,
        rtol=so.rtol,
        solver=so.name,
        drag=ph.drag,
        hydrodynamics=ph.hydrodynamics,
        bead_radius=ph.bead_radius,
        **drive,
        bending_scale=ph.bending_scale,
        floppy_tol=so.floppy_tol,
        **options,
    )
    defaults = {
        k: p.default
        for k, p in inspect.signature(analyse).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    return {**defaults, **kw}


def _old_run_kwargs(scene) -> dict:
    """run._run_scene before the plan: the scene's frequencies and the network picture's."""
    o = scene.outputs
    omega = scene.frequencies.values()
    w_net = o.network_omega if o.network_omega > 0 else float(omega.min())
    return _old_analyse_kwargs(scene, omega_w=omega, picture_omega=w_net if "network" in o.figures else None)


def _old_member_kwargs(scene) -> dict:
    """ensemble._compute before the plan (the member scene's keys but the network are the scene's)."""
    needs = Needs(spectra=True, modes="auto", vectors=True, kappa0=scene.ensemble.kappa0)
    return _old_analyse_kwargs(scene, needs=needs, tau_edges=tau_edges(scene), per_node=False)


def _assert_same_arguments(new: dict, old: dict):
    assert set(new) <= set(old), set(new) - set(old)
    for k, v in new.items():
        if isinstance(old[k], np.ndarray) or isinstance(v, np.ndarray):
            assert isinstance(v, np.ndarray) and v.dtype == np.float64, k
            np.testing.assert_array_equal(v, old[k], err_msg=k, strict=True)  # to the bit
        else:
            assert v == old[k] and type(v) is type(old[k]), (k, v, old[k])
    # what the request leaves out is at analyse's default, there and before
    defaults = {
        k: p.default
        for k, p in inspect.signature(analyse).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    rest = {k: old[k] for k in set(old) - set(new) - {"report", "progress", "floppy_space"}}
    assert all(rest[k] is defaults[k] or rest[k] == defaults[k] for k in rest), rest


def test_run_request_is_what_analyse_was_given(tmp_path):
    scenes = _scenes(tmp_path)
    kinds = set()
    for name, sc in scenes.items():
        plan = resolve(sc)
        req = plan.analysis
        assert (req.needs, req.distribution) == needs_of_scene(sc), name
        _assert_same_arguments(req.kwargs(), _old_run_kwargs(sc))
        kinds |= {(sc.network.source, req.protocol, req.needs.modes, req.picture_omega is None)}
    assert len({k[0] for k in kinds}) == 4 and len({k[1] for k in kinds}) == 2  # every source, both protocols
    assert {k[2] for k in kinds} >= {"all", "free"} and {k[3] for k in kinds} == {True, False}


def test_member_request_is_what_analyse_was_given(tmp_path):
    for name, sc in _scenes(tmp_path).items():
        plan = resolve_ensemble(sc)
        assert plan.analysis == member_request(sc)
        _assert_same_arguments(plan.analysis.kwargs(), _old_member_kwargs(sc))
        assert [mp.member for mp in plan.members] == members_of(sc)
        for mp in plan.members:
            assert mp.network == network_recipe(member_scene(sc, mp.member))
            assert mp.fingerprint == fingerprint(sc, mp.member)


def test_member_fingerprints_are_those_of_the_stores_before_the_plan():
    """A member store grown before the plan resumes: the fingerprint is the old code's recipe
    (commit 1ae4219: sha256 of the repr of the member scene's specs, its frequencies, the
    distribution's settings and the store format), with the specs' texts as that commit printed
    them. The frequencies enter as this machine's numpy computes them (np.logspace's last bits
    depend on the CPU's SIMD kernels, so a store moved to another machine may be recomputed:
    never a wrong resume); a renamed, added or reordered spec field fails here."""
    from nonaffine.pipeline.scene import parse_scene

    sc = parse_scene(
        '[network]\nsource = "peptide"\nsize = 24\nkernel = "metropolis"\n'
        "[ensemble]\nseeds = [3, 4]\nmcs = [64, 256]\nkappa0 = true\n"
    )
    plan = resolve_ensemble(sc)
    omega = np.logspace(np.log10(1e-06), np.log10(100.0), 81).tolist()
    for mp in plan.members:
        net = OLD_NETWORK_REPR.replace("seed=3", f"seed={mp.member.seed}").replace("mcs=64", f"mcs={mp.member.mcs}")
        text = f"({net}, {OLD_PHYSICS_REPR}, {OLD_DRIVE_REPR}, {omega!r}, {OLD_SOLVER_REPR}, True, 0.01, 100000000.0, 50, 4)"
        assert mp.fingerprint == hashlib.sha256(text.encode()).hexdigest(), mp.member.key
    assert len({mp.fingerprint for mp in plan.members}) == 4
    (other,) = plan.members[0].other_kernels
    assert other[0] == "rejection-free" and other[1] != plan.members[0].fingerprint


# the specs of member xi10_t64_s3 as commit 1ae4219 printed them (repr)
OLD_NETWORK_REPR = (
    "NetworkSpec(source='peptide', path='', coeffs='', boundary_tol=-1.0, prune=False, nx=24, "
    "ny=24, p=0.75, mu=1.0, kappa=0.001, seed=3, cut_fibres=False, intact_boundary=True, "
    "top=(), bottom=(), size=24, coverage=0.525, xi=10.0, mcs=64, psi_h=1.0, "
    "fibre_modulus=1.0, lateral_ratio=1.0, kernel='metropolis', rigid=False, dimension=0, "
    "nz=4, mapping='contact', crosslink='hinged', crosslink_bending=None, bundle='coupled', "
    "dangling='keep')"
)
OLD_PHYSICS_REPR = (
    "PhysicsSpec(drag=1.0, bending_scale=1.0, hydrodynamics='none', bead_radius=0.5, solvent_viscosity=0.0)"
)
OLD_DRIVE_REPR = "DriveSpec(f0=1.0, balance=False, protocol='boundary')"
OLD_SOLVER_REPR = "SolverSpec(name='auto', floppy_tol=None, rtol=1e-06, slowest_modes=0)"


def test_output_plan_is_what_run_wrote_with(tmp_path):
    from nonaffine.pipeline.resolve import planned_files, scene_inputs

    for name, sc in _scenes(tmp_path).items():
        o = resolve(sc).outputs
        assert list(o.files) == planned_files(sc) and list(o.inputs) == scene_inputs(sc)
        assert (o.units is not None) == sc.units.experimental and o.text == sc.text and o.source == sc.source
        assert o.protocol == sc.drive.protocol and o.rtol == sc.solver.rtol and o.seed == sc.network.seed
        if name == "example_scene.toml":
            assert str(tmp_path / "net.data") in o.inputs and o.units.young_modulus == sc.units.young_modulus


# ---------------------------------------------------------------------- (iii) frozen values
def test_plans_are_frozen_hashable_values(tmp_path):
    for name, sc in _scenes(tmp_path).items():
        plan, again = resolve(sc), resolve(sc)
        assert isinstance(plan, RunPlan) and plan == again and hash(plan) == hash(again)
        ens = resolve_ensemble(sc)
        assert isinstance(ens, EnsemblePlan) and hash(ens) == hash(resolve_ensemble(sc))
        assert pickle.loads(pickle.dumps(ens)) == ens  # what the dask workers receive
        for value in (plan, plan.network, plan.analysis, plan.outputs, ens, ens.members[0], ens.aggregate):
            field = dataclasses.fields(value)[0].name
            with pytest.raises(dataclasses.FrozenInstanceError):
                setattr(value, field, None)
        kw = plan.analysis.kwargs()
        kw["omega_w"][0] = -1.0  # the arrays handed out are copies: the plan stays as resolved
        assert plan.analysis.omega_w[0] > 0 and plan == again
