"""Work split into tasks (blocks of agents), run on a local process pool or a Dask cluster.

A task is a plain, JSON-able description: profile, parameter changes (section__key), seed
and an agent table (harness.batch.agents.Agents as lists). ``run_task`` runs it in one
``harness.batch.trainer.BatchTrainer``; its result is JSON. A task's hash names its cache file
``results/<name>/tasks/<hash>.json``, so an interrupted study resumes where it stopped and
a finished task is never run twice. Since an agent's run depends only on its own seeds
(harness.batch), splitting a study into tasks, the number of workers and the scheduler never
change the numbers.
"""
from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from codegen.schema import load_params

TASK_VERSION = 1          # bump when the meaning of a task's result changes
AGENT_KEYS = ("gid", "n_train", "n_eval", "sigma", "lambda_", "eps_step", "alpha0", "eps_episode0",
              "alpha_k", "schedule_n")


@dataclass
class Task:
    """One block of agents with one plant/core configuration."""
    study: str
    profile: str
    changes: dict
    seed: int
    agents: dict                      # AGENT_KEYS -> lists; optional "q0" (n, 27, 3) lists
    slots: int = 1000
    tag: str = ""
    keep_logs: str | None = None      # folder for the decision logs as CSV (not part of the key)

    def key(self) -> str:
        blob = json.dumps({"v": TASK_VERSION, "profile": self.profile, "changes": self.changes, "seed": self.seed,
                           "agents": self.agents}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def n_agents(self) -> int:
        return len(self.agents["gid"])

    def work(self) -> float:
        """Rough cost in agent-episodes (for ordering)."""
        return float(np.sum(np.asarray(self.agents["n_train"]) + np.asarray(self.agents["n_eval"])))


def agents_dict(agents) -> dict:
    d = {k: np.asarray(getattr(agents, k)).tolist() for k in AGENT_KEYS}
    if agents.q0 is not None:
        d["q0"] = np.asarray(agents.q0).round(12).tolist()
    return d


def split_agents(agents, block: int) -> list[dict]:
    """The agent table in blocks of at most ``block`` agents (in gid order)."""
    n = len(agents)
    return [agents_dict(agents.take(np.arange(i, min(i + block, n)))) for i in range(0, n, max(1, block))]


def run_task(task: Task) -> dict:
    """Run one task (in whatever process); JSON-able result {gid: per-agent summary}."""
    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer

    params = load_params(task.profile)
    if task.changes:
        params = params.replace(**task.changes)
    a = task.agents
    agents = Agents(**{k: np.asarray(a[k]) for k in AGENT_KEYS}, q0=None if "q0" not in a else np.asarray(a["q0"]))
    logs = None if task.keep_logs is None else Path(task.keep_logs) / task.study
    tr = BatchTrainer(params, agents, seed=task.seed, n_slots=task.slots, keep_logs=logs)
    res = tr.run()
    out = {}
    for gid, r in res.items():
        out[str(gid)] = {
            "q": r.q.tolist(), "greedy": r.greedy.tolist(),
            "train_reward": r.train_reward.tolist(), "train_outcome": r.train_outcome.tolist(),
            "eval_reward": r.eval_reward.tolist(), "eval_outcome": r.eval_outcome.tolist(),
            "eval_visits": r.eval_visits.tolist(), "eval_save_state": r.eval_save_state.tolist(),
            "last_change": int(r.last_change), "mean_q": np.round(r.mean_q, 6).tolist(),
            "policy_changes": r.policy_changes.tolist(), "ticks": int(r.ticks)}
    return {"key": task.key(), "study": task.study, "tag": task.tag, "agents": out,
            "slot_ticks": int(tr.ticks) * int(tr.n), "agent_ticks": int(tr.agent_ticks), "wall_s": tr.wall}


@dataclass
class Runner:
    """Runs tasks with a cache: local process pool (default) or Dask (``scheduler`` address,
    or a ``dask.distributed.Client``)."""
    cache_dir: Path
    workers: int | None = None
    scheduler: object = None
    progress: bool = True
    stats: dict = field(default_factory=lambda: {"tasks_run": 0, "tasks_cached": 0, "agent_ticks": 0,
                                                 "slot_ticks": 0, "task_wall_s": 0.0})

    def _path(self, task: Task) -> Path:
        return Path(self.cache_dir) / task.study / "tasks" / f"{task.key()}.json"

    def run(self, tasks: Iterable[Task], desc: str = "tasks") -> list[dict]:
        tasks = list(tasks)
        results: list[dict | None] = [None] * len(tasks)
        todo = []
        for i, t in enumerate(tasks):
            p = self._path(t)
            if p.is_file():
                try:
                    results[i] = json.loads(p.read_text())
                    self.stats["tasks_cached"] += 1
                    self._count(results[i], cached=True)
                    continue
                except json.JSONDecodeError:
                    p.unlink()   # a torn write: run it again
            todo.append(i)
        if todo:
            from tqdm import tqdm

            bar = tqdm(total=sum(tasks[i].n_agents() for i in todo), desc=desc, unit="agent",
                       disable=not self.progress, smoothing=0.05)
            order = sorted(todo, key=lambda i: -tasks[i].work())
            for i, res in self._execute([tasks[i] for i in order], order):
                self._store(tasks[i], res)
                results[i] = res
                self.stats["tasks_run"] += 1
                self._count(res)
                bar.update(tasks[i].n_agents())
            bar.close()
        return results  # type: ignore[return-value]

    def _count(self, res: dict, cached: bool = False) -> None:
        if not cached:
            self.stats["agent_ticks"] += res["agent_ticks"]
            self.stats["slot_ticks"] += res["slot_ticks"]
            self.stats["task_wall_s"] += res["wall_s"]

    def _store(self, task: Task, res: dict) -> None:
        p = self._path(task)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(res))
        tmp.replace(p)

    def _execute(self, tasks: list[Task], ids: list[int]):
        if self.scheduler is not None:
            from dask.distributed import Client, as_completed as dask_completed

            client = self.scheduler if isinstance(self.scheduler, Client) else Client(str(self.scheduler))
            futs = {client.submit(run_task, t, pure=False): i for t, i in zip(tasks, ids)}
            try:
                for f in dask_completed(futs):
                    yield futs[f], f.result()
            finally:
                if not isinstance(self.scheduler, Client):
                    client.close()
            return
        n = self.workers or os.cpu_count() or 1
        if n == 1 or len(tasks) == 1:
            for t, i in zip(tasks, ids):
                yield i, run_task(t)
            return
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=min(n, len(tasks)), mp_context=mp.get_context("spawn")) as ex:
            futs = {ex.submit(run_task, t): i for t, i in zip(tasks, ids)}
            for f in as_completed(futs):
                yield futs[f], f.result()


