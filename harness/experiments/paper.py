"""`paper`: every experiment of section V.B, then results/paper/REPORT.md side by side with the paper."""
from __future__ import annotations

import copy
import time
from pathlib import Path

from harness.experiments import evaluate, grid, snr, train, training_length
from harness.experiments.published import TABLE1
from harness.experiments.report import comparison_table, fmt, write_json
from harness.experiments.tasks import runner_of
from harness.experiments.variants import VARIANTS


def run(args) -> dict:
    only = set(args.only) if args.only else {"train", "evaluate", "snr", "episodes", "grid", "variants"}
    out: dict = {}
    times: dict = {}

    def timed(name, fn):
        t = time.perf_counter()
        r = fn()
        times[name] = time.perf_counter() - t
        return r

    if "train" in only or "evaluate" in only:
        out["train"] = timed("train", lambda: train.run(args))
    if "evaluate" in only:
        a = copy.copy(args)
        a.policy = str(Path(args.out) / "train" / "top_policy.json")
        out["evaluate"] = timed("evaluate", lambda: evaluate.run(a))
    if "snr" in only:
        out["snr"] = timed("snr", lambda: snr.run(args))
    if "episodes" in only:
        out["episodes"] = timed("episodes", lambda: training_length.run(args))
    if "grid" in only:
        a = copy.copy(args)
        a.agents = args.grid_agents
        out["grid"] = timed("grid", lambda: grid.run(a))
    if "variants" in only:
        out["variants"], out["snr_variants"] = {}, {}
        for v in args.variants:
            a, ch = _variant_args(args, v)
            r = out["variants"][v] = timed(f"variant {v}", lambda: train.run(
                a, name=f"variants/{v}", extra_changes=ch, title=f"Variant {v}"))
            # its top policy over blocks x per_block greedy episodes in the variant's own simulator
            r["evaluate"] = timed(f"evaluate {v}", lambda: evaluate.evaluate_policy(
                a, runner_of(a), r["top_policy"], args.blocks, args.per_block, study=f"variants/{v}_evaluate",
                extra_changes=ch))
        for v in args.snr_variants:
            a, ch = _variant_args(args, v, agents=args.snr_variant_agents)
            out["snr_variants"][v] = timed(f"snr variant {v}", lambda: snr.run(
                a, name=f"variants/{v}_snr", extra_changes=ch, title=f"Noise study, variant {v}"))
    d = Path(args.out) / "paper"
    d.mkdir(parents=True, exist_ok=True)
    write_json(d / "summary.json", {k: v for k, v in out.items()}, )
    (d / "REPORT.md").write_text(report(out, args, times))
    return out


def _variant_args(args, v: str, agents: int | None = None):
    """The arguments and profile changes of modelling variant v (variants.VARIANTS)."""
    ch, _ = VARIANTS[v]
    a = copy.copy(args)
    if agents is not None:
        a.agents = agents
    return a, ch


