"""python -m harness episodes — train and evaluate one agent as in flight.

Starts a simulated drone (`python -m harness drone`: sim + the generated C
module) and the ground-station critic (`python -m harness ground`) as two
processes on a fresh Ivy bus, runs N training episodes (default 50, the
paper's in-flight count) and then M greedy evaluation episodes (default 20),
with Table 1's hyper-parameters on the Bebop 1 profile, in the full chain by default (the true
vehicle, its sensors and the module's own estimator, docs/fullchain.md; --chain paper injects
Eq 18 plus the paper's noise instead). By default the agent flies the reconciled configuration
(harness.experiments.reconciled.RECONCILED: the readings the paper leaves open that make its claims
and the main job agree, the overlay params/overlays/reconciled.toml; --config paper for the paper's text
taken literally); --overlay, then --set, come on top.
Writes runs/<timestamp>/: the drone's flash (episode logs), the ground's
checkpoint and fetched logs, summary.json, and figures: the learning curve,
the final policy (as the paper's Fig 10) and the Q convergence (Fig 11).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from codegen.schema import (AC_ID, DEFAULT_PROFILE, DEFAULT_SEED, CommandParser, add_profile_arguments,
                            add_seed_argument, integer, load_truth, output_folder, profile_from_args, run_command)
from harness.checkpoint import read_json, write_json
from harness.ivylink import bus_address, bus_option, free_port


#: the main job's learner: the paper's critic; "plan" (harness.planning_critic) is one flag away. The
#: planning learner is better in paper mode but not in the full chain the main job flies
#: (docs/learner.md, bench/results/episodes_seeds.json)
DEFAULT_LEARNER = "paper"


def _spawn(args: list[str], **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "harness", *args], env=env, **kw)


def run(out: Path, n_train: int, n_eval: int, params: str = DEFAULT_PROFILE, seed: int = DEFAULT_SEED,
        ac_id: int = 1, bus: str | None = None, ftp: str = "ftp://127.0.0.1:0/", realtime: bool = False,
        progress: bool = True, changes: list[str] = (), chain: str = "paper", truth: str | None = None,
        overlays: list[str] = (), transport: str = "ftp", numeric: str = "float") -> dict:
    """Run a whole training + evaluation over a real bus; returns the summary.

    params: a profile name or path; overlays: its --overlay files (names in params/overlays/ or
    paths), then changes: its --set items (SECTION__KEY=VALUE), both for both sides;
    chain: "full" (the true vehicle ``truth``, default <params>_truth, and its sensors, the module's
    own estimator) or "paper"; transport: "ftp" (the logs) or "telemetry" (RL_STEPS only, no FTP);
    numeric: the drone's core, "float" or "fixed" (the integer-only core)."""
    if chain == "full":
        load_truth(params, truth)    # a missing true vehicle: one ParamError, before any process starts
    profile = (["--params", str(params)] + [w for o in overlays for w in ("--overlay", str(o))]
               + [w for c in changes for w in ("--set", c)])
    from tqdm import tqdm

    out.mkdir(parents=True, exist_ok=True)
    bus = bus or bus_address(free_port())
    ready = out / "drone_ready"
    ready.unlink(missing_ok=True)
    drone_args = ["drone", "--bus", bus, "--ac-id", str(ac_id), "--flash", str(out / "flash"),
                  *profile, "--seed", str(seed), "--noise-seed", str(seed),
                  "--ftp", ftp, "--ready-file", str(ready), "--chain", chain, "--transport", transport, "--numeric", numeric] + (
                  ["--realtime"] if realtime else []) + (
                  ["--truth", str(truth)] if truth else [])
    drone = _spawn(drone_args, stderr=open(out / "drone.log", "w"))
    try:
        deadline = time.monotonic() + 60
        while not ready.exists():
            if drone.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the drone did not start; see {out / 'drone.log'}")
            time.sleep(0.05)
        ftp = ready.read_text().strip()
        where = ["--ftp", ftp] if transport == "ftp" else ["--transport", "telemetry"]
        ground = _spawn(["ground", "--bus", bus, "--ac-id", str(ac_id), *where,
                         "--run-dir", str(out / "ground"), *profile,
                         "--train", str(n_train), "--eval", str(n_eval), "--seed", str(seed),
                         "--give-up-after", "60"],   # our own drone, silent for a minute, is gone
                        stdout=subprocess.PIPE, stderr=open(out / "ground.log", "w"), text=True)
        bar = tqdm(total=n_train + n_eval, desc=f"episodes ({n_train} train + {n_eval} eval)", unit="ep",
                   disable=not progress)
        seen = {True: 0, False: 0}
        saves = {True: 0, False: 0}
        for line in ground.stdout:
            res = json.loads(line)
            t = bool(res["training"])
            seen[t] += 1
            saves[t] += res["outcome"] == "CORRECT_SAVE"
            phase = "train" if t else "eval"
            bar.set_postfix_str(f"last: {phase} {res['outcome']}; correct saves: train {saves[True]}/{seen[True]}"
                                + (f", eval {saves[False]}/{seen[False]}" if seen[False] else ""))
            bar.update(1)
        bar.close()
        if ground.wait() != 0:
            raise RuntimeError(f"the ground station failed; see {out / 'ground.log'}")
    finally:
        drone.terminate()
        try:
            drone.wait(10)
        except subprocess.TimeoutExpired:
            drone.kill()
    ck = read_json(out / "ground" / "ground_checkpoint.json")
    summary = {"bus": bus, "ftp": ftp, "params": str(params), "overlays": [str(o) for o in overlays],
               "set": list(changes), "chain": chain, "seed": seed,
               "train": n_train, "eval": n_eval,
               "critic": ck["critic"]["config"], **read_json(out / "ground" / "ground_summary.json"),
               "results": ck["results"]}
    write_json(out / "summary.json", summary)
    from codegen.schema import load_params, parse_changes
    from harness.session_figures import plot_run
    ch = parse_changes(list(changes))
    p = load_params(params, overlays)
    plot_run(ck, out, p.replace(**ch) if ch else p)      # the run's own bins
    return summary


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input prints one line and returns 2."""
    return run_command(_main, argv)


def _main(argv: list[str] | None) -> int:
    ap = CommandParser(prog="python -m harness episodes", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", type=integer(0, 10**5), default=50, help="training episodes (default 50)")
    ap.add_argument("--eval", type=integer(0, 10**5), default=20, help="greedy evaluation episodes (default 20)")
    add_profile_arguments(ap)
    add_seed_argument(ap, "seed (exploration, on-board stream, noise)")
    ap.add_argument("--ac-id", type=AC_ID, default=1, help="aircraft id (default 1)")
    ap.add_argument("--bus", type=bus_option, default=None,
                    help="Ivy bus, e.g. 127.255.255.255:2010 (default: loopback, a free port)")
    ap.add_argument("--ftp", default="ftp://127.0.0.1:0/",
                    help="FTP address the drone serves its logs on (port 0: a free one)")
    ap.add_argument("--transport", choices=("ftp", "telemetry"), default="ftp",
                    help="ftp (default): the episodes' logs over FTP; telemetry: their steps in RL_STEPS only, "
                         "no log, no FTP (docs/wire.md)")
    ap.add_argument("--realtime", action="store_true", help="fly at 512 Hz wall clock (slow)")
    ap.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    ap.add_argument("--chain", choices=("full", "paper"), default="full",
                    help="full (default): the true vehicle, its sensors, the module's own estimator; "
                         "paper: Eq 18 plus the paper's noise injected")
    ap.add_argument("--truth", default=None, metavar="NAME|PATH",
                    help="--chain full: the true vehicle's profile (default <params>_truth)")
    ap.add_argument("--config", choices=("reconciled", "paper"), default="reconciled",
                    help="reconciled (default): the reconciled configuration of the paper's open choices "
                         "(the overlay params/overlays/reconciled.toml, before any --overlay; "
                         "docs/reconcile.md); paper: the paper's text taken literally")
    ap.add_argument("--learner", choices=("paper", "plan"), default=DEFAULT_LEARNER,
                    help="paper (default): the paper's Q(lambda), once per episode; plan: the ground station "
                         "plans on every accepted episode (harness.planning_critic, docs/learner.md)")
    args = ap.parse_args(argv)
    from harness.batch.agents import check_session_length
    check_session_length(args.train, args.eval)
    if args.config == "reconciled":
        from harness.experiments.reconciled import OVERLAY
        args.overlays = [OVERLAY] + list(args.overlays)
    args.set_ = [f"learning__learner={args.learner}"] + list(args.set_ or [])
    if args.task:                    # --task: its overlay, for both processes
        args.overlays, args.task = list(args.overlays) + [f"tasks/{args.task}"], None
    from sim.task_world import check_chain
    check_chain(profile_from_args(args), args.chain)   # the drone's loop (the engine's C loop); a bad profile stops here
    if args.chain == "full":
        load_truth(args.params, args.truth)     # and a missing true vehicle
    out = output_folder(args.out) / datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        s = run(out, args.train, args.eval, args.params, args.seed, args.ac_id, args.bus, args.ftp,
                args.realtime, changes=args.set_, chain=args.chain, truth=args.truth, overlays=args.overlays,
                transport=args.transport)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    mean = s["eval_mean_reward"]
    laid = " ".join([*(f"--overlay {o}" for o in s["overlays"]), *(f"--set {c}" for c in s["set"])])
    print(f"{s['chain']} chain, {args.config} configuration, {args.learner} learner ({laid}): "
          f"{s['episodes']} episodes ({s['train']} training, {s['eval']} evaluation), "
          f"{len(s['rejected'])} logs rejected, {len(s['lost'])} episodes lost")
    if mean is not None:
        print(f"evaluation: mean reward {mean:.1f}, correct saves {s['eval_correct_saves']:.0%} "
              "(paper, in flight: 80% after 50 episodes)")
    print(f"results in {out}/ (summary.json, learning_curve.png, policy.png, q_convergence.png)")
    return 0
