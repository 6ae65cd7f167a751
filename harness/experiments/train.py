"""`train`: 100 agents x 500 episodes with Table 1's hyper-parameters, each evaluated on 100
greedy episodes (section V.B, Fig 9, 10, 11)."""
from __future__ import annotations

import numpy as np

from harness.batch.agents import Agents
from harness.experiments import figures, metrics
from harness.experiments.report import out_dir
from harness.experiments.tasks import params_of, runner_of, tasks_for
from harness.experiments.published import BEAT_LEVEL
from harness.experiments.report import comparison_table, fmt, scale_note, write_csv, write_json
from harness.experiments.tasks import merge_agents


def train_tasks(args, study: str = "train", extra_changes: dict | None = None, gid0: int = 0) -> tuple[list, object]:
    """The training study's tasks and its profile."""
    params = params_of(args, extra_changes)
    ag = Agents.table1(np.arange(gid0, gid0 + args.agents), args.episodes, args.eval_episodes, params)
    return tasks_for(study, args, ag, params), params


def train_agents(args, runner, study: str = "train", extra_changes: dict | None = None,
                 gid0: int = 0) -> tuple[dict, object]:
    """Run the training study; return ({gid: agent}, params)."""
    tasks, params = train_tasks(args, study, extra_changes, gid0)
    return merge_agents(runner.run(tasks, desc=study)), params


def analyse(agents: dict, params) -> dict:
    s = metrics.summarise(agents)
    top = metrics.top_agent(s)
    opt = metrics.optimal_mask(s, s["greedy"][top], s["frequent"][top])
    key = int(s["key_state"][top])
    b = key // 3 if key >= 0 else -1
    keys_opt = s["key_state"][opt]
    return {
        "n_agents": int(len(s["gid"])),
        "mean_reward": float(np.nanmean(s["reward"])),
        "median_reward": float(np.nanmedian(s["reward"])),
        "share_beat_always_save": float(100 * np.mean(s["reward"] > BEAT_LEVEL)),
        "share_optimal": float(100 * opt.mean()),
        "share_80pct_saves": float(100 * np.mean(s["correct"] >= 80.0)),
        "top_gid": int(s["gid"][top]), "top_reward": float(s["reward"][top]),
        "top_correct": float(s["correct"][top]), "top_since_change": int(s["since_change"][top]),
        "top_policy": s["greedy"][top].tolist(), "top_frequent": s["frequent"][top].tolist(),
        "key_state": key, "key_state_label": metrics.state_label(key, params),
        "key_state_bin_low": (params.state.bin_first_centre + (b - 0.5) * params.state.bin_width) if b > 0 else None,
        "key_state_in_paper_bin_share": float(100 * np.mean(keys_opt == 12)) if len(keys_opt) else float("nan"),
        "optimal_gids": s["gid"][opt].tolist(),
        **convergence(agents[int(s["gid"][top])], int(s["since_change"][top])),
        "_s": s,
    }


def convergence(agent: dict, since_change: int, last: float = 0.2) -> dict:
    """Fig 11 as numbers: the share of training after the last greedy-policy change, and how much
    the mean Q moved during the last 20 % of training, in % of its range over the whole training."""
    mq = np.asarray(agent["mean_q"], dtype=np.float64)
    n = len(mq)
    if n == 0:
        return {"top_stable_pct": None, "top_q_drift_pct": None}
    tail = mq[int(np.floor((1 - last) * n)):]
    span = float(mq.max() - mq.min())
    return {"top_stable_pct": 100.0 * since_change / n,
            "top_q_drift_pct": 100.0 * float(tail.max() - tail.min()) / span if span > 0 else 0.0}


def run(args, name: str = "train", extra_changes: dict | None = None, title: str | None = None) -> dict:
    runner = runner_of(args)
    agents, params = train_agents(args, runner, study=name, extra_changes=extra_changes)
    d = out_dir(args, name)
    a = analyse(agents, params)
    s = a.pop("_s")
    write_csv(d / "agents.csv", ["gid", "avg_reward", "pct_correct", "since_change", "key_state", "optimal"],
              [(int(g), float(r), float(c), int(sc), int(k), int(g in a["optimal_gids"]))
               for g, r, c, sc, k in zip(s["gid"], s["reward"], s["correct"], s["since_change"], s["key_state"])])
    write_json(d / "summary.json", {**a, "scale": vars_of(args), "runner": runner.stats})
    write_json(d / "top_policy.json", {"policy": a["top_policy"], "gid": a["top_gid"], "profile": args.params,
                                       "changes": args.changes})
    figures.fig9(s, d / "fig9.png")
    figures.fig10(np.array(a["top_policy"]), a["key_state"], params, d / "fig10.png")
    mq = np.array([agents[g]["mean_q"] for g in sorted(agents)])
    ch = np.array([agents[g]["policy_changes"] for g in sorted(agents)])
    figures.fig11(mq, ch, d / "fig11.png")
    (d / "REPORT.md").write_text(report(a, args) if title is None else report(a, args, title))
    a["runner"] = dict(runner.stats)
    return a


def vars_of(args) -> dict:
    """The scale and the profile of a study, for its summary."""
    return {"agents": args.agents, "episodes": args.episodes, "eval_episodes": args.eval_episodes, "seed": args.seed,
            "profile": args.params, "changes": args.changes}


def claim_rows(a: dict) -> list[tuple[str, str, object]]:
    """The training study's judged claims (published.CLAIMS)."""
    return [("share with the optimal policy [%]", "share_optimal", a["share_optimal"]),
            ("share with >= 80% correct saves [%]", "share_80pct_saves", a["share_80pct_saves"]),
            ("top agent's key intervention state", "key_state", a["key_state"]),
            ("top agent: training after its last policy change [%]", "top_stable_pct", a["top_stable_pct"]),
            ("top agent: mean-Q drift over the last 20% [% of range]", "top_q_drift_pct", a["top_q_drift_pct"])]


def report(a: dict, args, title: str = "Training study (Fig 9, 10, 11)") -> str:
    rows = claim_rows(a)
    return f"""# {title}

{scale_note(args)} Eq 21 K = {"N" if params_of(args).learning.alpha_k == "n_episodes" else "N/2"}.

{comparison_table(rows)}

| other measure | ours |
|---|---|
| mean / median average reward | {fmt(a["mean_reward"])} / {fmt(a["median_reward"])} |
| agents beating always-save (-500) [%] | {fmt(a["share_beat_always_save"])} |
| top agent (gid) | {a["top_gid"]}: reward {fmt(a["top_reward"])}, {fmt(a["top_correct"])}% correct, {a["top_since_change"]} episodes since its last change |
| top agent's key intervention state | {a["key_state"]} = {a["key_state_label"]} (paper: -0.65 < F <= -0.55, previous no-action = state 12) |
| optimal agents whose key state is the paper's (state 12) [%] | {fmt(a["key_state_in_paper_bin_share"])} |

Definitions: {metrics_doc()}

Figures: fig9.png (distributions), fig10.png (top agent's policy), fig11.png (mean Q and policy changes).
Data: agents.csv, summary.json, top_policy.json, tasks/*.json (raw per-agent results).
"""


def metrics_doc() -> str:
    return ("average reward = mean over the agent's greedy evaluation episodes; optimal policy = greedy action equal "
            "to the top agent's (best reward, then most episodes since its last policy change) in every state "
            "visited in more than 10% of the evaluation episodes of either agent; key intervention state = the "
            "state in which most evaluation saves were decided.")
