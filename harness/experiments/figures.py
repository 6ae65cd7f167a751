"""The figures of section V.B (Fig 9-14), drawn with matplotlib (Agg) into PNG files."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness.experiments.published import ALWAYS_CRASH, ALWAYS_SAVE_LAST, ALWAYS_SAVE_START  # noqa: E402



def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

def _refs(ax, horizontal: bool = True) -> None:
    for v, name in ((ALWAYS_CRASH, "always crash"), (ALWAYS_SAVE_START, "always save (start)"),
                    (ALWAYS_SAVE_LAST, "save at last moment")):
        (ax.axhline if horizontal else ax.axvline)(v, ls="--", lw=0.8, color="grey")
        if horizontal:
            ax.text(ax.get_xlim()[0], v, " " + name, va="bottom", fontsize=7, color="grey")


def fig9(s: dict, path: Path) -> Path:
    """Fig 9 a/b/c: distributions of average reward, % correct saves, episodes since the last change."""
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
    ax[0].hist(s["reward"], bins=30, color="C0")
    for v in (ALWAYS_CRASH, ALWAYS_SAVE_START, ALWAYS_SAVE_LAST):
        ax[0].axvline(v, ls="--", lw=0.8, color="grey")
    ax[0].set_xlabel("average evaluation reward")
    ax[1].hist(s["correct"], bins=np.linspace(0, 100, 21), color="C1")
    ax[1].set_xlabel("% correct saves")
    ax[2].hist(s["since_change"], bins=30, color="C2")
    ax[2].set_xlabel("episodes since the last policy change")
    for a, t in zip(ax, "abc"):
        a.set_ylabel("agents")
        a.set_title(f"Fig 9{t}")
    return _save(fig, path)


def fig10(greedy: np.ndarray, key_state: int, params, path: Path, signal: str = "F_ext,z/m") -> Path:
    """Fig 10: the top agent's policy, F bins x previous action, key intervention state marked."""
    st = params.state
    nb = st.n_bins
    centres = st.bin_first_centre + st.bin_width * np.arange(nb)
    grid = np.asarray(greedy).reshape(nb, 3).T   # rows: previous action, cols: bin
    fig, ax = plt.subplots(figsize=(8, 2.8))
    cmap = matplotlib.colors.ListedColormap(["#d9ead3", "#f4cccc", "#cfe2f3"])
    ax.imshow(grid - 1, cmap=cmap, vmin=0, vmax=2, aspect="auto")
    names = {1: "no-act", 2: "SAVE", 3: "hover"}
    for p in range(3):
        for b in range(nb):
            ax.text(b, p, names[int(grid[p, b])], ha="center", va="center", fontsize=8)
    if key_state >= 0:
        b, p = divmod(int(key_state), 3)
        ax.add_patch(plt.Rectangle((b - 0.5, p - 0.5), 1, 1, fill=False, lw=2.5, color="k"))
    ax.set_xticks(range(nb), [f"{c:.1f}" for c in centres])
    ax.set_yticks(range(3), ["prev no-action", "prev save", "prev hover"])
    ax.set_xlabel(f"{signal} bin centre [N/kg]")
    ax.set_title("Fig 10: top agent's greedy policy (box: key intervention state)")
    return _save(fig, path)


def fig11(mean_q: np.ndarray, changes: np.ndarray, path: Path) -> Path:
    """Fig 11: mean Q and policy changes per training episode (mean over agents)."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.2))
    ep = np.arange(mean_q.shape[1])
    ax[0].plot(ep, mean_q.mean(0))
    ax[0].set_xlabel("episode")
    ax[0].set_ylabel("mean Q")
    ax[1].plot(ep, changes.mean(0))
    ax[1].set_xlabel("episode")
    ax[1].set_ylabel("states changed per episode")
    ax[0].set_title("Fig 11a")
    ax[1].set_title("Fig 11b")
    return _save(fig, path)


def fig_snr(db: np.ndarray, values: list[np.ndarray], ylabel: str, title: str, path: Path,
            refs: bool = True) -> Path:
    """Fig 12 / 13: per-agent values against SNR [dB] (sigma = 0 drawn at the right edge)."""
    fig, ax = plt.subplots(figsize=(8, 3.6))
    finite = np.isfinite(db)
    x = np.where(finite, db, (db[finite].max() + 4) if finite.any() else 0)
    for xi, v in zip(x, values):
        ax.scatter(np.full(len(v), xi), v, s=6, alpha=0.35, color="C0")
    order = np.argsort(x)
    ax.plot(x[order], [np.mean(values[i]) for i in order], "o-", color="C3", label="mean")
    if refs:
        _refs(ax)
    ax.set_xlabel("SNR [dB] (rightmost: no noise)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="lower right")
    return _save(fig, path)


def fig14(ns: list[int], rewards: list[np.ndarray], path: Path) -> Path:
    """Fig 14: boxplot of the agents' average evaluation reward per number of training episodes."""
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.boxplot(rewards, tick_labels=[str(n) for n in ns])
    _refs(ax)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("average evaluation reward")
    ax.set_title("Fig 14")
    return _save(fig, path)
