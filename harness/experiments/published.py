"""The paper's claims (van Dam & van Kampen 2020, sections V.B and VI, abstract) and the
tolerances this reproduction is judged by.

Every tolerance is computed here from the paper's own numbers and spread alone, before any
result exists (``tolerance_table``; `paper` writes it to results/paper/TOLERANCES.md before it
runs anything):

- a share of the paper's 100 agents (or 20 flights): its binomial 95 % interval (Wilson score);
- a mean over the 10,000 evaluation episodes, sigma given across 100 blocks of 100: the mean
  +- 1.96 sigma / sqrt(100);
- a sigma across 100 blocks: its chi-square 95 % interval (99 degrees of freedom);
- an SNR threshold: the paper's value (or range) +- one 2 dB level of its sweep (its resolution);
- a difference of two shares of 100 agents: +- 1.96 sqrt(p1 q1 / 100 + p2 q2 / 100);
- a qualitative claim ("almost all", "converged", "similar"): a threshold fixed here, stated
  with the reason, never adjusted after a run.

Verdicts: PASS inside the tolerance, MISS outside it or when the criterion is met nowhere (no
SNR level, no seed), NOT RUN when our data cannot judge the claim (the report says why).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: reference levels of the total episode reward (section V.B)
ALWAYS_CRASH, ALWAYS_SAVE_START, ALWAYS_SAVE_LAST = -2000.0, -500.0, -50.0
#: "beats always-save" as the paper defines it: an average reward above -500 (section V.B) ...
BEAT_LEVEL = ALWAYS_SAVE_START
#: ... and the variant reported beside it: above -450 (one save at the last moment better)
BEAT_LEVEL_VARIANT = ALWAYS_SAVE_START + 50.0
#: the paper's experiment sizes (section V.A, V.B, VI)
PAPER_AGENTS, PAPER_BLOCKS, PAPER_FLIGHTS = 100, 100, 20
SNR_STEP_DB = 2.0          # the noise sweep's level spacing (section V.A.2; our snr.levels)
Z95 = 1.959963984540054    # two-sided 95 % normal quantile

TABLE1 = {
    "initial": {"lambda_": 0.1, "eps_step": 0.01, "alpha0": 0.5, "eps_episode0": 0.5},
    "continued": {"lambda_": 0.1, "eps_step": 0.01, "alpha0": 0.1, "eps_episode0": 0.01},
}


@dataclass(frozen=True)
class Claim:
    """One claim: the paper's value, how its tolerance is derived (``rule``), where it is."""
    key: str
    text: str          # the claim, in the paper's words where possible
    value: float       # the paper's number (for a range: its low end, ``hi`` the high end)
    unit: str
    rule: str          # share | block_mean | block_sigma | snr | share_diff | at_least | at_most | equal
    source: str
    n: int = PAPER_AGENTS      # sample size of a share
    sigma: float = 0.0         # block_mean: the paper's sigma across blocks
    hi: float | None = None    # snr: high end of a stated range
    bound: float | None = None  # at_least / at_most: the fixed threshold
    why: str = ""              # how a qualitative claim was made a number
    part: str = ""             # the experiment that judges it: train evaluate snr episodes grid flight
    not_run: str = ""          # rule "not_run": why this study does not judge it (NOT RUN in the report)


