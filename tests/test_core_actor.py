"""The C actor + episode state machine against sim.actor.ReferenceActor, tick for tick.

Both see the same heights and state signals: the heights come from a kinematic
plant driven by the C module's own commands, the state signal is Eq 18 at that
height plus noise (paper mode, injected). The reference side applies the
episode timing of docs/episode.md / sim/env.py (crash, save end, timeout,
exploring start, hover/save freezing) with ReferenceActor making the decisions;
every tick the C module's state, action code, explore flag and command must be
the reference's, and every episode's z_expl and outcome too. >= 100 episodes.

With episode.decision_ticks = 32 (16 Hz decisions, the authors' flight module) two
expectations that need neither actor: a decision after a no-action comes exactly 32
ticks later, and the core's random stream has advanced by 1 draw per episode start plus
2 per decision, no more (eps-greedy draws are counted per decision, not per tick).
"""
from __future__ import annotations

import numpy as np
import pytest

from codegen.protocol import Action, Outcome, Phase
from codegen.schema import load_params
from harness.module import Core, policy_payload
from codegen.protocol import INDEX_TO_CODE
from sim.actor import ReferenceActor, build_episode_policy
from sim.groundeffect import GroundEffect, f_ext_eq18
from sim.rng import XorShift32, agent_seeds

# sim/env.py (the second implementation these tests compare with) flies the paper's save without
# the module's climb limit (flight.climb_*): the limit at its widest here (docs/fullchain.md)
P = load_params("bebop1").replace(flight__climb_height_max=3.4, flight__climb_speed_max=10.0)
EP = P.episode
DT = 1.0 / EP.freq
TIMEOUT = int(round(EP.timeout * EP.freq))
CLIMB, THROTTLE = 1, 3
GE = GroundEffect.from_params(P)
# the enum members as plain ints: the loop below reads them ~10^6 times (an Enum attribute is slow)
WAIT_POLICY, RETURN = int(Phase.WAIT_POLICY), int(Phase.RETURN)
CRASH, TIMEOUT_, CORRECT, FALSE = (int(Outcome.CRASH), int(Outcome.TIMEOUT), int(Outcome.CORRECT_SAVE),
                                   int(Outcome.FALSE_SAVE))
ABORTED, NONE = int(Action.ABORTED), int(Action.NONE)
Z_TERM32 = float(np.float32(EP.z_term))   # the float32 thresholds, exactly, as Python floats
Z_GE32 = float(np.float32(EP.z_ge))
VZ_DESCENT32 = float(np.float32(-P.guidance.descent_speed))


@pytest.mark.parametrize("eps_draw, faults, decision_ticks",
                         [("tick", False, 1), ("state_change", False, 1), ("tick", True, 1), ("tick", False, 32)])
