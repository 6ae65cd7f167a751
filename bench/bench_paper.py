"""Benchmark of `make paper`: the whole study's wall time on an idle 2-core machine, estimated
from a representative fraction (or measured end to end with --full).

The fraction is the study itself with every part at 1/--divide of its agents (100 -> 10 agents
per part, level, N and variant, 10 -> 1 per grid set, 100 -> 10 evaluation blocks) and the full
episode counts, run as `make paper` runs it (harness.experiments.paper.jobs on one pool). Every
task reports its process CPU time, split into phases (harness.batch.trainer.BatchTrainer.cpu:
C ticks, steps, critic, per-agent results, next policies). Process CPU time, not wall time:
other programs share the machine while it runs.

Estimate, per part: CPU seconds per agent-episode of the fraction x the part's agent-episodes in
the full study (counted from the study's own task lists at --seeds, plus --extra-headlines more
seeds' headline experiments, e.g. the reconciled configuration). Then the full study's tasks
(those costs) are scheduled as Runner.run_jobs schedules them on --cores workers (a list
schedule: follow-ups released when their training ends, longest first); its makespan, plus the
main process's CPU (storing results, the analysis after the pool) scaled from the fraction, is
the estimate. Fewer agents per task means fewer slots to share a learning round's fixed Python
cost, so the fraction's CPU per agent-episode, and the estimate, err on the high side.

Writes bench/results/paper.json.
"""
from __future__ import annotations

import argparse
import copy
import heapq
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PHASES = ("ticks", "steps", "critic", "results", "send")


def study_args(argv: list[str]):
    """`python -m harness experiments paper ARGV` as harness.experiments.cli._main prepares them."""
    from codegen.schema import parse_changes, profile_from_args
    from harness.experiments.cli import parser

    a = parser().parse_args(["paper", *argv])
    a.changes = parse_changes(a.set_)
    profile_from_args(a)
    a.workers = a.workers or os.cpu_count() or 1
    return a


def part_of(study: str) -> str:
    """The part of `make paper` a task's study belongs to (the REPORT's sections)."""
    if study.startswith("variants/"):
        return "snr_variants" if study.endswith("_snr") else "variants"
    return study


def full_study(seeds: int, extra_headlines: int, cores: int) -> tuple[list, dict]:
    """The full study's jobs as (part, [task work in agent-episodes], follow-up) trees, and its
    agent-episodes per part; extra_headlines more seeds count their headline experiments only
    (the grid and the variants run once). A follow-up's size is known before its training runs:
    an evaluation is blocks x per_block greedy episodes; the grid's continued training has the
    tasks of its initial training."""
    from codegen.schema import load_params
    from harness.batch.agents import Agents
    from harness.experiments import paper
    from harness.experiments.tasks import tasks_for

    a = study_args(["--seeds", str(seeds + extra_headlines), "--workers", str(cores), "--out", "/nonexistent"])
    p = load_params(a.params)
    ev_work = [t.work() for t in tasks_for("evaluate", a, Agents.table1(list(range(a.blocks)), 0, a.per_block, p), p)]
    trees, works_of = [], {}
    for j in paper.jobs(a, set(paper.PARTS)):
        part = part_of(j.tasks[0].study)
        works = [t.work() for t in j.tasks]
        follow = None
        if j.then is not None:
            follow = ("grid", works_of["grid"], None) if part == "grid" else \
                ("evaluate" if part == "train" else "variants", ev_work, None)
        works_of.setdefault(part, works)     # the grid: its initial training comes first (paper.jobs)
        trees.append((part, works, follow))
    per_part: dict = {}

    def count(tree):
        part, works, follow = tree
        per_part[part] = per_part.get(part, 0.0) + sum(works)
        if follow:
            count(follow)
    for t in trees:
        count(t)
    return trees, per_part


def schedule(trees: list, cost: dict, cores: int) -> float:
    """Makespan [s] of Runner.run_jobs's list schedule on `cores` workers: tasks of jobs with a
    follow-up first, then the longest; a follow-up released when its job's last task ends."""
    ready = []                     # (priority, seq, seconds, job id)
    jobs = {}
    seq = 0

    def add(tree):
        nonlocal seq
        part, works, follow = tree
        jid = len(jobs)
        jobs[jid] = [len(works), follow]
        for w in works:
            seq += 1
            ready.append(((follow is None, -w), seq, w * cost[part], jid))
    for t in trees:
        add(t)
    now, running = 0.0, []         # heap of (end time, job id)
    while ready or running:
        ready.sort()
        while ready and len(running) < cores:
            _, _, sec, jid = ready.pop(0)
            heapq.heappush(running, (now + sec, jid))
        now, jid = heapq.heappop(running)
        jobs[jid][0] -= 1
        if jobs[jid][0] == 0 and jobs[jid][1]:
            add(jobs[jid][1])
    return now


