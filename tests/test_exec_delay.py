"""The execution delay of a hover or save (episode.exec_delay_ticks, episode.exec_at).

The authors' flight module (rl_obstacle_avoidance.c) decides at every 512 Hz tick, but a chosen
hover or save is executed by Paparazzi's 16 Hz flight-plan exceptions, 0-62.5 ms later. Here:
the C core against sim.env.BatchEnv (its Python reference) in lock step, tick for tick
(commands, phases, decisions, outcomes), for no delay, a fixed delay and the 16 Hz form; and the
timing of the core alone against an expectation written here from the definition (a save decided
on episode tick t is executed on the first tick >= t that is a multiple of 32: the commanded
throttle changes exactly then; the log rows show the decision on tick t and the descent command
until the execution).
"""
from __future__ import annotations

import io

import numpy as np
import pytest

from codegen.protocol import INDEX_TO_CODE, Action, Outcome, Phase
from codegen.schema import load_params
from harness.module import Core, policy_payload
from sim.actor import build_episode_policy
from sim.env import BatchEnv
from sim.plant import MODE_OF_COMMAND, VerticalPlant
from sim.rng import XorShift32, agent_seed, agent_seeds

# sim/env.py (the second implementation these tests compare with) flies the paper's save without
# the module's climb limit (flight.climb_*): the limit at its widest here (docs/fullchain.md)
P = load_params("bebop1").replace(flight__climb_height_max=3.4, flight__climb_speed_max=10.0)
EP = P.episode
PHASE_OF = {-1: Phase.DESCEND, 0: Phase.ACTIVE, 1: Phase.SAVING, 2: Phase.HOVERING}   # by Q column


def _policy(rng, ns):
    """A greedy table that saves low and hovers a bin above, with some random entries."""
    g = np.ones(ns, np.int64)
    g[12:15], g[9:12] = 2, 3
    mix = rng.random(ns) < 0.15
    g[mix] = rng.choice([1, 2, 3], mix.sum())
    return g[None, :]


def _eq(a, b):
    """np.testing.assert_array_equal behind np.array_equal's fast check (the loop below compares
    ~10^5 times; the full assertion, and its message, only where the quick one says unequal)"""
    if not np.array_equal(a, b):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("delay, at", [(0, "delay"), (20, "delay"), (32, "period")])
def test_core_and_env_agree_tick_for_tick(delay, at):
    p = P.replace(episode__exec_delay_ticks=delay, episode__exec_at=at)
    n, episodes_each, seed = 4, 8, 3
    ns = 27
    policies: dict[int, tuple] = {}

    def policy_fn(idx, episodes):
        got = [policies.pop(int(i)) for i in idx]
        return (np.concatenate([g[0] for g in got]), np.concatenate([g[1] for g in got]),
                np.array([g[2] for g in got]), np.array([g[3] for g in got]))

    env = BatchEnv(n, p, seed=seed, policy_fn=policy_fn, record=True, reset_batch=1 << 30, reset_wait=1 << 30)
    env._pending_start = False           # each vehicle starts when its core does (below)
    core = Core(n, p, seeds=np.array([agent_seed(seed, v) for v in range(n)], np.uint32), inject=True, log=False)
    critic = XorShift32(agent_seeds(99, n))
    rng = np.random.default_rng(7)
    z_start = np.float32(EP.start_height)
    sent = np.zeros(n, bool)
    done = np.zeros(n, np.int64)
    last_a = np.full(n, -1)
    summaries: list[tuple[int, int, int]] = []     # (vehicle, outcome, ticks) of the core
    seen = {"decisions": 0, "hover": 0, "save": 0, "delayed_ticks": 0, "ticks": 0}
    for _ in range(400_000):
        if done.min() >= episodes_each:
            break
        for i in np.flatnonzero((core.out["phase"] == Phase.WAIT_POLICY) & ~sent & (done < episodes_each)):
            k = int(done[i]) + 1
            ev = k % 4 == 0
            g = _policy(rng, ns)
            pol, exp = (g, np.zeros_like(g, np.int8)) if ev else build_episode_policy(g, 0.2, critic, np.array([i]))
            eps = 0.0 if ev else 0.02
            if k % 4 == 2:                  # never intervenes: a crash
                pol, exp, eps = np.ones_like(g), np.zeros_like(g, np.int8), 0.0
            mask = int(sum(1 << s for s in range(ns) if exp[0, s]))
            assert core.uplink(i, policy_payload(1, k, k, pol[0].tolist(), mask, eps, int(ev))) == 0
            core.ack(i)
            sent[i] = True
            policies[int(i)] = (pol, exp, eps, ev)
            env._start(np.array([i]))       # tick 0 of both in this step
            last_a[i] = -1
        live0 = env.live.copy()
        core.sensors["z"] = np.where(live0, env.plant.z, z_start).astype(np.float32)
        core.sensors["f_ext_inject"] = (env.plant.f_ext + env.noise.current()).astype(np.float32)
        cmd = core.step()
        out = core.out
        dec = env.begin_tick()
        ended = live0 & ~env.live
        for i in np.flatnonzero(ended):
            summ = core.episode(i)
            assert summ is not None and out["phase"][i] == Phase.RETURN, (i, out["phase"][i])
            summaries.append((int(i), int(summ["outcome"]), int(summ["ticks"])))
            done[i] += 1
            sent[i] = False
        f = env.signal(dec)
        s, a, flag = env.agent.decide_index(dec, f)
        has = np.flatnonzero(out["state"] >= 0)
        _eq(has, dec)
        _eq(out["state"][dec], s)
        _eq(out["action"][dec], INDEX_TO_CODE[np.asarray(a)])
        _eq(out["explore"][dec], flag)
        env.apply(dec, f, s, a, flag)
        last_a[dec] = a
        seen["decisions"] += dec.size
        seen["hover"] += int(np.sum(np.asarray(a) == 2))
        seen["save"] += int(np.sum(np.asarray(a) == 1))
        lv = np.flatnonzero(env.live)
        seen["ticks"] += lv.size
        # commands: the plant mode, the climb speed or the throttle of the env's command
        _eq(MODE_OF_COMMAND[cmd["mode"][lv]], env.mode[lv])
        climb = lv[env.mode[lv] == VerticalPlant.CLIMB]
        _eq(cmd["vz_sp"][climb], env.vz_sp[climb].astype(np.float32))
        thr = lv[env.mode[lv] != VerticalPlant.CLIMB]
        _eq(cmd["throttle"][thr], env.throttle[thr].astype(np.float32))
        # phases: the core's of the last decision (decided, also while not yet executed)
        want = np.array([PHASE_OF[int(x)] for x in last_a[lv]])
        _eq(out["phase"][lv], want)
        seen["delayed_ticks"] += int(np.count_nonzero(env.pending[lv]))
        env.advance()
    else:
        raise AssertionError("episodes do not finish")
    res = env.results()
    assert len(summaries) == res["outcome"].size == n * episodes_each
    for v in range(n):
        core_v = [(o, t) for i, o, t in summaries if i == v]
        sel = res["vehicle"] == v
        assert core_v == list(zip(res["outcome"][sel].tolist(), res["length"][sel].tolist()))
    outcomes = set(res["outcome"].tolist())
    assert {int(Outcome.CORRECT_SAVE), int(Outcome.CRASH)} <= outcomes
    assert seen["hover"] > 5 and seen["save"] > 5
    assert (seen["delayed_ticks"] > 0) == (delay > 0)


