"""The C tick loop of the batch trainer (harness/batch/cloop.py) against the Python loop it replaces.

The Python loop (BatchTrainer.tick: sim.noise.StateNoise, the C core and the C plant one tick
per call, harness.batch.episode_steps in numpy) is the reference; the C loop must give the
same bits: the same sensor values every tick of every episode (noise drawn in C by numpy's own
standard normal from the episode's PCG64 generator, built in C as numpy builds it, filtered as
scipy's lfilter does), the same semi-Markov steps and rewards, and therefore the same Q tables,
rewards, outcomes and logs.
"""
from __future__ import annotations

import numpy as np
import pytest

from codegen.logio import read_log
from codegen.protocol import Column, Explore, Phase, decision_code
from codegen.schema import load_params
from harness.batch.agents import Agents
from harness.batch.episode_steps import episode_steps
from harness.batch.trainer import BatchTrainer
from sim.rewards import decision_rewards

P = load_params("bebop1")
RESULT_ARRAYS = ("q", "greedy", "train_reward", "train_outcome", "eval_reward", "eval_outcome", "eval_visits",
                 "eval_save_state", "mean_q", "policy_changes")


def _agents(n=8, n_train=6, n_eval=3):
    rng = np.random.default_rng(4)
    return Agents.table1(np.arange(n) * 7 + 3, n_train, n_eval, P, sigma=rng.uniform(0, 4, n),
                         lambda_=rng.uniform(0, 0.9, n), eps_step=np.array([0.0, 0.01, 0.05, 0.0] * (n // 4)),
                         alpha0=rng.uniform(0.1, 0.6, n))


def _same(a, b):
    assert a.keys() == b.keys()
    for g in a:
        for f in RESULT_ARRAYS:
            np.testing.assert_array_equal(getattr(a[g], f), getattr(b[g], f), err_msg=f"agent {g}: {f}")
        assert (a[g].last_change, a[g].ticks) == (b[g].last_change, b[g].ticks)


def test_c_loop_reproduces_the_python_loop_tick_for_tick():
    """Same sensor values (z, vz, f_ext_inject = plant + noise) in every tick, same steps at every round."""
    ag = _agents()
    py = BatchTrainer(P, ag, seed=9, n_slots=5, round_ticks=40, loop="python")
    c = BatchTrainer(P, ag, seed=9, n_slots=5, round_ticks=40, loop="c")
    for tr in (py, c):
        tr._assign(np.arange(tr.n))
    rounds, waited = 0, False
    for t in range(1, 5001):
        live = c.live.copy()  # outside an episode the noise is never used (and differs: the Python
        assert np.array_equal(py.live, live)     # chunk keeps the sigma of its last fill there)
        py.tick()                       # rounds itself every 40 ticks
        c.ticks_c(1)
        for name in ("z", "vz", "f_ext_inject"):
            np.testing.assert_array_equal(py.core.sensors[name][live], c.core.sensors[name][live],
                                          err_msg=f"tick {t}: {name}")
        ready = np.flatnonzero(c.ready)
        if t % 40 == 0 and ready.size:  # the C steps of the finished episodes = the numpy ones
            w = max(int(c.ndec[ready].max()), 1)
            s_c, tot_c = c.cloop.steps(ready)
            s_py, tot_py = episode_steps(c.codes[ready, :w], c.decision_z[ready, :w], c.ndec[ready], c.crashed[ready],
                                         P)
            for f in ("states", "actions", "rewards", "n_steps", "repeat", "explore"):
                np.testing.assert_array_equal(getattr(s_c, f), getattr(s_py, f), err_msg=f)
            np.testing.assert_array_equal(tot_c, tot_py)
            rounds += 1
        if t % 40 == 0:
            c._round()
        # a slot waiting for its policy is frozen in C (batch_loop.h); its plant is reset at the start
        waiting = ~c.live & (c.core.out["phase"] == int(Phase.WAIT_POLICY)) & (c.core.out["has_pending"] == 0)
        np.testing.assert_array_equal(py.plant.z[~waiting], c.plant.z[~waiting], err_msg=f"tick {t}")
        waited |= waiting.any()
        np.testing.assert_array_equal(py.critic.q, c.critic.q, err_msg=f"tick {t}")
    assert rounds >= 10 and c.agent_ticks == py.agent_ticks > 0 and waited
    assert np.array_equal(py.episode, c.episode) and py.episode.sum() >= 10


@pytest.mark.parametrize("slots,rounds", [(None, None), (3, 29)])
def test_c_loop_results_equal_the_python_loop(slots, rounds):
    ag = _agents()
    ag.q0 = np.random.default_rng(1).normal(0, 50, (len(ag), 27, 3))     # continued training
    py = BatchTrainer(P, ag, seed=21, n_slots=slots, round_ticks=rounds, loop="python", check_summary=True).run()
    c = BatchTrainer(P, ag, seed=21, n_slots=slots, round_ticks=rounds, loop="c", check_summary=True).run()
    _same(py, c)


def test_c_loop_logs_equal_the_python_loop_logs(tmp_path):
    ag = _agents(n=4, n_train=3, n_eval=1)
    BatchTrainer(P, ag, seed=2, loop="python", keep_logs=tmp_path / "py").run()
    BatchTrainer(P, ag, seed=2, loop="c", keep_logs=tmp_path / "c").run()
    files = sorted(p.relative_to(tmp_path / "py") for p in (tmp_path / "py").rglob("*.csv"))
    assert len(files) == 4 * 4
    for f in files:
        a, b = read_log(tmp_path / "py" / f), read_log(tmp_path / "c" / f)
        for col in a:
            np.testing.assert_array_equal(a[col], b[col], err_msg=f"{f}: {col}")


def test_c_loop_needs_the_c_plant():
    with pytest.raises(ValueError, match="C plant"):
        BatchTrainer(P, _agents(n=4), loop="c", plant="numpy")


def test_c_rewards_equal_the_reward_owner_over_random_decisions():
    """aoa_batch_steps (C) against sim.rewards.decision_rewards (the owner of Eq 19/20) and
    codegen.protocol.decision_parts, on random decision logs: heights across z_term and z_ge,
    every action, crashes; the state changes at every decision so that no step is merged."""
    rng = np.random.default_rng(11)
    tr = BatchTrainer(P, _agents(8), seed=1, loop="c")
    k, w = tr.n, 40
    n = rng.integers(0, w + 1, k)
    s = np.cumsum(rng.integers(1, tr.n_states, (k, w)), axis=1) % tr.n_states   # s[j] != s[j-1]
    a = rng.integers(0, len(Column), (k, w))
    flag = rng.integers(0, len(Explore), (k, w))
    z = rng.uniform(-0.05, 1.2, (k, w)).astype(np.float32)
    z[:, ::7] = np.float32(P.episode.z_ge)                                        # on the edges too
    z[:, 3::11] = np.float32(P.episode.z_term)
    crashed = rng.random(k) < 0.5
    tr.codes[:, :w] = decision_code(s, a, flag)
    tr.decision_z[:, :w] = z
    tr.ndec[:] = n
    tr.crashed[:] = crashed
    steps, total = tr.cloop.steps(np.arange(k))
    want = decision_rewards(z, a, n, crashed, P)
    for i in range(k):
        m = int(n[i])
        assert steps.n_steps[i] == m
        np.testing.assert_array_equal(steps.states[i, :m], s[i, :m])
        np.testing.assert_array_equal(steps.actions[i, :m], a[i, :m])
        np.testing.assert_array_equal(steps.rewards[i, :m], want[i, :m])
        assert total[i] == want[i, :m].sum() + (P.rewards.crash if crashed[i] and m == 0 else 0.0)


def test_c_episode_generator_is_numpys():
    """episode_rng.c's generator of (seed, vehicle, episode) draws what numpy's
    Generator(PCG64(SeedSequence([seed, vehicle, episode]))) draws (sim.noise.episode_generator),
    over the whole range of each entropy word: the first two standard normals of 3000 episodes
    per seed, the ziggurat's rare branches (next_double) included; the runs of ticks after them:
    test_c_loop_reproduces_the_python_loop_tick_for_tick."""
    from harness.batch import cloop
    from sim.noise import episode_generator

    ffi, lib = cloop.build(P, {"AOA_LOG_RING": 1})
    rng = np.random.default_rng(5)
    k = 3000
    vehicle = np.concatenate([[0, 1, 2**31 - 1], rng.integers(0, 2**31, k - 3)]).astype(np.int64)
    episode = np.concatenate([[0, 65000, 7], rng.integers(0, 65001, k - 3)]).astype(np.int64)
    for seed in (0, 1, 2**32 - 1):
        slots = np.arange(k, dtype=np.int64)
        rngs, gen = ffi.new("char[]", k * lib.aoa_rng_size()), ffi.new("void *[]", k)
        w0 = np.empty((k, 2))
        lib.aoa_rng_start(rngs, gen, ffi.cast("int64_t *", slots.ctypes.data), k, seed,
                          ffi.cast("int64_t *", vehicle.ctypes.data), ffi.cast("int64_t *", episode.ctypes.data),
                          ffi.cast("double *", w0.ctypes.data))
        want = np.array([episode_generator(seed, v, e).standard_normal(2) for v, e in zip(vehicle, episode)])
        np.testing.assert_array_equal(w0, want)
        assert (np.abs(w0) > 3.6541528853610088).any()   # beyond the ziggurat's last layer: its tail drawn
