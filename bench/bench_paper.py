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


def study_agent_episodes(seeds: int = 1) -> dict:
    """Agent-episodes of the full study at its defaults (training + evaluation): the headline
    experiments once per seed, the grid and the variants once."""
    from harness.experiments.cli import parser
    from harness.experiments.variants import VARIANTS

    d = parser().parse_args(["paper"])
    train = 100 * (500 + 100)
    evaluate = 100 * 100
    snr = 26 * 100 * (500 + 100)
    episodes = 100 * sum(n + 100 for n in (25, 50, 100, 500, 1000))
    grid = 216 * 10 * (500 + 100) * 2 + 10 * 500
    variants = len(VARIANTS) * (train + evaluate) + len(d.snr_variants) * 26 * d.snr_variant_agents * (500 + 100)
    return {"train": seeds * train, "evaluate": seeds * evaluate, "snr": seeds * snr, "episodes": seeds * episodes,
            "grid": grid, "variants": variants}


#: the last end-to-end `make paper` of one seed on this machine (docs/paper_report.md), in agent-episodes
#: of its study then (6 variants with their evaluations, 2 snr variants) and seconds
REFERENCE_RUN = {"agent_episodes": 5_644_500, "wall_s": 738.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--agents", type=int, default=1000, help="agents in the measured fraction (default 1000)")
    ap.add_argument("--episodes", type=int, default=20, help="training episodes each (default 20)")
    ap.add_argument("--full", action="store_true", help="run `make paper` end to end instead")
    ap.add_argument("--seeds", type=int, default=5, help="seeds of the study to extrapolate to (default 5)")
    ap.add_argument("--budget", type=float, default=1800.0, help="wall-time budget [s] (default 1800)")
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
            import resource

            def cpu():
                ch, me = resource.getrusage(resource.RUSAGE_CHILDREN), resource.getrusage(resource.RUSAGE_SELF)
                return ch.ru_utime + ch.ru_stime + me.ru_utime + me.ru_stime
            c0, t = cpu(), time.perf_counter()
            res = r.run(tasks)
            wall, cpu_s = time.perf_counter() - t, cpu() - c0
        agent_ticks = sum(x["agent_ticks"] for x in res)
        slot_ticks = sum(x["slot_ticks"] for x in res)
        episodes = args.agents * args.episodes
        ticks_per_episode = agent_ticks / episodes
        rate = agent_ticks / wall
        per_core = sum(x["slot_ticks"] / x["wall_s"] for x in res) / len(res)
        eps = study_agent_episodes(args.seeds)
        total_steps = sum(eps.values()) * ticks_per_episode
        est = total_steps / rate
        # on an idle machine: the CPU seconds the fraction took, every core busy
        cpu_rate = agent_ticks / cpu_s
        est_idle = total_steps / (cpu_rate * workers)
        # the same study scaled from the last end-to-end run (its mix of long and short episodes)
        by_ref = REFERENCE_RUN["wall_s"] * sum(eps.values()) / REFERENCE_RUN["agent_episodes"]
        cmd = f"python bench/bench_paper.py --agents {args.agents} --episodes {args.episodes}"
        out = {"name": "paper", "value": round(est, 1), "unit": "s (extrapolated wall time of make paper)",
               "command": cmd, "machine": machine, "agent_steps": int(agent_ticks),
               "agent_steps_per_s": round(rate, 0), "wall_s": round(wall, 2),
               "slot_steps_per_s_per_process": round(per_core, 0), "live_fraction": agent_ticks / slot_ticks,
               "mean_episode_ticks": ticks_per_episode, "study_agent_episodes": eps,
               "study_agent_steps_estimate": total_steps, "seeds": args.seeds, "target_s": args.budget,
               "meets_target": bool(est <= args.budget),
               "estimate_from_reference_run_s": round(by_ref, 1), "reference_run": REFERENCE_RUN,
               "cpu_s": round(cpu_s, 2), "agent_steps_per_cpu_s": round(cpu_rate, 0),
               "estimate_idle_machine_s": round(est_idle, 1), "fits_idle_machine": bool(est_idle <= args.budget),
               "note": "measured on a fraction (early-training episodes, which are longer than average) and "
                       "extrapolated linearly; the study's length is counted in agent-episodes; "
                       "estimate_from_reference_run_s scales the last end-to-end run instead; "
                       "estimate_idle_machine_s uses the CPU time of the fraction (every core free), value the "
                       "wall time as measured (with whatever else the machine was running)"}
    p = ROOT / "bench" / "results" / "paper.json"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
