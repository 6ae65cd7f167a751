"""`episodes`: how many training episodes are needed (section V.B, Fig 14)."""
from __future__ import annotations

import numpy as np

from harness.batch.agents import Agents
from harness.experiments import figures, metrics
from harness.experiments.report import out_dir
from harness.experiments.tasks import params_of, runner_of, tasks_for
from harness.experiments.report import comparison_table, fmt, write_csv, write_json
from harness.experiments.tasks import merge_agents

GID_STRIDE = 10000
PAPER_KEYS = {50: "optimal_after_50", 100: "optimal_after_100", 500: "optimal_after_500"}


def episodes_tasks(args) -> list:
    """The tasks of Fig 14's study: args.agents agents per training length of args.ns."""
    params = params_of(args)
    ag = Agents.concat([Agents.table1((i + 1) * GID_STRIDE + np.arange(args.agents), int(n), args.eval_episodes,
                                      params) for i, n in enumerate(args.ns)])
    return tasks_for("episodes", args, ag, params)


def run(args) -> dict:
    runner = runner_of(args)
    ns = [int(x) for x in args.ns]
    res = merge_agents(runner.run(episodes_tasks(args), desc="episodes"))
    groups = {n: metrics.summarise({g: a for g, a in res.items() if g // GID_STRIDE == i + 1})
              for i, n in enumerate(ns)}
    ref_n = 500 if 500 in groups else max(ns)
    ref = groups[ref_n]
    t = metrics.top_agent(ref)
    out = {"reference": f"top agent of the N={ref_n} group (gid {int(ref['gid'][t])})", "per_n": {}}
    rows = []
    for n, s in groups.items():
        opt = metrics.optimal_mask(s, ref["greedy"][t], ref["frequent"][t])
        out["per_n"][n] = {"share_optimal": float(100 * opt.mean()), "median_reward": float(np.median(s["reward"])),
                           "mean_reward": float(np.mean(s["reward"])), "mean_correct": float(np.mean(s["correct"])),
                           "rewards": s["reward"].tolist()}
        rows.append((n, out["per_n"][n]["share_optimal"], out["per_n"][n]["median_reward"],
                     out["per_n"][n]["mean_reward"], out["per_n"][n]["mean_correct"]))
    d = out_dir(args, "episodes")
    write_csv(d / "episodes.csv", ["n_train", "pct_optimal", "median_reward", "mean_reward", "mean_correct_pct"], rows)
    write_json(d / "summary.json", {**out, "runner": runner.stats})
    figures.fig14(ns, [np.array(out["per_n"][n]["rewards"]) for n in ns], d / "fig14.png")
    (d / "REPORT.md").write_text(report(out, args))
    return out


def claim_rows(out: dict) -> list[tuple[str, str, object]]:
    """Fig 14's judged claims (published.CLAIMS): the shares, and "100 episodes perform like 500"."""
    per = out["per_n"]
    rows = [(f"% optimal after {n} episodes", k, per[n]["share_optimal"]) for n, k in PAPER_KEYS.items() if n in per]
    if 100 in per and 500 in per:
        rows += [("% optimal after 500 minus after 100 [points]", "like_100_500",
                  per[500]["share_optimal"] - per[100]["share_optimal"]),
                 ("median reward after 500 minus after 100", "median_gap_100_500",
                  per[500]["median_reward"] - per[100]["median_reward"])]
    return rows


def report(out: dict, args) -> str:
    rows = claim_rows(out)
    tab = ["| training episodes | % optimal | median reward | mean reward | mean % correct |", "|---|---|---|---|---|"]
    for n, v in out["per_n"].items():
        tab.append(f"| {n} | {fmt(v['share_optimal'])} | {fmt(v['median_reward'])} | {fmt(v['mean_reward'])} | "
                   f"{fmt(v['mean_correct'])} |")
    return f"""# Number of training episodes (Fig 14)

{args.agents} agents per N, {args.eval_episodes} evaluation episodes each; "optimal" relative to the
{out["reference"]}. Paper: 100 training episodes perform like 500 or more.

{comparison_table(rows)}

{chr(10).join(tab)}

Figure: fig14.png. Data: episodes.csv, summary.json, tasks/*.json.
"""
