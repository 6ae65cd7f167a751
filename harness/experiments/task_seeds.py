"""`task --seeds`: one task's study beside the ground's over several seeds (issue 21; docs/task_study.md).

    python -m harness experiments task --task ceiling|wall --seeds 1 2 3

Every seed's studies (harness.experiments.task_study) run on one pool; each seed's parts and its own
report go into <out>/tasks/<name>/seed<s>/, while the task cache stays in <out>/tasks/<name>/ for all
seeds (a task's key holds its seed), so a seed run alone before (`--seed s`) is read, not recomputed.
<out>/tasks/<task>/task_<task>.json holds each seed's compact numbers and their mean and spread;
REPORT.md is generated from it alone (``report``), with the figures of harness.experiments.task_seed_figures.
"""
from __future__ import annotations

import sys
from pathlib import Path

from harness.experiments import task_seed_figures, task_study
from harness.experiments.paper import seeds_of
from harness.experiments.report import fmt, over_seeds, write_json
from harness.experiments.task_study import (LAW_NOTE, cache_note, check_task, command_of, jobs, none_line, one_seed,
                                            scale_of, signal_lines, signal_rows, study, study_args, write)
from harness.experiments.tasks import runner_of

#: the training study's numbers given over the seeds
HEAD_KEYS = ("share_80pct_saves", "mean_reward", "median_reward", "share_beat_always_save", "share_optimal",
             "top_reward", "top_correct")
SIDES = ("task", "ground")


def run(args) -> dict:
    """`experiments task`: one seed's study (task_study.run), or the study over several --seeds."""
    check_task(args)
    seeds = seeds_of(args)
    if len(seeds) == 1:
        args.seed = seeds[0]
        return task_study.run(args)
    return run_seeds(args, seeds)


def run_seeds(args, seeds: list[int]) -> dict:
    names = (args.task, "ground")
    per = {s: {t: study_args(args, t, s) for t in names} for s in seeds}
    runner = runner_of(args)
    runner.run_jobs([j for s in seeds for a in per[s].values() for j in jobs(a)],
                    desc=f"task {args.task}, seeds {' '.join(map(str, seeds))}")
    print(cache_note(args.task, runner), file=sys.stderr)
    parts = {}
    for s in seeds:
        got = {t: study(a) for t, a in per[s].items()}
        parts[s] = one_seed(per[s][args.task], got)
        write(parts[s], got, Path(per[s][args.task].parts_out))     # the seed's own report
    data = combine(args, seeds, parts)
    d = Path(args.out) / "tasks" / args.task
    write_json(d / f"task_{args.task}.json", data)
    task_seed_figures.draw(data, d)
    (d / "REPORT.md").write_text(report(data))
    return data


def combine(args, seeds: list[int], parts: dict) -> dict:
    """The JSON of the report over seeds: each seed's compact numbers (``parts[s]``, one_seed) without the
    signal, the signal once (it holds no random draw; checked equal in every seed), and over_seeds of the
    headlines, of each noise level and of each training length."""
    first = parts[seeds[0]]
    signal = {k: first[k]["signal"] for k in SIDES}
    for s in seeds:
        for k in SIDES:
            if parts[s][k]["signal"] != signal[k]:
                raise RuntimeError(f"task study: the {k}'s signal differs between seeds {seeds[0]} and {s}; it "
                                   f"must not depend on the seed (sim.task_snr)")
    per_seed = {str(s): {k: {f: v for f, v in parts[s][k].items() if f != "signal"} for k in SIDES} for s in seeds}
    over = {k: side_over(k, [per_seed[str(s)][k] for s in seeds]) for k in SIDES}
    scale = {f: v for f, v in scale_of(args).items() if f != "seed"} | {"seeds": list(seeds)}
    return {"scale": scale, "command": command_of(args, seeds), "seeds": list(seeds), "signal": signal,
            "per_seed": per_seed, "over_seeds": over}


def side_over(side: str, runs: list[dict]) -> dict:
    """over_seeds of one side's (task's or ground's) numbers, from its seeds' compact numbers."""
    studies = ("train", "train_climb") if side == "ground" else ("train",)
    out = {st: {k: over_seeds([r[st][k] for r in runs]) for k in HEAD_KEYS} for st in studies}
    levels = zip(*[r["snr"]["levels"] for r in runs])
    out["snr"] = [{"level": lv[0]["level"], "sigma": lv[0]["sigma"], "snr_db": lv[0]["snr_db"]}
                  | {k: over_seeds([x[k] for x in lv]) for k in ("mean_reward", "mean_correct", "share_80pct_saves")}
                  for lv in levels]
    out["snr_most_beat"] = over_seeds([r["snr"]["thresholds"]["snr_most_beat"] for r in runs])
    out["episodes"] = {n: {k: over_seeds([r["episodes"]["per_n"][n][k] for r in runs])
                           for k in ("share_optimal", "median_reward", "mean_correct")}
                       for n in runs[0]["episodes"]["per_n"]}
    return out


