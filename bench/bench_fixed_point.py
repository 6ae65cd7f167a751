"""The fixed-point core against the float core: the same episodes flown by both (issue 19).

Each world (paper mode: Eq 18 + state noise injected; the full chain: true vehicle, sensors, the
estimator of Eq 10/12) flies the same agents twice with the batch trainer (harness.batch.trainer),
once with the float core and once with the integer-only core (numeric "fixed",
docs/fixed_point.md), same seeds: the same noise, the same exploring starts and eps draws. The
agents start from one Q table (a save low in the bins, no-action above), train a few episodes
(Watkins Q(lambda), so exploration and learning are in the loop) and fly greedy evaluations. Per
episode tick the logs give F_ext,z/m, the state and the action; per episode the outcome.

Figures: max |F_ext,z/m fixed - float| over the ticks both flew identically up to then, the share of
ticks with the same state bin and the same action, the share of episodes with the same outcome
(every episode of every agent, also after a difference: a different outcome changes the agent's
Q table and so its later episodes, which still count). Writes bench/results/fixed_point.json, the worst
episode's trace as docs/fixed_point_worst.png, then docs/fixed_point.md from the JSON
(bench/fixed_point_doc.py). Host instructions per tick (callgrind) from bench_core_callgrind.py
--numeric both when valgrind is there.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from codegen.logio import read_log  # noqa: E402
from codegen.protocol import Action  # noqa: E402
from codegen.schema import load_params  # noqa: E402

DOCS = ROOT / "docs"
OUT = ROOT / "bench" / "results" / "fixed_point.json"
PNG = DOCS / "fixed_point_worst.png"
#: the acceptance figures of issue 19
LIMITS = {"max_fext_diff": 0.005, "same_bin": 0.999, "same_action": 0.999, "same_outcome": 0.99}


def start_policy(params) -> np.ndarray:
    """Action codes per state: save in the lowest `low` bins (near the ground), no-action above."""
    from codegen.derived import derived
    d = derived(params)
    n_bins, n_states = d["n_bins"], d["n_states"]
    low = n_bins // 3
    return np.array([int(Action.SAVE) if s // 3 < low else int(Action.NO_ACTION) for s in range(n_states)])


def fly(params, numeric: str, chain: str, n_agents: int, n_train: int, n_eval: int, seed: int, logs: Path):
    """The agents' episodes with one core; returns {gid: AgentResult} (logs under ``logs``)."""
    from harness.batch.agents import Agents, q_for_policy
    from harness.batch.trainer import BatchTrainer
    q0 = np.repeat(q_for_policy(start_policy(params))[None], n_agents, axis=0)
    agents = Agents.table1(np.arange(n_agents), n_train, n_eval, params, q0=q0)
    truth = None
    if chain == "full":
        from codegen.schema import load_truth
        truth = load_truth(params.source)
    tr = BatchTrainer(params, agents, seed=seed, keep_logs=logs, chain=chain, numeric=numeric, truth=truth)
    return tr.run()


