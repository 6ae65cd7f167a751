"""Benchmark of `make paper`: the whole study's wall time on an idle 2-core machine, estimated
from a representative sample (or measured end to end with --full).

The sample: one full-size task of each kind of work in the study (train, evaluate, snr,
episodes, grid), with as many agents as the study's largest task of that part but drawn evenly
across all of the part's agents (every noise level, training length, grid set), full episode
counts, run as `make paper` runs them (Runner.run_jobs; the evaluation of the sample's top
policy after its training). Every task reports its process CPU time, split into phases
(harness.batch.trainer.BatchTrainer.cpu: C ticks, steps, critic, per-agent results, next
policies). Process CPU time, not wall time: other programs share the machine while it runs.

Estimate: CPU seconds per agent-episode of each kind x the agent-episodes of the full study's
tasks (its own task lists at --seeds, plus --extra-headlines more seeds' headline experiments,
e.g. the reconciled configuration; the variants at the cost of train / evaluate / snr, the
grid's continued training at its initial training's). Those tasks are then scheduled as
Runner.run_jobs schedules them on --cores workers (follow-ups released when their training
ends, longest first): the makespan. Added: the main process's CPU shared with the workers,
/ cores: a tiny run of the whole study at --seeds (1 agent, few episodes: its fixed costs,
figures and reports) plus the result JSON written and read, per agent-episode of the sample.

Writes bench/results/paper.json.
"""
from __future__ import annotations

import argparse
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


#: the kind of work whose sample's cost a part's training tasks are counted at
KIND = {"train": "train", "evaluate": "evaluate", "snr": "snr", "episodes": "episodes", "grid": "grid",
        "variants": "train", "snr_variants": "snr"}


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
            follow = ("grid", "grid", works_of["grid"], None) if part == "grid" else \
                ("evaluate" if part == "train" else "variants", "evaluate", ev_work, None)
        works_of.setdefault(part, works)     # the grid: its initial training comes first (paper.jobs)
        trees.append((part, KIND[part], works, follow))
    per_part: dict = {}

    def count(tree):
        part, kind, works, follow = tree
        key = (part, kind)
        per_part[key] = per_part.get(key, 0.0) + sum(works)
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
        part, kind, works, follow = tree
        jid = len(jobs)
        jobs[jid] = [len(works), follow]
        for w in works:
            seq += 1
            ready.append(((follow is None, -w), seq, w * cost[kind], jid))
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


