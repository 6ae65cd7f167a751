"""Benchmark: the authors' own simulator and agent beside this project's batch agent (issue 17).

Drives the authors' public Python simulator and actor-critic (geartvd/paparazzi at 7fb7304,
``sw/tools/rl_obstacle_avoidance``; van Dam & van Kampen, AIAA SciTech 2020, AIAA 2020-2249) and
``harness.batch`` on one protocol, the paper's Table 1 (lambda 0.1, eps_step 0.01, alpha0 0.5,
eps_episode 0.5 -> 0 over the first half) with the authors' module's exploring start, U(0.1, 0.45)
m (``sw/airborne/modules/rl_obstacle_avoidance/rl_obstacle_avoidance.c:589-595``, the draw at
:591, ``random_float_in_range(0.1, 0.45)``; no action while above it, :640-651): N agents x
``--train`` training episodes, then ``--eval`` greedy episodes from 1 m (no exploring start, no
exploration, no learning). Prints per-agent % correct saves in evaluation for both (share of agents
with >= 80 % and its 95 % Wilson interval, median, mean), the training outcomes, and whether the
two >= 80 % shares agree (two-proportion z-test at 5 %, and whether the Wilson intervals overlap).
docs/authors_code.md lists what the authors' code does, point by point, against the paper and
this project.

The authors' code is NOT part of this repository: pass your checkout with ``--authors DIR`` (the
repository root or its ``sw/tools/rl_obstacle_avoidance`` folder); it is imported from there at
run time. Their files are never edited; what the bench has to do to run them (file:line at 7fb7304,
paths under sw/tools/rl_obstacle_avoidance):

1. Settings: their own ``prepare_training(N)`` (rl_obstacle_avoidance_critic.py:29-68: gamma 1,
   alpha (0.5, round(N/2)), Watkins Q-learning, lambda 0.1, critic policy eps (0.5, 0, round(N/2))
   episode-long, actor eps 0.01 per decision, 9 F_ext bins -1.0..-0.2 x prev_action). Its
   agent_settings lack the ``exploration`` argument RLActor requires (Classes/RLActor.py:7); the
   bench adds ``exploration='epsilon_greedy'``, the only mode RLActor implements (RLActor.py:39).
2. Imports unused on this path: Classes/ReinforcementLearningToolbox.py:3,5 import pandas and
   seaborn, Classes/QuadrotorConnection.py:3-5,10 ivy, pprzlink and pandas (the Ivy link to the
   drone, imported by the critic script). Any of them not installed is replaced by an empty module
   in sys.modules (none is called: no full history, no plots, no bus). matplotlib gets the Agg
   backend.
3. ReinforcementLearningToolbox.py:377-378 call ``filter_apl(None, ...)``, a name defined nowhere
   (the builtin ``filter`` renamed along with a keyword): a NameError at the end of every episode.
   The bench sets the module global ``filter_apl = filter``.
4. Exploring start: their Python simulator has none (Classes/GroundEnvironment.py:120-136 starts
   at 1 m); the bench uses the toolbox's own ``fast_forward`` hook (Toolbox:203-218) to fly
   no-action ticks until z < z0, z0 ~ U(lo, hi) drawn from np.random per training episode, as
   the module freezes the agent until then (c:640-651). lo, hi are read from the module's
   ``random_float_in_range(...)`` when the C file is found beside the folder, else 0.1, 0.45.
5. Episode length: the simulator has no timeout; the module ends an episode 10 s after it started
   (c:134, max_episode_length 10000 ms; c:632-637). The bench gives ``train``/``evaluate_agent``
   ``episode_length = 5120`` ticks (10 s at 512 Hz) counted after the exploring start (the
   toolbox's loop does not count the fast-forwarded ticks), and counts an episode the loop ends
   without save or crash as a timeout (their result 'Timeout', GroundEnvironment.py:68).
6. Seeds: per agent, as their ``train_and_evaluate_one_setting`` (Toolbox:1310-1312):
   ``random.seed(s)``, ``np.random.seed(s + 8888)``, s = 100000 * --seed + agent (their code draws
   from the global ``random`` and ``np.random`` only), so results do not depend on ``--jobs``.
7. Training and evaluation through their public methods: a fresh ``prepare_training(N)`` per
   agent (``train`` overwrites the schedule tuples in its settings, Toolbox:86-102), then
   ``training.train(..., fast_forward=...)`` (Toolbox:52) and ``training.evaluate_agent(...)``
   (Toolbox:432: actor and critic eps 0, alpha 0, no fast-forward); outcomes read from
   ``training.episode_result_list`` (env_statistics['result'], GroundEnvironment.py:363-376).
   Their printing is silenced; their SyntaxWarnings (``is`` with a literal, Toolbox:175,177) are
   harmless and filtered.

This project's side: ``BatchTrainer(params, Agents.table1(np.arange(N), train, eval, params))``,
params = bebop1 with episode.z_expl_min/max = 0.1/0.45 (paper mode), plus ``--set``.

Usage: python bench/bench_authors.py --authors DIR [--agents 30] [--train 50] [--eval 20]
[--seed 1] [--jobs 1] [--set SECTION__KEY=VALUE ...] [--out bench/results/authors_side_by_side.json]
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import math
import re
import sys
import time
import types
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

TOOL_SUBDIR = Path("sw/tools/rl_obstacle_avoidance")
MODULE_C = Path("sw/airborne/modules/rl_obstacle_avoidance/rl_obstacle_avoidance.c")
#: what --authors must hold: file -> a line it must contain
EXPECTED = {
    "Classes/GroundEnvironment.py": "class GroundEnvironment",
    "Classes/ReinforcementLearningToolbox.py": "class ReinforcementLearningTraining",
    "Classes/RLActor.py": "class RLActor",
    "Classes/TemporalDifferenceCritic.py": "class TemporalDifferenceCritic",
    "Classes/TemporalDifferenceAgent.py": "class TemporalDifferenceAgent",
    "Classes/ReinforcementLearningAgent.py": "class ReinforcementLearningAgent",
    "rl_obstacle_avoidance_critic.py": "def prepare_training",
}
EXPL_DEFAULT = (0.1, 0.45)
FREQ = 512
EPISODE_TICKS = 10 * FREQ          # the module's 10 s timeout (rl_obstacle_avoidance.c:134)
RESULTS = ("Correct Save", "False Save", "Crash", "Timeout")
STUBBED = ("pandas", "seaborn", "ivy", "ivy.std_api", "pprzlink", "pprzlink.ivy", "pprzlink.message")


class BadAuthors(Exception):
    pass


def locate(d: str | None) -> tuple[Path, Path | None]:
    """--authors DIR -> (the rl_obstacle_avoidance tool folder, the module's .c or None)."""
    want = " and ".join(EXPECTED)
    if not d:
        raise BadAuthors(f"--authors DIR is required: the authors' geartvd/paparazzi checkout (7fb7304) or its "
                         f"{TOOL_SUBDIR} folder, holding {want}")
    base = Path(d).expanduser()
    if not base.is_dir():
        raise BadAuthors(f"--authors {d}: no such folder (looked for {TOOL_SUBDIR}/ with {want})")
    for tool, module_c in ((base / TOOL_SUBDIR, base / MODULE_C),
                           (base, base.parent.parent / MODULE_C.relative_to("sw"))):
        if all((tool / f).is_file() for f in EXPECTED):
            for f, line in EXPECTED.items():
                if line not in (tool / f).read_text(errors="replace"):
                    raise BadAuthors(f"--authors {d}: {tool / f} has no '{line}'; not the authors' code at 7fb7304")
            return tool.resolve(), (module_c.resolve() if module_c.is_file() else None)
    raise BadAuthors(f"--authors {d}: neither {base} nor {base / TOOL_SUBDIR} holds {want} "
                     "(the authors' geartvd/paparazzi, commit 7fb7304)")


def exploring_start(module_c: Path | None) -> tuple[tuple[float, float], str]:
    """The module's exploring-start range, read from rl_obstacle_avoidance.c when it is there."""
    if module_c is None:
        return EXPL_DEFAULT, "default (rl_obstacle_avoidance.c not found beside the folder)"
    for i, line in enumerate(module_c.read_text(errors="replace").splitlines(), 1):
        m = re.search(r"rl_starting_height\s*=\s*random_float_in_range\(\s*([\d.]+)\s*,\s*([\d.]+)\s*\)", line)
        if m:
            return (float(m.group(1)), float(m.group(2))), f"{module_c.name}:{i}"
    return EXPL_DEFAULT, f"default ({module_c.name} has no random_float_in_range draw)"


# --- the authors' side --------------------------------------------------------------------------

_AUTH: dict = {}


def load_authors(tool: Path) -> dict:
    """Import their critic script and classes from the user's folder (adaptations 2 and 3)."""
    if _AUTH.get("tool") == tool:
        return _AUTH
    import matplotlib
    matplotlib.use("Agg")
    stubbed = []
    for name in STUBBED:
        try:
            importlib.import_module(name)
        except ImportError:
            sys.modules[name] = types.ModuleType(name)
            stubbed.append(name)
    sys.path.insert(0, str(tool))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntaxWarning)
        critic_script = importlib.import_module("rl_obstacle_avoidance_critic")
        toolbox = importlib.import_module("Classes.ReinforcementLearningToolbox")
        env_mod = importlib.import_module("Classes.GroundEnvironment")
    if not hasattr(toolbox, "filter_apl"):
        toolbox.filter_apl = filter
    _AUTH.update(tool=tool, critic=critic_script, toolbox=toolbox, env=env_mod, stubbed=stubbed)
    return _AUTH


