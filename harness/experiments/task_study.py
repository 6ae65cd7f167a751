"""`task`: one task's study against the ground's (issue 21; docs/task_study.md), in paper mode or
(``--chain full``) in the full chain (the true vehicle in the task's world, the core's own estimate).

    python -m harness experiments task --task ceiling|wall [--seed N | --seeds S1 S2 ...] [--agents 100 --episodes 500]
        [--chain full]

For the task and for the ground (``--task ground``, the paper's task), at the same seed and
scale: the training study (train: agents x episodes, greedy evaluation episodes each), the noise
sweep (snr: 26 levels from 10x the profile noise in 2 dB steps of Eq 22, with the task's A_signal,
sim.task_snr) and the training-length sweep (episodes). Each into <out>/tasks/<name>/<part>/ with
its own cache, so the ground's study is computed once for both tasks. Every task of both studies
runs first on one pool (Runner.run_jobs); the parts then read them from the cache.

Written: <out>/tasks/<task>/task_<task>.json (the compact numbers the report is made of),
REPORT.md (generated from that JSON alone, ``report``) and the figures task_<task>_*.png.
``python -m harness experiments snapshot task_<task>`` copies them into docs/. With several
``--seeds`` (harness.experiments.task_seeds) each seed's parts and report go into
<out>/tasks/<name>/seed<s>/, the task cache stays in <out>/tasks/<name>/ (so a seed run alone before is
read, not recomputed), and the REPORT.md of <out>/tasks/<task>/ gives the headlines over the seeds.
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

from codegen.schema import UsageError
from harness.experiments import snr, task_figures, train, training_length
from harness.experiments.report import fmt, write_json
from harness.experiments.tasks import Job, params_of, runner_of
from sim.task_bins import fit_bins, rounded, within_paper_rounding
from sim.task_snr import leaves_far_bin, summary as signal_summary

TASKS = ("ceiling", "wall")
#: what the report says of each task's law (docs/obstacles.md)
LAW_NOTE = {
    "ground": "Eq 18 (the profile's fit)",
    "ceiling": ("Eq 2 per rotor with a single rotor's bench fit (Sanchez-Cuevas et al. 2017) and an assumed "
                "quadcopter gain (ceiling.quad_gain); the paper gives the form, not the values"),
    "wall": ("an assumed law: the paper's onset (0.35 m) with assumed magnitudes (wall.force_away at wall.d_ref), "
             "McKinnon's numbers not in hand; the wall's results show what the assumption gives, not a measurement"),
}


def study_args(args, task: str, seed: int | None = None):
    """The arguments of one task's study: --task, and its folder <out>/tasks/<task>. With ``seed`` (a
    study over seeds): that seed, and its parts' files in <out>/tasks/<task>/seed<s>/ (``parts_out``,
    report.out_dir); the task cache stays in <out>/tasks/<task>/ for every seed."""
    a = copy.copy(args)
    a.task = task
    a.out = str(Path(args.out) / "tasks" / task)
    a.seeds = None
    if seed is not None:
        a.seed = seed
        a.parts_out = str(Path(a.out) / f"seed{seed}")
    return a


def parts_dir(a) -> Path:
    """Where a study's parts write their files (report.out_dir)."""
    return Path(getattr(a, "parts_out", None) or a.out)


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
        "expl": [params.episode.z_expl_min, params.episode.z_expl_max], "bins": bins_of(params),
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
                     "agents_csv": parts_dir(a) / "train" / "agents.csv"}


def bins_of(params) -> dict:
    """The study's [state] bins, the rule's for its signal (sim.task_bins) and which of them it used:
    "rule" (the task overlay's fitted bins), "paper" (the ground's, the rule's to within their rounding)
    or "ground" (the ground's bins on another task's signal)."""
    st = params.state
    used = {"bin_first_centre": st.bin_first_centre, "bin_width": st.bin_width, "n_bins": st.n_bins}
    fit = rounded(fit_bins(params))
    kind = ("rule" if used == fit else "paper" if params.task.obstacle == "ground" and within_paper_rounding(used, fit)
            else "ground")
    return {"used": used, "rule": fit, "kind": kind}


def scale_of(args) -> dict:
    return {"agents": args.agents, "episodes": args.episodes, "eval_episodes": args.eval_episodes,
            "seed": args.seed, "levels": args.levels, "ns": [int(n) for n in args.ns], "profile": args.params,
            "changes": args.changes, "chain": getattr(args, "chain", "paper")}


def check_task(args) -> None:
    if args.task not in TASKS:
        raise UsageError(f"experiments task: give --task {' or --task '.join(TASKS)} (the ground is the "
                         f"study it is compared with; its own study is `make paper`)")


def run(args) -> dict:
    """One seed's study (--seed); several --seeds: harness.experiments.task_seeds.run."""
    check_task(args)
    names = (args.task, "ground")
    per = {t: study_args(args, t) for t in names}
    runner = runner_of(args)
    runner.run_jobs([j for a in per.values() for j in jobs(a)], desc=f"task {args.task}")
    print(cache_note(args.task, runner), file=sys.stderr)
    got = {t: study(a) for t, a in per.items()}
    data = one_seed(per[args.task], got)
    write(data, got, Path(per[args.task].out))
    return data