CLAIMS: tuple[Claim, ...] = (
    # V.B.1 training 100 agents (Fig 9, 10, 11) and the 10,000-episode evaluation
    Claim("share_optimal", "22 of the 100 agents find the (one) optimal policy", 22.0, "% of agents", "share",
          "V.B.1, Fig 9", part="train"),
    Claim("share_80pct_saves", "85 % of all agents save in >= 80 % of the evaluation episodes", 85.0,
          "% of agents", "share", "V.B.1, Fig 9b", part="train"),
    Claim("optimal_reward", "the optimal policy over 10,000 greedy episodes: average reward -86.5", -86.5,
          "reward", "block_mean", "V.B.1", sigma=32.1, part="evaluate"),
    Claim("optimal_reward_sigma", "... sigma 32.1 (across blocks of 100 episodes)", 32.1, "reward",
          "block_sigma", "V.B.1", part="evaluate"),
    Claim("optimal_correct", "the optimal policy: 96.4 % correct saves", 96.4, "% episodes", "block_mean",
          "V.B.1", sigma=2.0, part="evaluate"),
    Claim("optimal_correct_sigma", "... sigma 2.0", 2.0, "% episodes", "block_sigma", "V.B.1", part="evaluate"),
    Claim("key_state", "key intervention state: save when -0.65 < F <= -0.55 N/kg after no-action", 12.0,
          "state", "equal", "V.B.1, Fig 10", why="our state 12 is that bin with previous action no-action",
          part="train"),
    Claim("top_stable_pct", "the top agent converged (Fig 11): its policy no longer changes", 20.0,
          "% of training", "at_least", "V.B.1, Fig 11", bound=20.0,
          why="no number in the paper; read as: no greedy-policy change in the last 20 % of the training "
              "episodes (100 of 500)", part="train"),
    Claim("top_q_drift_pct", "the top agent converged (Fig 11): its mean Q levels off", 0.0,
          "% of its range", "at_most", "V.B.1, Fig 11", bound=5.0,
          why="no number in the paper; read as: the mean Q moves by at most 5 % of its range over the "
              "training during the last 20 % of the episodes", part="train"),
    # V.B.2 noise (Fig 12, 13)
    Claim("snr_all_save", "below -9 dB almost all agents always save (reward -500, 0 % saves)", -9.0, "dB",
          "snr", "V.B.2, Fig 12/13",
          why="highest SNR up to which >= 90 % of the agents make < 5 % correct saves at every level",
          part="snr"),
    Claim("snr_worse_band", "between -9 and -1 dB all agents do worse than always-save", 0.0, "% of agents",
          "at_most", "V.B.2, Fig 12", bound=10.0,
          why="largest share of agents above -500 at any level in [-9, -1] dB; 'all' read as >= 90 %",
          part="snr"),
    Claim("snr_some_beat", "from -1..2 dB some agents beat always-save (> -500)", -1.0, "dB", "snr",
          "V.B.2, Fig 12", hi=2.0,
          why="lowest SNR from which >= 10 % of the agents average above -500 at every higher level",
          part="snr"),
    Claim("snr_most_beat", "beyond 6 dB almost all agents beat always-save, with >= 70 % correct saves", 6.0,
          "dB", "snr", "V.B.2, Fig 12/13",
          why="lowest SNR from which >= 90 % of the agents average above -500 and the mean correct-save "
              "rate is >= 70 % at every higher level", part="snr"),
    Claim("snr_saved_from_12", "from 12 dB all agents save correctly in almost every episode", 90.0,
          "% of agents", "at_least", "V.B.2, Fig 13", bound=90.0,
          why="smallest share, over the levels >= 12 dB, of agents with >= 90 % correct saves; 'all' read as "
              ">= 90 %", part="snr"),
    # V.B.3 training length (Fig 14)
    Claim("optimal_after_50", "25 % of the agents have the optimal policy after 50 episodes", 25.0,
          "% of agents", "share", "V.B.3, Fig 14", part="episodes"),
    Claim("optimal_after_100", "19 % after 100 episodes", 19.0, "% of agents", "share", "V.B.3, Fig 14",
          part="episodes"),
    Claim("optimal_after_500", "22 % after 500 episodes", 22.0, "% of agents", "share", "V.B.3, Fig 14",
          part="episodes"),
    Claim("like_100_500", "agents trained 100 episodes perform like those trained 500: % optimal", 3.0,
          "points", "share_diff", "V.B.3, Fig 14", why="% optimal after 500 minus after 100 (paper 22 - 19)",
          part="episodes"),
    Claim("median_gap_100_500", "... and their reward distributions are similar (median)", 0.0, "reward",
          "at_most", "V.B.3, Fig 14", bound=50.0,
          why="median reward after 500 minus after 100 episodes; 'similar' read as within 50, the reward of "
              "one save at the last moment (the smallest step Fig 12 draws)", part="episodes"),
    # IV.E Table 1 from the grid searches
    Claim("table1_rank_initial", "Table 1's initial set is the best of the 216 (initial training)", 1.0, "rank",
          "at_most", "IV.E, Table 1", bound=22.0,
          why="rank of the paper's set by mean reward; within the top 10 % (22 of 216), since 10 agents per "
              "set leave the ranking noisy", part="grid"),
    Claim("table1_rank_continued", "Table 1's continued set is the best of the 216 (continued training)", 1.0,
          "rank", "at_most", "IV.E, Table 1", bound=22.0, why="as for the initial set", part="grid"),
    # stated by the paper, not judged here (NOT RUN with the reason; rule "not_run")
    Claim("snr_all_save_reward", "below -9 dB the agents' reward is that of always-save, -500", -500.0, "reward",
          "not_run", "V.B.2, Fig 12", part="snr",
          not_run="snr_all_save judges this end by the correct-save rate (< 5 %); the reward at those levels "
                  "is in results/snr but no tolerance was fixed for it before the run"),
    Claim("snr_most_agents_2db", "from about 2 dB most agents beat always-save", 2.0, "dB", "not_run",
          "V.B.2, Fig 12", part="snr",
          not_run="'most' has no number in the paper; snr_some_beat (>= 10 %) and snr_most_beat (>= 90 %) "
                  "bracket it"),
    Claim("snr_narrowing", "with less noise the distribution of rewards narrows", 0.0, "-", "not_run",
          "V.B.2, Fig 12", part="snr",
          not_run="a reading of Fig 12's boxes with no number; the spread per level is in results/snr, no "
                  "criterion was fixed before the run"),
    Claim("snr_saves_farther", "at 12-26 dB the agents save farther from the ground than with less noise", 0.0,
          "-", "not_run", "V.B.2, Fig 13", part="snr",
          not_run="the noise study keeps each episode's outcome and reward, not the height of its save"),
    Claim("snr_constant_26db", "beyond 26 dB the results stay constant", 26.0, "dB", "not_run",
          "V.B.2, Fig 12/13", part="snr",
          not_run="the sweep's 26 levels (sigma 0 to 10 x the Bebop's) have one level above 26 dB (sigma 0), "
                  "so 'constant beyond' has nothing to compare"),
    Claim("episodes_25_50_lower", "after 25 and 50 episodes the mean reward is lower than after 100", 0.0,
          "reward", "not_run", "V.B.3, Fig 14", part="episodes",
          not_run="the 50-episode arm is run (results/episodes) but no tolerance was fixed for its mean; "
                  "the 25-episode arm is not run"),
    Claim("episodes_25_1000", "the N = 25 and N = 1000 arms of Fig 14", 0.0, "-", "not_run", "V.B.3, Fig 14",
          part="episodes",
          not_run="the training-length study runs N = 50, 100, 500 (the arms the paper puts numbers on), "
                  "within make paper's 30-minute budget"),
    # VI and abstract: flight
    Claim("flight_top_agent", "in flight, the top agent from simulation prevents the crash in 80 % of 20 "
          "episodes", 80.0, "% of episodes", "share", "VI, abstract", n=PAPER_FLIGHTS, part="flight"),
    Claim("flight_from_scratch", "learning from scratch in 50 flight episodes reaches the same level", 80.0,
          "% of episodes", "share", "VI, abstract", n=PAPER_FLIGHTS, part="flight"),
)
BY_KEY = {c.key: c for c in CLAIMS}


