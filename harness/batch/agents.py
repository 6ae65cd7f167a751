"""The agent table of a batch run: one entry per agent, its seeds and Table 1 hyper-parameters.

Owner of the per-agent hyper-parameters (van Dam & van Kampen 2020, Table 1 and Eq 21): the
batch trainer (harness.batch.trainer), the experiments and the tasks all build and split agents
through ``Agents``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_STATES, N_ACT = 27, 3
POLICY_STREAM_BIT = 1 << 31   # policy-building stream of agent gid: agent_seed(seed, gid | 2**31)
MAX_GID = POLICY_STREAM_BIT - 1


@dataclass
class Agents:
    """The agents of one batch run, one entry per agent (arrays of equal length).

    gid: global agent id (seeds); n_train, n_eval: training and greedy evaluation
    episodes; sigma: unfiltered noise std (sim.noise); lambda_, eps_step, alpha0,
    eps_episode0: Table 1 hyper-parameters; alpha_k: K of Eq 21 (episodes, e.g. n_train or
    n_train / 2); schedule_n: episodes over which eps_episode decays (over its first half);
    q0: initial Q tables (n, 27, 3) (continued training; default 0).
    """
    gid: np.ndarray
    n_train: np.ndarray
    n_eval: np.ndarray
    sigma: np.ndarray
    lambda_: np.ndarray
    eps_step: np.ndarray
    alpha0: np.ndarray
    eps_episode0: np.ndarray
    alpha_k: np.ndarray
    schedule_n: np.ndarray
    q0: np.ndarray | None = None

    def __post_init__(self):
        n = len(np.asarray(self.gid))
        for name in ("gid", "n_train", "n_eval", "sigma", "lambda_", "eps_step", "alpha0", "eps_episode0",
                     "alpha_k", "schedule_n"):
            v = np.broadcast_to(np.asarray(getattr(self, name)), (n,)).copy()
            setattr(self, name, v)
        self.gid = self.gid.astype(np.int64)
        self.n_train = self.n_train.astype(np.int64)
        self.n_eval = self.n_eval.astype(np.int64)
        for name in ("sigma", "lambda_", "eps_step", "alpha0", "eps_episode0", "alpha_k", "schedule_n"):
            setattr(self, name, getattr(self, name).astype(np.float64))
        if np.any((self.gid < 0) | (self.gid > MAX_GID)):
            raise ValueError(f"agent ids must be in 0 .. {MAX_GID}")
        if len(np.unique(self.gid)) != n:
            raise ValueError("agent ids (gid) must be unique within a batch")
        if np.any(self.n_train + self.n_eval > 65000):
            raise ValueError("at most 65000 episodes per agent (RL_POLICY.episode is a uint16)")
        if np.any(self.sigma < 0):
            raise ValueError("noise sigma must be >= 0")
        if self.q0 is not None:
            self.q0 = np.asarray(self.q0, dtype=np.float64).reshape(n, N_STATES, N_ACT)

    def __len__(self) -> int:
        return len(self.gid)

    @classmethod
    def table1(cls, gids, n_train: int, n_eval: int, params, sigma: float | np.ndarray | None = None,
               alpha_k: str | None = None, q0=None, **hyper) -> "Agents":
        """Agents with the profile's [learning] values (Table 1), overridable per keyword (arrays ok).

        alpha_k: "n_episodes" (Eq 21 as in the paper, K = N) or "half" (the authors' critic, K = N/2).
        """
        lp = params.learning
        gids = np.asarray(gids, dtype=np.int64)
        ak = lp.alpha_k if alpha_k is None else alpha_k
        if ak not in ("n_episodes", "half"):
            raise ValueError(f"alpha_k = {ak!r}: use 'n_episodes' (paper) or 'half' (authors' critic)")
        n_tr = np.broadcast_to(np.asarray(n_train), gids.shape).astype(np.float64)
        k = np.maximum(n_tr if ak == "n_episodes" else n_tr / 2.0, 1.0)
        vals = dict(lambda_=lp.lambda_, eps_step=lp.eps_step, alpha0=lp.alpha0, eps_episode0=lp.eps_episode0)
        vals.update(hyper)
        return cls(gid=gids, n_train=n_train, n_eval=n_eval,
                   sigma=params.filters.noise_sigma if sigma is None else sigma,
                   alpha_k=k, schedule_n=n_tr, q0=q0, **vals)

    def take(self, idx: np.ndarray) -> "Agents":
        idx = np.asarray(idx, dtype=np.int64)
        kw = {k: getattr(self, k)[idx] for k in ("gid", "n_train", "n_eval", "sigma", "lambda_", "eps_step",
                                                 "alpha0", "eps_episode0", "alpha_k", "schedule_n")}
        return Agents(q0=None if self.q0 is None else self.q0[idx], **kw)
