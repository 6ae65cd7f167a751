"""The core's height checks per task in the full chain (docs/sensor_checks.md "Per task"): a
ceiling or wall task flies whole episodes in its world (sim.chain_task on the engine's Python loop)
without the inertial or force-balance check refusing a healthy distance, and a drifting or frozen
distance still aborts. The ground's checks built into the same flight (AIRFLOW_OA_DIST_AXIS 0,
DIST_SIGN 1: the vertical acceleration, up) refuse the healthy distance: what the per-task
parameters fix."""
from __future__ import annotations

import numpy as np
import pytest

from codegen.protocol import Outcome, Phase, StatusFlag
from codegen.schema import load_params
from harness.fullchain import ChainFlight
from sim import task_world
from sim.reference_policies import reference_policies

TRUTH = load_params("bebop1_truth")
#: the save's bin per task: bin <= b is below -0.95 + 0.1 b N/kg, which the law crosses at ~0.17 m
#: (ceiling, -0.25 N/kg) and ~0.19 m (wall, -0.25 N/kg): sim.task_world.law
SAVE_BIN = {"ceiling": 7, "wall": 7}
GROUND_CHECKS = {"AIRFLOW_OA_DIST_AXIS": 0, "AIRFLOW_OA_DIST_SIGN": 1}
#: the paper's bins: the threshold above. The wall's own bins (docs/task_bins.md) have no edge this low (their
#: lowest, -0.244 N/kg, the estimate's excursion far from the wall reaches: measured -0.245 N/kg at 0.54 m, seed 3)
PAPER_BINS = {"state__bin_first_centre": -1.0, "state__bin_width": 0.1, "state__n_bins": 9}


def _params(task):
    return load_params("bebop1", overlays=[f"tasks/{task}"]).replace(**PAPER_BINS)


def _fly(task, episodes=3, defines=None, seed=3, P=None, truth=TRUTH):
    """Episodes of the threshold policy; per tick the true distance, the distance the core read, its
    state signal, flags and phase."""
    P = _params(task) if P is None else P
    fl = ChainFlight(1, P, truth, seed=seed, loop="python", world=task, defines=defines)
    fl.run_until_waiting()
    rec = {k: [] for k in ("d", "z", "sig", "flags", "phase")}
    o, s = fl.core.out, fl.core.sensors

    def on_tick(f):
        rec["d"].append(f.chain.task.distance(0))
        rec["z"].append(float(s["z"][0]))
        rec["sig"].append(float(o["state_sig"][0]))
        rec["flags"].append(int(o["z_flags"][0]))
        rec["phase"].append(int(o["phase"][0]))

    pol = reference_policies(threshold_bin=SAVE_BIN[task])["threshold"]
    eps = fl.run_episodes(pol, episodes, on_tick=on_tick)[0]
    return P, eps, {k: np.array(v) for k, v in rec.items()}


@pytest.mark.parametrize("task", ["ceiling", "wall"])
def test_healthy_episodes_are_not_refused_and_the_ground_checks_would_refuse_them(task):
    P, eps, r = _fly(task)
    outcomes = [Outcome(e["outcome"]) for e in eps]
    assert Outcome.ABORTED not in outcomes and Outcome.TIMEOUT not in outcomes, outcomes
    assert Outcome.CORRECT_SAVE in outcomes, outcomes       # an approach, a save near it, a return
    assert not np.any(r["flags"] & (StatusFlag.HEIGHT_INCONSISTENT | StatusFlag.HEIGHT_FROZEN))
    # the core flew the task's distance: what it read is the true distance (motion capture lag, noise)
    ep = (r["phase"] == Phase.ACTIVE) | (r["phase"] == Phase.SAVING)
    assert np.max(np.abs(r["z"][ep] - r["d"][ep])) < 0.06
    assert r["d"][ep].min() < 0.3 and r["d"][ep].max() > 0.9  # it approached from the start distance
    # the estimate follows the task's law at the true distance over the approach: a positive slope
    # (measured 0.23 ceiling, 0.49 wall; seed 4: 0.24, 1.22: the filter's lag on the steep ceiling law,
    # the wall's 0.1 N/kg bins of noise), and far from it an offset (measured +0.18 ceiling, seed 4
    # +0.12: the truth's propeller inflow, thrust per omega^2 1.7 % lower while climbing at 0.3 m/s,
    # not the Eq 10 hover, which the ceiling flies at the start point as its flight plan does; -0.01 wall)
    act = r["phase"] == Phase.ACTIVE
    law = task_world.law(P, r["d"])
    slope = np.polyfit(law[act], r["sig"][act], 1)[0]
    assert 0.1 < slope < 2.0, slope
    far = act & (r["d"] > 0.6)
    assert far.sum() > 500 and abs(np.mean(r["sig"][far] - law[far])) < 0.3
    # every episode's end: a save far from the obstacle or the crash distance, never below it by much
    for e in eps:
        o = Outcome(e["outcome"])
        assert (e["z_end"] > P.episode.z_ge) if o == Outcome.FALSE_SAVE else True
        assert (e["z_end"] <= P.episode.z_term + 1e-6) if o == Outcome.CRASH else True
    # the same flight with the ground's checks (vertical acceleration, up): the save is refused
    _, eps_g, r_g = _fly(task, defines=GROUND_CHECKS)
    assert Outcome.ABORTED in [Outcome(e["outcome"]) for e in eps_g]
    assert np.any(r_g["flags"] & StatusFlag.HEIGHT_INCONSISTENT)