def wilson(p_pct: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval [%] of a share p_pct of n."""
    p = p_pct / 100.0
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100.0 * (c - h), 100.0 * (c + h)


def share_diff_band(p1_pct: float, n1: int, p2_pct: float, n2: int, z: float = Z95) -> tuple[float, float]:
    """95 % normal interval [points] of the difference p1 - p2 of two independent shares."""
    p1, p2 = p1_pct / 100.0, p2_pct / 100.0
    h = 100.0 * z * math.sqrt(p1 * (1 - p1) / n1 + p2 * (1 - p2) / n2)
    return p1_pct - p2_pct - h, p1_pct - p2_pct + h


def sigma_interval(sigma: float, n: int) -> tuple[float, float]:
    """95 % chi-square interval of a standard deviation estimated from n values."""
    from scipy.stats import chi2

    df = n - 1
    return sigma * math.sqrt(df / chi2.ppf(0.975, df)), sigma * math.sqrt(df / chi2.ppf(0.025, df))


def tolerance(c: Claim) -> tuple[float, float, str]:
    """(low, high, how) of a claim, from the paper alone."""
    if c.rule == "share":
        lo, hi = wilson(c.value, c.n)
        return lo, hi, f"binomial 95 % (Wilson) of {c.value:g} % of {c.n}"
    if c.rule == "block_mean":
        h = Z95 * c.sigma / math.sqrt(PAPER_BLOCKS)
        return c.value - h, c.value + h, f"+- 1.96 x {c.sigma:g} / sqrt({PAPER_BLOCKS})"
    if c.rule == "block_sigma":
        lo, hi = sigma_interval(c.value, PAPER_BLOCKS)
        return lo, hi, f"chi-square 95 % of a sigma from {PAPER_BLOCKS} blocks"
    if c.rule == "snr":
        top = c.value if c.hi is None else c.hi
        return c.value - SNR_STEP_DB, top + SNR_STEP_DB, f"+- one {SNR_STEP_DB:g} dB level"
    if c.rule == "share_diff":
        p1, p2 = BY_KEY["optimal_after_100"].value / 100, BY_KEY["optimal_after_500"].value / 100
        h = 100 * Z95 * math.sqrt(p1 * (1 - p1) / PAPER_AGENTS + p2 * (1 - p2) / PAPER_AGENTS)
        return c.value - h, c.value + h, f"+- 1.96 x sqrt(p1 q1 / {PAPER_AGENTS} + p2 q2 / {PAPER_AGENTS})"
    if c.rule == "at_least":
        return c.bound, math.inf, f">= {c.bound:g} (fixed)"
    if c.rule == "at_most":
        return -math.inf, c.bound, f"<= {c.bound:g} (fixed)"
    if c.rule == "not_run":
        return math.nan, math.nan, "not judged: " + c.not_run
    if c.rule == "equal":
        return c.value, c.value, "exactly"
    raise ValueError(f"claim {c.key}: unknown rule {c.rule!r}")


def tolerance_table() -> list[dict]:
    """Every claim with its tolerance: computed from this file alone (no result is read)."""
    rows = []
    for c in CLAIMS:
        lo, hi, how = tolerance(c)
        rows.append({"key": c.key, "claim": c.text, "paper": c.value, "paper_hi": c.hi, "unit": c.unit,
                     "low": lo, "high": hi, "how": how, "reading": c.why, "source": c.source, "part": c.part})
    return rows


def _num(x: float) -> str:
    return "-" if math.isnan(x) else "-inf" if x == -math.inf else "inf" if x == math.inf else f"{x:.4g}"


def tolerance_markdown() -> str:
    """The tolerance table as markdown (results/paper/TOLERANCES.md and the report's appendix)."""
    out = ["| claim | paper | accepted | unit | derived by | our reading | source |", "|---|---|---|---|---|---|---|"]
    for r in tolerance_table():
        paper = f"{r['paper']:g}" if r["paper_hi"] is None else f"{r['paper']:g}..{r['paper_hi']:g}"
        out.append(f"| {r['claim']} (`{r['key']}`) | {paper} | {_num(r['low'])} .. {_num(r['high'])} | "
                   f"{r['unit']} | {r['how']} | {r['reading'] or '-'} | {r['source']} |")
    return "\n".join(out)


def paper_text(key: str) -> str:
    c = BY_KEY[key]
    return f"{c.value:g}" if c.hi is None else f"{c.value:g}..{c.hi:g}"


def judge(key: str, value: float | None) -> tuple[str, str]:
    """(paper text with its accepted range, PASS/MISS) for one claim. None or NaN means the
    criterion was met nowhere (no SNR level, some seed): MISS, never n/a."""
    lo, hi, _ = tolerance(BY_KEY[key])
    txt = f"{paper_text(key)} ({_num(lo)}..{_num(hi)})" if lo != hi else paper_text(key)
    if value is None or value != value:
        return txt, "MISS"
    return txt, "PASS" if lo <= value <= hi else "MISS"