# ------------------------------------------------------------------ the report, from the JSON alone

def spread(st: dict, unit: str = "", nd: int = 1) -> str:
    """mean (min..max) of an over_seeds entry; seeds where a threshold was met at no level are counted."""
    if st["mean"] is None:
        return f"no level (in any of the {st['n']} seeds)"
    out = f"{fmt(st['mean'], nd)}{unit} ({fmt(st['min'], nd)}..{fmt(st['max'], nd)}{unit})"
    return out + (f"; no level in {st['missing']} of {st['n']} seeds" if st["missing"] else "")


def _vals(st: dict, nd: int = 1) -> str:
    return ", ".join("none" if v is None else fmt(v, nd) for v in st["values"])


def _count(a: list, b: list, cmp) -> int:
    return sum(bool(cmp(x, y)) for x, y in zip(a, b))


def _compare(name: str, a: dict, b: dict, other: str) -> str:
    """In how many seeds the task's value is above, equal to, below the other's."""
    n, va, vb = a["n"], a["values"], b["values"]
    up, eq = _count(va, vb, lambda x, y: x > y), _count(va, vb, lambda x, y: x == y)
    parts = [f"above {other}'s in {up}", f"equal in {eq}" if eq else "", f"below in {n - up - eq}"]
    return f"the {name}'s is " + ", ".join(p for p in parts if p) + f" of {n} seeds"


def verdict(data: dict) -> list[str]:
    seeds, o, sig = data["seeds"], data["over_seeds"], data["signal"]
    t0, g0 = (data["per_seed"][str(seeds[0])][k] for k in SIDES)
    name = t0["task"]
    tr, gt, gc = o["task"]["train"], o["ground"]["train"], o["ground"]["train_climb"]
    s80, r = "share_80pct_saves", "mean_reward"
    out = [f"- Over seeds {', '.join(map(str, seeds))}, {spread(tr[s80])} % of the {name} agents save correctly in at "
           f"least 80 % of their evaluation episodes (mean (min..max) over the seeds; per seed {_vals(tr[s80])}), "
           f"against {spread(gt[s80])} % on the ground ({_vals(gt[s80])}): "
           f"{_compare(name, tr[s80], gt[s80], 'the ground')}.",
           f"- Mean average reward {spread(tr[r])} ({name}) against {spread(gt[r])} (ground): "
           f"{_compare(name, tr[r], gt[r], 'the ground')}."]
    if t0["save_form"] != g0["save_form"]:
        out.append(f"- With the {name}'s save (`save_form = {t0['save_form']}`) the ground's agents reach "
                   f"{spread(gc[s80])} % ({_vals(gc[s80])}; mean reward {spread(gc[r])}), the like-for-like "
                   f"comparison for the obstacle alone: {_compare(name, tr[s80], gc[s80], 'the climb-save ground')}.")
    t, g = t0 | {"signal": sig["task"]}, g0 | {"signal": sig["ground"]}
    out += signal_lines(t, g)
    out.append("- The signal's numbers and the detection distances do not depend on the seed: they come from the "
               "noiseless law and the profile's noise sigma, with no random draw (one value for all seeds).")
    if tr[s80]["max"] == 0:
        out.append(none_line(t, g, 0, tr[r]["mean"], f" in any of the {tr[s80]['n']} seeds").replace(
            "(mean reward", "(mean reward over the seeds"))
    th = o["task"]["snr_most_beat"], o["ground"]["snr_most_beat"]
    out.append(f"- Noise sweep: >= 90 % of the agents beat always-save (with >= 70 % correct saves) from "
               f"{spread(th[0], ' dB')} ({name}; per seed {_vals(th[0])}) and {spread(th[1], ' dB')} (ground; "
               f"{_vals(th[1])}), each in its own signal's Eq 22 SNR.")
    out.append(f"- The law: {LAW_NOTE[name]}.")
    return out


