"""Semi-Markov steps and rewards of many episodes from their decision arrays.

The rules of harness/episode_log.py, vectorised (Eq 19, 20): the Python reference of the C
loop's ``aoa_batch_steps`` (harness/batch/batch_loop.c), equal bit for bit (tested).
"""
from __future__ import annotations

import numpy as np

from harness.critic import Steps
from sim.rewards import action_reward


def episode_steps(codes: np.ndarray, z: np.ndarray, n: np.ndarray, crashed: np.ndarray, params,
                  compress: bool = True) -> tuple[Steps, np.ndarray]:
    """Semi-Markov steps of k episodes from their decision logs.

    codes: int (k, W) ``state * 9 + action_index * 3 + explore_flag`` per decision; z: float32
    (k, W) logged height at each decision; n: decisions per episode; crashed: bool (k,).
    Rewards as harness/episode_log.py: Eq 20 from the height at the decision; Eq 19's crash
    penalty on the step during whose action the crash happened (the last one). With
    ``compress`` the runs of identical self-transitions are merged exactly as
    ``Steps.from_lists(..., compress=True)`` does. Returns (Steps, total reward per episode).
    """
    codes = np.asarray(codes, dtype=np.int64)
    k, w = codes.shape
    valid = np.arange(w)[None, :] < np.asarray(n)[:, None]
    s = codes // 9
    a = (codes // 3) % 3
    r = np.where(valid, action_reward(np.asarray(z, dtype=np.float64), np.where(valid, a, 0), params), 0.0)
    last = np.asarray(n) - 1
    rows = np.arange(k)
    crash = np.asarray(crashed, dtype=bool) & (last >= 0)
    r[rows[crash], last[crash]] += params.rewards.crash
    s = np.where(valid, s, 0)
    a = np.where(valid, a, 0)
    x = np.where(valid, codes % 3, 0)   # the logged exploration flag (the default trace cut reads it)
    steps = Steps.from_padded(s, a, r, n, compress, x)
    return steps, episode_totals(steps, crashed, params)


def episode_totals(steps: Steps, crashed: np.ndarray, params) -> np.ndarray:
    """Total reward of each episode: the sum of its step rewards (compressed steps merge only
    zero rewards), plus the crash penalty of an episode that crashed before its first decision
    (it has no step to carry it)."""
    total = steps.rewards.sum(axis=1)
    early = np.asarray(crashed, dtype=bool) & (steps.n_steps == 0)
    total[early] += params.rewards.crash
    return total
