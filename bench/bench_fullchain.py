"""Full-chain against paper-mode agent-steps per second on one core, in the batch, in the same run.

Both run the batch trainer (harness.batch.trainer.BatchTrainer in this process, its C loop) on
the same agents: N agents x E training episodes (Table 1), 1000 slots; per core = per CPU second
of this process (the machine is shared; wall time is recorded too). Paper mode: core + plant +
noise per tick. Full chain (chain="full"): the chain's 8 normals per tick from each agent's
generator, cfull_sense_one, the glue, the core in estimate mode (its 2 s Eq 10 initialisation
first), cfull_step_one. Agent-steps = ticks of the agents' episodes (the full chain's
initialisations and flights back to the start point are flown but not counted, as paper mode's
teleport costs nothing; they are reported as ticks flown). Target of issue 9: >= 1.5e6
full-chain agent-steps/s per core. Writes bench/results/fullchain.json.
Usage: python bench/bench_fullchain.py [--agents N] [--episodes E]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from codegen.schema import load_params  # noqa: E402


def batch(chain: str, agents: int, episodes: int) -> dict:
    """One BatchTrainer in this process: wall and CPU time (the machine is shared)."""
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer
    P, T = load_params("bebop1"), load_params("bebop1_truth")
    tr = BatchTrainer(P, Agents.table1(np.arange(agents), episodes, 0, P), seed=1, n_slots=1000, chain=chain,
                      truth=T)
    t, c = time.perf_counter(), time.process_time()
    tr.run()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    out = {"chain": chain, "agents": agents, "episodes": episodes, "agent_steps": tr.agent_ticks,
           "wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "agent_steps_per_s": tr.agent_ticks / wall,
           "agent_steps_per_cpu_s": tr.agent_ticks / cpu}
    if chain == "full":
        out["ticks_flown"] = tr.flown_ticks
        out["ticks_flown_per_cpu_s"] = tr.flown_ticks / cpu
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=20)
    a = ap.parse_args(argv)
    paper = batch("paper", a.agents, a.episodes)
    full = batch("full", a.agents, a.episodes)
    out = {"name": "fullchain_steps", "value": round(full["agent_steps_per_cpu_s"]), "unit": "agent-steps/s per core",
           "target": 1.5e6, "paper_mode_agent_steps_per_s": round(paper["agent_steps_per_cpu_s"]),
           "ratio_full_to_paper": full["agent_steps_per_cpu_s"] / paper["agent_steps_per_cpu_s"],
           "command": "python bench/bench_fullchain.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "machine": {"platform": platform.platform(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "numpy": np.__version__},
           "paper": paper, "full": full}
    from harness.experiments.report import write_json
    path = write_json(Path(__file__).resolve().parent / "results" / "fullchain.json", out)
    print(f"per CPU second: full chain {full['agent_steps_per_cpu_s']:.3g} agent-steps "
          f"({full['ticks_flown_per_cpu_s']:.3g} ticks flown), paper mode {paper['agent_steps_per_cpu_s']:.3g} "
          f"(ratio {out['ratio_full_to_paper']:.3f}); wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
