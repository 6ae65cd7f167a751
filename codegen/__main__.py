"""python -m codegen {check,fit,generate} ... (each with --help)."""
from __future__ import annotations

import argparse
import sys


def _check(argv: list[str]) -> int:
    from codegen.schema import ParamError, load_params
    ap = argparse.ArgumentParser(prog="python -m codegen check", description="Validate vehicle profiles.")
    ap.add_argument("profiles", nargs="+", help="TOML files or names in params/")
    args = ap.parse_args(argv)
    rc = 0
    for prof in args.profiles:
        try:
            load_params(prof)
            print(f"{prof}: ok")
        except ParamError as exc:
            print(f"error: {exc}", file=sys.stderr)
            rc = 1
    return rc


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    commands = {"check": "validate vehicle profiles",
                "fit": "fit vehicle parameters from measurement logs",
                "generate": "render the Paparazzi module"}
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in commands:
        print("usage: python -m codegen {check,fit,generate} ...\n")
        for k, v in commands.items():
            print(f"  {k:10s} {v}")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    cmd, rest = argv[0], argv[1:]
    if cmd == "check":
        return _check(rest)
    if cmd == "fit":
        from codegen.fits.cli import main as fit_main
        return fit_main(rest)
    from codegen.render import main as gen_main
    return gen_main(rest)


if __name__ == "__main__":
    sys.exit(main())
