"""Which critic the ground station learns with: the profile's ``learning.learner``.

"paper": harness.critic.QLambdaCritic, Watkins's Q(lambda) over each episode once (Eq 3, 4, 21);
"plan": harness.planning_critic.PlanningCritic, planning on every accepted episode. Both have one
interface (q, episode, config, greedy, update, state_dict, from_state); checkpoints name theirs.
"""
from __future__ import annotations

from harness.critic import CriticConfig, QLambdaCritic
from harness.planning_critic import PlanningCritic

LEARNERS = {"paper": QLambdaCritic, "plan": PlanningCritic}


def make_critic(learner: str, n_agents: int, config: CriticConfig, n_states: int):
    if learner not in LEARNERS:
        raise ValueError(f"learner {learner!r}: use one of {', '.join(LEARNERS)}")
    return LEARNERS[learner](n_agents, config, n_states)


def critic_from_state(state: dict):
    """The critic a state_dict came from (a checkpoint without a learner is the paper's)."""
    return LEARNERS[state.get("learner", "paper")].from_state(state)
