"""`snr`: agents trained and evaluated at 26 noise levels (section V.B, Fig 12, 13).

Levels: sigma = 0, then 25 levels in 2 dB steps of Eq 22's SNR from the SNR of 10x the
Bebop 1 noise (about -14 dB) upwards (sim.noise.snr_db / sigma_for_snr).
"""
from __future__ import annotations

import numpy as np

from harness.batch.agents import Agents
from harness.experiments import figures, metrics
from harness.experiments.report import out_dir
from harness.experiments.tasks import params_of, runner_of, tasks_for
from harness.experiments.published import BEAT_LEVEL, BEAT_LEVEL_VARIANT
from harness.experiments.report import comparison_table, fmt, write_csv, write_json
from harness.experiments.tasks import merge_agents
from sim.noise import filtered_std_ratio, sigma_for_snr, snr_db
from sim.task_snr import amplitude

GID_STRIDE = 10000
#: Fig 12's band where all agents do worse than always-save, and where Fig 13 has them all saving
WORSE_BAND_DB, SAVED_FROM_DB = (-9.0, -1.0), 12.0
#: an agent saves "in almost every episode": >= 90 % correct saves
ALMOST_EVERY = 90.0


def levels(params, n: int = 26, step_db: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(sigma, SNR dB) of the sweep: sigma 0 first, then n-1 levels step_db apart from 10x the profile noise.
    The SNR is Eq 22's with the task's A_signal (sim.task_snr: the ground's Eq 18 at 0.15 m, a ceiling's
    or wall's signal in the middle of its correct-save band)."""
    if params.task.obstacle == "ground":        # the paper's sweep (sim.noise, Eq 18), to the bit
        lo = float(snr_db(10.0 * params.filters.noise_sigma, params))
        db = lo + step_db * np.arange(n - 1)
        return np.concatenate([[0.0], sigma_for_snr(db, params)]), np.concatenate([[np.inf], db])
    a, ratio = amplitude(params), filtered_std_ratio(params.filters.noise_cutoff, params.episode.freq)
    s = 10.0 * params.filters.noise_sigma * ratio
    lo = float(10.0 * np.log10(a * a / (s * s)))
    db = lo + step_db * np.arange(n - 1)
    sig = abs(a) / 10.0 ** (db / 20.0) / ratio
    return np.concatenate([[0.0], sig]), np.concatenate([[np.inf], db])


def pick(n_all: int, k: int) -> np.ndarray:
    """k level indices spread over the sweep (always the noiseless one and the noisiest)."""
    if k >= n_all:
        return np.arange(n_all)
    return np.unique(np.round(np.linspace(0, n_all - 1, k)).astype(int))


def thresholds(db: np.ndarray, beat: np.ndarray, saves0: np.ndarray, correct: np.ndarray) -> dict:
    """SNR thresholds [dB] (finite levels only, sorted by SNR):
    all_save: the highest SNR below which >= 90% of agents save in < 5% of episodes at every level;
    some_beat: the lowest SNR from which >= 10% of agents beat always-save at every higher level;
    most_beat: the lowest SNR from which >= 90% beat it with >= 70% mean correct saves."""
    f = np.isfinite(db)
    order = np.argsort(db[f])
    d, b, s0, c = db[f][order], beat[f][order], saves0[f][order], correct[f][order]

    def lowest_from(cond):
        ok = np.flatnonzero([cond[i:].all() for i in range(len(cond))])
        return float(d[ok[0]]) if len(ok) else None

    def highest_upto(cond):
        ok = np.flatnonzero([cond[:i + 1].all() for i in range(len(cond))])
        return float(d[ok[-1]]) if len(ok) else None

    return {"snr_all_save": highest_upto(s0 >= 90.0), "snr_some_beat": lowest_from(b >= 10.0),
            "snr_most_beat": lowest_from((b >= 90.0) & (c >= 70.0))}


def band_claims(per_level: list[dict]) -> tuple[dict, dict]:
    """Fig 12's "all worse than always-save in [-9, -1] dB" (largest % of agents above -500 there)
    and Fig 13's "from 12 dB all save in almost every episode" (smallest % of agents with >= 90 %
    correct saves there): ({key: value}, {key: why not judged}) -- not judged when the sweep has
    no level in the band."""
    vals, why = {}, {}
    band = [p["beat_always_save"] for p in per_level if WORSE_BAND_DB[0] <= p["snr_db"] <= WORSE_BAND_DB[1]]
    high = [p["almost_all_saved"] for p in per_level if SAVED_FROM_DB <= p["snr_db"] < np.inf]
    if band:
        vals["snr_worse_band"] = float(max(band))
    else:
        why["snr_worse_band"] = "no level of this sweep lies in [-9, -1] dB"
    if high:
        vals["snr_saved_from_12"] = float(min(high))
    else:
        why["snr_saved_from_12"] = "no finite level of this sweep is >= 12 dB"
    return vals, why


def snr_tasks(args, name: str = "snr", extra_changes: dict | None = None) -> list:
    """The noise study's tasks: args.agents agents at each selected level."""
    params = params_of(args, extra_changes)
    sig, _ = levels(params)
    # the level as paper mode's sigma and as the full chain's scale of its sensors' noise
    ag = Agents.concat([Agents.table1(li * GID_STRIDE + np.arange(args.agents), args.episodes, args.eval_episodes,
                                      params, sigma=sig[li], noise_scale=sig[li] / params.filters.noise_sigma)
                        for li in pick(len(sig), args.levels)])
    return tasks_for(name, args, ag, params)


def run(args, name: str = "snr", extra_changes: dict | None = None, title: str | None = None) -> dict:
    runner = runner_of(args)
    params = params_of(args, extra_changes)
    sig, db = levels(params)
    sel = pick(len(sig), args.levels)
    res = merge_agents(runner.run(snr_tasks(args, name, extra_changes), desc=name))
    rows, per_level = [], []
    for li in sel:
        sub = {g: a for g, a in res.items() if g // GID_STRIDE == li}
        s = metrics.summarise(sub)
        lv = {"level": int(li), "sigma": float(sig[li]), "snr_db": float(db[li]),
              "mean_reward": float(np.mean(s["reward"])), "mean_correct": float(np.mean(s["correct"])),
              "beat_always_save": float(100 * np.mean(s["reward"] > BEAT_LEVEL)),
              "beat_always_save_450": float(100 * np.mean(s["reward"] > BEAT_LEVEL_VARIANT)),
              "no_saves": float(100 * np.mean(s["correct"] < 5.0)),
              "almost_all_saved": float(100 * np.mean(s["correct"] >= ALMOST_EVERY)),
              "rewards": s["reward"].tolist(), "correct": s["correct"].tolist()}
        per_level.append(lv)
        rows.append((lv["level"], lv["sigma"], lv["snr_db"], lv["mean_reward"], lv["mean_correct"],
                     lv["beat_always_save"], lv["beat_always_save_450"], lv["no_saves"], lv["almost_all_saved"]))
    dbs = np.array([p["snr_db"] for p in per_level])
    arr = {k: np.array([p[k] for p in per_level]) for k in ("beat_always_save", "beat_always_save_450",
                                                            "no_saves", "mean_correct")}
    th = thresholds(dbs, arr["beat_always_save"], arr["no_saves"], arr["mean_correct"])
    th_450 = thresholds(dbs, arr["beat_always_save_450"], arr["no_saves"], arr["mean_correct"])
    bands, not_judged = band_claims(per_level)
    d = out_dir(args, name)
    write_csv(d / "levels.csv", ["level", "sigma", "snr_db", "mean_reward", "mean_correct_pct",
                                 "pct_above_minus_500", "pct_above_minus_450", "pct_agents_under_5pct_saves",
                                 "pct_agents_90pct_saves"], rows)
    write_json(d / "summary.json", {"levels": per_level, "thresholds": th, "thresholds_450": th_450,
                                    "bands": bands, "not_judged": not_judged, "runner": runner.stats})
    figures.fig_snr(dbs, [np.array(p["rewards"]) for p in per_level], "average evaluation reward",
                    "Fig 12: reward vs SNR", d / "fig12.png")
    figures.fig_snr(dbs, [np.array(p["correct"]) for p in per_level], "% correct saves",
                    "Fig 13: correct saves vs SNR", d / "fig13.png", refs=False)
    out = {"levels": per_level, "thresholds": th, "thresholds_450": th_450, "bands": bands,
           "not_judged": not_judged}
    (d / "REPORT.md").write_text(report(out, args, title or "Noise study (Fig 12, 13)"))
    return out


def claim_rows(out: dict) -> list[tuple[str, str, float | None]]:
    """The noise study's judged claims (published.CLAIMS), the -450 variant beside the paper's -500."""
    th, t4, b = out["thresholds"], out["thresholds_450"], out["bands"]
    rows = [("SNR below which almost all agents always save [dB]", "snr_all_save", th["snr_all_save"]),
            ("SNR from which some agents beat always-save (> -500) [dB]", "snr_some_beat", th["snr_some_beat"]),
            ("  variant, beating = > -450: some beat from [dB]", "snr_some_beat", t4["snr_some_beat"]),
            ("SNR from which almost all beat it (> -500), >= 70% saves [dB]", "snr_most_beat", th["snr_most_beat"]),
            ("  variant, beating = > -450: almost all beat from [dB]", "snr_most_beat", t4["snr_most_beat"])]
    if "snr_worse_band" in b:
        rows.append(("largest % of agents above -500 in [-9, -1] dB", "snr_worse_band", b["snr_worse_band"]))
    if "snr_saved_from_12" in b:
        rows.append(("smallest % of agents with >= 90% correct saves from 12 dB", "snr_saved_from_12",
                     b["snr_saved_from_12"]))
    return rows


def report(out: dict, args, title: str = "Noise study (Fig 12, 13)") -> str:
    per_level = out["levels"]
    lines = ["| SNR [dB] | sigma | mean reward | mean % correct | % agents > -500 (beat always-save) | "
             "% > -450 (variant) | % agents < 5% saves | % agents >= 90% saves |", "|---|---|---|---|---|---|---|---|"]
    for p in sorted(per_level, key=lambda p: p["snr_db"]):
        lines.append(f"| {fmt(p['snr_db'])} | {fmt(p['sigma'], 3)} | {fmt(p['mean_reward'])} | "
                     f"{fmt(p['mean_correct'])} | {fmt(p['beat_always_save'])} | {fmt(p['beat_always_save_450'])} | "
                     f"{fmt(p['no_saves'])} | {fmt(p['almost_all_saved'])} |")
    nj = "".join(f"\nNot judged here: `{k}`: {v}." for k, v in out["not_judged"].items())
    return f"""# {title}

{args.changes or ""} {args.agents} agents x {args.episodes} training episodes per level, {args.eval_episodes} evaluation
episodes each; {len(per_level)} of the 26 levels (sigma 0, then 2 dB steps from 10x the Bebop noise).
Thresholds: all_save = highest SNR up to which >= 90% of the agents save in < 5% of their evaluation
episodes; some_beat = lowest SNR from which >= 10% of the agents beat always-save at every higher
level, beating meaning an average reward above -500 (the paper's always-save line; the variant
with -450, one save at the last moment better, is shown beside it, never instead); most_beat =
lowest SNR from which >= 90% beat it and the mean correct-save rate is >= 70%. A threshold met at
no level is a MISS.

{comparison_table(claim_rows(out))}
{nj}

{chr(10).join(lines)}

Figures: fig12.png, fig13.png. Data: levels.csv, summary.json, tasks/*.json.
"""
