"""Safety soak of the generated C core in paper mode: does a vehicle ever touch the ground?

N vehicles, each flown by its own instance of the C core (harness.module.Core, injected state
signal) in closed loop with the C vertical plant (sim.cplant: Paparazzi's vertical loop,
actuator and body dynamics, Eq 18 airflow; the plant clamps the height at 0 and counts a
contact). Episodes follow each other as on the real drone (return to the start point, wait,
next policy). Policies per vehicle (index mod 4): random tables with eps_step 0.01, and the
adversarial "never save" (all no-action), "always hover", "save late" (save only in bin 0).
The state noise is the paper's at 10x sigma. Injected sensor faults, each starting with
probability 1/1500 per tick: NaN bursts (height and state signal, 5-100 ticks), a frozen
height (held at its value, 50-1000 ticks), height jumps (+-U(0.05, 2) m, or +-1e6 m, 1-100
ticks), a lost fix (z_valid = 0, 5-200 ticks), NaN/inf state signal only (5-100 ticks).
(rpm drop-outs need the full chain with the estimator, not this paper-mode loop.)

Measured: ground contacts (ticks on which a vehicle's true height reached 0, and the number of
vehicle-episodes with one; target 0), the lowest true height, the lowest true height by the
fault active at that moment, and the episodes per second. Not a timed test: writes
bench/results/safety_soak.json.
Usage: python bench/bench_safety_soak.py [--episodes 100000] [--vehicles 2000] [--no-faults]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from codegen.protocol import CommandMode, Phase  # noqa: E402
from codegen.schema import load_params  # noqa: E402
from harness.module import Core, policy_payload  # noqa: E402
from sim.cplant import CVerticalPlant  # noqa: E402
from sim.noise import StateNoise  # noqa: E402

OUT = ROOT / "bench" / "results" / "safety_soak.json"
FAULTS = ("none", "nan_burst", "frozen", "jump", "huge_jump", "no_fix", "bad_signal")
KINDS = ("random", "never_save", "always_hover", "save_late")


def policy_of(kind: str, rng: np.random.Generator, n_states: int) -> list[int]:
    if kind == "random":
        return rng.integers(1, 4, n_states).tolist()
    if kind == "never_save":
        return [1] * n_states
    if kind == "always_hover":
        return [3] * n_states
    return [2, 2, 2] + [1] * (n_states - 3)  # save late: only in bin 0 (the strongest push)


def run(params, episodes: int, n: int, seed: int, faults: bool, fault_p: float = 1 / 1500) -> dict:
    rng = np.random.default_rng(seed)
    core = Core(n, params, seeds=np.arange(1, n + 1, dtype=np.uint32), inject=True, log=False)
    plant = CVerticalPlant(n, params)
    noise = StateNoise(n, params, seed, sigma=10.0 * params.filters.noise_sigma)
    noise.reset(np.arange(n), np.zeros(n, dtype=np.int64))
    n_states = params.state.n_bins * 3
    kinds = [KINDS[i % len(KINDS)] for i in range(n)]
    ep_count = np.zeros(n, dtype=np.int64)
    mode = np.zeros(n, dtype=np.int64)
    to_plant = np.array([plant.HOVER, plant.CLIMB, plant.HOVER, plant.THROTTLE], dtype=np.int64)
    fault = np.zeros(n, dtype=np.int64)       # index into FAULTS
    fault_left = np.zeros(n, dtype=np.int64)
    fault_val = np.zeros(n)
    contact_ticks, contact_eps = 0, set()
    low = {f: np.inf for f in FAULTS}
    z_min = np.inf
    started = 0
    sens = core.sensors
    t0 = time.perf_counter()
    ticks = 0
    while started < episodes or np.any(core.out["phase"] != Phase.WAIT_POLICY):
        # the next policy for every vehicle waiting for one (until the episode budget is used)
        wait = np.flatnonzero((core.out["phase"] == Phase.WAIT_POLICY) & (core.out["has_pending"] == 0))
        for i in wait.tolist():
            if started >= episodes:
                break
            ep_count[i] += 1
            started += 1
            eps = 0.01 if kinds[i] == "random" else 0.0
            core.uplink(i, policy_payload(1, int(ep_count[i]), int(ep_count[i]),
                                          policy_of(kinds[i], rng, n_states), eps_step=eps))
            noise.reset(np.array([i]), ep_count[i:i + 1])
        # sensors: true height, speed, Eq 18 + 10x noise, then the faults
        z = plant.z.copy()
        f = plant.f_ext + noise.sample()
        valid = np.ones(n, dtype=np.uint8)
        if faults:
            new = (fault_left == 0) & (rng.random(n) < fault_p)
            if new.any():
                k = rng.integers(1, len(FAULTS), new.sum())
                fault[new] = k
                length = np.select([k == 2, k == 5], [rng.integers(50, 1001, k.size), rng.integers(5, 201, k.size)],
                                   rng.integers(5, 101, k.size))
                length = np.where(k == 3, rng.integers(1, 101, k.size), length)
                fault_left[new] = length
                jump = rng.uniform(0.05, 2.0, k.size) * rng.choice([-1.0, 1.0], k.size)
                fault_val[new] = np.select([k == 2, k == 3, k == 4], [z[new], jump, 1e6 * np.sign(jump)], 0.0)
            on = fault_left > 0
            fk = np.where(on, fault, 0)
            z = np.where(fk == 1, np.nan, z)
            z = np.where(fk == 2, fault_val, z)
            z = np.where(fk == 3, z + fault_val, z)
            z = np.where(fk == 4, fault_val, z)
            valid[fk == 5] = 0
            f = np.where((fk == 1) | (fk == 6), rng.choice(np.array([np.nan, np.inf, -np.inf, 3e38]), n), f)
            fault_left[on] -= 1
        else:
            fk = np.zeros(n, dtype=np.int64)
        sens["z"] = z
        sens["z_valid"] = valid
        sens["vz"] = plant.vz
        sens["f_ext_inject"] = f
        cmd = core.step()
        np.take(to_plant, cmd["mode"], out=mode)
        plant.step(mode, cmd["vz_sp"], cmd["throttle"])
        hov = cmd["mode"] == int(CommandMode.HOVER)
        if hov.any():
            plant.set_hover_height(cmd["z_sp"])
        ticks += 1
        zt = plant.z
        zm = float(zt.min())
        if zm < z_min:
            z_min = zm
        for k in np.unique(fk).tolist():
            sel = fk == k
            low[FAULTS[k]] = min(low[FAULTS[k]], float(zt[sel].min()))
        touch = zt <= 0.0
        if touch.any():
            contact_ticks += int(touch.sum())
            for i in np.flatnonzero(touch).tolist():
                contact_eps.add((i, int(ep_count[i])))
        if ticks > 60 * 512 * (episodes // n + 2):
            ph = {Phase(int(p)).name: int(c) for p, c in zip(*np.unique(core.out["phase"], return_counts=True))}
            raise RuntimeError(f"soak does not finish: phases {ph}, flags "
                               f"{sorted({core.status(i)['flags'] for i in range(n)})}")
    wall = time.perf_counter() - t0
    return {"episodes": int(started), "vehicles": n, "faults": faults, "ticks": ticks,
            "vehicle_ticks": ticks * n, "ground_contact_ticks": contact_ticks,
            "ground_contact_episodes": len(contact_eps), "lowest_true_height_m": z_min,
            "lowest_true_height_by_fault_m": {k: (v if np.isfinite(v) else None) for k, v in low.items()},
            "wall_s": wall, "episodes_per_s": started / wall}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100_000)
    ap.add_argument("--vehicles", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-faults", action="store_true", help="noise and adversarial policies only")
    ap.add_argument("--params", default="bebop1")
    a = ap.parse_args(argv)
    if a.episodes < 1 or a.vehicles < 1:
        print("bench_safety_soak: --episodes and --vehicles must be >= 1", file=sys.stderr)
        return 2
    params = load_params(a.params)
    res = run(params, a.episodes, a.vehicles, a.seed, not a.no_faults)
    res.update({"params": params.vehicle.name, "seed": a.seed, "machine": platform.machine(),
                "python": platform.python_version()})
    print(json.dumps(res, indent=2))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUT.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=2) + "\n")
    tmp.replace(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