def cache_note(task: str, runner) -> str:
    st = runner.stats
    return f"task {task}: {st['tasks_run']} tasks run, {st['tasks_cached']} read from the cache"


def one_seed(a, got: dict) -> dict:
    """One seed's compact numbers (the JSON of its report) from its studies' parts."""
    data = {"scale": scale_of(a), "command": command_of(a), "task": got[a.task][0], "ground": got["ground"][0]}
    gb = data["ground"]["bins"]["used"]      # where the task's mean state leaves the far bin with the ground's bins
    data["task"]["bins"]["ground_bins_leave_m"] = leaves_far_bin(
        got[a.task][1]["params"].replace(**{f"state__{k}": v for k, v in gb.items()}))
    return data


def write(data: dict, got: dict, d: Path) -> None:
    """One seed's task_<task>.json, figures and REPORT.md into d."""
    name = data["task"]["task"]
    write_json(d / f"task_{name}.json", data)
    task_figures.draw(name, got[name][1], got["ground"][1], d)
    (d / "REPORT.md").write_text(report(data))


def command_of(args, seeds: list[int] | None = None) -> str:
    """The command of one seed's study, or (seeds) of the study over those seeds."""
    extra = f" --agents {args.agents} --episodes {args.episodes} --eval-episodes {args.eval_episodes}"
    if args.levels != 26:
        extra += f" --levels {args.levels}"
    if [int(n) for n in args.ns] != [25, 50, 100, 500, 1000]:
        extra += " --ns " + " ".join(str(n) for n in args.ns)
    if getattr(args, "chain", "paper") == "full":
        extra += " --chain full" + (f" --truth {args.truth}" if args.truth else "")
    which = f"--seed {args.seed}" if seeds is None else "--seeds " + " ".join(map(str, seeds))
    return f"python -m harness experiments task --task {args.task} {which}{extra}"


# ------------------------------------------------------------------ the report, from the JSON alone

def _m(v, nd: int = 3) -> str:
    return "never (not even at the crash distance)" if v is None else f"{v:.{nd}f} m"


def _db(v) -> str:
    return fmt(v) + " dB"


def verdict(t: dict, g: dict) -> list[str]:
    """The report's conclusions, from the numbers (no hand-written result)."""
    name, tr, gt = t["task"], t["train"], g["train"]
    out = [f"- {fmt(tr['share_80pct_saves'])} % of the {name} agents save correctly in at least 80 % of their "
           f"evaluation episodes, against {fmt(gt['share_80pct_saves'])} % on the ground; mean average reward "
           f"{fmt(tr['mean_reward'])} against {fmt(gt['mean_reward'])}."]
    out += signal_lines(t, g)
    z0 = [next((lv for lv in x["snr"]["levels"] if lv["sigma"] == 0), None) for x in (t, g)]
    if tr["share_80pct_saves"] < 10:
        out.append(none_line(t, g, tr["share_80pct_saves"], tr["mean_reward"],
                             quiet=z0[0]["share_80pct_saves"] if z0[0] else None))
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


def _bins(b: dict) -> str:
    return f"{b['n_bins']} bins from {b['bin_first_centre']} N/kg, {b['bin_width']} N/kg wide"


def _bins_said(t: dict) -> str:
    """Which state bins the task's study used, and why (docs/task_bins.md)."""
    b = t.get("bins")
    if b is None:
        return "The bins are the profile's [state]."
    name, used, rule = t["task"], b["used"], b["rule"]
    if b["kind"] == "rule":
        return (f"The {name}'s state bins are fitted to its signal ({_bins(used)}: the first bin centred on the mean "
                f"state at the crash distance, {used['n_bins']} equal steps up to the far state; docs/task_bins.md). "
                f"With the ground's bins its mean state would leave the far bin at "
                f"{_m(b.get('ground_bins_leave_m'), 4)}.")
    if b["kind"] == "paper":
        return (f"The ground's state bins are the paper's ({_bins(used)}); the rule of docs/task_bins.md gives "
                f"{_bins(rule)} on Eq 18, the same to within the paper's rounding.")
    return (f"The {name}'s state bins are the ground's ({_bins(used)}), not fitted to the {name}'s signal; the rule of "
            f"docs/task_bins.md would give {_bins(rule)}.")


