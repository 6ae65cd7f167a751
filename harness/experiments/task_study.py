"""`task`: one task's study against the ground's (issue 21; docs/task_study.md), in paper mode or
(``--chain full``) in the full chain (the true vehicle in the task's world, the core's own estimate).

    python -m harness experiments task --task ceiling|wall [--seed N] [--agents 100 --episodes 500] [--chain full]

For the task and for the ground (``--task ground``, the paper's task), at the same seed and
scale: the training study (train: agents x episodes, greedy evaluation episodes each), the noise
sweep (snr: 26 levels from 10x the profile noise in 2 dB steps of Eq 22, with the task's A_signal,
sim.task_snr) and the training-length sweep (episodes). Each into <out>/tasks/<name>/<part>/ with
its own cache, so the ground's study is computed once for both tasks. Every task of both studies
runs first on one pool (Runner.run_jobs); the parts then read them from the cache.

Written: <out>/tasks/<task>/task_<task>.json (the compact numbers the report is made of),
REPORT.md (generated from that JSON alone, ``report``) and the figures task_<task>_*.png.
``python -m harness experiments snapshot task_<task>`` copies them into docs/.
"""
from __future__ import annotations

import copy
from pathlib import Path

from codegen.schema import UsageError
from harness.experiments import snr, task_figures, train, training_length
from harness.experiments.report import fmt, write_json
from harness.experiments.tasks import Job, params_of, runner_of
from sim.task_snr import summary as signal_summary

TASKS = ("ceiling", "wall")
#: what the report says of each task's law (docs/obstacles.md)
LAW_NOTE = {
    "ground": "Eq 18 (the profile's fit)",
    "ceiling": ("Eq 2 per rotor with a single rotor's bench fit (Sanchez-Cuevas et al. 2017) and an assumed "
                "quadcopter gain (ceiling.quad_gain); the paper gives the form, not the values"),
    "wall": ("an assumed law: the paper's onset (0.35 m) with assumed magnitudes (wall.force_away at wall.d_ref), "
             "McKinnon's numbers not in hand; the wall's results show what the assumption gives, not a measurement"),
}


def study_args(args, task: str):
    """The arguments of one task's study: --task, and its folder <out>/tasks/<task>."""
    a = copy.copy(args)
    a.task = task
    a.out = str(Path(args.out) / "tasks" / task)
    return a


#: the ground's control: its training study with the tasks' save (away at the save climb speed), so the
#: save form's share of a difference is seen apart from the obstacle's
CLIMB = {"episode__save_form": "climb"}


def jobs(a) -> list[Job]:
    """Every task of one study (train, snr, episodes; the ground's climb-save control) for Runner.run_jobs."""
    out = [Job(train.train_tasks(a)[0], Path(a.out)), Job(snr.snr_tasks(a), Path(a.out)),
           Job(training_length.episodes_tasks(a), Path(a.out))]
    if a.task == "ground":
        out.append(Job(train.train_tasks(a, "train_climb", CLIMB)[0], Path(a.out)))
    return out


TRAIN_KEYS = ("n_agents", "share_80pct_saves", "mean_reward", "median_reward", "share_beat_always_save",
              "share_optimal", "top_reward", "top_correct", "key_state", "key_state_label")


def study(a) -> tuple[dict, dict]:
    """One study's parts from the cache: (compact numbers, the parts' full results for the figures)."""
    params = params_of(a)
    tr = train.run(a)
    sn = snr.run(a)
    ep = training_length.run(a)
    compact = {
        "task": a.task, "signal": signal_summary(params), "save_form": params.episode.save_form,
        "z_term": params.episode.z_term, "z_ge": params.episode.z_ge,
        "train": {k: tr[k] for k in TRAIN_KEYS},
        "snr": {"thresholds": sn["thresholds"],
                "levels": [{k: lv[k] for k in ("level", "sigma", "snr_db", "mean_reward", "mean_correct",
                                               "beat_always_save", "almost_all_saved", "no_saves")}
                           | {"share_80pct_saves": 100.0 * sum(c >= 80.0 for c in lv["correct"]) / len(lv["correct"])}
                           for lv in sn["levels"]]},
        "episodes": {"reference": ep["reference"],
                     "per_n": {str(n): {k: v[k] for k in ("share_optimal", "median_reward", "mean_reward",
                                                          "mean_correct")} for n, v in ep["per_n"].items()}},
    }
    if a.task == "ground":
        tc = train.run(a, "train_climb", CLIMB, "Training study: the ground with the climb save (task control)")
        compact["train_climb"] = {k: tc[k] for k in TRAIN_KEYS}
    return compact, {"train": tr, "snr": sn, "episodes": ep, "params": params,
                     "agents_csv": Path(a.out) / "train" / "agents.csv"}