def sample_jobs(a) -> list:
    """The sample (module docstring): per kind of work, one task like the part's largest, its
    agents drawn evenly from all of the part's agents; the training's top policy then evaluated."""
    import numpy as np

    from harness.batch.agents import Agents
    from harness.experiments import evaluate, paper, train
    from harness.experiments.tasks import Job, Task, merge_agents, params_of

    def spread(tasks) -> Task:
        ag = Agents.concat([Agents.from_dict(t.agents) for t in tasks])
        n = max(t.n_agents() for t in tasks)
        t0 = tasks[0]
        return Task(t0.study, t0.profile, t0.seed, ag.take(np.arange(n) * len(ag) // n).to_dict(), t0.slots, t0.tag)

    def then(results):
        policy = train.analyse(merge_agents(results), params_of(a))["top_policy"]
        return [Job(evaluate.evaluate_tasks(a, policy, a.blocks, a.per_block)[:1], Path(a.out))]
    out, seen = [], set()
    for j in paper.jobs(a, {"train", "snr", "episodes", "grid"}):
        kind = part_of(j.tasks[0].study)
        if kind not in seen:
            seen.add(kind)
            out.append(Job([spread(j.tasks)], Path(a.out), then if kind == "train" else None))
    return out


def schedule_parts_in_turn(trees: list, cost: dict, cores: int) -> float:
    """Makespan [s] of the same tasks part after part, each on its own pool (longest first), a
    follow-up after its training: how `paper` ran before Runner.run_jobs."""
    total = 0.0
    for part, kind, works, follow in trees:
        while True:
            free = [0.0] * cores
            for w in sorted(works, reverse=True):
                free[free.index(min(free))] += w * cost[kind]
            total += max(free)
            if follow is None:
                break
            part, kind, works, follow = follow
    return total


def measure_sample(workers: int) -> dict:
    """Run the sample; per kind: CPU, agent-episodes, steps, phases; and the CPU of writing and
    reading its result JSON (the main process's share that grows with the study)."""
    from harness.experiments.tasks import runner_of

    with tempfile.TemporaryDirectory() as d:
        a = study_args(["--workers", str(workers), "--out", d, "--no-progress"])
        w0 = time.perf_counter()
        runner_of(a).run_jobs(sample_jobs(a), desc="sample")
        wall = time.perf_counter() - w0
        kinds: dict = {}
        c0 = time.process_time()
        files = list(Path(d).rglob("tasks/*.json"))
        for f in files:
            r = json.loads(f.read_text())
            json.dumps(r)
            k = kinds.setdefault(part_of(r["study"]), {"tasks": 0, "agents": 0, "agent_episodes": 0, "agent_steps": 0,
                                                        "cpu_s": 0.0, **{p: 0.0 for p in PHASES}})
            k["tasks"] += 1
            k["agents"] += len(r["agents"])
            k["agent_episodes"] += r["agent_episodes"]
            k["agent_steps"] += r["agent_ticks"]
            k["cpu_s"] += r["cpu_s"]["task"]
            for p in PHASES:
                k[p] += r["cpu_s"][p]
        json_cpu = time.process_time() - c0
    return {"kinds": kinds, "wall_s": wall, "json_cpu_s_per_agent_episode":
            json_cpu / sum(k["agent_episodes"] for k in kinds.values())}


def measure_main_fixed(seeds: int, workers: int) -> float:
    """The main process's CPU of the whole study at --seeds with 1 agent and few episodes per
    part (its fixed costs: task lists, analyses, figures, reports, one pool)."""
    from harness.experiments import paper

    with tempfile.TemporaryDirectory() as d:
        a = study_args(["--seeds", str(seeds), "--agents", "1", "--episodes", "20", "--eval-episodes", "5",
                        "--ns", "5", "10", "--grid-agents", "1", "--sets", "10", "--snr-variant-agents", "1",
                        "--blocks", "1", "--per-block", "5", "--workers", str(workers), "--out", d, "--no-progress"])
        c0 = time.process_time()
        paper.run(a)
        return time.process_time() - c0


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
        workers = args.workers or os.cpu_count() or 1
        sm = measure_sample(workers)
        fixed = measure_main_fixed(args.seeds + args.extra_headlines, workers)
        trees, full = full_study(args.seeds, args.extra_headlines, args.cores)
        kinds = sm["kinds"]
        cost = {k: v["cpu_s"] / v["agent_episodes"] for k, v in kinds.items()}
        study_ae = sum(full.values())
        per_part: dict = {}
        for (part, kind), ae in full.items():
            p = per_part.setdefault(part, {"agent_episodes": 0, "cpu_s": 0.0})
            p["agent_episodes"] += int(ae)
            p["cpu_s"] = round(p["cpu_s"] + ae * cost[kind], 1)
        workers_cpu = sum(v["cpu_s"] for v in per_part.values())
        main_cpu = fixed + sm["json_cpu_s_per_agent_episode"] * study_ae
        span = schedule(trees, cost, args.cores)
        in_turn = schedule_parts_in_turn(trees, cost, args.cores)
        bound = workers_cpu / args.cores
        est = span + main_cpu / args.cores
        out = {
            "name": "paper", "value": round(est, 1),
            "unit": f"s (estimated wall time of make paper PAPER_SEEDS={args.seeds} on an idle {args.cores}-core machine)",
            "command": f"python bench/bench_paper.py --seeds {args.seeds} --extra-headlines {args.extra_headlines}",
            "machine": machine, "seeds": args.seeds, "extra_headlines": args.extra_headlines, "cores": args.cores,
            "target_s": args.budget, "meets_target": bool(est <= args.budget),
            "sample": {k: {"agents": v["agents"], "agent_episodes": v["agent_episodes"], "cpu_s": round(v["cpu_s"], 1),
                           "cpu_us_per_agent_episode": round(1e6 * cost[k], 1),
                           "agent_steps_per_cpu_s": round(v["agent_steps"] / v["cpu_s"]),
                           "agent_steps_per_tick_cpu_s": round(v["agent_steps"] / v["ticks"]),
                           "mean_episode_ticks": round(v["agent_steps"] / v["agent_episodes"], 1),
                           "phases_pct": {p: round(100 * v[p] / v["cpu_s"], 1) for p in PHASES}}
                       for k, v in sorted(kinds.items())},
            "sample_wall_s": round(sm["wall_s"], 1),
            "study_per_part": per_part, "study_agent_episodes": int(study_ae),
            "workers_cpu_s": round(workers_cpu, 1), "main_process_cpu_s": round(main_cpu, 1),
            "main_process_fixed_cpu_s": round(fixed, 1),
            "lower_bound_s": round(bound, 1), "schedule_makespan_s": round(span, 1),
            "scheduling_efficiency": round(bound / span, 4),
            "parts_in_turn_makespan_s": round(in_turn, 1),
            "note": "value = makespan of the study's tasks (CPU per agent-episode of the sample's kind) on the cores "
                    "as Runner.run_jobs schedules them + the main process's CPU / cores; each task's CPU includes "
                    "its start (profile, trainer, result JSON). A machine shared with other programs runs longer; "
                    "CPU times measured on a loaded machine run high (shared caches)."}
    from harness.experiments.report import write_json
    write_json(ROOT / "bench" / "results" / "paper.json", out)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