def authors_agent(job: tuple) -> dict:
    """One of the authors' agents: train on N episodes with the exploring start, evaluate greedily."""
    import random

    tool, idx, seed, n_train, n_eval, expl = job
    a = load_authors(tool)
    s = 100000 * seed + idx
    random.seed(s)
    np.random.seed(s + 8888)

    def fast_forward(state, z0=None):   # the module's exploring start (c:589-595, 640-651)
        if z0 is None:
            z0 = np.random.uniform(expl[0], expl[1])
        return ({"intervene": 1.0} if state["z"] >= z0 else False), z0

    env_settings = dict(a["env"].default_env_settings)
    with contextlib.redirect_stdout(io.StringIO()):
        training = a["critic"].prepare_training(n_train)
        training.agent_settings["exploration"] = "epsilon_greedy"
        agent = training.train(episode_length=EPISODE_TICKS, number_of_episodes=n_train, save_full_history=False,
                               env_settings=env_settings, fast_forward=fast_forward)
        train_res = [r["result"] for r in training.episode_result_list]
        if n_eval:
            training.evaluate_agent(agent, episode_length=EPISODE_TICKS, number_of_episodes=n_eval,
                                    env_settings=env_settings)
            eval_res = [r["result"] for r in training.episode_result_list]
        else:
            eval_res = []
    return {"agent": idx, "train": [RESULTS.index(r) for r in train_res],
            "eval": [RESULTS.index(r) for r in eval_res]}