def scale_of(args) -> dict:
    return {"agents": args.agents, "episodes": args.episodes, "eval_episodes": args.eval_episodes,
            "seed": args.seed, "levels": args.levels, "ns": [int(n) for n in args.ns], "profile": args.params,
            "changes": args.changes, "chain": getattr(args, "chain", "paper")}


def run(args) -> dict:
    if args.task not in TASKS:
        raise UsageError(f"experiments task: give --task {' or --task '.join(TASKS)} (the ground is the "
                         f"study it is compared with; its own study is `make paper`)")
    names = (args.task, "ground")
    per = {t: study_args(args, t) for t in names}
    runner_of(args).run_jobs([j for a in per.values() for j in jobs(a)], desc=f"task {args.task}")
    got = {t: study(a) for t, a in per.items()}
    data = {"scale": scale_of(args), "command": command_of(args), "task": got[args.task][0],
            "ground": got["ground"][0]}
    d = Path(per[args.task].out)
    write_json(d / f"task_{args.task}.json", data)
    task_figures.draw(args.task, got[args.task][1], got["ground"][1], d)
    (d / "REPORT.md").write_text(report(data))
    return data


def command_of(args) -> str:
    extra = f" --agents {args.agents} --episodes {args.episodes} --eval-episodes {args.eval_episodes}"
    if args.levels != 26:
        extra += f" --levels {args.levels}"
    if [int(n) for n in args.ns] != [25, 50, 100, 500, 1000]:
        extra += " --ns " + " ".join(str(n) for n in args.ns)
    if getattr(args, "chain", "paper") == "full":
        extra += " --chain full" + (f" --truth {args.truth}" if args.truth else "")
    return f"python -m harness experiments task --task {args.task} --seed {args.seed}{extra}"


# ------------------------------------------------------------------ the report, from the JSON alone

def _m(v, nd: int = 3) -> str:
    return "never (not even at the crash distance)" if v is None else f"{v:.{nd}f} m"


def _db(v) -> str:
    return fmt(v) + " dB"


def verdict(t: dict, g: dict) -> list[str]:
    """The report's conclusions, from the numbers (no hand-written result)."""
    name, tr, gt = t["task"], t["train"], g["train"]
    sig, gsig = t["signal"], g["signal"]
    out = [f"- {fmt(tr['share_80pct_saves'])} % of the {name} agents save correctly in at least 80 % of their "
           f"evaluation episodes, against {fmt(gt['share_80pct_saves'])} % on the ground; mean average reward "
           f"{fmt(tr['mean_reward'])} against {fmt(gt['mean_reward'])}."]
    crash = sig["at"]["z_term"]
    d0 = sig["detect_0db_m"]
    band = f"[{t['z_term']}, {t['z_ge']}] m"
    where = ("never, not even at the crash distance" if d0 is None else
             f"from {d0:.3f} m, " + ("beyond the reward edge z_ge" if d0 > t["z_ge"] else "inside the correct-save band "
                                     + band))
    out.append(f"- The {name}'s signal reaches the filtered state noise (0 dB) {where}; the ground's from "
               f"{_m(gsig['detect_0db_m'])}. At the crash distance {t['z_term']} m it is "
               f"{fmt(crash['amplitude'], 3)} N/kg ({_db(crash['snr_db'])}); the ground's at its "
               f"{g['z_term']} m {fmt(g['signal']['at']['z_term']['amplitude'], 3)} N/kg "
               f"({_db(g['signal']['at']['z_term']['snr_db'])}).")
    out.append(f"- The state: far away the mean state is {fmt(sig['far_state'], 3)} N/kg, in the last bin "
               f"(F >= {fmt(sig['far_bin_edge'], 2)} N/kg); the mean state leaves it at {_leave(sig, t['z_term'])} "
               f"(ground: {_leave(gsig, g['z_term'])}). Before that the state does not change as the {name} nears.")
    if tr["share_80pct_saves"] == 0:
        why = ("never leaves it before the crash" if sig["leaves_far_bin_m"] is None else
               f"leaves it only {1000 * (sig['leaves_far_bin_m'] - t['z_term']):.1f} mm before the crash distance")
        a_crash, gap = abs(sig["at"]["z_term"]["amplitude"]), sig["far_state"] - sig["far_bin_edge"]
        cmp = ("is smaller than" if a_crash < gap else f"exceeds by only {fmt(a_crash - gap, 3)} N/kg")
        out.append(f"- No {name} agent learns to save correctly in 80 % of its episodes (mean reward "
                   f"{fmt(tr['mean_reward'])}; always-save's is -500): the mean state {why}. The signal's change at "
                   f"the crash distance ({fmt(a_crash, 3)} N/kg) {cmp} the far state's distance to the bin edge "
                   f"({fmt(gap, 3)} N/kg), so in the correct-save band the state differs from far away only by "
                   f"the noise, and a policy of the state cannot time a save. The bins are the ground's (the "
                   f"profile's [state]); bins fitted to the {name}'s signal are not part of this study.")
    z0 = [next((lv for lv in x["snr"]["levels"] if lv["sigma"] == 0), None) for x in (t, g)]
    if all(z0):
        out.append(f"- Without noise (sigma = 0), {fmt(z0[0]['share_80pct_saves'])} % of the {name} agents reach "
                   f"80 % correct saves (mean {fmt(z0[0]['mean_correct'])} % correct), the ground's "
                   f"{fmt(z0[1]['share_80pct_saves'])} % ({fmt(z0[1]['mean_correct'])} %).")
    th, gth = t["snr"]["thresholds"], g["snr"]["thresholds"]
    out.append(f"- Noise sweep: >= 90 % of the agents beat always-save (with >= 70 % correct saves) from "
               f"{_sn(th['snr_most_beat'])} ({name}) and {_sn(gth['snr_most_beat'])} (ground), each in its own "
               f"signal's Eq 22 SNR.")
    if t["save_form"] != g["save_form"]:
        out.append(f"- The {name} saves by moving away at the save climb speed (`save_form = {t['save_form']}`); the "
                   f"ground by the paper's `{g['save_form']}` save. With the {name}'s save the ground's agents reach "
                   f"{fmt(g['train_climb']['share_80pct_saves'])} % (mean reward "
                   f"{fmt(g['train_climb']['mean_reward'])}): the like-for-like comparison for the obstacle alone.")
    out.append(f"- The law: {LAW_NOTE[name]}.")
    return out