def signal_lines(t: dict, g: dict) -> list[str]:
    """The verdict's lines on the signal, the state and its bins (no random draw: the same in every seed)."""
    name, sig, gsig = t["task"], t["signal"], g["signal"]
    crash = sig["at"]["z_term"]
    d0 = sig["detect_0db_m"]
    band = f"[{t['z_term']}, {t['z_ge']}] m"
    where = ("never, not even at the crash distance" if d0 is None else
             f"from {d0:.3f} m, " + ("beyond the reward edge z_ge" if d0 > t["z_ge"] else "inside the correct-save band "
                                     + band))
    return [f"- The {name}'s signal reaches the filtered state noise (0 dB) {where}; the ground's from "
            f"{_m(gsig['detect_0db_m'])}. At the crash distance {t['z_term']} m it is "
            f"{fmt(crash['amplitude'], 3)} N/kg ({_db(crash['snr_db'])}); the ground's at its "
            f"{g['z_term']} m {fmt(g['signal']['at']['z_term']['amplitude'], 3)} N/kg "
            f"({_db(g['signal']['at']['z_term']['snr_db'])}).",
            f"- The state: far away the mean state is {fmt(sig['far_state'], 3)} N/kg, in the last bin "
            f"(F >= {fmt(sig['far_bin_edge'], 3)} N/kg); the mean state leaves it at {_leave(sig, t['z_term'])} "
            f"(ground: {_leave(gsig, g['z_term'])}). Before that the state does not change as the {name} nears.",
            f"- {_bins_said(t)} The filtered noise's std is {sig['sigma_f'] / sig['bin_width']:.1f} of its bins "
            f"(ground: {gsig['sigma_f'] / gsig['bin_width']:.1f})."]


def none_line(t: dict, g: dict, share: float, mean_reward: float, where: str = "", quiet: float | None = None) -> str:
    """Why (almost) no agent of the task reaches 80 % correct saves: the state tells too late, or it
    tells in time and the noise hides it (from the signal's numbers; quiet: the share at sigma 0)."""
    name, sig, gsig = t["task"], t["signal"], g["signal"]
    who = f"No {name} agent learns" if share == 0 else f"Only {fmt(share)} % of the {name} agents learn"
    head = (f"- {who} to save correctly in 80 % of its episodes{where} (mean reward {fmt(mean_reward)}; "
            f"always-save's is -500)")
    leave = sig["leaves_far_bin_m"]
    if leave is None or leave - t["z_term"] < 0.25 * (t["z_ge"] - t["z_term"]):   # the state tells too late
        why = ("never leaves it before the crash" if leave is None else
               f"leaves it only {1000 * (leave - t['z_term']):.1f} mm before the crash distance")
        a_crash, gap = abs(sig["at"]["z_term"]["amplitude"]), sig["far_state"] - sig["far_bin_edge"]
        cmp = ("is smaller than" if a_crash < gap else f"exceeds by only {fmt(a_crash - gap, 3)} N/kg")
        return (f"{head}: the mean state {why}. The signal's change at the crash distance ({fmt(a_crash, 3)} "
                f"N/kg) {cmp} the far state's distance to the bin edge ({fmt(gap, 3)} N/kg), so in the "
                f"correct-save band the state differs from far away only by the noise, and a policy of the "
                f"state cannot time a save.")
    quiet_s = "" if quiet is None else f", and without noise {fmt(quiet)} % of the agents reach 80 % correct saves"
    return (f"{head}. The state tells in time: its mean leaves the far bin "
            f"{1000 * (leave - t['z_term']):.0f} mm before the crash distance{quiet_s}. The noise hides it: the "
            f"filtered noise's std ({fmt(sig['sigma_f'], 3)} N/kg) is {sig['sigma_f'] / sig['bin_width']:.1f} of the "
            f"{name}'s bins, and the signal reaches it only from {_m(sig['detect_0db_m'])} "
            f"({_db(sig['at']['reference']['snr_db'])} at the reference distance, the ground "
            f"{_db(gsig['at']['reference']['snr_db'])}).")


def _leave(sig: dict, z_term: float) -> str:
    """Where the mean state leaves the far bin, and how long before the crash that is at the approach speed."""
    d = sig["leaves_far_bin_m"]
    if d is None:
        return "never before the crash distance"
    return f"{d:.4f} m ({1000 * (d - z_term) / sig['approach_speed']:.0f} ms before the crash at {sig['approach_speed']} m/s)"


def _expl(t: dict, g: dict) -> str:
    """The exploring starts of the two studies."""
    if "expl" not in t:
        return ""
    a, b = t["expl"], g["expl"]
    return (f"Exploring start U({a[0]}, {a[1]}) m ({t['task']}: outside its crash distance {t['z_term']} m), "
            f"U({b[0]}, {b[1]}) m (ground).")


def _sn(v) -> str:
    return "no level" if v is None else f"{v:.1f} dB"


def signal_rows(t: dict, g: dict) -> list[tuple[str, str, str]]:
    """The rows of the signal's table (seed-independent: the noiseless law and the profile's noise)."""
    ts, gs = t["signal"], g["signal"]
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
                 (f"mean state leaves the far bin (F >= {fmt(ts['far_bin_edge'], 3)} / {fmt(gs['far_bin_edge'], 3)} N/kg) at",
                  _leave(ts, t["z_term"]), _leave(gs, g["z_term"]))]
    return sig_rows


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
    sig_rows = signal_rows(t, g)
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

Filtered state noise sigma_f = {fmt(ts['sigma_f'], 3)} N/kg, state bin {ts['bin_width']} N/kg ({name}) and
{gs['bin_width']} N/kg (ground). {_bins_said(g)} {_expl(t, g)}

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
