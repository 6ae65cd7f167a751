"""Agent-steps per second of the batched paper-mode environment (sim.env) on one core.

N = 1000 vehicles, reference actor (sim.actor) with a threshold policy, exploring starts and
eps_step = 0.01 (training-like episodes). One agent-step is one vehicle-tick (1/512 s).
The headline value is without the per-step SMDP records; the run with records
(``sim.env.EpisodeRecord``, what a learner uses) is measured as well. Target: >= 3e6
agent-steps/s. Writes bench/results/sim_steps.json.
Usage: python bench/bench_sim.py [--vehicles N] [--seconds S] [--record]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from codegen.protocol import N_PREV, Action, n_states  # noqa: E402
from codegen.schema import load_params  # noqa: E402
from sim.env import BatchEnv  # noqa: E402


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def measure(n: int, seconds: float, record: bool) -> dict:
    p = load_params("bebop1")
    env = BatchEnv(n, p, seed=1, record=record)
    pol = np.full(n_states(p), int(Action.NO_ACTION), dtype=np.int64)
    pol[:5 * N_PREV] = int(Action.SAVE)  # save in bins <= -0.6 N/kg
    env.agent.set_policy(np.broadcast_to(pol, (n, pol.size)), None, 0.01, False)
    env.run(300)                         # warm-up
    plant_step = env.plant.step
    spent = [0.0]

    def timed_step(*a):
        t = time.perf_counter()
        plant_step(*a)
        spent[0] += time.perf_counter() - t

    env.plant.step = timed_step
    ep0 = env.n_finished
    ticks, live, t0 = 0, [], time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.run(256)
        ticks += 256
        live.append(np.count_nonzero(env.live) / n)
    dt = time.perf_counter() - t0
    return {"ticks": ticks, "seconds": round(dt, 3), "agent_steps_per_s": n * ticks / dt,
            "plant": type(env.plant).__name__,
            "us_per_tick": 1e6 * dt / ticks, "plant_us_per_tick": 1e6 * spent[0] / ticks,
            "live_fraction": float(np.mean(live)),   # vehicles in an episode (not waiting for a restart)
            "episodes": env.n_finished - ep0, "record": record}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vehicles", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--record", action="store_true", help="headline run with the per-step SMDP records")
    a = ap.parse_args(argv)
    main_run = measure(a.vehicles, a.seconds, a.record)
    other = measure(a.vehicles, a.seconds / 2, not a.record)
    out = {"name": "sim_steps", "value": round(main_run["agent_steps_per_s"]),
           "unit": "agent-steps/s", "target": 3e6, "N": a.vehicles, "ticks": main_run["ticks"],
           "command": "python bench/bench_sim.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "machine": {"platform": platform.platform(), "cpu": cpu_name(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "numpy": np.__version__},
           "run": main_run, "other_record_setting": other}
    from harness.experiments.report import write_json
    path = write_json(Path(__file__).resolve().parent / "results" / "sim_steps.json", out)
    for r in (main_run, other):
        print(f"N={a.vehicles} record={r['record']}: {r['agent_steps_per_s'] / 1e6:.2f} M agent-steps/s, "
              f"{r['us_per_tick']:.0f} us/tick (plant {r['plant_us_per_tick']:.0f} us), {r['episodes']} episodes")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
