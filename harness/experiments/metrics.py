"""Per-agent measures of the simulation study (section V.B), from task results.

Definitions used throughout (stated in every report):

- average reward: mean total reward over the agent's greedy evaluation episodes;
- correct saves: % of evaluation episodes ended by a save decided at z <= z_ge (Eq 20);
- episodes since the last policy change: training episodes after the last one that changed
  the greedy policy (Fig 9c);
- frequent states: states visited in more than 10% of an agent's evaluation episodes;
- top agent: the best average reward; ties broken by stability (more episodes since the
  last change), then by the lower id;
- "the optimal policy": an agent has it when its greedy action equals the top agent's in
  every state frequent for either of them;
- key intervention state: the state in which most of an agent's evaluation saves were decided.
"""
from __future__ import annotations

import numpy as np

from codegen.protocol import Outcome

FREQUENT = 0.10


def summarise(agents: dict[int, dict]) -> dict[str, np.ndarray]:
    """Arrays over agents (sorted by gid)."""
    gids = np.array(sorted(agents), dtype=np.int64)
    A = [agents[int(g)] for g in gids]
    er = np.array([np.mean(a["eval_reward"]) if a["eval_reward"] else np.nan for a in A])
    cs = np.array([100.0 * np.mean(np.asarray(a["eval_outcome"]) == int(Outcome.CORRECT_SAVE))
                   if a["eval_outcome"] else np.nan for a in A])
    ntr = np.array([len(a["train_reward"]) for a in A])
    since = np.array([n - 1 - a["last_change"] if a["last_change"] >= 0 else n for a, n in zip(A, ntr)])
    greedy = np.array([a["greedy"] for a in A], dtype=np.int64)
    visits = np.array([a["eval_visits"] for a in A], dtype=np.int64)
    neval = np.array([max(len(a["eval_reward"]), 1) for a in A])
    saves = np.array([a["eval_save_state"] for a in A], dtype=np.int64)
    key = np.where(saves.sum(1) > 0, saves.argmax(1), -1)
    return {"gid": gids, "reward": er, "correct": cs, "since_change": since, "greedy": greedy,
            "frequent": visits > FREQUENT * neval[:, None], "key_state": key, "n_train": ntr}


def top_agent(s: dict[str, np.ndarray]) -> int:
    """Index of the top agent: best average reward, then stability, then lowest id."""
    order = np.lexsort((s["gid"], -s["since_change"], -s["reward"]))
    return int(order[0])


def optimal_mask(s: dict[str, np.ndarray], ref_greedy: np.ndarray, ref_frequent: np.ndarray) -> np.ndarray:
    """Agents whose greedy policy equals the reference in every state frequent for either."""
    states = s["frequent"] | ref_frequent[None, :]
    same = s["greedy"] == ref_greedy[None, :]
    return np.all(same | ~states, axis=1)


def state_label(state: int, params) -> str:
    """'F in (lo, hi], prev = no-action' for a state index."""
    if state < 0:
        return "none"
    st = params.state
    b, prev = divmod(int(state), 3)
    lo = st.bin_first_centre + (b - 0.5) * st.bin_width
    hi = lo + st.bin_width
    prev_name = ("no-action", "save", "hover")[prev]
    if b == 0:
        rng = f"F < {hi:.2f}"
    elif b == st.n_bins - 1:
        rng = f"F >= {lo:.2f}"
    else:
        rng = f"{lo:.2f} <= F < {hi:.2f}"
    return f"{rng} N/kg, previous action {prev_name}"


def block_stats(rewards: np.ndarray, correct: np.ndarray, block: int = 100) -> dict:
    """Mean and sigma across blocks of ``block`` episodes (the paper's 100 x 100)."""
    n = len(rewards) // block * block
    rb = np.asarray(rewards[:n]).reshape(-1, block).mean(1)
    cb = 100.0 * np.asarray(correct[:n]).reshape(-1, block).mean(1)
    return {"reward": float(rb.mean()), "reward_sigma": float(rb.std(ddof=1)) if len(rb) > 1 else float("nan"),
            "correct": float(cb.mean()), "correct_sigma": float(cb.std(ddof=1)) if len(cb) > 1 else float("nan"),
            "blocks": int(len(rb))}
