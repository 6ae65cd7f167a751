"""Benchmark: the best any agent can do. Fixed threshold policies "save as soon as the state's
F_ext,z/m bin is at or below b, else no-action" (whatever the previous action), evaluated greedily
from 1 m in paper mode (Eq 18 plus the paper's noise) and in the full chain (the true vehicle of
params/bebop1_truth.toml, its sensors, the module's own estimate, docs/fullchain.md) at sensor-noise
scales 1, 0.5 and 0, and at 1 with the accelerometer noise shaped by a 1.8 Hz Butterworth2
(ChainSensors.acc_shape_hz: the estimate's noise with the spectrum of the paper's noise model). The best threshold's correct saves bound what a learner maximising Eq 19/20
reaches with the paper's state: if it is below 80 %, no learner makes the main job reach the
paper's 80 % there. Writes bench/results/chain_ceiling.json.

Usage: python bench/bench_chain_ceiling.py [--agents 10] [--eval 40] [--seed 5]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def thresholds(params, chain: str, scale: float, n_agents: int, n_eval: int, seed: int, truth,
               shape_hz: float = 0.0) -> list[dict]:
    import numpy as np

    from codegen.protocol import INDEX_TO_CODE, Column, Outcome, n_states
    from harness.batch.agents import Agents, q_for_policy
    from harness.batch.trainer import BatchTrainer
    from sim.fullchain import ChainSensors

    nb, ns = params.state.n_bins, n_states(params)
    pols = [np.where(np.arange(ns) // (ns // nb) <= b, INDEX_TO_CODE[Column.SAVE], INDEX_TO_CODE[Column.NO_ACTION])
            for b in range(nb)]
    q0 = np.concatenate([np.repeat(q_for_policy(p)[None], n_agents, 0) for p in pols])
    ag = Agents.table1(np.arange(len(q0)), 0, n_eval, params, q0=q0, sigma=params.filters.noise_sigma * scale)
    r = BatchTrainer(params, ag, seed=seed, chain=chain, truth=truth, sensors=ChainSensors(acc_shape_hz=shape_hz)).run()
    rows = []
    for b in range(nb):
        o = np.concatenate([r[g].eval_outcome for g in range(b * n_agents, (b + 1) * n_agents)])
        rw = np.concatenate([r[g].eval_reward for g in range(b * n_agents, (b + 1) * n_agents)])
        rows.append({"save_at_or_below": round(params.state.bin_first_centre + b * params.state.bin_width, 3),
                     "correct_pct": float(100 * np.mean(o == int(Outcome.CORRECT_SAVE))),
                     "false_pct": float(100 * np.mean(o == int(Outcome.FALSE_SAVE))),
                     "crash_pct": float(100 * np.mean(o == int(Outcome.CRASH))), "mean_reward": float(rw.mean())})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=10, help="vehicles per threshold (default 10)")
    ap.add_argument("--eval", type=int, default=40, help="greedy episodes each (default 40)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "chain_ceiling.json"))
    args = ap.parse_args(argv)

    from codegen.schema import load_params
    from harness.experiments.reconciled import RECONCILED

    params = load_params("bebop1").replace(**RECONCILED["changes"])
    truth = load_params("bebop1_truth")
    t = time.perf_counter()
    out = {"name": "chain_ceiling", "unit": "% correct saves of the best fixed threshold policy (by mean reward)",
           "cases": []}
    for chain, scale, shape in (("paper", 1.0, 0.0), ("full", 1.0, 0.0), ("full", 0.5, 0.0), ("full", 0.0, 0.0),
                                ("full", 1.0, 1.8)):
        rows = thresholds(params, chain, scale, args.agents, args.eval, args.seed, truth if chain == "full" else None,
                          shape)
        best = max(rows, key=lambda r: r["mean_reward"])
        out["cases"].append({"chain": chain, "noise_scale": scale, "acc_shape_hz": shape, "best_by_reward": best,
                             "most_correct": max(rows, key=lambda r: r["correct_pct"]), "thresholds": rows})
        print(f"{chain} chain, noise x{scale:g}, shaped at {shape:g} Hz: best by reward saves at <= {best['save_at_or_below']:+.1f} N/kg, "
              f"{best['correct_pct']:.1f} % correct", file=sys.stderr, flush=True)
    out["value"] = out["cases"][1]["best_by_reward"]["correct_pct"]
    out["wall_s"] = round(time.perf_counter() - t, 1)
    out["command"] = f"python bench/bench_chain_ceiling.py --agents {args.agents} --eval {args.eval} --seed {args.seed}"
    from harness.experiments.report import write_json
    write_json(Path(args.out), out)
    print(json.dumps({k: v for k, v in out.items() if k != "cases"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
