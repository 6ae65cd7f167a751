"""Benchmark of `make paper`: agent-steps per second of the batch trainer, and the whole study's
wall time, measured on a fraction and extrapolated (or measured end to end with --full).

Writes bench/results/paper.json {name, value, unit, command, machine, agent_steps,
agent_steps_per_s, wall_s, ...}. The study's size is counted from its tasks (agent-episodes x
the mean episode length measured here).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def study_agent_episodes() -> dict:
    """Agent-episodes of the full study at its defaults (training + evaluation)."""
    train = 100 * (500 + 100)
    evaluate = 100 * 100
    snr = 26 * 100 * (500 + 100)
    episodes = 100 * sum(n + 100 for n in (25, 50, 100, 500, 1000))
    grid = 216 * 10 * (500 + 100) * 2 + 10 * 500
    variants = 4 * train
    return {"train": train, "evaluate": evaluate, "snr": snr, "episodes": episodes, "grid": grid,
            "variants": variants}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--agents", type=int, default=1000, help="agents in the measured fraction (default 1000)")
    ap.add_argument("--episodes", type=int, default=20, help="training episodes each (default 20)")
    ap.add_argument("--full", action="store_true", help="run `make paper` end to end instead")
    args = ap.parse_args(argv)
    import numpy as np

    machine = {"platform": platform.platform(), "cores": os.cpu_count(), "python": platform.python_version()}
    if args.full:
        t = time.perf_counter()
        subprocess.run(["make", "paper"], cwd=ROOT, check=True)
        wall = time.perf_counter() - t
        out = {"name": "paper", "value": wall, "unit": "s", "command": "make paper", "machine": machine, "wall_s": wall}
    else:
        from harness.experiments.tasks import Runner, Task, split_agents
        from harness.batch.agents import Agents
        from codegen.schema import load_params

        P = load_params("bebop1")
        ag = Agents.table1(np.arange(args.agents), args.episodes, 0, P)
        workers = os.cpu_count() or 1
        with tempfile.TemporaryDirectory() as d:
            r = Runner(Path(d), workers=workers, progress=False)
            tasks = [Task("bench", P.to_dict(), 1, a, slots=1000) for a in split_agents(ag, -(-args.agents // workers))]
            t = time.perf_counter()
            res = r.run(tasks)
            wall = time.perf_counter() - t
        agent_ticks = sum(x["agent_ticks"] for x in res)
        slot_ticks = sum(x["slot_ticks"] for x in res)
        episodes = args.agents * args.episodes
        ticks_per_episode = agent_ticks / episodes
        rate = agent_ticks / wall
        per_core = sum(x["slot_ticks"] / x["wall_s"] for x in res) / len(res)
        eps = study_agent_episodes()
        total_steps = sum(eps.values()) * ticks_per_episode
        est = total_steps / rate
        cmd = f"python bench/bench_paper.py --agents {args.agents} --episodes {args.episodes}"
        out = {"name": "paper", "value": round(est, 1), "unit": "s (extrapolated wall time of make paper)",
               "command": cmd, "machine": machine, "agent_steps": int(agent_ticks),
               "agent_steps_per_s": round(rate, 0), "wall_s": round(wall, 2),
               "slot_steps_per_s_per_process": round(per_core, 0), "live_fraction": agent_ticks / slot_ticks,
               "mean_episode_ticks": ticks_per_episode, "study_agent_episodes": eps,
               "study_agent_steps_estimate": total_steps, "target_s": 900,
               "meets_target": bool(est <= 900),
               "note": "measured on a fraction (early-training episodes, which are longer than average) and "
                       "extrapolated linearly; the study's length is counted in agent-episodes"}
    p = ROOT / "bench" / "results" / "paper.json"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
