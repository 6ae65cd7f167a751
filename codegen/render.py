"""Render the Paparazzi module: every template under codegen/templates/overlay/.

`python -m codegen generate --params params/bebop1.toml --out DIR` writes each
`*.j2` (recursively, sorted) to DIR/<relative path without .j2>, all with one
context (codegen.context.build_context), and copies every other file (C files
in which nothing is substituted) as it is. The output is deterministic: same
profile -> same bytes (no timestamps, sorted traversal, one trailing newline).
The command renders the module a vehicle flies: the profile ``as_flown`` (codegen.schema; with
flight.save_as_flown, the Bebop's default, the authors' flown save). ``render()`` renders the
profile it is given (the simulator's extension, paper mode, keeps [episode]'s save).
"""
from __future__ import annotations

import errno
import os
import shutil
import sys
import tempfile
from pathlib import Path

import jinja2

from codegen.messages import LOG_SIGN_LINK

#: the core's numeric variants (aoa_qformat.h AOA_FIXED 0 / 1)
NUMERIC = ("float", "fixed")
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


def _install(files: dict[Path, bytes], out_dir: Path) -> None:
    """Write files (relative path -> bytes) under out_dir with no partial overlay: everything is
    written into a staging folder next to out_dir first (a full disk fails there), then renamed
    into place; a file whose bytes are unchanged is left alone (its mtime kept for make)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "not a directory", str(out_dir))
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        for rel, data in files.items():
            (stage / rel).parent.mkdir(parents=True, exist_ok=True)
            (stage / rel).write_bytes(data)
        if not out_dir.exists():
            os.rename(stage, out_dir)  # a new overlay appears whole
            return
        for rel, data in files.items():
            dest = out_dir / rel
            if not dest.is_file() or dest.read_bytes() != data:
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(stage / rel, dest)  # atomic: a parallel build never reads half a file
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def render(params, out_dir: str | Path, only: str | None = None, paparazzi: str = "master",
           msg_ids: dict[str, int] | None = None, sign_key: bytes | None = None,
           numeric: str = "float") -> list[Path]:
    """Render every template into out_dir; return the written paths (sorted).

    only: a glob on the output file name (e.g. "aoa_*" for the portable core alone).
    paparazzi: the target tree, "master" or "v5" (codegen.paparazzi_context.TARGETS).
    msg_ids: {message name: id} replacing codegen.messages' default ids.
    sign_key: the vehicle's signing key (codegen.signkey), rendered into aoa_config.h as
    AIRFLOW_OA_SIGN_KEY; None (the default) renders no key: the module runs unsigned.
    numeric: "float" (float32, the default) or "fixed" (the integer-only core, codegen.fixedpoint):
    the default of AOA_FIXED in aoa_qformat.h; every other file is the same.
    """
    from codegen.context import build_context
    from codegen.messages import with_ids
    from codegen.module_config import core_defines, glue_defines, nps_defines, task_defines
    from codegen.paparazzi_context import FLIGHT_PLANS
    from codegen.signkey import KEY_BYTES
    out_dir = Path(out_dir)
    if numeric not in NUMERIC:
        raise ValueError(f"numeric {numeric!r}: one of {', '.join(NUMERIC)}")
    ctx = build_context(params, with_ids(msg_ids or {}), paparazzi, numeric)
    if paparazzi == "v5" and params.task.obstacle == "wall":
        raise ValueError("a wall task needs Paparazzi master's guided horizontal navigation "
                         "(NAV_HORIZONTAL_MODE_GUIDED), which 5.x has not; render it with --paparazzi master")
    ctx["config"] = {"core": core_defines(params),
                     "glue": glue_defines() + task_defines(params) + nps_defines(params)}
    # one flight plan: the task's (the module flies no other); the others are not rendered
    skip = {Path("conf/flight_plans") / f"{n}.xml" for t, n in FLIGHT_PLANS.items() if t != params.task.obstacle}
    if sign_key is not None and len(sign_key) != KEY_BYTES:
        raise ValueError(f"sign_key has {len(sign_key)} bytes, a signing key {KEY_BYTES}")
    ctx["sign_key_hex"] = sign_key.hex() if sign_key is not None else ""
    ctx["log_sign_link"] = LOG_SIGN_LINK
    env = _env()
    files: dict[Path, bytes] = {}
    for rel in templates():
        if rel.with_suffix("") in skip:
            continue
        if only is None or rel.with_suffix("").match(only):
            text = env.get_template(rel.as_posix()).render(**ctx)
            files[rel.with_suffix("")] = (text.rstrip("\n") + "\n").encode("utf-8")
    for rel in static_files():
        if only is None or rel.match(only):
            files[rel] = (TEMPLATE_ROOT / rel).read_bytes()
    _install(files, out_dir)
    return sorted(out_dir / rel for rel in files)


def main(argv: list[str] | None = None) -> int:
    from codegen.schema import run_command
    return run_command(_main, sys.argv[1:] if argv is None else argv)


def _main(argv: list[str]) -> int:
    from codegen.messages import parse_id_options, with_ids
    from codegen.schema import CommandParser, UsageError, add_profile_arguments, as_flown, profile_from_args
    ap = CommandParser(prog="python -m codegen generate",
                       description="Render the Paparazzi module (portable C core, glue, "
                                   "airframe/messages fragments) from a vehicle profile, with the save "
                                   "it flies (flight.save_as_flown: the authors' flown save, THROTTLE "
                                   "flight.save_throttle for flight.save_time; --set flight__save_as_flown=false "
                                   "for [episode]'s save).")
    add_profile_arguments(ap)
    ap.add_argument("--out", required=True, help="output directory (the overlay root)")
    ap.add_argument("--paparazzi", default="master", choices=["master", "v5"],
                    help="the Paparazzi tree: current master, or the 5.x series the paper flew (5.13)")
    ap.add_argument("--msg-id", action="append", metavar="NAME=ID",
                    help="message id other than codegen/messages.py's (repeatable, or comma-separated)")
    key = ap.add_mutually_exclusive_group()
    key.add_argument("--sign-key", metavar="FILE",
                     help="render this vehicle's signing key file (docs/signing.md) into the module as "
                          "AIRFLOW_OA_SIGN_KEY; without a key the module's messages are unsigned")
    key.add_argument("--new-sign-key", action="store_true",
                     help="make a new random signing key file beside the output, <out>.sign.key (mode 0600), "
                          "and render it into the module; an existing key file is never overwritten")
    ap.add_argument("--numeric", default="float", choices=list(NUMERIC),
                    help="the core's arithmetic: float32 (default) or the integer-only fixed-point core "
                         "(AOA_FIXED 1 in aoa_qformat.h; docs/fixed_point.md)")
    args = ap.parse_args(argv)
    params = as_flown(profile_from_args(args))
    sign_key = _sign_key(args)
    try:
        ids = parse_id_options(args.msg_id)
        with_ids(ids)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    try:
        paths = render(params, args.out, paparazzi=args.paparazzi, msg_ids=ids, sign_key=sign_key,
                       numeric=args.numeric)
    except OSError as exc:
        raise UsageError(f"cannot write the overlay to {args.out}: {exc.strerror or exc}; nothing was "
                         "changed there, free space or choose another --out") from None
    except ValueError as exc:  # a task the tree or the arena cannot fly (codegen.paparazzi_context)
        raise UsageError(str(exc)) from None
    for p in paths:
        print(p)
    if args.new_sign_key:
        _write_new_key(args.out, sign_key)
    if sign_key is None:  # after the rendering: bad input stays one line (tests/test_cli_bad_input.py)
        print("warning: no signing key (--sign-key FILE or --new-sign-key): the module's RL messages are unsigned",
              file=sys.stderr)
    return 0


def _write_new_key(out, key: bytes) -> None:
    from codegen.schema import UsageError
    from codegen.signkey import KeyFileError, key_path_beside, write_new_key
    try:
        path = write_new_key(key_path_beside(out), key)
    except KeyFileError as exc:
        raise UsageError(f"{exc}; the module in {out} holds a key no file has: render it again") from None
    print(f"signing key: new key file {path} (mode 0600; give it to the ground station with --sign-key)",
          file=sys.stderr)


def _sign_key(args) -> bytes | None:
    """The key of --sign-key / --new-sign-key (the new file's path is printed, the key never);
    None when neither is given."""
    from codegen.schema import UsageError
    from codegen.signkey import KeyFileError, already_exists, key_path_beside, new_key, read_key
    try:
        if args.new_sign_key:  # made now, written once the module is rendered (_write_new_key)
            path = key_path_beside(args.out)
            if path.exists() or path.is_symlink():
                raise KeyFileError(already_exists(path))
            return new_key()
        if args.sign_key:
            return read_key(args.sign_key)
    except KeyFileError as exc:
        raise UsageError(str(exc)) from None
    return None


if __name__ == "__main__":
    sys.exit(main())
