"""Benchmark: how much the critic's reading matters on the same episodes. Trains agents in batch
(default critic: traces cut by the logged exploration flags, no pruning) keeping their logs, then
replays each agent's training logs through the critic read three ways: the default, the Q-based
cut (variant q_cut) and the 1e-4 pruning (variant prune_traces); reports the largest difference
in Q and in greedy actions against the default.

Writes bench/results/critic_cuts.json. Usage: python bench/bench_critic_cuts.py [--agents 10 --episodes 100]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=100)
    args = ap.parse_args(argv)
    import numpy as np

    from codegen.schema import load_params
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer
    from harness.replay import replay

    P = load_params("bebop1")
    readings = {"default": {}, "q_cut": {"learning__trace_cut": "greedy"},
                "prune_traces": {"learning__trace_min": 1e-4}}
    out = {k: {"max_abs_dq": 0.0, "max_greedy_diff": 0} for k in readings if k != "default"}
    with tempfile.TemporaryDirectory() as d:
        res = BatchTrainer(P, Agents.table1(np.arange(args.agents), args.episodes, 0, P), seed=1,
                           keep_logs=d).run()
        for gid, r in res.items():
            logs = [Path(d) / f"agent{gid}" / f"ep{k}.csv" for k in range(args.episodes)]
            q = {}
            for name, ch in readings.items():
                critic, problems = replay(logs, P.replace(**ch) if ch else P, n_episodes=args.episodes)
                assert not problems, problems
                q[name] = critic.q[0]
            assert np.allclose(q["default"], r.q, atol=1e-9)   # the replay is the batch's own critic
            for name in out:
                out[name]["max_abs_dq"] = max(out[name]["max_abs_dq"], float(np.abs(q[name] - q["default"]).max()))
                g = int(np.sum(np.argmax(q[name], 1) != np.argmax(q["default"], 1)))
                out[name]["max_greedy_diff"] = max(out[name]["max_greedy_diff"], g)
    result = {"name": "critic_cuts", "value": out["q_cut"]["max_abs_dq"], "unit": "largest |Q(q_cut) - Q(default)|",
              "agents": args.agents, "episodes": args.episodes, "per_reading": out,
              "command": f"python bench/bench_critic_cuts.py --agents {args.agents} --episodes {args.episodes}"}
    from harness.experiments.report import write_json
    write_json(ROOT / "bench" / "results" / "critic_cuts.json", result)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
