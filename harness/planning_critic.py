"""The planning critic: Q from the semi-MDP estimated from every accepted episode.

The paper's critic (harness.critic, Watkins's Q(lambda), Eq 3, 4, 21) takes one pass over each
episode and forgets it. This one keeps what the ground station already holds, every accepted
episode, as counts: for each decision (s, a) how often it was taken, the rewards it earned (Eq 19,
20) and the decisions that followed it. After each episode it solves that estimated model for Q by
value iteration (gamma of the profile, 1 in the paper)::

    Q(s, a) = ( sum of the rewards of (s, a) + gamma sum_s' N(s, a, s') V(s') ) / N(s, a)
    V(s)    = max over the actions tried in s of Q(s, a)        (0 if none was tried)

This is certainty-equivalence planning: the value the paper's Q-learning would converge to if
it replayed the same episodes over and over with a small learning rate (batch TD converges to
the certainty-equivalence estimate, Sutton 1988, *Learning to predict by the methods of
temporal differences*; experience replay, Lin 1992; planning on the learned model, Dyna, Sutton
1990, and prioritized sweeping, Moore & Atkeson 1993). It needs no learning rate, no trace and no
trace cut: the model is built from the transitions whatever chose them (off-policy). Actions never
tried keep Q = 0, the highest reward the task gives (every reward of Eq 19/20 is <= 0), so the
greedy policy tries them (optimism under uncertainty, as R-max, Brafman & Tennenholtz 2002, and as
the paper's zero-initialised table), but a value is never *propagated* from an action that was
not tried: a crash seen below a state is not hidden behind an untried zero there.

Runs of identical no-action self-transitions (s, no-action, 0) -> s (most of a descent's ticks)
are left out of the counts when gamma = 1: such a loop changes no V and no greedy action (V(s) is
the same fixed point with or without it), and it would make the iteration slow. With gamma < 1
they are counted (compressed runs then cannot be used: ValueError).

The exploration of the actor (exploring starts, episode-long actions, eps-greedy; section IV.D)
is unchanged; only what the ground station learns from the logs differs. Selected by the
profile's ``learning.learner = "plan"``; "paper" is harness.critic.
"""
from __future__ import annotations

import numpy as np

from codegen.protocol import Column
from harness.critic import N_ACTIONS, CriticConfig, QLambdaCritic, Steps

#: value iteration stops when no Q moves by more than this (reward units), or after MAX_SWEEPS
TOL = 1e-9
MAX_SWEEPS = 2000


def accumulate(counts, n_sa, r_sa, rows, steps: Steps, gamma: float) -> None:
    """Add the episodes of ``steps`` (row i of steps for agent rows[i]) to the model counts:
    counts (A, S, 3, S) transitions, n_sa (A, S, 3) decisions, r_sa (A, S, 3) their rewards.
    A compressed step (repeat m) stands for m - 1 dropped self-loops and its last transition."""
    k, w = steps.states.shape
    t = np.arange(w)[None, :]
    valid = t < steps.n_steps[:, None]
    terminal = t == steps.n_steps[:, None] - 1
    s, a, r = steps.states, steps.actions, steps.rewards
    s_next = np.concatenate([s[:, 1:], s[:, -1:]], axis=1)
    repeat = steps.repeat if steps.repeat is not None else np.ones_like(s)
    if gamma == 1.0:
        selfloop = valid & ~terminal & (a == Column.NO_ACTION) & (s_next == s) & (r == 0.0)
    else:
        if np.any(repeat[valid] > 1):
            raise ValueError("compressed steps need gamma = 1 (their self-loops are left out only then)")
        selfloop = np.zeros_like(valid)
    take = valid & ~selfloop
    row = np.broadcast_to(np.asarray(rows)[:, None], (k, w))
    np.add.at(n_sa, (row[take], s[take], a[take]), 1.0)
    np.add.at(r_sa, (row[take], s[take], a[take]), r[take])
    go = take & ~terminal
    np.add.at(counts, (row[go], s[go], a[go], s_next[go]), 1.0)


def solve(counts, n_sa, r_sa, gamma: float = 1.0) -> np.ndarray:
    """Q of the estimated semi-MDP by value iteration, one table per agent: (k, S, 3); untried 0."""
    tried = n_sa > 0
    inv = np.where(tried, 1.0 / np.maximum(n_sa, 1.0), 0.0)
    p = counts * inv[..., None]                 # (k, S, 3, S) empirical successor distributions
    mean_r = r_sa * inv
    q = np.zeros_like(n_sa)
    live = np.arange(len(q))         # each agent sweeps until its own Q settles: results never depend on the batch
    for _ in range(MAX_SWEEPS):
        if not live.size:
            break
        t = tried[live]
        v = np.where(t, q[live], -np.inf).max(axis=2)
        v[~np.isfinite(v)] = 0.0
        new = np.where(t, mean_r[live] + gamma * np.einsum("ksat,kt->ksa", p[live], v), 0.0)
        moved = np.abs(new - q[live]).reshape(len(live), -1).max(axis=1, initial=0.0) > TOL
        q[live] = new
        live = live[moved]
    return q


class PlanningCritic:
    """The planning critic over A agents (the interface of harness.critic.QLambdaCritic: q,
    episode, greedy, update, state_dict, from_state). ``config``'s alpha, lambda, traces are not
    used; its gamma is."""

    learner = "plan"

    def __init__(self, n_agents: int, config: CriticConfig, n_states: int = 27):
        self.config = config
        self.n_states = n_states
        self.q = np.zeros((n_agents, n_states, N_ACTIONS))
        self.episode = np.zeros(n_agents, np.int64)
        self.counts = np.zeros((n_agents, n_states, N_ACTIONS, n_states))
        self.n_sa = np.zeros((n_agents, n_states, N_ACTIONS))
        self.r_sa = np.zeros((n_agents, n_states, N_ACTIONS))

    def greedy(self, agents: np.ndarray | None = None, ties: str = "first", stream=None,
               idx: np.ndarray | None = None) -> np.ndarray:
        """Greedy Q column per state: (k, S); ties as harness.critic.QLambdaCritic.greedy."""
        return QLambdaCritic.greedy(self, agents, ties, stream, idx)

    def forget(self, agents: np.ndarray) -> None:
        """Start these agents afresh (a new agent in a batch slot): no episode, Q = 0."""
        for x in (self.q, self.counts, self.n_sa, self.r_sa):
            x[agents] = 0.0
        self.episode[agents] = 0

    def update(self, agents: np.ndarray, steps: Steps) -> np.ndarray:
        """Add one episode of each agent in ``agents`` to its model, re-solve; the new greedy policies."""
        agents = np.asarray(agents, dtype=np.int64)
        gamma = float(self.config.gamma)
        accumulate(self.counts, self.n_sa, self.r_sa, agents, steps, gamma)
        self.q[agents] = solve(self.counts[agents], self.n_sa[agents], self.r_sa[agents], gamma)
        self.episode[agents] += 1
        return self.greedy(agents)

    def state_dict(self) -> dict:
        return {"learner": self.learner, "config": self.config.to_dict(), "q": self.q.copy(),
                "episode": self.episode.copy(), "n_states": self.n_states, "counts": self.counts.copy(),
                "n_sa": self.n_sa.copy(), "r_sa": self.r_sa.copy()}

    @classmethod
    def from_state(cls, state: dict) -> "PlanningCritic":
        c = cls(len(state["episode"]), CriticConfig(**state["config"]), int(state["n_states"]))
        for key in ("q", "episode", "counts", "n_sa", "r_sa"):
            getattr(c, key)[...] = state[key]
        return c
