"""Benchmark: how reliably does the main job learn? `make episodes` trains one agent for 50
episodes and evaluates it on 20 greedy ones (the paper learned from scratch in flight to 80 %
correct saves in 50 episodes). This runs the same agent in batch mode (the same generated core,
plant and critic, harness.batch; the Ivy-bus run draws its own streams, so seed s here is not
bit for bit `make episodes --seed s`) for seeds 1..N and reports the distribution of correct
saves and the share of seeds reaching >= 80 %.

Writes bench/results/episodes_seeds.json. Usage: python bench/bench_episodes_seeds.py [--seeds 20]
[--set section__key=value ...]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def learn(params, seed: int, n_train: int = 50, n_eval: int = 20) -> dict:
    """One `make episodes`-style agent in batch: % correct saves and mean reward of its evaluation."""
    import numpy as np

    from codegen.protocol import Outcome
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer

    r = BatchTrainer(params, Agents.table1(np.arange(1), n_train, n_eval, params), seed=seed).run()[0]
    return {"seed": seed, "correct_pct": float(100 * np.mean(r.eval_outcome == int(Outcome.CORRECT_SAVE))),
            "mean_reward": float(np.mean(r.eval_reward))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 1..N (default 20)")
    ap.add_argument("--train", type=int, default=50)
    ap.add_argument("--eval", type=int, default=20)
    ap.add_argument("--set", dest="set_", action="append", metavar="SECTION__KEY=VALUE", help="profile change")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "episodes_seeds.json"))
    args = ap.parse_args(argv)
    import numpy as np

    from codegen.schema import load_params, parse_changes

    changes = parse_changes(args.set_)
    params = load_params("bebop1")
    params = params.replace(**changes) if changes else params
    t = time.perf_counter()
    runs = [learn(params, s, args.train, args.eval) for s in range(1, args.seeds + 1)]
    c = np.array([r["correct_pct"] for r in runs])
    out = {"name": "episodes_seeds", "value": float(100 * np.mean(c >= 80.0)),
           "unit": f"% of {args.seeds} seeds with >= 80 % correct saves after {args.train} training episodes",
           "target": 80.0, "meets_target": bool(np.mean(c >= 80.0) >= 0.8), "changes": changes,
           "correct_pct": {"mean": float(c.mean()), "median": float(np.median(c)), "min": float(c.min()),
                           "max": float(c.max())},
           "default_seed_of_make_episodes": 1, "seed_1": runs[0], "runs": runs,
           "wall_s": round(time.perf_counter() - t, 1),
           "command": "python bench/bench_episodes_seeds.py --seeds %d" % args.seeds
                      + "".join(f" --set {s}" for s in (args.set_ or []))}
    p = Path(args.out)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "runs"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
