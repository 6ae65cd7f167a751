"""The published numbers (van Dam & van Kampen 2020, section V.B and abstract) with the
tolerances this reproduction is judged by."""
from __future__ import annotations

#: reference levels of the total episode reward (section V.B)
ALWAYS_CRASH, ALWAYS_SAVE_START, ALWAYS_SAVE_LAST = -2000.0, -500.0, -50.0

#: name -> (paper value, tolerance, unit, where in the paper)
PAPER = {
    "share_optimal": (22.0, (10.0, 35.0), "% of agents", "V.B, Fig 9: 22 of 100 agents find the same policy"),
    "share_80pct_saves": (85.0, 10.0, "% of agents", "V.B, Fig 9b: 85% save in >= 80% of evaluations"),
    "optimal_reward": (-86.5, 20.0, "reward", "V.B: optimal policy over 10,000 episodes, sigma 32.1"),
    "optimal_reward_sigma": (32.1, 15.0, "reward", "V.B: sigma across blocks of 100 episodes"),
    "optimal_correct": (96.4, 3.0, "% episodes", "V.B: correct saves of the optimal policy, sigma 2.0"),
    "optimal_correct_sigma": (2.0, 1.5, "% episodes", "V.B"),
    "key_state_low": (-0.65, None, "N/kg", "V.B, Fig 10: save when -0.65 < F <= -0.55 after no-action"),
    "snr_all_save": (-9.0, 2.0, "dB", "V.B, Fig 12/13: below -9 dB almost all agents always save"),
    "snr_some_beat": (-1.0, 2.0, "dB", "V.B: from -1..2 dB some agents beat always-save"),
    "snr_most_beat": (6.0, 2.0, "dB", "V.B: beyond 6 dB almost all do, with >= 70% correct saves"),
    "optimal_after_50": (25.0, 12.0, "% of agents", "V.B, Fig 14: 25% optimal after 50 episodes"),
    "optimal_after_100": (19.0, 12.0, "% of agents", "V.B, Fig 14: 19% after 100"),
    "optimal_after_500": (22.0, 12.0, "% of agents", "V.B, Fig 14: 22% after 500"),
}

TABLE1 = {
    "initial": {"lambda_": 0.1, "eps_step": 0.01, "alpha0": 0.5, "eps_episode0": 0.5},
    "continued": {"lambda_": 0.1, "eps_step": 0.01, "alpha0": 0.1, "eps_episode0": 0.01},
}


def judge(name: str, value: float | None) -> tuple[str, str]:
    """(paper text, PASS/MISS) for one quantity."""
    paper, tol, unit, _ = PAPER[name]
    if value is None or value != value:
        return f"{paper:g}", "n/a"
    if isinstance(tol, tuple):
        ok = tol[0] <= value <= tol[1]
        return f"{paper:g} (range {tol[0]:g}..{tol[1]:g})", "PASS" if ok else "MISS"
    if tol is None:
        return f"{paper:g}", "-"
    return f"{paper:g} ± {tol:g}", "PASS" if abs(value - paper) <= tol else "MISS"