def _run_core_alone(p, policy_code, n=6, episodes_each=4, seed=5):
    """The core with a kinematic plant driven by its own commands (training episodes: exploring
    starts at random heights, so decisions fall on arbitrary ticks); a fixed policy, no
    exploration. Returns each episode's log rows (one dict of columns per episode)."""
    core = Core(n, p, seeds=agent_seeds(seed, n), inject=True, log=True)
    header = core.header()
    z = np.full(n, float(EP.start_height))
    rng = np.random.default_rng(seed)
    sent, done = np.zeros(n, bool), np.zeros(n, np.int64)
    text = [io.StringIO() for _ in range(n)]
    for _ in range(200_000):
        if done.min() >= episodes_each:
            break
        for i in np.flatnonzero((core.out["phase"] == Phase.WAIT_POLICY) & ~sent & (done < episodes_each)):
            k = int(done[i]) + 1
            assert core.uplink(i, policy_payload(1, k, k, [policy_code] * 27, 0, 0.0, 0)) == 0
            core.ack(i)
            sent[i] = True
        core.sensors["z"] = z.astype(np.float32)
        core.sensors["f_ext_inject"] = np.float32(-0.3)
        before = core.out["phase"].copy()
        cmd = core.step()
        ended = np.isin(before, [Phase.DESCEND, Phase.ACTIVE, Phase.HOVERING, Phase.SAVING]) & \
            (core.out["phase"] == Phase.RETURN)
        done[ended] += 1
        sent[ended] = False
        vz = np.where(cmd["mode"] == 1, cmd["vz_sp"], np.where(cmd["mode"] == 3, 1.0, 0.0))
        z = np.where(core.out["phase"] == Phase.WAIT_POLICY, float(EP.start_height),
                     z + vz / EP.freq + 1e-6 * rng.standard_normal(n))
        for i in range(n):
            text[i].write(core.drain(i))
    else:
        raise AssertionError("episodes do not finish")
    names = header.strip().split(",")
    episodes = []
    for i in range(n):
        rows = [r.split(",") for r in text[i].getvalue().splitlines() if r and not r.startswith("#")]
        cols = {c: np.array([r[j] for r in rows]) for j, c in enumerate(names)}
        for c in ("tick", "episode", "phase", "state", "action"):
            cols[c] = cols[c].astype(np.int64)
        for c in ("z", "vz_cmd", "throttle_cmd"):   # 9 significant digits: float32 round trip
            cols[c] = cols[c].astype(np.float32)
        for e in range(1, episodes_each + 1):
            sel = (cols["episode"] == e) & np.isin(cols["phase"], [Phase.DESCEND, Phase.ACTIVE, Phase.HOVERING,
                                                                   Phase.SAVING, Phase.RETURN])
            idx = np.flatnonzero(sel)
            first = idx[0]
            last = idx[np.flatnonzero(cols["phase"][idx] == Phase.RETURN)[0]]
            episodes.append({c: v[first:last + 1] for c, v in cols.items()})
    return episodes