def report(out: dict, args, times: dict) -> str:
    rows = []
    tr = out.get("train")
    if tr:
        rows += [("share with the optimal policy [%]", "share_optimal", tr["share_optimal"]),
                 ("share with >= 80% correct saves [%]", "share_80pct_saves", tr["share_80pct_saves"])]
    ev = out.get("evaluate")
    if ev:
        n_ev = f"{args.blocks * args.per_block:,}"
        rows += [(f"top policy: average reward ({n_ev} episodes)", "optimal_reward", ev["reward"]),
                 ("top policy: sigma across blocks", "optimal_reward_sigma", ev["reward_sigma"]),
                 ("top policy: correct saves [%]", "optimal_correct", ev["correct"]),
                 ("top policy: sigma of correct saves [%]", "optimal_correct_sigma", ev["correct_sigma"])]
    sn = out.get("snr")
    if sn:
        th = sn["thresholds"]
        rows += [("SNR: all agents always save below [dB]", "snr_all_save", th["snr_all_save"]),
                 ("SNR: some agents beat always-save from [dB]", "snr_some_beat", th["snr_some_beat"]),
                 ("SNR: almost all beat it, >= 70% saves, from [dB]", "snr_most_beat", th["snr_most_beat"])]
    ep = out.get("episodes")
    if ep:
        for n, k in training_length.PAPER_KEYS.items():
            if n in ep["per_n"]:
                rows.append((f"% optimal after {n} episodes", k, ep["per_n"][n]["share_optimal"]))
    parts = [f"""# The simulation study of van Dam & van Kampen (AIAA SciTech 2020), reproduced

Batch mode: the generated C core (paper mode) against sim.plant, the Q(lambda) critic of
harness.critic; profile {args.params} {args.changes or ""}, seed {args.seed}; {args.agents} agents x
{args.episodes} training episodes x {args.eval_episodes} evaluation episodes (train, snr, episodes per N),
{args.grid_agents} agents per grid set. Per-experiment details: ../train, ../evaluate, ../snr,
../episodes, ../grid, ../variants (each has its own REPORT.md and figures).

{comparison_table(rows)}
"""]
    if tr:
        parts.append(f"Top agent's key intervention state: {tr['key_state']} = {tr['key_state_label']} "
                     "(paper: -0.65 < F <= -0.55 after no-action, our state 12).\n")
    gr = out.get("grid")
    if gr:
        parts.append("## Table 1 from the grid\n\n| | lambda | eps_step | alpha0 | eps_episode0 | score |\n|---|---|---|---|---|---|")
        for ph in ("initial", "continued"):
            t = TABLE1[ph]
            parts.append(f"| paper, {ph} | {t['lambda_']} | {t['eps_step']} | {t['alpha0']} | {t['eps_episode0']} | "
                         f"rank {gr['table1_rank'][ph].get('rank')} of {gr['table1_rank'][ph]['of']} |")
            b = gr[ph][0]
            parts.append(f"| ours, {ph} | {b['lambda_']} | {b['eps_step']} | {b['alpha0']} | {b['eps_episode0']} | "
                         f"{fmt(b['mean_reward'])} |")
        parts.append("")
    va = out.get("variants")
    if va:
        n_ev = args.blocks * args.per_block
        parts.append("## Modelling variants (same scale as train)\n\n| variant | what | % optimal | % >= 80% saves | "
                     f"mean reward | top agent reward / % correct | key state | top policy over {n_ev:,} episodes: "
                     "reward / % correct (paper -86.5 / 96.4) |\n|---|---|---|---|---|---|---|---|")

        def ev_cell(e):
            return f"{fmt(e['reward'])} / {fmt(e['correct'])}" if e else "n/a"
        if tr:
            parts.append(f"| default | paper's text | {fmt(tr['share_optimal'])} | {fmt(tr['share_80pct_saves'])} | "
                         f"{fmt(tr['mean_reward'])} | {fmt(tr['top_reward'])} / {fmt(tr['top_correct'])} | "
                         f"{tr['key_state']} | {ev_cell(ev)} |")
        for v, r in va.items():
            parts.append(f"| {v} | {VARIANTS[v][1]} | {fmt(r['share_optimal'])} | {fmt(r['share_80pct_saves'])} | "
                         f"{fmt(r['mean_reward'])} | {fmt(r['top_reward'])} / {fmt(r['top_correct'])} | "
                         f"{r['key_state']} | {ev_cell(r.get('evaluate'))} |")
        parts.append("")
    sv = out.get("snr_variants")
    if sv:
        parts.append(f"## Noise study of the variants ({args.snr_variant_agents} agents per level)\n\n"
                     "| variant | all always save below [dB] | some beat always-save from [dB] | "
                     "almost all beat it, >= 70% saves, from [dB] |\n|---|---|---|---|")
        if sn:
            th = sn["thresholds"]
            parts.append(f"| default | {fmt(th['snr_all_save'])} | {fmt(th['snr_some_beat'])} | "
                         f"{fmt(th['snr_most_beat'])} |")
        for v, r in sv.items():
            th = r["thresholds"]
            parts.append(f"| {v} | {fmt(th['snr_all_save'])} | {fmt(th['snr_some_beat'])} | "
                         f"{fmt(th['snr_most_beat'])} |")
        parts.append("| paper | -9 | -1..2 | 6 |\n")
    parts.append("Wall time per part [s]: " + ", ".join(f"{k} {v:.0f}" for k, v in times.items()) + ".\n")
    return "\n".join(parts)