def run_authors(tool: Path, n: int, seed: int, n_train: int, n_eval: int, expl, jobs: int) -> list[dict]:
    work = [(tool, i, seed, n_train, n_eval, expl) for i in range(n)]
    if jobs <= 1:
        return [authors_agent(w) for w in work]
    import multiprocessing as mp
    with mp.get_context("fork").Pool(jobs) as pool:
        return list(pool.imap(authors_agent, work))


# --- this project's side ------------------------------------------------------------------------

def run_project(n: int, seed: int, n_train: int, n_eval: int, changes: dict) -> list[dict]:
    from codegen.protocol import Outcome
    from codegen.schema import load_params
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer

    params = load_params("bebop1").replace(**changes)
    res = BatchTrainer(params, Agents.table1(np.arange(n), n_train, n_eval, params), seed=seed).run()
    code = {int(Outcome.CORRECT_SAVE): 0, int(Outcome.FALSE_SAVE): 1, int(Outcome.CRASH): 2,
            int(Outcome.TIMEOUT): 3}
    # ABORTED (the safety controller stopped an invalid episode) has no counterpart in their simulator;
    # counted as a crash (the safety controller intervened), reported separately
    out = []
    for g in range(n):
        r = res[g]
        out.append({"agent": g, "train": [code.get(int(o), 2) for o in r.train_outcome],
                    "eval": [code.get(int(o), 2) for o in r.eval_outcome],
                    "aborted": int(np.sum(r.train_outcome == int(Outcome.ABORTED))
                                   + np.sum(r.eval_outcome == int(Outcome.ABORTED)))})
    return out


