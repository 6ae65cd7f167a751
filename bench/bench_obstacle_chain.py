"""Benchmark: the SNR of each on-board estimate (Eq 12-17, the generated C core) near each
obstacle in the full chain, against the ground's F_ext,z/m at 0.25 m.

Flights (harness.obstacle_chain.hover_at): n true vehicles with their sensors and the hover
wobble (params/bebop1_truth.toml), the 2 s Eq 10 window at the take-off height, then at 0.3 m/s
to a hover point, 3 s of settling, 4 s recorded. Hover points: the ground at 0.25 m and at 1.5 m
(its far value), the ceiling 0.25 m below it and the same height in the ground world (the
ceiling's far value: everything else equal), a wall ahead and to the right at its d_ref, and
1 m from it (far: w(1 m) ~ 5e-6).

Per estimate: A = mean over the vehicles of the hover's mean at the reference point minus that
at the far point; sigma = the mean within-hover std at the far point (what an agent sees as
noise: sensor noise and, for the torques, the hover's disturbance torques too); SNR = 10
log10(A^2 / sigma^2) dB, the form of the paper's Eq 22; sigma_no_disturbance: the same far
hover without the wobble's disturbance torque (sim.chain_vehicle.Wobble.off: sensor noise only). A_truth: the true obstacle's part (the
wrench's mean at the reference point; the ground: Eq 18 of the truth at the true heights).
Writes bench/results/obstacle_chain.json.

Usage: python bench/bench_obstacle_chain.py [--vehicles 4] [--seconds 4] [--seed 0]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: (case, world, truth changes, distance, estimate, wrench column or "ground", far case)
CASES = (
    ("ground", "ground", {}, 0.25, "f_ext_z", "ground", "ground_far"),
    ("ceiling", "ceiling", {}, 0.25, "f_ext_z", 2, "ceiling_far"),
    ("wall_ahead", "wall", {}, None, "f_ext_x", 0, "wall_far"),
    ("wall_ahead", "wall", {}, None, "f_ext_z", 2, "wall_far"),
    ("wall_ahead", "wall", {}, None, "tau_y", 4, "wall_far"),
    ("wall_right", "wall", {"wall__bearing": math.pi / 2}, None, "f_ext_y", 1, "wall_far"),
    ("wall_right", "wall", {"wall__bearing": math.pi / 2}, None, "tau_x", 3, "wall_far"),
)


def main(argv=None) -> int:
    import numpy as np

    from codegen.schema import load_params
    from harness.obstacle_chain import hover_at
    from sim.chain_vehicle import Wobble
    from sim.groundeffect import GroundEffect, f_ext_eq18

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "bench/results/obstacle_chain.json"))
    a = ap.parse_args(argv)
    if a.vehicles < 1 or a.seconds <= 0:
        ap.error("--vehicles >= 1 and --seconds > 0")
    params, truth = load_params("bebop1"), load_params("bebop1_truth")
    ticks = int(round(a.seconds * params.episode.freq))
    t0 = time.time()
    flights = {}

    def fly(key, world, changes, dist, wobble=Wobble()):
        if key not in flights:
            tr = truth.replace(**changes) if changes else truth
            flights[key] = hover_at(params, tr, world, dist, ticks, n=a.vehicles, seed=a.seed, wobble=wobble)
            print(f"{key}: {time.time() - t0:.0f} s", flush=True)
        return flights[key]

    fly("ground_far", "ground", {}, 1.5)
    fly("ceiling_far", "ground", {}, truth.ceiling.height - 0.25)
    fly("wall_far", "wall", {}, truth.wall.distance)
    quiet = fly("wall_far_quiet", "wall", {}, truth.wall.distance, Wobble().off())
    ge = GroundEffect.from_params(truth)
    rows = []
    for case, world, changes, dist, est, col, far in CASES:
        d = truth.wall.d_ref if dist is None else dist
        r, rf = fly(case, world, changes, d), flights[far]
        e, ef = r["c_" + est], rf["c_" + est]
        amp = float(np.mean(e.mean(axis=0) - ef.mean(axis=0)))
        sigma = float(np.mean(ef.std(axis=0)))
        sigma_q = float(np.mean(quiet["c_" + est].std(axis=0)))
        if col == "ground":
            a_truth = float(np.mean(f_ext_eq18(r["z"], ge)) - np.mean(f_ext_eq18(rf["z"], ge)))
        else:
            a_truth = float(np.mean(r["wrench"][..., col]))
        rows.append({"case": case, "estimate": est, "distance_m": d,
                     "mean_distance_m": float(np.mean(r["obst_dist"])),
                     "signal_est": amp, "signal_truth": a_truth, "sigma_far_hover": sigma,
                     "snr_db": 10.0 * math.log10(amp * amp / (sigma * sigma)),
                     "sigma_no_disturbance": sigma_q,
                     "snr_db_no_disturbance": 10.0 * math.log10(amp * amp / (sigma_q * sigma_q))})
        print(f"{case:11s} {est:8s} d={d:.2f} A_est={amp:+.4f} A_true={a_truth:+.4f} sigma={sigma:.4f} "
              f"SNR={rows[-1]['snr_db']:+.1f} dB", flush=True)
    ground = rows[0]["snr_db"]
    for row in rows:
        row["snr_db_vs_ground"] = row["snr_db"] - ground
    out = {"name": "obstacle_chain", "unit": "dB (10 log10 A^2/sigma^2)", "vehicles": a.vehicles,
           "seconds": a.seconds, "seed": a.seed, "approach_speed": 0.3, "cases": rows,
           "runtime_s": time.time() - t0,
           "command": "python bench/bench_obstacle_chain.py --vehicles %d --seconds %g --seed %d"
                      % (a.vehicles, a.seconds, a.seed)}
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
