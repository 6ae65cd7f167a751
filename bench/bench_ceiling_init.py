"""Benchmark: where the ceiling task's estimate offset comes from in the full chain (issue 21).

The ceiling task flies its episodes in the full chain (harness.fullchain.ChainFlight, the engine's
Python loop, the threshold policy of bin 7) and the core's state signal, far from the ceiling
(distance > 0.6 m), is compared with the ceiling's law at the true distance (sim.task_world.law).
Three flights per seed:

  take-off    the Eq 10 hover at the take-off height (sim.fullchain.init_height, in the ground's
              effect), as the ground task's flight does;
  start       the Eq 10 hover at the start point, start_height below the ceiling, as the ceiling's
              flight plan does ("Rotor gain hover" at CLIMB) and ChainFlight now does;
  start, no inflow   the same with the truth's propeller inflow off (chain.inflow = 0: thrust per
              omega^2 independent of the vertical speed).

Per flight: the mean of (signal - law) far from the ceiling while approaching it (ACTIVE: climbing
at guidance.descent_speed) and while moving away (SAVING and RETURN: descending), and the episodes'
outcomes. Writes bench/results/ceiling_init.json.

Usage: python bench/bench_ceiling_init.py [--seeds 3 4] [--episodes 3]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

FAR = 0.6   # m from the ceiling: the law is above -0.02 N/kg there


def fly(params, truth, seed: int, episodes: int, z_init):
    import numpy as np

    from codegen.protocol import Outcome, Phase
    from harness.fullchain import ChainFlight
    from sim import task_world
    from sim.reference_policies import reference_policies

    fl = ChainFlight(1, params, truth, seed=seed, loop="python", world="ceiling", z_init=z_init)
    fl.run_until_waiting()
    rec = {"d": [], "sig": [], "phase": []}
    o = fl.core.out

    def on_tick(f):
        rec["d"].append(f.chain.task.distance(0))
        rec["sig"].append(float(o["state_sig"][0]))
        rec["phase"].append(int(o["phase"][0]))

    eps = fl.run_episodes(reference_policies(threshold_bin=7)["threshold"], episodes, on_tick=on_tick)[0]
    d, sig, ph = (np.array(rec[k]) for k in ("d", "sig", "phase"))
    off = sig - task_world.law(params, d)
    toward = (ph == Phase.ACTIVE) & (d > FAR)
    away = ((ph == Phase.SAVING) | (ph == Phase.RETURN)) & (d > FAR)
    return {"z_init_m": fl.z_init, "offset_toward": float(off[toward].mean()), "ticks_toward": int(toward.sum()),
            "offset_away": float(off[away].mean()) if away.any() else None, "ticks_away": int(away.sum()),
            "outcomes": [Outcome(e["outcome"]).name for e in eps]}


def main(argv=None) -> int:
    from codegen.schema import load_params
    from harness.experiments.report import write_json
    from sim.fullchain import init_height

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 4])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench/results/ceiling_init.json"))
    a = ap.parse_args(argv)
    params = load_params("bebop1", overlays=["tasks/ceiling"])
    truth = load_params("bebop1_truth")
    t0 = time.time()
    cases = (("take-off", truth, init_height(truth)), ("start", truth, None),
             ("start, no inflow", truth.replace(chain__inflow=0.0), None))
    rows = []
    for name, tr, z_init in cases:
        for seed in a.seeds:
            r = {"case": name, "seed": seed, **fly(params, tr, seed, a.episodes, z_init)}
            rows.append(r)
            print(f"{name:17s} seed {seed}: z_init {r['z_init_m']:.3f} m, toward {r['offset_toward']:+.3f}, "
                  f"away {r['offset_away']:+.3f} N/kg, {r['outcomes']} ({time.time() - t0:.0f} s)", flush=True)
    out = {"name": "ceiling_init", "unit": "N/kg (state signal - ceiling law, distance > %g m)" % FAR,
           "ceiling_height_m": truth.ceiling.height, "approach_speed": params.guidance.descent_speed,
           "inflow": truth.chain.inflow, "episodes": a.episodes, "cases": rows, "runtime_s": time.time() - t0,
           "command": "python bench/bench_ceiling_init.py --seeds %s --episodes %d"
                      % (" ".join(map(str, a.seeds)), a.episodes)}
    print(f"wrote {write_json(Path(a.out), out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