def report(data: dict) -> str:
    seeds, o, sc, sig = data["seeds"], data["over_seeds"], data["scale"], data["signal"]
    t0, g0 = (data["per_seed"][str(seeds[0])][k] for k in SIDES)
    name, form = t0["task"], t0["save_form"]
    s80, r = "share_80pct_saves", "mean_reward"
    head = [f"| seed | {name}: % agents >= 80 % | ground | ground, {form} save | {name}: mean reward | ground | "
            f"ground, {form} save |", "|---|---|---|---|---|---|---|"]
    cols = [o["task"]["train"], o["ground"]["train"], o["ground"]["train_climb"]]
    for i, s in enumerate(seeds):
        head.append(f"| {s} | " + " | ".join(fmt(c[k]["values"][i]) for k in (s80, r) for c in cols) + " |")
    head.append("| mean | " + " | ".join(fmt(c[k]["mean"]) for k in (s80, r) for c in cols) + " |")
    head.append("| spread (min..max) | " + " | ".join(f"{fmt(c[k]['min'])}..{fmt(c[k]['max'])}"
                                                       for k in (s80, r) for c in cols) + " |")
    labels = {"share_80pct_saves": "agents with >= 80 % correct saves [%]", "mean_reward": "mean average reward",
              "median_reward": "median average reward", "share_beat_always_save": "agents beating always-save "
              "(> -500) [%]", "share_optimal": "agents with the top agent's policy [%]",
              "top_reward": "top agent's reward", "top_correct": "top agent's % correct saves"}
    train = [f"| measure, mean (min..max) over the seeds | {name} | ground | ground, {form} save |",
             "|---|---|---|---|"]
    train += [f"| {labels[k]} | " + " | ".join(spread(c[k]) for c in cols) + " |" for k in HEAD_KEYS]
    keys = [", ".join(f"{s}: {data['per_seed'][str(s)][side][st]['key_state']}" for s in seeds)
            for side, st in (("task", "train"), ("ground", "train"), ("ground", "train_climb"))]
    train.append(f"| top agent's key intervention state, per seed | {keys[0]} | {keys[1]} | {keys[2]} |")
    t, g = t0 | {"signal": sig["task"]}, g0 | {"signal": sig["ground"]}
    sigt = "\n".join([f"| quantity | {name} | ground |", "|---|---|---|"] +
                     [f"| {a} | {b} | {c} |" for a, b, c in signal_rows(t, g)])
    lv = [f"| level | {name} SNR [dB] | {name} mean reward | {name} % agents >= 80 % | ground SNR [dB] | ground mean "
          "reward | ground % agents >= 80 % |", "|---|---|---|---|---|---|---|"]
    for a, b in zip(o["task"]["snr"], o["ground"]["snr"]):
        lv.append(f"| {a['level']} | {fmt(a['snr_db'])} | {spread(a[r])} | {spread(a[s80])} | {fmt(b['snr_db'])} | "
                  f"{spread(b[r])} | {spread(b[s80])} |")
    ep = [f"| training episodes | {name} % optimal | {name} median reward | ground % optimal | ground median reward |",
          "|---|---|---|---|---|"]
    for n, a in o["task"]["episodes"].items():
        b = o["ground"]["episodes"][n]
        ep.append(f"| {n} | {spread(a['share_optimal'])} | {spread(a['median_reward'])} | "
                  f"{spread(b['share_optimal'])} | {spread(b['median_reward'])} |")
    fig = f"task_{name}"
    mode = "full chain" if sc.get("chain", "paper") == "full" else "paper mode"
    return f"""# The {name} task against the ground over seeds {', '.join(map(str, seeds))} ({mode})

`{data['command']}`: per seed {sc['agents']} agents x {sc['episodes']} training episodes, {sc['eval_episodes']}
greedy evaluation episodes each, profile {sc['profile']} with `--task {name}` and, beside it, the same study
with `--task ground`. Numbers over the seeds are given as mean (min..max). Each seed's full report (its
noise sweep and training-length tables, histograms and top policy) is seed<s>/REPORT.md in the run's
folder (results/tasks/{name}/seed<s>/). Definitions as in docs/task_study.md.

## Verdict

{chr(10).join(verdict(data))}

## Headline per seed

{chr(10).join(head)}

The ground, {form} save column is the ground's training study with the {name}'s save form (a control).

![headline over seeds]({fig}_seeds.png)

## Training and evaluation over the seeds

{chr(10).join(train)}

## Signal, SNR and detection distance (the same in every seed)

Filtered state noise sigma_f = {fmt(sig['task']['sigma_f'], 3)} N/kg, state bin {sig['task']['bin_width']} N/kg.

{sigt}

## Noise sweep over the seeds

Each task's levels: sigma 0, then 2 dB steps of its own Eq 22 SNR from 10x the profile noise; mean (min..max)
over the seeds.

{chr(10).join(lv)}

![noise sweep]({fig}_noise.png)

## Training length over the seeds

"Optimal" relative to the top agent of the same task, seed and reference length.

{chr(10).join(ep)}

![training length]({fig}_episodes.png)

Data: task_{name}.json (every number above, and each seed's).
"""
