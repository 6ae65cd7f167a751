"""Render the Paparazzi module: every template under codegen/templates/overlay/.

`python -m codegen generate --params params/bebop1.toml --out DIR` writes each
`*.j2` (recursively, sorted) to DIR/<relative path without .j2>, all with one
context (codegen.context.build_context), and copies every other file (C files
in which nothing is substituted) as it is. The output is deterministic: same
profile -> same bytes (no timestamps, sorted traversal, one trailing newline).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import jinja2

TEMPLATE_ROOT = Path(__file__).resolve().parent / "templates" / "overlay"


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_ROOT)),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                              trim_blocks=True, lstrip_blocks=True, autoescape=False)


def templates() -> list[Path]:
    """Relative paths of every template, sorted."""
    return sorted(p.relative_to(TEMPLATE_ROOT) for p in TEMPLATE_ROOT.rglob("*.j2") if p.is_file())


def static_files() -> list[Path]:
    """Relative paths of the files copied unchanged (everything under the overlay that is not a template)."""
    return sorted(p.relative_to(TEMPLATE_ROOT) for p in TEMPLATE_ROOT.rglob("*")
                  if p.is_file() and p.suffix != ".j2" and not p.name.startswith("."))


def _write(dest: Path, data: bytes) -> None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    if not dest.is_file() or dest.read_bytes() != data:  # keep mtimes for make
        tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, dest)  # atomic: a parallel build never reads half a file


def render(params, out_dir: str | Path, numeric: str = "float32", only: str | None = None,
           paparazzi: str = "master", msg_ids: dict[str, int] | None = None) -> list[Path]:
    """Render every template into out_dir; return the written paths (sorted).

    only: a glob on the output file name (e.g. "aoa_*" for the portable core alone).
    paparazzi: the target tree, "master" or "v5" (codegen.paparazzi_context.TARGETS).
    msg_ids: {message name: id} replacing codegen.messages' default ids.
    """
    from codegen.context import build_context
    from codegen.messages import with_ids
    if numeric != "float32":
        raise ValueError(f"numeric={numeric!r}: only float32 is implemented (fixed point is reserved)")
    out_dir = Path(out_dir)
    from codegen.module_config import core_defines, glue_defines
    ctx = build_context(params, with_ids(msg_ids or {}), paparazzi)
    ctx["config"] = {"core": core_defines(params), "glue": glue_defines()}
    ctx["numeric"] = numeric
    env = _env()
    written = []
    for rel in templates():
        if only is not None and not rel.with_suffix("").match(only):
            continue
        text = env.get_template(rel.as_posix()).render(**ctx)
        dest = out_dir / rel.with_suffix("")
        _write(dest, (text.rstrip("\n") + "\n").encode("utf-8"))
        written.append(dest)
    for rel in static_files():
        if only is not None and not rel.match(only):
            continue
        dest = out_dir / rel
        _write(dest, (TEMPLATE_ROOT / rel).read_bytes())
        written.append(dest)
    return sorted(written)


def main(argv: list[str] | None = None) -> int:
    from codegen.schema import load_params_or_exit
    ap = argparse.ArgumentParser(prog="python -m codegen generate",
                                 description="Render the Paparazzi module (portable C core, glue, "
                                             "airframe/messages fragments) from a vehicle profile.")
    ap.add_argument("--params", default="params/bebop1.toml", help="profile TOML or a name in params/")
    ap.add_argument("--out", required=True, help="output directory (the overlay root)")
    ap.add_argument("--numeric", default="float32", choices=["float32"],
                    help="numeric type of the core (fixed point reserved for later)")
    ap.add_argument("--paparazzi", default="master", choices=["master", "v5"],
                    help="the Paparazzi tree: current master, or the 5.x series the paper flew (5.13)")
    ap.add_argument("--msg-id", action="append", metavar="NAME=ID",
                    help="message id other than codegen/messages.py's (repeatable, or comma-separated)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    params = load_params_or_exit(args.params)
    from codegen.messages import parse_id_options, with_ids
    try:
        ids = parse_id_options(args.msg_id)
        with_ids(ids)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    paths = render(params, args.out, args.numeric, paparazzi=args.paparazzi, msg_ids=ids)
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
