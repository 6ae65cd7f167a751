"""The figures of a task's study against the ground's (harness.experiments.task_study), PNG:
task_<name>_hist.png (Fig 9a/b: average reward and % correct saves per agent), _policy.png (Fig 10:
the top agent's policy), _noise.png (Fig 12/13: the noise sweep's means) and _episodes.png
(Fig 14: reward per training length)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from harness.experiments import figures
from harness.experiments.figures import _refs, _save, plt

SIGNAL_LABEL = {"f_ext_z": "F_ext,z/m", "f_ext_x": "F_ext,x/m", "f_ext_y": "F_ext,y/m"}


def _agents(path: Path) -> tuple[np.ndarray, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    return (np.array([float(r["avg_reward"]) for r in rows]), np.array([float(r["pct_correct"]) for r in rows]))


def hist(name: str, task: dict, ground: dict, path: Path) -> Path:
    (rt, ct), (rg, cg) = _agents(task["agents_csv"]), _agents(ground["agents_csv"])
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    rb = np.linspace(min(rt.min(), rg.min()), max(rt.max(), rg.max()) + 1e-9, 31)
    cb = np.linspace(0, 100, 21)
    for r, c, lab, col in ((rt, ct, name, "C3"), (rg, cg, "ground", "C0")):
        ax[0].hist(r, bins=rb, histtype="step", lw=1.6, color=col, label=lab)
        ax[1].hist(c, bins=cb, histtype="step", lw=1.6, color=col, label=lab)
    ax[0].set_xlabel("average evaluation reward")
    ax[1].set_xlabel("% correct saves")
    ax[1].axvline(80, ls="--", lw=0.8, color="grey")
    for a in ax:
        a.set_ylabel("agents")
        a.legend()
    ax[0].set_title(f"{name} vs ground: reward (Fig 9a)")
    ax[1].set_title("correct saves (Fig 9b; line: 80 %)")
    return _save(fig, path)


def noise(name: str, task: dict, ground: dict, path: Path) -> Path:
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    for res, lab, col in ((task["snr"], name, "C3"), (ground["snr"], "ground", "C0")):
        lv = sorted(res["levels"], key=lambda p: p["snr_db"])
        db = np.array([p["snr_db"] for p in lv])
        fin = np.isfinite(db)
        x = db[fin]
        ax[0].plot(x, [p["mean_reward"] for p, f in zip(lv, fin) if f], "o-", ms=3, color=col, label=lab)
        ax[1].plot(x, [p["mean_correct"] for p, f in zip(lv, fin) if f], "o-", ms=3, color=col, label=lab)
    noise_axes(ax)
    return _save(fig, path)


def noise_axes(ax, over: str = "") -> None:
    """The noise sweep's two panels' references, labels and titles (Figs 12, 13); over: e.g. " over 3 seeds"."""
    _refs(ax[0])
    ax[0].set_ylabel("mean average reward")
    ax[1].set_ylabel("mean % correct saves")
    for a in ax:
        a.set_xlabel("SNR [dB] (each task's own Eq 22 A_signal)")
        a.legend(loc="lower right")
    ax[0].set_title(f"noise sweep: reward{over} (Fig 12)")
    ax[1].set_title(f"{'' if over else 'noise sweep: '}correct saves{over} (Fig 13)")


def episodes(name: str, task: dict, ground: dict, path: Path) -> Path:
    ns = list(task["episodes"]["per_n"])
    fig, ax = plt.subplots(figsize=(8, 3.6))
    pos = np.arange(len(ns))
    for res, lab, col, off in ((task["episodes"], name, "C3", -0.18), (ground["episodes"], "ground", "C0", 0.18)):
        b = ax.boxplot([res["per_n"][n]["rewards"] for n in ns], positions=pos + off, widths=0.3,
                       patch_artist=True)
        for p in b["boxes"]:
            p.set_facecolor(col)
            p.set_alpha(0.5)
        ax.plot([], [], color=col, lw=6, alpha=0.5, label=lab)
    ax.set_xticks(pos, [str(n) for n in ns])
    _refs(ax)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("average evaluation reward")
    ax.set_title(f"training length (Fig 14): {name} vs ground")
    ax.legend(loc="lower right")
    return _save(fig, path)


def draw(name: str, task: dict, ground: dict, folder: Path) -> list[Path]:
    """Every figure of the task's report into folder (names as the report links them)."""
    f = f"task_{name}"
    tr = task["train"]
    return [hist(name, task, ground, folder / f"{f}_hist.png"),
            figures.fig10(np.array(tr["top_policy"]), tr["key_state"], task["params"], folder / f"{f}_policy.png",
                          signal=SIGNAL_LABEL.get(task["params"].task.signal, task["params"].task.signal)),
            noise(name, task, ground, folder / f"{f}_noise.png"),
            episodes(name, task, ground, folder / f"{f}_episodes.png")]