def merge_agents(results: list[dict]) -> dict[int, dict]:
    """{gid: agent summary} over task results."""
    out: dict[int, dict] = {}
    for r in results:
        for g, a in r["agents"].items():
            out[int(g)] = a
    return out


def params_of(args, extra: dict | None = None):
    """The profile of a study with its --set changes (and ``extra``): (Params, changes)."""
    ch = dict(getattr(args, "changes", {}) or {})
    ch.update(extra or {})
    p = load_params(args.profile)
    return p.replace(**ch) if ch else p, ch


def runner_of(args) -> Runner:
    """The task runner of a study's command line (workers, scheduler, progress bar)."""
    return Runner(Path(args.out), workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)


def tasks_for(study: str, args, agents, changes: dict, seed: int | None = None, tag: str = "") -> list[Task]:
    """The agents of a study as tasks for ``Runner.run``."""
    # a multiple of the workers in tasks of at most --block agents: no core idles at the end
    workers = args.workers or os.cpu_count() or 1
    n_tasks = -(-max(-(-len(agents) // max(1, args.block)), 1) // workers) * workers
    block = max(1, -(-len(agents) // n_tasks))
    return [Task(study, args.profile, changes, args.seed if seed is None else seed, a, slots=args.slots, tag=tag,
                 keep_logs=getattr(args, "keep_logs", None)) for a in split_agents(agents, block)]
