"""The critic of the batch trainer: Watkins's Q(lambda) (Eq 3, 4, 21) with hyper-parameters per agent."""
from __future__ import annotations

import numpy as np

from harness.critic import CriticConfig, QLambdaCritic, Steps


class AgentCritic(QLambdaCritic):
    """QLambdaCritic with lambda, alpha0 and K of Eq 21 per agent (row); gamma (Eq 4) is the
    profile's, one for the batch.

    Each update runs the stock Eq 3/4 code with the selected agents' values as (k,) arrays;
    element for element this is the arithmetic of a scalar configuration (tested).
    """

    def __init__(self, n_agents: int, n_states: int, gamma: float = 1.0, trace_min: float = 0.0,
                 trace_cut: str = "explore"):
        super().__init__(n_agents, CriticConfig(gamma=gamma, trace_min=trace_min, trace_cut=trace_cut), n_states)
        self.lambda_ = np.zeros(n_agents)
        self.alpha0 = np.zeros(n_agents)
        self.k = np.ones(n_agents)
        self.gamma = float(gamma)
        self.trace_min = trace_min
        self.trace_cut = trace_cut

    def update(self, agents: np.ndarray, steps: Steps) -> np.ndarray:
        agents = np.asarray(agents, dtype=np.int64)
        self.config = CriticConfig(n_episodes=self.k[agents], lambda_=self.lambda_[agents], gamma=self.gamma,
                                   alpha0=self.alpha0[agents], alpha_k="n_episodes", trace_min=self.trace_min,
                                   trace_cut=self.trace_cut)
        return super().update(agents, steps)
