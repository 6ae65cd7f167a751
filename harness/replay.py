"""python -m harness critic replay LOG.csv... --out Q.json

Replays recorded episode logs (simulated or flown), in the order given,
through the profile's critic offline (learning.learner: the paper's Q(lambda), or
the planning critic) and writes Q in the layout of
harness.qtable. A log that cannot be learned from is reported by name and
skipped (or, with --strict, stops the replay); Q is never touched by it.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from codegen.protocol import n_states
from codegen.schema import COUNT, CommandParser, ParamError, UsageError, add_profile_arguments, profile_from_args
from harness.checkpoint import write_json
from harness.critic import CriticConfig, Steps
from harness.episode_log import EpisodeLogError, load_episode
from harness.learner import make_critic
from harness.qtable import q_to_json


def replay(logs, params, n_episodes: int | None = None, strict: bool = False):
    cfg = CriticConfig.from_params(params, n_episodes or max(len(logs), 1))
    critic = make_critic(params.learning.learner, 1, cfg, n_states(params))   # the profile's learner
    problems = []
    for path in logs:
        try:
            ep = load_episode(path, params)
        except EpisodeLogError as exc:
            if strict:
                raise
            problems.append(str(exc))
            continue
        critic.update(np.array([0]), Steps.from_lists([(ep.states, ep.actions, ep.rewards, ep.explore)]))
    return critic, problems


def main(argv: list[str] | None = None) -> int:
    ap = CommandParser(prog="python -m harness critic replay", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="+", help="episode logs (CSV), replayed in this order")
    ap.add_argument("--out", required=True, help="Q table JSON to write")
    add_profile_arguments(ap)
    ap.add_argument("--episodes", type=COUNT, default=None,
                    help="N of the schedules (Eq 21); default: the number of logs")
    ap.add_argument("--strict", action="store_true", help="stop at the first bad log")
    args = ap.parse_args(argv)
    try:
        params = profile_from_args(args)
        critic, problems = replay(args.logs, params, args.episodes, args.strict)
    except (ParamError, UsageError, EpisodeLogError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if problems and len(problems) == len(args.logs):   # nothing learned: no Q to write
        print(f"error: none of the {len(args.logs)} logs can be learned from ({problems[0]}); nothing written",
              file=sys.stderr)
        return 2
    for p in problems:
        print(f"skipped: {p}", file=sys.stderr)
    try:
        write_json(args.out, q_to_json(critic.q[0], int(critic.episode[0]), critic.config.to_dict(),
                                       params.state.n_bins))
    except OSError as exc:
        print(f"error: cannot write {args.out}: {exc.strerror or exc}; choose another --out or free space",
              file=sys.stderr)
        return 2
    print(f"{int(critic.episode[0])} episodes learned, {len(problems)} skipped -> {args.out}")
    return 0 if not problems else 1
