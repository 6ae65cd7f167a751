"""From one episode log (CSV file or in-memory columns) to the critic's semi-Markov steps.

A decision is a row whose `action` is a decision code (1 no-action, 2 save,
3 hover) and whose `state` is a valid index. Its reward (Eq 20) comes from
the logged height at the decision; the crash penalty (Eq 19) goes to the
decision during whose action the height first reached z_term (or the safety
controller logged an abort). The agent never saw the height: only the
critic uses it, as in the paper.

A log that is truncated or corrupt (missing columns, gaps in the ticks, more
than one episode, unknown codes, states whose previous-action part does not
follow the decisions) is refused with an EpisodeLogError naming the problem.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from codegen.logio import LogError, read_log
from codegen.protocol import CODE_TO_INDEX, INDEX_ACTION, N_PREV, Action, Column, Outcome, n_states
from sim.rewards import decision_rewards, is_crash, save_outcome

REQUIRED = ("tick", "episode", "z", "state", "action", "explore")


class EpisodeLogError(ValueError):
    """An episode log cannot be learned from; Q must stay unchanged."""


@dataclass
class EpisodeSteps:
    """One episode's decisions as the critic needs them."""
    episode: int
    states: np.ndarray    # int (K,)
    actions: np.ndarray   # Q column (K,)
    rewards: np.ndarray   # float (K,)
    explore: np.ndarray   # flag (K,): 0 greedy, 1 episode-long, 2 eps-greedy
    outcome: Outcome
    total_reward: float


def load_episode(source: str | Path | Mapping[str, np.ndarray], params) -> EpisodeSteps:
    """Read and check an episode log, then build its steps and rewards."""
    name = str(source) if isinstance(source, (str, Path)) else "<in-memory log>"
    try:
        cols = read_log(source, REQUIRED) if isinstance(source, (str, Path)) else dict(source)
    except LogError as exc:
        raise EpisodeLogError(str(exc)) from None
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise EpisodeLogError(f"{name}: missing column(s) {missing}")
    tick = np.asarray(cols["tick"], dtype=np.int64)
    if len(tick) == 0:
        raise EpisodeLogError(f"{name}: no rows")
    if np.any(np.diff(tick) != 1):
        at = int(np.argmax(np.diff(tick) != 1))
        raise EpisodeLogError(f"{name}: ticks jump from {tick[at]} to {tick[at + 1]} "
                              "(rows lost: truncated or corrupt log)")
    episodes = np.unique(np.asarray(cols["episode"], dtype=np.int64))
    if len(episodes) != 1:
        raise EpisodeLogError(f"{name}: rows of episodes {episodes.tolist()}; one episode per log expected")
    z = np.asarray(cols["z"], dtype=np.float64)
    code = np.asarray(cols["action"], dtype=np.int64)
    state = np.asarray(cols["state"], dtype=np.int64)
    ns = n_states(params)
    valid_codes = {int(a) for a in Action}
    bad = ~np.isin(code, list(valid_codes))
    if bad.any():
        raise EpisodeLogError(f"{name}: unknown action code {int(code[bad][0])} at tick {int(tick[bad][0])}")
    decision = np.isin(code, [int(c) for c in INDEX_ACTION])
    if not decision.any():
        raise EpisodeLogError(f"{name}: no decision of the agent in this episode")
    idx = np.flatnonzero(decision)
    s = state[idx]
    if np.any((s < 0) | (s >= ns)):
        raise EpisodeLogError(f"{name}: state index outside 0..{ns - 1} at a decision")
    a = CODE_TO_INDEX[code[idx]]
    prev = np.concatenate([[int(Column.NO_ACTION)], a[:-1]])
    if np.any(s % N_PREV != prev):
        k = int(np.argmax(s % N_PREV != prev))
        raise EpisodeLogError(f"{name}: decision at tick {int(tick[idx[k]])} has state {int(s[k])} whose "
                              "previous action does not match the decision before it (corrupt log)")
    after = np.arange(len(z)) >= idx[0]
    crash = is_crash(np.nan_to_num(z, nan=np.inf), params) & after
    aborted = (code == int(Action.ABORTED)) & ~crash & after
    if aborted.any():
        raise EpisodeLogError(f"{name}: aborted by the safety controller at tick {int(tick[aborted][0])} "
                              "(height invalid or lost); an aborted episode is not learned from")
    if not np.all(np.isfinite(z[idx[0]:])):
        raise EpisodeLogError(f"{name}: non-finite height after the agent started; cannot compute rewards")
    crashed_tick = np.flatnonzero(crash)
    outcome = Outcome.TIMEOUT
    if len(crashed_tick):
        outcome = Outcome.CRASH
        k = np.searchsorted(idx, crashed_tick[0], side="right") - 1
        if k + 1 != len(idx):   # the crash happens during the last decision's action
            raise EpisodeLogError(f"{name}: decisions after the crash at tick {int(tick[crashed_tick[0]])}")
    # Eq 20 per decision, Eq 19's penalty on the step during which the crash happened
    rewards = decision_rewards(z[idx][None, :], a[None, :], [len(idx)], [outcome == Outcome.CRASH], params)[0]
    saves = np.flatnonzero(a == Column.SAVE)
    if len(saves):
        if saves[0] != len(a) - 1:
            raise EpisodeLogError(f"{name}: decisions after a save (a save ends the episode)")
        if outcome != Outcome.CRASH:
            outcome = Outcome(int(save_outcome(z[idx[saves[0]]], params)))
    explore = np.asarray(cols["explore"], dtype=np.int64)[idx]
    return EpisodeSteps(int(episodes[0]), s, a, rewards, explore, outcome, float(rewards.sum()))
