"""docs/api.md is generated from the docstrings (``python docs/gen_api.py``): it is current, it
documents every public name, and the API's own functions have numpydoc docstrings."""

from __future__ import annotations

import importlib.util
import inspect
import types
from pathlib import Path

import pytest

import nonaffine as na

ROOT = Path(__file__).resolve().parents[1]

#: public names defined outside nonaffine.api whose docstring is missing or not numpydoc
NO_DOCSTRING_YET: set[str] = set()


def _generator():
    spec = importlib.util.spec_from_file_location("gen_api", ROOT / "docs" / "gen_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_docs_api_md_is_current():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    assert text == _generator().render(), "docs/api.md is stale: run python docs/gen_api.py"
    assert "python docs/gen_api.py" in text.splitlines()[2]  # the command, at the top


def test_every_public_name_is_documented():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    for name in na.__all__:
        if name == "__version__":
            assert "`na.__version__`" in text
            continue
        obj = getattr(na, name)
        assert f"`na.{name}" in text, name
        if isinstance(obj, types.ModuleType):
            for sub in obj.__all__:
                assert f"`na.{name}.{sub}" in text, f"{name}.{sub}"


def _api_functions():
    """(qualified name, function) of every public function and method the api package defines."""
    out = []
    for name in na.__all__[1:]:
        obj = getattr(na, name)
        members = (
            [(f"{name}.{s}", getattr(obj, s)) for s in obj.__all__]
            if isinstance(obj, types.ModuleType)
            else [(name, obj)]
        )
        for qual, o in members:
            if inspect.isfunction(o) and o.__module__.startswith("nonaffine.api"):
                out.append((qual, o))
            if isinstance(o, type) and o.__module__ == "nonaffine.observables.results":  # the result values (ours)
                out += [
                    (f"{qual}.{m}", f)
                    for m, f in inspect.getmembers(o, inspect.isfunction)
                    if not m.startswith("_") and m not in ("fit",)
                ]
    return out


@pytest.mark.parametrize("qual,fn", _api_functions(), ids=lambda x: x if isinstance(x, str) else "")
def test_the_api_functions_have_numpydoc_docstrings(qual, fn):
    doc = inspect.getdoc(fn) or ""
    assert "Returns\n-------" in doc, f"{qual}: no numpydoc Returns section"
    params = [p for p in inspect.signature(fn).parameters if p not in ("self", "options", "kw")]
    if params:
        assert "Parameters\n----------" in doc, f"{qual}: no numpydoc Parameters section"
        body = doc.split("Parameters\n----------")[1].split("Returns\n-------")[0]
        missing = [p for p in params if p not in body]
        assert not missing, f"{qual}: parameters not documented: {missing}"


def test_every_public_class_has_a_docstring():
    for name in na.__all__[1:]:
        obj = getattr(na, name)
        if isinstance(obj, type) and name not in NO_DOCSTRING_YET:
            doc = obj.__doc__ or ""
            assert doc.strip() and not doc.startswith(f"{obj.__name__}("), name  # not the dataclass default


def test_the_staleness_check_can_fail(tmp_path, monkeypatch):
    gen = _generator()
    monkeypatch.setattr(gen, "OUT", tmp_path / "api.md")
    (tmp_path / "api.md").write_text("old\n")
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    assert gen.main(["--check"]) == 1