def measure_fraction(divide: int, workers: int) -> dict:
    """Run the study at 1/divide of its agents on one pool; per part: CPU, agent-episodes, phases."""
    from harness.experiments import paper
    from harness.experiments.tasks import runner_of

    with tempfile.TemporaryDirectory() as d:
        a = study_args(["--agents", str(100 // divide), "--grid-agents", str(max(1, 10 // divide)),
                        "--snr-variant-agents", str(max(1, 25 // divide)), "--blocks", str(100 // divide),
                        "--workers", str(workers), "--out", d, "--no-progress"])
        c0, w0 = time.process_time(), time.perf_counter()
        runner_of(a).run_jobs(paper.jobs(a, set(paper.PARTS)), desc="fraction")
        main_pool_cpu, pool_wall = time.process_time() - c0, time.perf_counter() - w0
        c1 = time.process_time()
        b = copy.copy(a)
        paper.run(b)                 # the analysis after the pool (every task cached now)
        main_after_cpu = time.process_time() - c1
        parts: dict = {}
        for f in Path(d).rglob("tasks/*.json"):
            r = json.loads(f.read_text())
            p = parts.setdefault(part_of(r["study"]), {"tasks": 0, "agent_episodes": 0, "agent_steps": 0,
                                                        "cpu_s": 0.0, **{k: 0.0 for k in PHASES}})
            p["tasks"] += 1
            p["agent_episodes"] += r["agent_episodes"]
            p["agent_steps"] += r["agent_ticks"]
            p["cpu_s"] += r["cpu_s"]["task"]
            for k in PHASES:
                p[k] += r["cpu_s"][k]
    return {"parts": parts, "main_pool_cpu_s": main_pool_cpu, "main_after_cpu_s": main_after_cpu,
            "pool_wall_s": pool_wall, "args": {"agents": a.agents, "grid_agents": a.grid_agents,
                                               "snr_variant_agents": a.snr_variant_agents, "blocks": a.blocks}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--divide", type=int, default=10, help="the fraction: 1/DIVIDE of every part's agents (default 10)")
    ap.add_argument("--seeds", type=int, default=5, help="seeds of the study to estimate (default 5)")
    ap.add_argument("--extra-headlines", type=int, default=1,
                    help="more seeds' headline experiments counted (default 1: the reconciled configuration)")
    ap.add_argument("--cores", type=int, default=2, help="cores of the idle machine estimated (default 2)")
    ap.add_argument("--workers", type=int, default=None, help="workers of the fraction's run (default all cores)")
    ap.add_argument("--budget", type=float, default=1800.0, help="wall-time budget [s] (default 1800)")
    ap.add_argument("--full", action="store_true", help="run `make paper PAPER_SEEDS=SEEDS` end to end instead")
    args = ap.parse_args(argv)
    machine = {"platform": platform.platform(), "cores": os.cpu_count(), "python": platform.python_version()}
    if args.full:
        t = time.perf_counter()
        subprocess.run(["make", "paper", f"PAPER_SEEDS={args.seeds}"], cwd=ROOT, check=True)
        wall = time.perf_counter() - t
        out = {"name": "paper", "value": round(wall, 1), "unit": "s (measured wall time of make paper)",
               "command": f"python bench/bench_paper.py --full --seeds {args.seeds}", "machine": machine,
               "seeds": args.seeds, "target_s": args.budget, "meets_target": bool(wall <= args.budget)}
    else:
        fr = measure_fraction(args.divide, args.workers or os.cpu_count() or 1)
        trees, full = full_study(args.seeds, args.extra_headlines, args.cores)
        parts = fr["parts"]
        cost = {p: v["cpu_s"] / v["agent_episodes"] for p, v in parts.items()}
        cpu_full = {p: cost[p] * full[p] for p in full}
        frac_ae = sum(v["agent_episodes"] for v in parts.values())
        scale = sum(full.values()) / frac_ae
        main_cpu = (fr["main_pool_cpu_s"] + fr["main_after_cpu_s"]) * scale   # grows with the results' size
        total_cpu = sum(cpu_full.values()) + main_cpu
        span = schedule(trees, cost, args.cores)
        bound = sum(cpu_full.values()) / args.cores
        est = span + main_cpu / args.cores
        frac_cpu = sum(v["cpu_s"] for v in parts.values())
        out = {
            "name": "paper", "value": round(est, 1),
            "unit": f"s (estimated wall time of make paper PAPER_SEEDS={args.seeds} on an idle {args.cores}-core machine)",
            "command": f"python bench/bench_paper.py --divide {args.divide} --seeds {args.seeds} "
                       f"--extra-headlines {args.extra_headlines}",
            "machine": machine, "seeds": args.seeds, "extra_headlines": args.extra_headlines, "cores": args.cores,
            "target_s": args.budget, "meets_target": bool(est <= args.budget),
            "fraction": {**fr["args"], "divide": args.divide, "agent_episodes": frac_ae, "cpu_s": round(frac_cpu, 1),
                         "pool_wall_s": round(fr["pool_wall_s"], 1),
                         "main_process_cpu_s": round(fr["main_pool_cpu_s"] + fr["main_after_cpu_s"], 1)},
            "per_part": {p: {"agent_episodes_fraction": v["agent_episodes"],
                             "cpu_us_per_agent_episode": round(1e6 * cost[p], 1),
                             "agent_steps_per_cpu_s": round(v["agent_steps"] / v["cpu_s"]),
                             "mean_episode_ticks": round(v["agent_steps"] / v["agent_episodes"], 1),
                             "phases_pct": {k: round(100 * v[k] / v["cpu_s"], 1) for k in PHASES},
                             "agent_episodes_study": int(full.get(p, 0)),
                             "cpu_s_study": round(cpu_full.get(p, 0.0), 1)} for p, v in sorted(parts.items())},
            "study_agent_episodes": int(sum(full.values())),
            "study_cpu_s": round(total_cpu, 1),
            "lower_bound_s": round(bound, 1), "schedule_makespan_s": round(span, 1),
            "scheduling_efficiency": round(bound / span, 4),
            "main_process_cpu_s_study": round(main_cpu, 1),
            "note": "process CPU per agent-episode of each part at 1/divide of the agents and full episode counts, "
                    "times the study's agent-episodes per part; scheduled on the cores as Runner.run_jobs does "
                    "(value = makespan + the main process's CPU / cores); every task's CPU includes its start "
                    "(profile, trainer, result JSON). A machine shared with other programs runs longer."}
    p = ROOT / "bench" / "results" / "paper.json"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
