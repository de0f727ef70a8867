"""Generate docs/api.md, the reference of the public Python API, from the docstrings.

    python docs/gen_api.py           # (re)write docs/api.md
    python docs/gen_api.py --check   # exit 1 if docs/api.md is not what the docstrings give

Documents every name of ``nonaffine.__all__`` in the order of ``nonaffine.api.EXPORTS``: functions
with their signature and docstring, classes with their docstring and public methods, namespaces
(``na.generate``, ``na.analysis``, ...) with every name of their ``__all__``. tests/test_api_docs.py
checks that docs/api.md is current. A build tool of the documentation, not of the library: it lives
here, not in the installed package, and reads the package of this tree (``src``), whatever is
installed.
"""

from __future__ import annotations

import inspect
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "api.md"
COMMAND = "python docs/gen_api.py"


def _import():
    sys.path.insert(0, str(ROOT / "src"))
    import nonaffine
    import nonaffine.api

    return nonaffine, nonaffine.api


def _doc(obj) -> str:
    doc = obj.__doc__ if isinstance(obj, (types.ModuleType, type)) else inspect.getdoc(obj)
    return inspect.cleandoc(doc or "").strip()


def _block(text: str) -> list[str]:
    return ["```text", text, "```", ""] if text else ["(no docstring)", ""]


def _signature(obj) -> str:
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return "(...)"


def _methods(cls) -> list[str]:
    """Public methods and properties defined on ``cls`` or its own bases in the package."""
    out = []
    seen = set()
    for klass in cls.__mro__:
        if klass is object or not klass.__module__.startswith("nonaffine"):
            continue
        for name, member in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            if isinstance(member, property):
                out.append((name, "", member.fget))
            elif inspect.isfunction(member):
                out.append((name, _signature(member), member))
            elif isinstance(member, (classmethod, staticmethod)):
                out.append((name, _signature(member.__func__), member.__func__))
    lines = []
    for name, sig, fn in sorted(out):
        lines += [f"#### `.{name}{sig}`", ""] + _block(_doc(fn))
    return lines


def _entry(prefix: str, name: str, obj, level: str = "###") -> list[str]:
    if isinstance(obj, type):
        kind = "exception" if issubclass(obj, BaseException) else "class"
        where = f"{obj.__module__}.{obj.__qualname__}"
        return (
            [f"{level} {kind} `{prefix}{name}`", "", f"Defined in `{where}`.", ""] + _block(_doc(obj)) + _methods(obj)
        )
    if callable(obj):
        return [f"{level} `{prefix}{name}{_signature(obj)}`", ""] + _block(_doc(obj))
    return [f"{level} `{prefix}{name}`", "", f"A constant: `{obj!r}`.", ""]


def render() -> str:
    """The text of docs/api.md."""
    nonaffine, api = _import()
    lines = [
        "# The public Python API",
        "",
        f"Generated from the docstrings by `{COMMAND}`; do not edit (tests/test_api_docs.py checks "
        "that it is current).",
        "",
        "```python",
        "import nonaffine as na",
        "```",
        "",
        "`na.__version__` is the installed version. Every other name of `nonaffine.__all__` follows, "
        "in the order of `nonaffine.api.EXPORTS`; the names are imported when first used, so "
        "`import nonaffine` stays cheap. Nothing below `nonaffine.api` is public.",
        "",
    ]
    names = [n for n in nonaffine.__all__ if n != "__version__"]
    lines += ["## Contents", ""] + [f"- `na.{n}`" for n in names] + [""]
    for name in names:
        obj = getattr(nonaffine, name)
        if isinstance(obj, types.ModuleType):
            lines += [f"## namespace `na.{name}`", "", f"Module `{obj.__name__}`.", ""] + _block(_doc(obj))
            for sub in obj.__all__:
                lines += _entry(f"na.{name}.", sub, getattr(obj, sub))
        else:
            lines += _entry("na.", name, obj, "##")
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = render()
    if "--check" in argv:
        if not OUT.exists() or OUT.read_text(encoding="utf-8") != text:
            print(f"{OUT.relative_to(ROOT)} is stale: run {COMMAND}", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text, encoding="utf-8")
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
