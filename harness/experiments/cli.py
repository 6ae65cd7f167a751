"""`python -m harness experiments {train,evaluate,snr,episodes,grid,paper,reconcile,task}`: the paper's
simulation study (van Dam & van Kampen 2020, section V.B) in batch mode (harness.batch), in paper
mode (train, evaluate, snr and episodes also with `--chain full`: the full chain, issue 9, into
results/fullchain/ by default); `python -m harness experiments flight`: its section VI in the
full chain (harness.experiments.flight, results/flight/REPORT.md).

Every command writes results/<name>/ (REPORT.md with our numbers next to the paper's, JSON/CSV
data, PNG figures, tasks/<hash>.json cache) and resumes from the cache when re-run.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

from codegen.schema import (COUNT, MAX_SEED, CommandParser, UsageError, add_profile_arguments, add_seed_argument,
                            integer, output_folder, parse_changes, profile_from_args, run_command)
from harness.experiments.variants import VARIANTS

#: command -> module of harness.experiments that runs it (``run(args)``)
MODULES = {"train": "train", "evaluate": "evaluate", "snr": "snr", "episodes": "training_length", "grid": "grid",
           "paper": "paper", "reconcile": "reconcile", "task": "task_seeds"}


def _common(p: argparse.ArgumentParser, agents: int, episodes: int, eval_episodes: int, chain: bool = False) -> None:
    g = p.add_argument_group("scale")
    g.add_argument("--agents", type=COUNT, default=agents, help=f"agents (per level / set / N) (default {agents})")
    g.add_argument("--episodes", type=integer(0, 10**6), default=episodes,
                   help=f"training episodes per agent (default {episodes})")
    g.add_argument("--eval-episodes", type=integer(0, 10**6), default=eval_episodes,
                   help=f"greedy evaluation episodes per agent (default {eval_episodes})")
    add_seed_argument(g)
    g.add_argument("--seeds", type=integer(0, MAX_SEED), nargs="+", default=None, metavar="N",
                   help="independent seeds instead of --seed: N (= 1..N) or a list S1 S2 ...; each seed's "
                        "results in OUT/seed<s>/ and the headlines as mean and spread over them")
    m = p.add_argument_group("model")
    add_profile_arguments(m)
    if chain:
        m.add_argument("--chain", choices=("paper", "full"), default="paper",
                       help="paper: Eq 18 + the paper's noise injected (default); full: the true vehicle, its "
                            "sensors and the core's own estimate (docs/fullchain.md), default --out results/fullchain")
        m.add_argument("--truth", default=None, metavar="NAME|PATH",
                       help="--chain full: the true vehicle's profile (default <params>_truth)")
    x = p.add_argument_group("execution")
    x.add_argument("--workers", type=integer(1, 1024), default=None,
                   help="local worker processes (default: all cores)")
    x.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786", help="run the tasks on this Dask cluster")
    x.add_argument("--block", type=COUNT, default=520, help="agents per task (default 520)")
    x.add_argument("--slots", type=COUNT, default=1000, help="agents stepped at once per task (default 1000)")
    x.add_argument("--out", default="results", help="results folder (default results/)")
    x.add_argument("--no-progress", action="store_true", help="no progress bar")
    x.add_argument("--keep-logs", metavar="DIR", default=None,
                   help="also write every episode's decision log as CSV to DIR/<study>/agent<gid>/ep<k>.csv "
                        "(tasks run from now on; cached tasks are not re-run)")


def parser() -> argparse.ArgumentParser:
    ap = CommandParser(prog="python -m harness experiments",
                       description="The paper's simulation study (section V.B) in batch mode.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("train", help="100 agents x 500 episodes, 100 evaluations each (Fig 9, 10, 11)")
    _common(p, 100, 500, 100, chain=True)
    p = sub.add_parser("evaluate", help="one policy over 10,000 greedy episodes (100 blocks of 100)")
    _common(p, 100, 0, 100, chain=True)
    p.add_argument("--policy", help="JSON file with 'policy': 27 action codes (default results/train/top_policy.json)")
    p.add_argument("--blocks", type=COUNT, default=100, help="blocks (default 100)")
    p.add_argument("--per-block", type=COUNT, default=100, help="episodes per block (default 100)")
    p = sub.add_parser("snr", help="26 noise levels, 100 agents x 500 episodes each (Fig 12, 13)")
    _common(p, 100, 500, 100, chain=True)
    p.add_argument("--levels", type=integer(1, 26), default=26, help="how many of the 26 levels (spread; default 26)")
    p = sub.add_parser("episodes", help="N in {25, 50, 100, 500, 1000} training episodes (Fig 14)")
    _common(p, 100, 0, 100, chain=True)
    p.add_argument("--ns", nargs="+", type=COUNT, default=[25, 50, 100, 500, 1000], help="training lengths")
    p = sub.add_parser("grid", help="216 hyper-parameter sets x 10 agents, initial and continued training (Table 1)")
    _common(p, 10, 500, 100)
    p.add_argument("--sets", type=integer(1, 216), default=216, help="how many of the 216 sets (spread; default 216)")
    sub.add_parser("flight", add_help=False,   # dispatched in main before parsing; listed for --help
                   help="section VI in the full chain into results/flight/REPORT.md (own options: flight --help)")
    sub.add_parser("readme", add_help=False, help="the docs' numbers from the committed results (--check, --snapshot)")
    sub.add_parser("snapshot", add_help=False, help="a finished run's REPORT.md into docs/<name>_report.md")
    sub.add_parser("task-bins", add_help=False,
                   help="a task's state bins fitted to its signal (own options: task-bins --help)")
    p = sub.add_parser("paper", help="all of the above into results/paper/REPORT.md")
    _common(p, 100, 500, 100)
    p.add_argument("--levels", type=integer(1, 26), default=26)
    p.add_argument("--sets", type=integer(1, 216), default=216)
    p.add_argument("--grid-agents", type=COUNT, default=10, help="agents per grid set (default 10)")
    p.add_argument("--blocks", type=COUNT, default=100)
    p.add_argument("--per-block", type=COUNT, default=100)
    p.add_argument("--ns", nargs="+", type=COUNT, default=[25, 50, 100, 500, 1000])
    p.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS),
                   help="modelling variants to train as well (default all)")
    p.add_argument("--snr-variants", nargs="*", default=["eps_tick", "eps_state"], choices=list(VARIANTS),
                   help="modelling variants whose noise study runs too (default eps_tick eps_state)")
    p.add_argument("--snr-variant-agents", type=COUNT, default=25,
                   help="agents per noise level in a variant's noise study (default 25)")
    p.add_argument("--reconciled-seeds", type=COUNT, default=1,
                   help="the reconciled part's seeds: the first N of --seeds (default 1: the 30-minute budget)")
    p.add_argument("--only", nargs="*", default=None,
                   choices=["train", "evaluate", "snr", "episodes", "flight", "grid", "variants", "reconciled"],
                   help="run only these parts")
    p = sub.add_parser("task", help="a ceiling's or wall's study (train, snr, episodes) beside the ground's, "
                                    "into results/tasks/<task>/REPORT.md (--task ceiling|wall; --chain full: "
                                    "results/fullchain/tasks/<task>/)")
    _common(p, 100, 500, 100, chain=True)
    p.add_argument("--levels", type=integer(1, 26), default=26, help="how many of the 26 noise levels (default 26)")
    p.add_argument("--ns", nargs="+", type=COUNT, default=[25, 50, 100, 500, 1000], help="training lengths")
    p = sub.add_parser("reconcile", help="every combination of the paper's open choices, judged on all claims at once")
    _common(p, 100, 500, 100)
    p.add_argument("--levels", type=integer(1, 26), default=26)
    p.add_argument("--blocks", type=COUNT, default=100)
    p.add_argument("--per-block", type=COUNT, default=100)
    p.add_argument("--ns", nargs="+", type=COUNT, default=[25, 50, 100, 500, 1000])
    p.add_argument("--configs", nargs="*", default=None, metavar="NAME",
                   help="only these combinations (names as in the report, e.g. per_tick+paper+full_thrust+flags+512hz)")
    p.add_argument("--learn-seeds", type=COUNT, default=20,
                   help="seeds of the make-episodes-style learning check per combination (default 20)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input (arguments, profile, --set) prints one line and returns 2."""
    return run_command(_main, sys.argv[1:] if argv is None else argv)


