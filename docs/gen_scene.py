"""Generate docs/scene.md, the reference of every scene key, from nonaffine.pipeline.scene_keys.

    python docs/gen_scene.py           # (re)write docs/scene.md
    python docs/gen_scene.py --check   # exit 1 if docs/scene.md is not what the table gives

The table is ONE: the spec dataclasses' fields (types, defaults) and scene_keys.DOCS (units,
meaning); ``nonaffine scene keys`` prints the same rows. tests/test_scene_keys.py checks that
docs/scene.md is current. Reads the package of this tree (``src``), whatever is installed.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "scene.md"


def generate() -> str:
    sys.path.insert(0, str(ROOT / "src"))
    from nonaffine.pipeline.scene_keys import markdown

    return markdown()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = generate()
    if "--check" in argv:
        if OUT.read_text(encoding="utf-8") != text:
            print(f"{OUT} is stale: run python docs/gen_scene.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
