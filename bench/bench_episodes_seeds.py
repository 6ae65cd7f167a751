"""Benchmark: how reliably does the main job learn? `make episodes` trains one agent for 50
episodes and evaluates it on 20 greedy ones (the paper learned from scratch in flight to 80 %
correct saves in 50 episodes). This runs the same agent in batch mode (the same generated core,
plant and critic, harness.batch; the Ivy-bus run draws the batch agent's streams but flies back
to the start point instead of teleporting, so seed s here is close to, not bit for bit,
`make episodes --seed s`) for seeds 1..N and reports the distribution of correct saves and the
share of seeds reaching >= 80 %, for the paper-literal and the reconciled configuration
(harness.experiments.reconciled.RECONCILED). ``--bus K`` also runs seeds 1..K through the real
bus (`python -m harness episodes`, full chain by default, about 10 s each).

Writes bench/results/episodes_seeds.json. Usage: python bench/bench_episodes_seeds.py [--seeds 20]
[--bus 0] [--chain full|paper] [--set section__key=value ...]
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


def on_bus(changes: dict, seed: int, chain: str, n_train: int, n_eval: int) -> dict:
    """One `python -m harness episodes` run (drone + ground over a real Ivy bus)."""
    from harness.bus_session import run

    with tempfile.TemporaryDirectory() as d:
        s = run(Path(d) / "run", n_train, n_eval, seed=seed, progress=False, chain=chain,
                changes=[f"{k}={v}" for k, v in changes.items()])
    if s["eval_correct_saves"] is None:   # no evaluation episode reached the ground
        return {"seed": seed, "correct_pct": None, "mean_reward": None, "episodes": s["episodes"],
                "rejected": len(s["rejected"]), "lost": len(s["lost"])}
    return {"seed": seed, "correct_pct": float(100 * s["eval_correct_saves"]),
            "mean_reward": float(s["eval_mean_reward"]), "rejected": len(s["rejected"]), "lost": len(s["lost"])}


def distribution(runs: list[dict]) -> dict:
    import numpy as np

    c = np.array([r["correct_pct"] for r in runs if r["correct_pct"] is not None])
    if not c.size:
        return {"share_80": None, "failed": len(runs), "runs": runs}
    return {"failed": len(runs) - c.size, "share_80": float(100 * np.mean(c >= 80.0)), "mean": float(c.mean()), "median": float(np.median(c)),
            "min": float(c.min()), "max": float(c.max()), "seed_1": runs[0], "runs": runs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="batch: seeds 1..N (default 20)")
    ap.add_argument("--bus", type=int, default=0, help="bus: seeds 1..K (default 0: none)")
    ap.add_argument("--chain", choices=("full", "paper"), default="full", help="bus runs: chain (default full)")
    ap.add_argument("--train", type=int, default=50)
    ap.add_argument("--eval", type=int, default=20)
    ap.add_argument("--set", dest="set_", action="append", metavar="SECTION__KEY=VALUE",
                    help="profile change on top of both configurations")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "episodes_seeds.json"))
    args = ap.parse_args(argv)

    from codegen.schema import load_params, parse_changes
    from harness.experiments.reconciled import RECONCILED, learn_one

    extra = parse_changes(args.set_)
    t = time.perf_counter()
    configs = {}
    for name, ch in (("paper", {}), ("reconciled", RECONCILED["changes"])):
        ch = {**ch, **extra}
        params = load_params("bebop1")
        params = params.replace(**ch) if ch else params
        c = {"changes": ch, "batch": distribution([learn_one(params, s, args.train, args.eval)
                                                   for s in range(1, args.seeds + 1)])}
        if args.bus:
            c[f"bus_{args.chain}"] = distribution([on_bus(ch, s, args.chain, args.train, args.eval)
                                                   for s in range(1, args.bus + 1)])
        configs[name] = c
    rec = configs["reconciled"]["batch"]["share_80"]
    out = {"name": "episodes_seeds", "value": rec,
           "unit": f"% of {args.seeds} seeds (batch) with >= 80 % correct saves after {args.train} training "
                   "episodes, reconciled configuration", "target": 80.0, "meets_target": rec >= 80.0,
           "reconciled": RECONCILED["name"], "default_seed_of_make_episodes": 1, "configs": configs,
           "wall_s": round(time.perf_counter() - t, 1),
           "command": f"python bench/bench_episodes_seeds.py --seeds {args.seeds} --bus {args.bus} --chain {args.chain}"
                      + "".join(f" --set {s}" for s in (args.set_ or []))}
    from harness.experiments.report import write_json
    write_json(Path(args.out), out)
    brief = {k: {m: {q: v for q, v in d.items() if q not in ("runs", "seed_1")} for m, d in c.items()
                 if m != "changes"} for k, c in configs.items()}
    print(json.dumps({**{k: v for k, v in out.items() if k != "configs"}, "configs": brief}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