def test_actor_tick_for_tick_over_120_episodes(eps_draw, faults, decision_ticks):
    """faults: 3 % of the state signals are NaN, +-inf or 3e38 (the paper-mode NaN contract:
    unknown -> bin 0 in C as in sim.actor; docs/actor.md)."""
    n, episodes_each = 8, 15
    seeds = agent_seeds(2024, n)
    params = P.replace(learning__eps_draw=eps_draw, episode__decision_ticks=decision_ticks)
    tally = XorShift32(seeds)                  # advanced by the expected number of draws only
    last_dec = np.full(n, -1, dtype=np.int64)  # tick of the vehicle's last no-action decision
    core = Core(n, params, seeds=seeds, inject=True, log=False)
    ref = ReferenceActor(params, seeds)
    critic = XorShift32(agent_seeds(77, n))
    rng = np.random.default_rng(1)
    z = np.full(n, EP.start_height) + 1e-5 * rng.standard_normal(n)
    noise = np.zeros(n)
    seq = np.zeros(n, dtype=np.int64)
    done = np.zeros(n, dtype=np.int64)
    # reference per-vehicle episode state
    live = np.zeros(n, dtype=bool)
    t_ep = np.zeros(n, dtype=np.int64)
    gate = np.zeros(n, dtype=np.float32)
    next_dec = np.zeros(n, dtype=np.int64)
    end_tick = np.zeros(n, dtype=np.int64)
    z_save = np.full(n, np.nan, dtype=np.float32)
    cur = np.zeros(n, dtype=np.int64)  # current action index (command)
    sent = np.zeros(n, dtype=bool)
    evaluation = np.zeros(n, dtype=bool)
    pending = {}  # vehicle -> the policy sent, until its episode starts
    n_checked = {"decisions": 0, "eps": 0, "episode": 0, "hover": 0, "save": 0, "ticks": 0, "faults": 0,
                 "unknown_decisions": 0, "no_action_gaps": 0}
    outcomes = []
    ticks = 0
    while done.min() < episodes_each:
        ticks += 1
        assert ticks < 400_000, "episodes do not finish"
        # the policy for the next episode, once the module waits for one
        for i in np.flatnonzero((core.out["phase"] == WAIT_POLICY) & ~sent & (done < episodes_each)):
            seq[i] += 1
            evaluation[i] = seq[i] % 5 == 0
            greedy = rng.choice([1, 2, 3], size=(1, 27), p=[0.9, 0.04, 0.06])
            if evaluation[i]:
                pol, exp = greedy, np.zeros((1, 27), dtype=np.int8)
            else:
                pol, exp = build_episode_policy(greedy, 0.3, critic, np.array([i]))
            mask = int(sum(1 << s for s in range(27) if exp[0, s]))
            eps = 0.0 if evaluation[i] else 0.05
            pay = policy_payload(1, int(seq[i]), int(seq[i]), pol[0].tolist(), mask, eps, int(evaluation[i]))
            assert core.uplink(i, pay) == 0
            core.ack(i)
            sent[i] = True
            pending[i] = (pol, exp, eps, bool(evaluation[i]))
        noise = 0.9 * noise + 0.05 * rng.standard_normal(n)
        zf = z.astype(np.float32)
        f = (f_ext_eq18(np.maximum(z, 0.02), GE) + noise).astype(np.float32)
        if faults:
            bad = rng.random(n) < 0.03
            f[bad] = rng.choice(np.array([np.nan, np.inf, -np.inf, 3e38], dtype=np.float32), bad.sum())
            n_checked["faults"] += int(bad.sum())
        core.sensors["z"] = zf
        core.sensors["f_ext_inject"] = f
        phase_before = core.out["phase"].copy()
        cmd = core.step().copy()
        # this tick's outputs as Python lists: the per-vehicle checks below read them element by element
        out = {k: core.out[k].tolist() for k in ("phase", "ep_tick", "z_expl", "action", "state", "explore", "rng")}
        c_mode, c_thr, c_vz = cmd["mode"].tolist(), cmd["throttle"].tolist(), cmd["vz_sp"].tolist()
        zfl, before = zf.tolist(), phase_before.tolist()
        for i in range(n):
            starting = before[i] == WAIT_POLICY and sent[i] and out["ep_tick"][i] >= 0 and \
                out["phase"][i] != WAIT_POLICY
            if starting:  # the module started its episode on this tick: tick 0 of the reference
                pol, exp, eps, ev = pending.pop(i)
                zx = ref.begin_episode(np.array([i]), pol, exp, eps, ev)[0]
                if not ev:
                    assert out["z_expl"][i] == zx, (i, out["z_expl"][i], zx)
                live[i], t_ep[i], gate[i], next_dec[i] = True, 0, (np.inf if ev else zx), 0  # evaluation: tick 0
                tally.next(np.array([i]))  # the z_expl draw
                last_dec[i] = -1
                end_tick[i], z_save[i], cur[i], sent[i] = TIMEOUT, np.nan, 0, False
            if not live[i]:
                continue
            n_checked["ticks"] += 1
            t = t_ep[i]
            ended = zfl[i] <= Z_TERM32 or t >= end_tick[i]
            if ended:
                crash = zfl[i] <= Z_TERM32
                want = (CRASH if crash else TIMEOUT_ if np.isnan(z_save[i]) else
                        CORRECT if z_save[i] <= Z_GE32 else FALSE)
                summ = core.episode(i)
                assert summ is not None and summ["outcome"] == want and summ["ticks"] == t, (i, t, summ, want)
                assert out["action"][i] == (ABORTED if crash else NONE)
                assert out["phase"][i] == RETURN
                outcomes.append(want)
                live[i] = False
                done[i] += 1
                z[i] = EP.start_height  # back at the start point (the return flight is not compared)
                continue
            if zfl[i] <= gate[i] and t >= next_dec[i]:
                s, a, flag = ref.decide_index(np.array([i]), f[i:i + 1])
                s, a, flag = int(s[0]), int(a[0]), int(flag[0])
                assert (out["state"][i], out["action"][i], out["explore"][i]) == (s, INDEX_TO_CODE[a], flag), \
                    (i, t, out["state"][i], out["action"][i], out["explore"][i], s, a, flag)
                n_checked["decisions"] += 1
                if last_dec[i] >= 0:  # the previous decision was a no-action: one semi-Markov step
                    assert t - last_dec[i] == decision_ticks, (i, t, last_dec[i])
                    n_checked["no_action_gaps"] += 1
                last_dec[i] = t if a == 0 else -1
                if eps_draw == "tick":
                    tally.next_pair(np.array([i]))
                n_checked["unknown_decisions"] += not (abs(f[i]) < 1e6)
                n_checked["eps"] += flag == 2
                n_checked["episode"] += flag == 1
                gate[i] = np.inf
                cur[i] = a
                if a == 2:
                    next_dec[i] = t + EP.hover_ticks
                    n_checked["hover"] += 1
                elif a == 1:
                    next_dec[i] = 1 << 40
                    z_save[i] = zfl[i]
                    end_tick[i] = min(t + EP.save_ticks, TIMEOUT)
                    n_checked["save"] += 1
                else:
                    next_dec[i] = t + decision_ticks
            else:
                assert out["state"][i] == -1 and out["action"][i] == 0, (i, t, out["state"][i], out["action"][i])
            # the command that reaches guidance this tick
            if cur[i] == 1:
                assert c_mode[i] == THROTTLE and c_thr[i] == 1.0
            else:
                assert c_mode[i] == CLIMB
                assert c_vz[i] == (0.0 if cur[i] == 2 else VZ_DESCENT32)
            if eps_draw == "tick":
                assert out["rng"][i] == tally.state[i], (i, t)
            t_ep[i] += 1
        # kinematic plant from the module's commands (+ tiny noise so the height is never stale)
        vz = np.where(cmd["mode"] == CLIMB, cmd["vz_sp"], np.where(cmd["mode"] == THROTTLE, 1.0, 0.0))
        z = z + vz * DT + 1e-6 * rng.standard_normal(n)
    assert done.sum() >= 100
    assert n_checked["no_action_gaps"] > 100
    assert not faults or n_checked["unknown_decisions"] > 50
    # the run exercised every path
    assert n_checked["eps"] > 0 and n_checked["episode"] > 0 and n_checked["hover"] > 0 and n_checked["save"] > 0
    want = {int(Outcome.CRASH), int(Outcome.FALSE_SAVE)} | (set() if faults else {int(Outcome.CORRECT_SAVE)})
    assert want <= set(outcomes)