def _leave(sig: dict, z_term: float) -> str:
    """Where the mean state leaves the far bin, and how long before the crash that is at the approach speed."""
    d = sig["leaves_far_bin_m"]
    if d is None:
        return "never before the crash distance"
    return f"{d:.4f} m ({1000 * (d - z_term) / sig['approach_speed']:.0f} ms before the crash at {sig['approach_speed']} m/s)"


def _sn(v) -> str:
    return "no level" if v is None else f"{v:.1f} dB"


def report(data: dict) -> str:
    t, g, sc = data["task"], data["ground"], data["scale"]
    name, tr, gt = t["task"], t["train"], g["train"]
    ts, gs = t["signal"], g["signal"]
    rows = [("agents with >= 80 % correct saves [%]", fmt(tr["share_80pct_saves"]), fmt(gt["share_80pct_saves"])),
            ("mean / median average reward", f"{fmt(tr['mean_reward'])} / {fmt(tr['median_reward'])}",
             f"{fmt(gt['mean_reward'])} / {fmt(gt['median_reward'])}"),
            ("agents beating always-save (> -500) [%]", fmt(tr["share_beat_always_save"]),
             fmt(gt["share_beat_always_save"])),
            ("agents with the top agent's policy [%]", fmt(tr["share_optimal"]), fmt(gt["share_optimal"])),
            ("top agent: reward, % correct saves", f"{fmt(tr['top_reward'])}, {fmt(tr['top_correct'])}",
             f"{fmt(gt['top_reward'])}, {fmt(gt['top_correct'])}"),
            ("top agent's key intervention state", f"{tr['key_state']}: {tr['key_state_label']}",
             f"{gt['key_state']}: {gt['key_state_label']}"),
            ("save", t["save_form"], g["save_form"])]
    sig_rows = [("signal", ts["signal"], gs["signal"]),
                ("crash distance z_term / reward edge z_ge", f"{t['z_term']} / {t['z_ge']} m",
                 f"{g['z_term']} / {g['z_ge']} m")]
    for k, what in (("reference", "reference distance"), ("z_term", "crash distance"), ("z_ge", "reward edge")):
        a, b = ts["at"][k], gs["at"][k]
        sig_rows.append((f"A at the {what} [N/kg] (SNR)", f"{fmt(a['amplitude'], 3)} at {a['distance_m']:.3f} m "
                         f"({_db(a['snr_db'])})", f"{fmt(b['amplitude'], 3)} at {b['distance_m']:.3f} m "
                         f"({_db(b['snr_db'])})"))
    sig_rows += [("detected from (0 dB: A reaches sigma_f)", _m(ts["detect_0db_m"]), _m(gs["detect_0db_m"])),
                 ("detected from (one state bin)", _m(ts["detect_bin_m"]), _m(gs["detect_bin_m"])),
                 ("mean state far away (signal's far value + noise mean) [N/kg]", fmt(ts["far_state"], 3),
                  fmt(gs["far_state"], 3)),
                 (f"mean state leaves the far bin (F >= {fmt(ts['far_bin_edge'], 2)} N/kg) at",
                  _leave(ts, t["z_term"]), _leave(gs, g["z_term"]))]
    lv = ["| level | {0} SNR [dB] | {0} mean reward | {0} mean % correct | {0} % agents >= 80 % | ground SNR [dB] | "
          "ground mean reward | ground mean % correct | ground % agents >= 80 % |".format(name),
          "|---|---|---|---|---|---|---|---|---|"]
    for a, b in zip(t["snr"]["levels"], g["snr"]["levels"]):
        lv.append(f"| {a['level']} | {fmt(a['snr_db'])} | {fmt(a['mean_reward'])} | {fmt(a['mean_correct'])} | "
                  f"{fmt(a['share_80pct_saves'])} | {fmt(b['snr_db'])} | {fmt(b['mean_reward'])} | "
                  f"{fmt(b['mean_correct'])} | {fmt(b['share_80pct_saves'])} |")
    ep = [f"| training episodes | {name} % optimal | {name} median reward | {name} mean % correct | ground % optimal "
          "| ground median reward | ground mean % correct |", "|---|---|---|---|---|---|---|"]
    for n, a in t["episodes"]["per_n"].items():
        b = g["episodes"]["per_n"][n]
        ep.append(f"| {n} | {fmt(a['share_optimal'])} | {fmt(a['median_reward'])} | {fmt(a['mean_correct'])} | "
                  f"{fmt(b['share_optimal'])} | {fmt(b['median_reward'])} | {fmt(b['mean_correct'])} |")

    def table(head, rs, third=None):
        if third is None:
            return "\n".join([f"| {head} | {name} | ground |", "|---|---|---|"] +
                             [f"| {a} | {b} | {c} |" for a, b, c in rs])
        return "\n".join([f"| {head} | {name} | ground | ground, {t['save_form']} save |", "|---|---|---|---|"] +
                         [f"| {a} | {b} | {c} | {d} |" for (a, b, c), d in zip(rs, third)])
    gc = g["train_climb"]
    climb = [fmt(gc["share_80pct_saves"]), f"{fmt(gc['mean_reward'])} / {fmt(gc['median_reward'])}",
             fmt(gc["share_beat_always_save"]), fmt(gc["share_optimal"]),
             f"{fmt(gc['top_reward'])}, {fmt(gc['top_correct'])}", f"{gc['key_state']}: {gc['key_state_label']}",
             t["save_form"]]
    fig = f"task_{name}"
    full = sc.get("chain", "paper") == "full"
    mode = "full chain" if full else "paper mode"
    chain_note = ("\n\nThe full chain (docs/fullchain.md): the true vehicle flies in the task's world and the core "
                  "estimates its state signal itself. The signal numbers (the verdict's and the signal section's) are the paper-mode "
                  "law's and noise's, and the noise sweep's levels scale the chain's sensor noise by the paper-mode "
                  "level's factor.") if full else ""
    return f"""# The {name} task against the ground ({mode})

`{data['command']}`: {sc['agents']} agents x {sc['episodes']} training episodes, {sc['eval_episodes']} greedy
evaluation episodes each, seed {sc['seed']}, profile {sc['profile']} with `--task {name}` and, beside it, the
same study with `--task ground`. Definitions as the ground study's (harness/experiments/metrics.py); the
reference distance, the SNR and the detection distance in docs/task_study.md.{chain_note}

## Verdict

{chr(10).join(verdict(t, g))}

## Training and evaluation

{table("measure", rows, climb)}

The third column is the ground's training study with the {name}'s save form (train_climb, a control).

![evaluation]({fig}_hist.png)

![policy]({fig}_policy.png)

## Signal, SNR and detection distance

Filtered state noise sigma_f = {fmt(ts['sigma_f'], 3)} N/kg, state bin {ts['bin_width']} N/kg.

{table("quantity", sig_rows)}

## Noise sweep

Each task's 26 levels: sigma 0, then 2 dB steps of its own Eq 22 SNR from 10x the profile noise.

{chr(10).join(lv)}

![noise sweep]({fig}_noise.png)

## Training length

"Optimal" relative to the same task's {t["episodes"]["reference"]} (ground: its {g["episodes"]["reference"]}).

{chr(10).join(ep)}

![training length]({fig}_episodes.png)

Data: task_{name}.json (every number above).
"""