def _main(argv: list[str]) -> int:
    if argv and argv[0] == "flight":   # section VI in the full chain (its own options, --help)
        from harness.experiments.flight import main as flight_main
        return flight_main(argv[1:])
    if argv and argv[0] == "readme":   # README's generated numbers (its own options, --help)
        from harness.experiments.readme import main as readme_main
        return readme_main(argv[1:])
    if argv and argv[0] == "snapshot":   # a run's REPORT.md into docs/ (its own options, --help)
        from harness.experiments.snapshot import main as snapshot_main
        return snapshot_main(argv[1:])
    if argv and argv[0] == "task-bins":   # a task's fitted [state] bins (its own options, --help)
        from harness.experiments.task_bins import main as task_bins_main
        return task_bins_main(argv[1:])
    args = parser().parse_args(argv)
    args.changes = parse_changes(args.set_)
    from sim.task_world import check_chain
    check_chain(profile_from_args(args), getattr(args, "chain", "paper"))   # a bad profile or value stops here
    if getattr(args, "chain", "paper") == "full":
        from harness.experiments.tasks import truth_of
        truth_of(args)               # and a bad truth profile
        if args.out == "results":
            args.out = "results/fullchain"
    output_folder(args.out)
    if args.keep_logs:
        output_folder(args.keep_logs, "--keep-logs")
    if args.cmd != "evaluate" and args.eval_episodes < 1:
        raise UsageError("--eval-episodes must be >= 1: the reports are about the greedy evaluation episodes")
    if args.seeds == [0]:
        raise UsageError("--seeds: N >= 1, or a list of seeds in 0 .. 2**32-1")
    if args.workers is None:
        args.workers = os.cpu_count() or 1
    t0 = time.perf_counter()
    mod = importlib.import_module(f"harness.experiments.{MODULES[args.cmd]}")
    if args.cmd not in ("paper", "reconcile", "task") and args.seeds:
        from harness.experiments.paper import over_seeds_report
        where = over_seeds_report(args, mod)
    else:
        mod.run(args)
        where = f"{args.out}/tasks/{args.task}/REPORT.md" if args.cmd == "task" else f"{args.out}/{args.cmd}/REPORT.md"
    print(f"{args.cmd}: done in {time.perf_counter() - t0:.1f} s; report in {where}")
    return 0