def compare(params, chain: str, n_agents: int, n_train: int, n_eval: int, seed: int) -> dict:
    """Fly both cores and compare them tick by tick and episode by episode."""
    work = Path(tempfile.mkdtemp(prefix="fixed_point_"))
    try:
        t0 = time.perf_counter()
        res = {nm: fly(params, nm, chain, n_agents, n_train, n_eval, seed, work / nm) for nm in ("float", "fixed")}
        wall = time.perf_counter() - t0
        ticks = same_bin = same_act = 0
        eps = same_out = 0
        max_diff, worst = 0.0, None
        outcomes = {"float": {}, "fixed": {}}
        per_episode = []   # [gid, episode, ticks, ticks before a different action, max |dF|, outcomes]
        for gid in sorted(res["float"]):
            a, b = res["float"][gid], res["fixed"][gid]
            out_a = list(a.train_outcome) + list(a.eval_outcome)
            out_b = list(b.train_outcome) + list(b.eval_outcome)
            for k, (oa, ob) in enumerate(zip(out_a, out_b)):
                eps += 1
                same_out += int(oa == ob)
                for nm, o in (("float", oa), ("fixed", ob)):
                    outcomes[nm][str(int(o))] = outcomes[nm].get(str(int(o)), 0) + 1
                la = read_log(work / "float" / f"agent{gid}" / f"ep{k}.csv")
                lb = read_log(work / "fixed" / f"agent{gid}" / f"ep{k}.csv")
                n = min(len(la["tick"]), len(lb["tick"]))
                sa, sb = la["state"][:n], lb["state"][:n]
                aa, ab = la["action"][:n], lb["action"][:n]
                ticks += n
                same_bin += int(np.sum((sa // 3) == (sb // 3)))   # state -1 (no decision): -1 on both
                same_act += int(np.sum(aa == ab))
                # the state signal compared while both flew the same commands (up to the first
                # different action: from there the vehicles are at different heights)
                diff_at = np.flatnonzero(aa != ab)
                m = int(diff_at[0]) if len(diff_at) else n
                d = np.abs(lb["f_ext_z"][:m] - la["f_ext_z"][:m])
                dm = float(np.max(d)) if m else 0.0
                per_episode.append([int(gid), k, n, m, round(dm, 6), int(oa), int(ob)])
                if dm >= max_diff:
                    max_diff = dm
                    worst = {"gid": int(gid), "episode": k, "outcome_float": int(oa), "outcome_fixed": int(ob),
                             "ticks": n, "same_until": m,
                             **{f"{c}_{nm}": np.round(lg[col][:n], 6).tolist() for c, col in (("z", "z"), ("f", "f_ext_z"))
                                for nm, lg in (("float", la), ("fixed", lb))}}
        return {"chain": chain, "agents": n_agents, "train": n_train, "eval": n_eval, "seed": seed,
                "episodes": eps, "ticks": ticks, "max_fext_diff": max_diff, "same_bin": same_bin / ticks,
                "same_action": same_act / ticks, "same_outcome": same_out / eps, "outcomes": outcomes,
                "wall_s": round(wall, 1), "worst": worst, "per_episode": per_episode}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def headline(params, seed: int, numeric: str, n_agents: int = 100, n_train: int = 500, n_eval: int = 100) -> dict:
    """The training study (harness.experiments.train: 100 agents x 500 episodes, 100 greedy
    evaluations each, paper mode) with one core: its share with >= 80 % correct saves and more."""
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer
    from harness.experiments import train
    from harness.experiments.tasks import agent_summaries, merge_agents
    t0 = time.perf_counter()
    ag = Agents.table1(np.arange(n_agents), n_train, n_eval, params)
    res = agent_summaries(BatchTrainer(params, ag, seed=seed, numeric=numeric).run())
    a = train.analyse(merge_agents([{"agents": res}]), params)
    return {"share_80pct_saves": a["share_80pct_saves"], "share_optimal": a["share_optimal"],
            "key_state": a["key_state"], "mean_reward": round(a["mean_reward"], 3),
            "wall_s": round(time.perf_counter() - t0, 1)}


def plot_worst(worlds: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(worlds), 1, figsize=(8, 3.2 * len(worlds)), squeeze=False)
    freq = 512.0
    for ax, (name, w) in zip(axes[:, 0], worlds.items()):
        wt = w["worst"]
        t = np.arange(wt["ticks"]) / freq
        ax.plot(t, wt["f_float"], lw=1.0, label="float core")
        ax.plot(t, wt["f_fixed"], lw=1.0, ls="--", label="fixed core")
        diff = np.abs(np.asarray(wt["f_fixed"]) - np.asarray(wt["f_float"]))
        ax2 = ax.twinx()
        ax2.plot(t, diff, color="0.6", lw=0.6, label="|difference|")
        ax2.set_ylabel("|difference| [N/kg]")
        ax.set_title(f"{name}: agent {wt['gid']} episode {wt['episode']} (the largest difference, "
                     f"{w['max_fext_diff']:.2g} N/kg)", fontsize=9)
        ax.set_xlabel("episode time [s]")
        ax.set_ylabel("F_ext,z/m [N/kg]")
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_json(out: dict, path: Path) -> None:
    """The report's JSON: indented, but each trace and the per-episode table on one line."""
    big = {}

    def slim(d):
        if isinstance(d, dict):
            return {k: (big.setdefault(f"@@{len(big)}@@", v) and f"@@{len(big) - 1}@@")
                    if k in ("per_episode", "z_float", "z_fixed", "f_float", "f_fixed") else slim(v)
                    for k, v in d.items()}
        return d
    text = json.dumps(slim(out), indent=1, sort_keys=True)
    for k, v in big.items():
        text = text.replace(f'"{k}"', json.dumps(v))
    path.write_text(text + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Fly the same episodes with the float and the fixed-point core "
                                             "(paper mode and the full chain) and write bench/results/fixed_point.json, "
                                             "docs/fixed_point_worst.png and docs/fixed_point.md.")
    ap.add_argument("--params", default="bebop1")
    ap.add_argument("--agents", type=int, default=40, help="agents per world (default 40)")
    ap.add_argument("--train", type=int, default=2, help="training episodes per agent (default 2)")
    ap.add_argument("--eval", type=int, default=1, help="greedy evaluation episodes per agent (default 1)")
    ap.add_argument("--seed", type=int, default=19)
    ap.add_argument("--worlds", default="paper,full", help="comma-separated: paper, full")
    ap.add_argument("--headline-seeds", default="", help="comma-separated seeds of the training study's headline "
                    "flown with both cores (100 agents x 500 episodes each; default none)")
    ap.add_argument("--out", default=str(OUT), help="the JSON (default bench/results/fixed_point.json)")
    a = ap.parse_args(argv)
    if a.agents < 1 or a.train < 0 or a.eval < 0 or a.train + a.eval < 1:
        ap.error("--agents >= 1 and at least one episode per agent (--train, --eval)")
    worlds = [w.strip() for w in a.worlds.split(",") if w.strip()]
    bad = [w for w in worlds if w not in ("paper", "full")]
    if bad:
        ap.error(f"--worlds {bad}: paper or full")
    from codegen.fixedpoint import report
    params = load_params(a.params)
    out = {"profile": a.params, "limits": LIMITS, "formats": report(params), "worlds": {}}
    for w in worlds:
        r = compare(params, w, a.agents, a.train, a.eval, a.seed)
        out["worlds"][w] = r
        print(f"{w}: {r['episodes']} episodes, {r['ticks']} ticks, max |dF| {r['max_fext_diff']:.3g} N/kg, "
              f"same bin {r['same_bin']:.5f}, action {r['same_action']:.5f}, outcome {r['same_outcome']:.4f} "
              f"({r['wall_s']} s)", flush=True)
    seeds = [int(x) for x in a.headline_seeds.split(",") if x.strip()]
    if seeds:
        out["headline"] = {}
        for s_ in seeds:
            out["headline"][str(s_)] = {nm: headline(params, s_, nm) for nm in ("float", "fixed")}
            print(f"headline seed {s_}: {out['headline'][str(s_)]}", flush=True)
        out["headline_committed"] = json.loads((DOCS / "paper_headline.json").read_text())["claims"]
    cg = ROOT / "bench" / "results" / "core_callgrind_fixed.json"
    if cg.is_file():
        out["callgrind"] = json.loads(cg.read_text())
    write_json(out, Path(a.out))
    plot_worst(out["worlds"], PNG if Path(a.out) == OUT else Path(a.out).with_suffix(".png"))
    from bench.fixed_point_doc import write_doc
    if Path(a.out) == OUT:
        write_doc()
    return 0


if __name__ == "__main__":
    sys.exit(main())
