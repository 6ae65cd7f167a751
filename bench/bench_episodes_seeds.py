"""Benchmark: how reliably does the main job learn? `make episodes` trains one agent for 50
episodes and evaluates it on 20 greedy ones (the paper learned from scratch in flight to 80 %
correct saves in 50 episodes). This runs the same agent (the reconciled configuration,
harness.experiments.reconciled.RECONCILED) for seeds 1..N in batch mode — the same generated
core, plant and critic (harness.batch), in paper mode (Eq 18 plus the paper's noise injected) and
in the full chain (the true vehicle of params/bebop1_truth.toml, its sensors, the module's own
estimate) — with the paper's learner (``paper``, Watkins's Q(lambda), the main job's) and the
planning learner (``plan``, harness.planning_critic), and reports for each the distribution of correct saves, the
share of seeds reaching >= 80 %, and the crashes per agent in training (each a hit of the safety
controller in flight). ``--bus K`` also runs seeds 1..K of `python -m harness episodes` itself
(drone and ground over a real Ivy bus, full chain, about 10 s each) for both learners. Seed s in
batch is close to, not bit for bit, `make episodes --seed s` (the bus run flies back to the start
point instead of teleporting).

Writes bench/results/episodes_seeds.json. Usage: python bench/bench_episodes_seeds.py [--seeds 100]
[--bus 0] [--set section__key=value ...]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

LEARNERS = ("plan", "paper")
CHAINS = ("paper", "full")


def on_bus(changes: dict, seed: int, n_train: int, n_eval: int) -> dict:
    """One `python -m harness episodes` run (drone + ground over a real Ivy bus, full chain)."""
    from harness.bus_session import run
    from harness.checkpoint import read_json

    with tempfile.TemporaryDirectory() as d:
        s = run(Path(d) / "run", n_train, n_eval, seed=seed, progress=False, chain="full",
                changes=[f"{k}={v}" for k, v in changes.items()])
        results = read_json(Path(d) / "run" / "ground" / "ground_checkpoint.json")["results"]
    crashes = sum(1 for r in results[:n_train] if r.get("outcome") == "CRASH")
    pct = None if s["eval_correct_saves"] is None else float(100 * s["eval_correct_saves"])
    return {"seed": seed, "correct_pct": pct, "train_crashes": crashes,
            "mean_reward": None if pct is None else float(s["eval_mean_reward"]),
            "rejected": len(s["rejected"]), "lost": len(s["lost"])}


def distribution(runs: list[dict]) -> dict:
    import numpy as np

    c = np.array([r["correct_pct"] for r in runs if r["correct_pct"] is not None])
    crashes = np.array([r["train_crashes"] for r in runs])
    if not c.size:
        return {"share_80": None, "failed": len(runs), "runs": runs}
    return {"seeds": len(runs), "failed": len(runs) - c.size, "share_80": float(100 * np.mean(c >= 80.0)),
            "mean": float(c.mean()), "median": float(np.median(c)), "min": float(c.min()), "max": float(c.max()),
            "train_crashes_per_agent": float(crashes.mean()), "seed_1": runs[0], "runs": runs}


def headline(results: dict, seeds: int, n_train: int) -> dict:
    """The summary fields: the main job's learner (harness.bus_session.DEFAULT_LEARNER) in the full chain."""
    from harness.bus_session import DEFAULT_LEARNER
    from harness.experiments.reconciled import RECONCILED

    main_job = results[DEFAULT_LEARNER]["batch_full"]["share_80"]
    return {"name": "episodes_seeds", "value": main_job,
            "unit": f"% of {seeds} seeds (batch, full chain) with >= 80 % correct saves after {n_train} "
                    f"training episodes, the main job's configuration and learner ({DEFAULT_LEARNER})",
            "target": 90.0, "meets_target": main_job >= 90.0, "reconciled": RECONCILED["name"],
            "main_learner": DEFAULT_LEARNER, "default_seed_of_make_episodes": 1}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100, help="batch: seeds 1..N (default 100)")
    ap.add_argument("--bus", type=int, default=0, help="bus (full chain): seeds 1..K (default 0: none)")
    ap.add_argument("--train", type=int, default=50)
    ap.add_argument("--eval", type=int, default=20)
    ap.add_argument("--set", dest="set_", action="append", metavar="SECTION__KEY=VALUE",
                    help="profile change on top of the reconciled configuration")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "episodes_seeds.json"))
    args = ap.parse_args(argv)

    from codegen.schema import load_params, parse_changes
    from harness.experiments.reconciled import RECONCILED, learn_one

    extra = parse_changes(args.set_)
    truth = load_params("bebop1_truth")
    t = time.perf_counter()
    results = {}
    for learner in LEARNERS:
        ch = {**RECONCILED["changes"], "learning__learner": learner, **extra}
        params = load_params("bebop1").replace(**ch)
        r = {"changes": ch}
        for chain in CHAINS:
            r[f"batch_{chain}"] = distribution([learn_one(params, s, args.train, args.eval, chain=chain,
                                                          truth=truth if chain == "full" else None)
                                                for s in range(1, args.seeds + 1)])
            print(f"{learner} learner, batch, {chain} chain: {r[f'batch_{chain}']['share_80']:.0f} % of seeds >= 80 %",
                  file=sys.stderr, flush=True)
        if args.bus:
            r["bus_full"] = distribution([on_bus(ch, s, args.train, args.eval) for s in range(1, args.bus + 1)])
        results[learner] = r
    out = {**headline(results, args.seeds, args.train), "learners": results, "wall_s": round(time.perf_counter() - t, 1),
           "command": f"python bench/bench_episodes_seeds.py --seeds {args.seeds} --bus {args.bus}"
                      + "".join(f" --set {s}" for s in (args.set_ or []))}
    from harness.experiments.report import write_json
    write_json(Path(args.out), out)
    brief = {k: {m: {q: v for q, v in d.items() if q not in ("runs", "seed_1")} for m, d in c.items()
                 if m != "changes"} for k, c in results.items()}
    print(json.dumps({**{k: v for k, v in out.items() if k != "learners"}, "learners": brief}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
