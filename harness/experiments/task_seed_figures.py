"""The figures of a task's study over seeds (harness.experiments.task_seeds), from its JSON alone, PNG:
task_<name>_seeds.png (the headline per seed: share with >= 80 % correct saves and mean reward, the
task, the ground and the ground with the task's save), _noise.png (Fig 12/13's means over the seeds,
min..max shaded) and _episodes.png (Fig 14: % optimal and median reward per training length)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.experiments.figures import _refs, _save, plt
from harness.experiments.task_figures import noise_axes

COLOURS = ("C3", "C0", "C2")


def _sides(data: dict) -> list[tuple[str, dict]]:
    name = data["per_seed"][str(data["seeds"][0])]["task"]["task"]
    form = data["per_seed"][str(data["seeds"][0])]["task"]["save_form"]
    o = data["over_seeds"]
    return [(name, o["task"]["train"]), ("ground", o["ground"]["train"]),
            (f"ground, {form} save", o["ground"]["train_climb"])]


def headline(data: dict, path: Path) -> Path:
    seeds = data["seeds"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    x = np.arange(len(seeds) + 1)
    w = 0.26
    for a, key, lab in ((ax[0], "share_80pct_saves", "% agents with >= 80 % correct saves"),
                        (ax[1], "mean_reward", "mean average reward")):
        for i, ((side, st), col) in enumerate(zip(_sides(data), COLOURS)):
            v = st[key]
            a.bar(x[:-1] + (i - 1) * w, v["values"], w, color=col, alpha=0.8, label=side)
            a.bar(x[-1] + (i - 1) * w, v["mean"], w, color=col, alpha=0.4,
                  yerr=[[v["mean"] - v["min"]], [v["max"] - v["mean"]]], capsize=3)
        a.set_xticks(x, [f"seed {s}" for s in seeds] + ["mean\n(min..max)"])
        a.set_ylabel(lab)
    _refs(ax[1])
    ax[0].legend(loc="best", fontsize=8)
    ax[0].set_title("correct saves per seed")
    ax[1].set_title("reward per seed")
    return _save(fig, path)


def noise(data: dict, path: Path) -> Path:
    name = _sides(data)[0][0]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    for side, lab, col in (("task", name, "C3"), ("ground", "ground", "C0")):
        lv = sorted((p for p in data["over_seeds"][side]["snr"] if np.isfinite(p["snr_db"])), key=lambda p: p["snr_db"])
        db = np.array([p["snr_db"] for p in lv])
        for a, key in ((ax[0], "mean_reward"), (ax[1], "mean_correct")):
            a.plot(db, [p[key]["mean"] for p in lv], "o-", ms=3, color=col, label=f"{lab}, mean")
            a.fill_between(db, [p[key]["min"] for p in lv], [p[key]["max"] for p in lv], color=col, alpha=0.2)
    noise_axes(ax, f" over {len(data['seeds'])} seeds")
    return _save(fig, path)


def episodes(data: dict, path: Path) -> Path:
    name = _sides(data)[0][0]
    o = data["over_seeds"]
    ns = list(o["task"]["episodes"])
    pos = np.arange(len(ns))
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    for side, lab, col, off in (("task", name, "C3", -0.08), ("ground", "ground", "C0", 0.08)):
        for a, key in ((ax[0], "share_optimal"), (ax[1], "median_reward")):
            st = [o[side]["episodes"][n][key] for n in ns]
            m = np.array([s["mean"] for s in st])
            err = [m - [s["min"] for s in st], [s["max"] for s in st] - m]
            a.errorbar(pos + off, m, yerr=err, fmt="o-", ms=4, capsize=3, color=col, label=lab)
    for a in ax:
        a.set_xticks(pos, ns)
        a.set_xlabel("training episodes")
        a.legend(loc="lower right")
    _refs(ax[1])
    ax[0].set_ylabel("% agents with the top agent's policy")
    ax[1].set_ylabel("median average reward")
    ax[0].set_title("training length (Fig 14): mean (min..max) over the seeds")
    return _save(fig, path)


def draw(data: dict, folder: Path) -> list[Path]:
    """Every figure of the report over seeds into folder (names as the report links them)."""
    f = f"task_{_sides(data)[0][0]}"
    return [headline(data, folder / f"{f}_seeds.png"), noise(data, folder / f"{f}_noise.png"),
            episodes(data, folder / f"{f}_episodes.png")]
