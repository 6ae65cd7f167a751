"""Full-chain against paper-mode agent-steps per second on one core, measured in the same run.

Paper mode: the batch trainer (harness.batch, its C loop: core + plant + noise) on one worker,
1000 agents x 20 training episodes, agent-steps = ticks of the agents' episodes. Full chain:
harness.fullchain.ChainFlight with its C loop (harness/chain_loop: per-vehicle numpy bit
generators, the C chain sim/cplant/fullchain.c, the glue's conversions, the C core in estimate
mode), N vehicles flying greedy episodes of a fixed policy after their Eq 10 initialisation,
64 ticks per call; agent-steps = vehicle-ticks. Target of issue 9: >= 1.5e6 full-chain
agent-steps/s per core. Writes bench/results/fullchain.json.
Usage: python bench/bench_fullchain.py [--vehicles N] [--seconds S]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from codegen.protocol import Phase  # noqa: E402
from codegen.schema import load_params  # noqa: E402


def paper_mode(agents: int = 1000, episodes: int = 20) -> dict:
    from harness.batch.agents import Agents
    from harness.experiments.tasks import Runner, Task, split_agents
    P = load_params("bebop1")
    ag = Agents.table1(np.arange(agents), episodes, 0, P)
    with tempfile.TemporaryDirectory() as d:
        r = Runner(Path(d), workers=1, progress=False)
        t = time.perf_counter()
        res = r.run([Task("bench", P.to_dict(), 1, x, slots=1000) for x in split_agents(ag, agents)])
        wall = time.perf_counter() - t
    ticks = sum(x["agent_ticks"] for x in res)
    return {"agents": agents, "episodes": episodes, "agent_steps": ticks, "wall_s": round(wall, 2),
            "agent_steps_per_s": ticks / wall}


def full_chain(n: int, seconds: float) -> dict:
    from harness.fullchain import ChainFlight
    P, T = load_params("bebop1"), load_params("bebop1_truth")
    fl = ChainFlight(n, P, T, seed=1, loop="c")
    fl.run_c(1800)                      # INIT, RETURN, settle: every vehicle waits for a policy
    policy = [2 if s // 3 <= 4 else 1 for s in range(27)]
    sent = np.zeros(n, np.int64)
    ticks, in_ep, t0 = 0, 0, time.perf_counter()
    out = fl.core.out
    while time.perf_counter() - t0 < seconds:
        for i in np.flatnonzero((out["phase"] == Phase.WAIT_POLICY) & (out["has_pending"] == 0)):
            sent[i] += 1
            fl.send_policy(int(i), policy, int(sent[i]), evaluation=True)
            fl.core.episode(int(i))
        fl.run_c(64)
        ticks += 64
        in_ep += 64 * int(np.count_nonzero(np.isin(out["phase"], (Phase.DESCEND, Phase.ACTIVE, Phase.HOVERING,
                                                                  Phase.SAVING))))
    dt = time.perf_counter() - t0
    return {"vehicles": n, "ticks": ticks, "wall_s": round(dt, 2), "agent_steps_per_s": n * ticks / dt,
            "in_episode_fraction": in_ep / (n * ticks), "us_per_tick": 1e6 * dt / ticks}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vehicles", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=8.0)
    a = ap.parse_args(argv)
    paper = paper_mode()
    full = full_chain(a.vehicles, a.seconds)
    out = {"name": "fullchain_steps", "value": round(full["agent_steps_per_s"]), "unit": "agent-steps/s",
           "target": 1.5e6, "paper_mode_agent_steps_per_s": round(paper["agent_steps_per_s"]),
           "ratio_full_to_paper": full["agent_steps_per_s"] / paper["agent_steps_per_s"],
           "command": "python bench/bench_fullchain.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "machine": {"platform": platform.platform(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "numpy": np.__version__},
           "paper": paper, "full": full}
    path = Path(__file__).resolve().parent / "results" / "fullchain.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"full chain {full['agent_steps_per_s']:.3g} agent-steps/s, paper mode {paper['agent_steps_per_s']:.3g} "
          f"(ratio {out['ratio_full_to_paper']:.3f}); wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