@pytest.mark.parametrize("delay, at", [(32, "period"), (20, "delay")])
def test_a_save_is_executed_at_its_execution_tick(delay, at):
    """The save decided on episode tick t: executed on e = the first multiple of 32 >= t (period)
    or t + 20 (delay). Until e the command is the descent (vz_cmd -0.3, throttle_cmd -1), from e full
    throttle; the episode ends on e + save_ticks with the outcome of the height at t."""
    p = P.replace(episode__exec_delay_ticks=delay, episode__exec_at=at)
    eps = _run_core_alone(p, int(Action.SAVE))
    offsets = set()
    for ep in eps:
        t_ep = np.arange(ep["tick"].size)            # episode tick: rows from tick 0, one per tick
        dec = np.flatnonzero(ep["action"] == int(Action.SAVE))
        assert dec.size == 1
        t = int(dec[0])
        e = -(-t // 32) * 32 if at == "period" else t + 20
        offsets.add(e - t)
        assert np.all(ep["phase"][t:-1] == Phase.SAVING)
        assert np.all(ep["vz_cmd"][:e] == np.float32(-P.guidance.descent_speed)) and np.all(ep["throttle_cmd"][:e] == -1)
        assert np.all(ep["throttle_cmd"][e:-1] == 1.0)
        end = min(e + EP.save_ticks, int(EP.timeout * EP.freq))
        assert t_ep[-1] == end and ep["phase"][-1] == Phase.RETURN
        assert np.all(ep["state"][t + 1:] == -1)    # frozen: no decision while the save waits or runs
    if at == "period":
        assert len(offsets) > 3 and max(offsets) <= 31   # several phases of the 16 Hz clock
    else:
        assert offsets == {20}


@pytest.mark.parametrize("delay, at", [(32, "period"), (20, "delay")])
def test_a_hover_is_executed_at_its_execution_tick_and_lasts_from_there(delay, at):
    p = P.replace(episode__exec_delay_ticks=delay, episode__exec_at=at)
    eps = _run_core_alone(p, int(Action.HOVER), n=3, episodes_each=2)
    n_hovers = 0
    for ep in eps:
        dec = np.flatnonzero(ep["action"] == int(Action.HOVER))
        assert dec.size >= 2
        for k, t in enumerate(dec.tolist()):
            e = -(-t // 32) * 32 if at == "period" else t + 20
            stop = dec[k + 1] if k + 1 < dec.size else ep["tick"].size - 1   # the end row: RETURN's command
            assert np.all(ep["vz_cmd"][t:min(e, stop)] == np.float32(-P.guidance.descent_speed))
            assert np.all(ep["vz_cmd"][e:stop] == 0.0)
            if k + 1 < dec.size:
                assert dec[k + 1] == e + EP.hover_ticks    # the hover's 256 ticks count from e
            n_hovers += 1
    assert n_hovers > 5


@pytest.mark.parametrize("delay, at", [(20, "delay"), (32, "period")])
def test_the_delay_changes_the_batch_flights(delay, at):
    """The batch trainer with the delay flies other episodes than without (the loop against
    sim.env.run_episodes: tests/test_batch.py; against its Python reference: tests/test_reference.py)."""
    from harness.batch.agents import Agents, q_for_policy
    from harness.batch.trainer import BatchTrainer

    p = P.replace(episode__exec_delay_ticks=delay, episode__exec_at=at)
    policy = np.ones(27, np.int64)
    policy[12:15] = 2
    policy[9:12] = 3
    ag = Agents.table1(np.arange(6), 0, 5, p, q0=np.broadcast_to(q_for_policy(policy), (6, 27, 3)))
    res, base = BatchTrainer(p, ag, seed=11).run(), BatchTrainer(P, ag, seed=11).run()
    assert any(not np.array_equal(base[v].eval_reward, res[v].eval_reward) for v in range(6))


def test_the_full_chain_flies_the_16_hz_execution():
    """The full chain (the batch's C loop and the Python-driven ChainFlight, the core in estimate
    mode) with exec_at = period, 32: the same outcomes and Q."""
    from harness.experiments.flight import ChainTrainer

    p = P.replace(episode__exec_delay_ticks=32, episode__exec_at="period")
    t = load_params("bebop1_truth").replace(episode__exec_delay_ticks=32, episode__exec_at="period")
    py = ChainTrainer(p, t, 2, seed=5, n_train=6, loop="python")
    c = ChainTrainer(p, t, 2, seed=5, n_train=6, loop="c")
    ra, rb = py.run(1), c.run(1)
    for x, y in zip(ra, rb):
        assert [e["outcome"] for e in x] == [e["outcome"] for e in y]
    np.testing.assert_allclose(c.q, py.q, rtol=0, atol=1e-6)
