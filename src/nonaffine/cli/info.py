"""``info`` (the provenance of an output file) and ``scene show | keys`` (the default scene, the keys)."""

from __future__ import annotations

import sys

from .common import add_command


def register(sub) -> None:
    i = add_command(
        sub,
        "info",
        help="the provenance of a CSV table or results.h5 this tool wrote",
        func=cmd_info,
        example="nonaffine info out/spectra.csv",
        description="Print the provenance of a CSV table or results.h5 written by nonaffine: its first "
        "header line, then one KEY = VALUE line per option that changed its numbers (friction, "
        "protocol, solver, rtol, ...; docs/outputs.md 'Provenance'). Any other file: exit status 2.",
    )
    i.add_argument("file", help="a CSV table or results.h5 written by nonaffine")

    s = add_command(
        sub,
        "scene",
        help="the embedded default scene as TOML (show), or every scene key (keys)",
        func=cmd_scene,
        example="nonaffine scene show",
        description="show: print the embedded default scene as TOML (nonaffine run FILE of it reproduces "
        "nonaffine run); keys: every scene key with its type, default, units and meaning (docs/scene.md).",
    )
    s.add_argument("what", choices=("show", "keys"), help="show: the default scene; keys: the keys")


def cmd_info(args) -> int:
    from ..api.tools import describe_output_file

    sys.stdout.write("\n".join(describe_output_file(args.file)) + "\n")
    return 0


def cmd_scene(args) -> int:
    from ..api.tools import default_scene_text, scene_keys_text

    sys.stdout.write(default_scene_text() if args.what == "show" else scene_keys_text())
    return 0
