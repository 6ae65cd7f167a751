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
from harness.experiments.published import ALWAYS_SAVE_START
from harness.experiments.report import comparison_table, fmt, write_csv, write_json
from harness.experiments.tasks import merge_agents
from sim.noise import sigma_for_snr, snr_db

GID_STRIDE = 10000
#: "beats always-save": an average reward above -500 + 50 (50 = a save at the last moment), a
#: margin visible on Fig 12's scale; agents that save at the start but for a rare lucky episode
#: (reward -499) are still always-savers
BEAT_MARGIN = 50.0


def levels(params, n: int = 26, step_db: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(sigma, SNR dB) of the sweep: sigma 0 first, then n-1 levels step_db apart from 10x the profile noise."""
    lo = float(snr_db(10.0 * params.filters.noise_sigma, params))
    db = lo + step_db * np.arange(n - 1)
    sig = np.concatenate([[0.0], sigma_for_snr(db, params)])
    return sig, np.concatenate([[np.inf], db])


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


def run(args, name: str = "snr", extra_changes: dict | None = None, title: str | None = None) -> dict:
    runner = runner_of(args)
    params = params_of(args, extra_changes)
    sig, db = levels(params)
    sel = pick(len(sig), args.levels)
    parts = []
    for li in sel:
        parts.append(Agents.table1(li * GID_STRIDE + np.arange(args.agents), args.episodes, args.eval_episodes,
                                   params, sigma=sig[li]))
    ag = Agents.concat(parts)
    res = merge_agents(runner.run(tasks_for(name, args, ag, params), desc=name))
    rows, per_level = [], []
    for li in sel:
        sub = {g: a for g, a in res.items() if g // GID_STRIDE == li}
        s = metrics.summarise(sub)
        lv = {"level": int(li), "sigma": float(sig[li]), "snr_db": float(db[li]),
              "mean_reward": float(np.mean(s["reward"])), "mean_correct": float(np.mean(s["correct"])),
              "beat_always_save": float(100 * np.mean(s["reward"] > ALWAYS_SAVE_START + BEAT_MARGIN)),
              "above_always_save": float(100 * np.mean(s["reward"] > ALWAYS_SAVE_START)),
              "no_saves": float(100 * np.mean(s["correct"] < 5.0)),
              "rewards": s["reward"].tolist(), "correct": s["correct"].tolist()}
        per_level.append(lv)
        rows.append((lv["level"], lv["sigma"], lv["snr_db"], lv["mean_reward"], lv["mean_correct"],
                     lv["beat_always_save"], lv["above_always_save"], lv["no_saves"]))
    dbs = np.array([p["snr_db"] for p in per_level])
    th = thresholds(dbs, np.array([p["beat_always_save"] for p in per_level]),
                    np.array([p["no_saves"] for p in per_level]), np.array([p["mean_correct"] for p in per_level]))
    d = out_dir(args, name)
    write_csv(d / "levels.csv", ["level", "sigma", "snr_db", "mean_reward", "mean_correct_pct",
                                 "pct_beat_always_save", "pct_above_minus_500", "pct_agents_under_5pct_saves"], rows)
    write_json(d / "summary.json", {"levels": per_level, "thresholds": th, "runner": runner.stats})
    figures.fig_snr(dbs, [np.array(p["rewards"]) for p in per_level], "average evaluation reward",
                    "Fig 12: reward vs SNR", d / "fig12.png")
    figures.fig_snr(dbs, [np.array(p["correct"]) for p in per_level], "% correct saves",
                    "Fig 13: correct saves vs SNR", d / "fig13.png", refs=False)
    (d / "REPORT.md").write_text(report(per_level, th, args, title or "Noise study (Fig 12, 13)"))
    return {"levels": per_level, "thresholds": th}


def report(per_level: list[dict], th: dict, args, title: str = "Noise study (Fig 12, 13)") -> str:
    rows = [("SNR below which almost all agents always save [dB]", "snr_all_save", th["snr_all_save"]),
            ("SNR from which some agents beat always-save [dB]", "snr_some_beat", th["snr_some_beat"]),
            ("SNR from which almost all beat it, >= 70% saves [dB]", "snr_most_beat", th["snr_most_beat"])]
    lines = ["| SNR [dB] | sigma | mean reward | mean % correct | % beat always-save (> -450) | % > -500 | "
             "% agents < 5% saves |", "|---|---|---|---|---|---|---|"]
    for p in sorted(per_level, key=lambda p: p["snr_db"]):
        lines.append(f"| {fmt(p['snr_db'])} | {fmt(p['sigma'], 3)} | {fmt(p['mean_reward'])} | "
                     f"{fmt(p['mean_correct'])} | {fmt(p['beat_always_save'])} | {fmt(p.get('above_always_save'))} | "
                     f"{fmt(p['no_saves'])} |")
    return f"""# {title}

{args.changes or ""} {args.agents} agents x {args.episodes} training episodes per level, {args.eval_episodes} evaluation
episodes each; {len(per_level)} of the 26 levels (sigma 0, then 2 dB steps from 10x the Bebop noise).
Thresholds: all_save = highest SNR up to which >= 90% of the agents save in < 5% of their evaluation
episodes; some_beat = lowest SNR from which >= 10% of the agents beat always-save at every higher
level, beating meaning an average reward above -450 (-500 plus the 50 of a save at the last moment:
a margin visible on Fig 12; the column "> -500" counts every agent above -500); most_beat = lowest
SNR from which >= 90% beat it and the mean correct-save rate is >= 70%.

{comparison_table(rows)}

{chr(10).join(lines)}

Figures: fig12.png, fig13.png. Data: levels.csv, summary.json, tasks/*.json.
"""
