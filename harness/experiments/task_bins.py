"""`python -m harness experiments task-bins --task wall`: a task's [state] bins by the rule of
sim.task_bins (docs/task_bins.md), printed as the TOML section its overlay holds.

    python -m harness experiments task-bins --task wall           # print the rule's [state]
    python -m harness experiments task-bins --task wall --check   # exit 1 if tasks/wall.toml differs
    python -m harness experiments task-bins --task wall --write   # put them into tasks/wall.toml
"""
from __future__ import annotations

import argparse
import re
import sys

from codegen.schema import (OVERLAYS_DIR, CommandParser, UsageError, add_profile_arguments, profile_from_args,
                            run_command)
from sim.task_bins import fit_bins, rounded, state_toml, within_paper_rounding
from sim.task_snr import far_state


def _parser() -> argparse.ArgumentParser:
    ap = CommandParser(prog="python -m harness experiments task-bins",
                       description="A task's state bins fitted to its signal (docs/task_bins.md): the first bin "
                                   "centred on the mean state at the crash distance, n_bins steps of "
                                   "(far state - crash state) / n_bins.")
    add_profile_arguments(ap)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true",
                   help="exit 1 when the profile's [state] (with --task's overlay) is not the rule's")
    g.add_argument("--write", action="store_true",
                   help="write the rule's [state] into params/overlays/tasks/<task>.toml (needs --task)")
    return ap


def write_overlay(task: str, section: str) -> str:
    """Replace (or append) the [state] section of params/overlays/tasks/<task>.toml; its path."""
    p = OVERLAYS_DIR / "tasks" / f"{task}.toml"
    text = p.read_text(encoding="utf-8")
    block = re.compile(r"^\[state\][^\n]*\n(?:(?!\[)[^\n]*\n)*", re.M)
    if block.search(text):
        text = block.sub(lambda _m: section + "\n", text, count=1).rstrip("\n") + "\n"
    else:
        text = text.rstrip("\n") + "\n\n" + section
    p.write_text(text, encoding="utf-8")
    return str(p)


def _main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.write and args.task in (None, "ground"):
        raise UsageError("task-bins --write: give --task ceiling|wall (the overlay it writes, "
                         "params/overlays/tasks/NAME.toml; the ground keeps the paper's bins)")
    params = profile_from_args(args)
    fit = fit_bins(params)
    st = params.state
    now = {"bin_first_centre": st.bin_first_centre, "bin_width": st.bin_width, "n_bins": st.n_bins}
    section = state_toml(params)
    print(f"# task {params.task.obstacle}, signal {params.task.signal}: far state {far_state(params):.4f} N/kg, "
          f"{fit['bin_first_centre']:.4f} N/kg at the crash distance {params.episode.z_term} m")
    print(section, end="")
    ground = params.task.obstacle == "ground"
    # the ground keeps the paper's bins (its configuration hash): the rule's to within the paper's rounding
    same = within_paper_rounding(now, fit) if ground else now == rounded(fit)
    what = ("the paper's, the rule's to within their rounding" if ground and same else
            "the rule's" if same else "not the rule's")
    print(f"# the profile's bins now: first centre {now['bin_first_centre']}, width {now['bin_width']}, "
          f"{now['n_bins']} bins ({what})")
    if args.write:
        print(f"# written into {write_overlay(args.task, section)}")
    if args.check and not same:
        print("task-bins --check: the profile's [state] is not the rule's; run it again with --write", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command(_main, sys.argv[1:] if argv is None else argv)