# --- statistics ---------------------------------------------------------------------------------

def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, c - h), min(1.0, c + h))


def two_proportion_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided pooled z-test of p1 = p2."""
    p = (k1 + k2) / (n1 + n2)
    se = math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
    if se == 0:
        return 1.0
    z = (k1 / n1 - k2 / n2) / se
    return math.erfc(abs(z) / math.sqrt(2))


def summarize(agents: list[dict], n_eval: int) -> dict:
    c = np.array([100.0 * np.mean(np.asarray(a["eval"]) == 0) if a["eval"] else np.nan for a in agents])
    n = len(c)
    k = int(np.sum(c >= 80.0))
    lo, hi = wilson(k, n)
    tr = np.concatenate([np.asarray(a["train"], dtype=np.int64) for a in agents])
    crashes = np.array([np.sum(np.asarray(a["train"]) == 2) for a in agents])
    ev = np.concatenate([np.asarray(a["eval"], dtype=np.int64) for a in agents]) if n_eval else np.zeros(0, int)
    per = lambda x, j: float(100 * np.mean(x == j)) if x.size else None   # noqa: E731
    return {
        "agents": n, "eval": {
            "share_80_pct": float(100 * k / n), "n_80": k, "wilson95_pct": [100 * lo, 100 * hi],
            "median_pct": float(np.median(c)), "mean_pct": float(np.mean(c)),
            "min_pct": float(np.min(c)), "max_pct": float(np.max(c)),
            "per_episode_pct": {name: per(ev, j) for j, name in enumerate(RESULTS)},
            "correct_pct_per_agent": c.tolist()},
        "train": {"per_episode_pct": {name: per(tr, j) for j, name in enumerate(RESULTS)},
                  "crashes_per_agent_mean": float(crashes.mean()),
                  "agents_with_a_crash_pct": float(100 * np.mean(crashes > 0)),
                  "crashes_per_agent": crashes.tolist()},
    }


def verdict(a: dict, b: dict) -> dict:
    ka, na, kb, nb = a["eval"]["n_80"], a["agents"], b["eval"]["n_80"], b["agents"]
    p = two_proportion_p(ka, na, kb, nb)
    (l1, h1), (l2, h2) = a["eval"]["wilson95_pct"], b["eval"]["wilson95_pct"]
    overlap = not (h1 < l2 or h2 < l1)
    agree = p >= 0.05
    return {"two_proportion_p": p, "wilson_overlap": overlap, "agree": agree,
            "text": (f"{'AGREE' if agree else 'DIFFER'}: >= 80 % share authors {100 * ka / na:.0f} % "
                     f"({ka}/{na}) vs project {100 * kb / nb:.0f} % ({kb}/{nb}), two-proportion p = {p:.2f}; "
                     f"95 % Wilson intervals {'overlap' if overlap else 'do not overlap'}")}


def table(name: str, s: dict) -> str:
    e, t = s["eval"], s["train"]
    tp = t["per_episode_pct"]
    return (f"{name:8s} agents {s['agents']:4d} | eval: >= 80 % {e['share_80_pct']:5.1f} % "
            f"[{e['wilson95_pct'][0]:.0f}, {e['wilson95_pct'][1]:.0f}]  median {e['median_pct']:5.1f} %  "
            f"mean {e['mean_pct']:5.1f} % | train per episode: correct {tp['Correct Save']:5.1f} %  "
            f"crash {tp['Crash']:4.1f} %  false {tp['False Save']:5.1f} %  timeout {tp['Timeout']:4.1f} %  "
            f"crashes/agent {t['crashes_per_agent_mean']:.2f} ({t['agents_with_a_crash_pct']:.0f} % of agents >= 1)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--authors", metavar="DIR",
                    help="the authors' geartvd/paparazzi checkout (7fb7304) or its sw/tools/rl_obstacle_avoidance")
    ap.add_argument("--agents", type=int, default=30, help="agents on each side (default 30)")
    ap.add_argument("--train", type=int, default=50, help="training episodes per agent (default 50)")
    ap.add_argument("--eval", type=int, default=20, help="greedy evaluation episodes from 1 m (default 20)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1, help="processes for the authors' agents (default 1)")
    ap.add_argument("--set", dest="set_", action="append", metavar="SECTION__KEY=VALUE",
                    help="profile change on this project's side, e.g. episode__decision_ticks=32")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "authors_side_by_side.json"))
    args = ap.parse_args(argv)
    try:
        tool, module_c = locate(args.authors)
    except BadAuthors as e:
        print(f"bench_authors: {e}", file=sys.stderr)
        return 2
    if args.agents < 1 or args.train < 0 or args.eval < 1:
        print("bench_authors: --agents and --eval must be >= 1, --train >= 0", file=sys.stderr)
        return 2
    from codegen.schema import parse_changes
    try:
        extra = parse_changes(args.set_)
    except Exception as e:   # codegen.schema.UsageError
        print(f"bench_authors: {e}", file=sys.stderr)
        return 2
    expl, expl_src = exploring_start(module_c)
    changes = {"episode__z_expl_min": expl[0], "episode__z_expl_max": expl[1], **extra}

    stubbed = load_authors(tool)["stubbed"]   # before any fork: the workers inherit the imports
    t0 = time.perf_counter()
    auth = run_authors(tool, args.agents, args.seed, args.train, args.eval, expl, args.jobs)
    t_auth = time.perf_counter() - t0
    t0 = time.perf_counter()
    proj = run_project(args.agents, args.seed, args.train, args.eval, changes)
    t_proj = time.perf_counter() - t0
    sa, sp = summarize(auth, args.eval), summarize(proj, args.eval)
    v = verdict(sa, sp)
    print(table("authors", sa))
    print(table("project", sp))
    print(v["text"])

    cmd = (f"python bench/bench_authors.py --authors DIR --agents {args.agents} --train {args.train} "
           f"--eval {args.eval} --seed {args.seed} --jobs {args.jobs}" + "".join(f" --set {s}" for s in args.set_ or []))
    out = {"name": "authors_side_by_side", "value": v["agree"],
           "unit": "whether the shares of agents with >= 80 % correct saves (authors' code, this project) agree",
           "verdict": v, "command": cmd,
           "protocol": {"agents": args.agents, "train": args.train, "eval": args.eval, "seed": args.seed,
                        "table1": {"lambda": 0.1, "eps_step": 0.01, "alpha0": 0.5, "eps_episode": "0.5 -> 0, first half"},
                        "exploring_start_m": list(expl), "exploring_start_from": expl_src,
                        "episode_ticks": EPISODE_TICKS},
           "authors": {**sa, "code": "geartvd/paparazzi@7fb7304 sw/tools/rl_obstacle_avoidance",
                       "stubbed_imports": stubbed,
                       "wall_s": round(t_auth, 1)},
           "project": {**sp, "changes": changes, "aborted": int(sum(a["aborted"] for a in proj)),
                       "wall_s": round(t_proj, 1)},
           "reference_authors_earlier": {"agents": 30, "train": 50, "share_80_pct": 73, "wilson95_pct": [57, 90],
                                         "median_pct": 90, "train_correct_pct": 65, "train_crash_pct": 4.5,
                                         "train_false_pct": 29}}
    from harness.experiments.report import write_json
    write_json(Path(args.out), out)
    print(json.dumps({k: out[k] for k in ("verdict", "command", "protocol")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
