"""`evaluate`: one policy over 10,000 greedy episodes, reported as mean and sigma across
100 blocks of 100 (section V.B: -86.5, sigma 32.1; 96.4% correct saves, sigma 2.0)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from codegen.protocol import INDEX_TO_CODE, Outcome, n_states
from codegen.schema import UsageError
from harness.batch.agents import Agents, q_for_policy
from harness.experiments import metrics
from harness.experiments.report import comparison_table, out_dir, write_json
from harness.experiments.tasks import merge_agents, params_of, runner_of, tasks_for

EVAL_SEED_OFFSET = 7919   # evaluation draws are independent of the training seeds


def evaluate_tasks(args, policy, blocks: int, per_block: int, study: str = "evaluate",
                   extra_changes: dict | None = None) -> list:
    """The tasks of one policy's evaluation: one greedy agent per block."""
    params = params_of(args, extra_changes)
    n = blocks
    ag = Agents.table1(np.arange(n), 0, per_block, params, q0=np.broadcast_to(q_for_policy(policy), (n, *np.shape(q_for_policy(policy)))))
    seed = (args.seed + EVAL_SEED_OFFSET) % (1 << 32)
    return tasks_for(study, args, ag, params, seed=seed)


def evaluate_policy(args, runner, policy, blocks: int, per_block: int, study: str = "evaluate",
                    extra_changes: dict | None = None) -> dict:
    res = merge_agents(runner.run(evaluate_tasks(args, policy, blocks, per_block, study, extra_changes), desc=study))
    r = np.concatenate([res[g]["eval_reward"] for g in sorted(res)])
    c = np.concatenate([np.asarray(res[g]["eval_outcome"]) == int(Outcome.CORRECT_SAVE) for g in sorted(res)])
    st = metrics.block_stats(r, c, per_block)
    st["episodes"] = int(len(r))
    st["outcomes"] = {o.name: int(np.sum(np.concatenate([res[g]["eval_outcome"] for g in sorted(res)]) == int(o)))
                      for o in (Outcome.CORRECT_SAVE, Outcome.FALSE_SAVE, Outcome.CRASH, Outcome.TIMEOUT)}
    return st


def load_policy(args, params) -> tuple[list[int], str]:
    """The policy to evaluate (--policy, default the train study's top policy): n_states action codes."""
    ns, codes = n_states(params), sorted(int(c) for c in INDEX_TO_CODE)
    p = Path(args.policy) if args.policy else Path(args.out) / "train" / "top_policy.json"
    if not p.is_file():
        raise UsageError(f"no policy at {p}: run `python -m harness experiments train` first or pass --policy FILE "
                         f"(JSON with a 'policy' list of {ns} action codes)")
    try:
        data = json.loads(p.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"{p}: not a JSON policy ({exc}); pass --policy FILE with a 'policy' list of "
                         f"{ns} action codes") from None
    pol = data.get("policy") if isinstance(data, dict) else data
    # whole numbers only: 1.9 is no action code (and True is no 1)
    if (not isinstance(pol, list) or len(pol) != ns
            or not all(type(c) is int and c in codes for c in pol)):
        raise UsageError(f"{p}: 'policy' must be a list of {ns} action codes out of {codes}")
    return pol, str(p)


def run(args) -> dict:
    runner = runner_of(args)
    policy, src = load_policy(args, params_of(args))
    st = evaluate_policy(args, runner, policy, args.blocks, args.per_block)
    st["policy"], st["policy_source"] = policy, src
    d = out_dir(args, "evaluate")
    write_json(d / "summary.json", {**st, "runner": runner.stats})
    (d / "REPORT.md").write_text(report(st, args))
    return st


def report(st: dict, args) -> str:
    rows = [("average reward", "optimal_reward", st["reward"]),
            ("sigma of the block means", "optimal_reward_sigma", st["reward_sigma"]),
            ("correct saves [%]", "optimal_correct", st["correct"]),
            ("sigma of the block % [%]", "optimal_correct_sigma", st["correct_sigma"])]
    return f"""# Evaluation of one policy (section V.B)

Policy {st["policy"]} from {st["policy_source"]}; {st["episodes"]} greedy episodes in {st["blocks"]} blocks of
{args.per_block}, profile {args.params} {args.changes or ""}, seed {args.seed} + {EVAL_SEED_OFFSET}.

{comparison_table(rows)}

Outcomes: {st["outcomes"]}.
"""