def test_a_wall_on_the_right_is_checked_along_body_y():
    """f_ext_y (the wall on the right, AIRFLOW_OA_DIST_AXIS 2): the same healthy episodes, none refused."""
    import math
    P = _params("wall").replace(task__signal="f_ext_y")
    _, eps, r = _fly("wall", episodes=2, P=P, truth=TRUTH.replace(wall__bearing=math.pi / 2))
    outcomes = [Outcome(e["outcome"]) for e in eps]
    assert Outcome.ABORTED not in outcomes
    assert not np.any(r["flags"] & StatusFlag.HEIGHT_INCONSISTENT)
    # it approached the wall (east of the start) and saved, away from it along body y (measured: two
    # false saves at 0.62 m and more, the y signal's noise 0.09 N/kg against the -0.25 N/kg edge)
    assert r["d"][r["phase"] == Phase.ACTIVE].min() < 0.9
    assert {Outcome.CORRECT_SAVE, Outcome.FALSE_SAVE} & set(outcomes), outcomes
    _, eps_x, _ = _fly("wall", episodes=2, P=P, truth=TRUTH.replace(wall__bearing=math.pi / 2),
                       defines={"AIRFLOW_OA_DIST_AXIS": 1})   # checked along body x instead: refused
    assert Outcome.ABORTED in [Outcome(e["outcome"]) for e in eps_x]


def _fault_episode(task, kind, ticks, value=0.0):
    """One episode with a fault of `ticks` started 0.5 s into the approach: its outcome, the true
    distances and the flags from then on, the first tick the inertial check refused (-1: none)."""
    P = _params(task)
    fl = ChainFlight(1, P, TRUTH, seed=5, loop="python", world=task)
    fl.run_until_waiting()
    pol = reference_policies(threshold_bin=0)["threshold"]   # never saves: only the checks end it early
    assert fl.send_policy(0, pol, 1) == 0
    o = fl.core.out
    for _ in range(5 * 512):
        fl.tick()
        if o["phase"][0] == Phase.ACTIVE:
            break
    fl.run(256)
    z0 = fl.chain.task.distance(0)
    faults = fl.inject_faults()
    faults.start(0, kind, ticks, value)
    d, flags, seen = [], 0, -1
    summary = None
    for t in range(12 * 512):
        fl.tick()
        d.append(fl.chain.task.distance(0))
        flags |= int(o["z_flags"][0])
        if seen < 0 and o["z_flags"][0] & StatusFlag.HEIGHT_INCONSISTENT:
            seen = t
        if o["summary_pending"][0]:
            summary = fl.core.episode(0)
            break
    assert summary is not None, "the episode did not end"
    for _ in range(2 * 512):                                 # the climb away after the abort
        fl.tick()
        d.append(fl.chain.task.distance(0))
    return P, z0, summary, np.array(d), flags, seen


@pytest.mark.parametrize("task", ["ceiling", "wall"])
@pytest.mark.parametrize("kind", ["drift", "frozen"])
def test_a_drifting_or_frozen_distance_still_aborts(task, kind):
    """A distance that drifts away at 1 m/s for 0.5 s (the vehicle nearer than it reads; inside the
    rate check's bound) is refused by the inertial check within a quarter second; a frozen one by the
    frozen check. The episode is aborted, the vehicle moves away and stays clear of the obstacle."""
    P0 = _params(task)
    freq = P0.episode.freq
    ticks, value = (freq // 2, 1.0 / freq) if kind == "drift" else (6 * freq, 0.0)
    P, z0, summary, d, flags, seen = _fault_episode(task, kind, ticks, value)
    assert Outcome(summary["outcome"]) == Outcome.ABORTED, Outcome(summary["outcome"])
    want = StatusFlag.HEIGHT_INCONSISTENT if kind == "drift" else StatusFlag.HEIGHT_FROZEN
    assert flags & want
    if kind == "drift":
        assert 0 <= seen < freq // 4, seen
    assert d.min() > P.episode.z_term                       # never at the crash distance
    assert d[-1] > d.min() + 0.05                           # it moved away after the abort
