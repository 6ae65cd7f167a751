"""Work split into tasks (blocks of agents), run on a local process pool or a Dask cluster.

A task is a plain, JSON-able description: the profile's values (after --set), seed, an agent
table (harness.batch.agents.Agents as lists) and the version of the code that runs it.
``run_task`` runs it in one ``harness.batch.trainer.BatchTrainer``; its result is JSON. A
task's hash names its cache file ``results/<name>/tasks/<hash>.json``, so an interrupted study
resumes where it stopped and a finished task is never run twice; the hash covers the profile's
content (not its name) and ``code_version()``, so an edited profile or changed code runs again.
Since an agent's run depends only on its own seeds (harness.batch.trainer), splitting a study
into tasks, the number of workers and the scheduler never change the numbers.
"""
from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from codegen.schema import Params, load_params, load_truth, overlays_of
from harness.source_graph import Tree
from sim.cffi_build import digest

TASK_VERSION = 2          # bump when the meaning of a task's result changes
ROOT = Path(__file__).resolve().parents[2]
#: where a task's code starts: run_task's imports reach the batch trainer, its C loops, the generated
#: core and the plant (harness.source_graph follows them)
TASK_MODULES = ("harness.experiments.tasks",)


#: a worker is one process per core: numpy's BLAS threads would only take CPU from the other workers
#: (OpenBLAS spins its threads after a call); set for the spawned workers unless the caller set them
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def worker_pool(n: int) -> ProcessPoolExecutor:
    """n spawned worker processes with WORKER_ENV (in the environment before they import numpy)."""
    import multiprocessing as mp

    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)
    return ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"))


def code_files(root: Path = ROOT) -> list[Path]:
    """The files a task's result depends on: every project module TASK_MODULES reach by imports,
    the C files and templates those modules build, and the headers they include
    (harness.source_graph.Tree.files_of), derived from the source so no part is forgotten."""
    return Tree(root).files_of(TASK_MODULES)


def code_digest(root: Path) -> str:
    """16 hex digits over the names and bytes of code_files(root)."""
    return digest(code_files(root), TASK_VERSION)


@lru_cache(maxsize=None)
def code_version() -> str:
    """code_digest of this tree (read once per process)."""
    return code_digest(ROOT)


@dataclass
class Task:
    """One block of agents with one plant/core configuration."""
    study: str
    profile: dict                     # the profile's values (codegen.schema.Params.to_dict)
    seed: int
    agents: dict                      # harness.batch.agents.Agents.to_dict
    slots: int = 1000
    tag: str = ""
    keep_logs: str | None = None      # folder for the decision logs as CSV (not part of the key)
    source: str = ""                  # where the profile came from (a label, not part of the key)
    code: str = field(default_factory=code_version)
    chain: str = "paper"              # BatchTrainer's chain: "paper" or "full"
    truth: dict | None = None         # chain "full": the true vehicle's profile values

    def key(self) -> str:
        extra = {} if self.chain == "paper" else {"chain": self.chain, "truth": self.truth}
        blob = json.dumps({"v": TASK_VERSION, "code": self.code, "profile": self.profile, "seed": self.seed,
                           "agents": self.agents, **extra}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def n_agents(self) -> int:
        return len(self.agents["gid"])

    def work(self) -> float:
        """Rough cost in agent-episodes (for ordering)."""
        return float(np.sum(np.asarray(self.agents["n_train"]) + np.asarray(self.agents["n_eval"])))


def split_agents(agents, block: int) -> list[dict]:
    """The agent table in blocks of at most ``block`` agents (in gid order)."""
    n = len(agents)
    return [agents.take(np.arange(i, min(i + block, n))).to_dict() for i in range(0, n, max(1, block))]


def agent_summaries(res: dict) -> dict:
    """A BatchTrainer's {gid: AgentResult} as the JSON-able per-agent summaries of a task result
    (what merge_agents joins and the studies' analyses read)."""
    out = {}
    for gid, r in res.items():
        out[str(gid)] = {
            "q": r.q.tolist(), "greedy": r.greedy.tolist(),
            "train_reward": r.train_reward.tolist(), "train_outcome": r.train_outcome.tolist(),
            "eval_reward": r.eval_reward.tolist(), "eval_outcome": r.eval_outcome.tolist(),
            "eval_visits": r.eval_visits.tolist(), "eval_save_state": r.eval_save_state.tolist(),
            "last_change": int(r.last_change), "mean_q": np.round(r.mean_q, 6).tolist(),
            "policy_changes": r.policy_changes.tolist(), "ticks": int(r.ticks)}
    return out


def run_task(task: Task) -> dict:
    """Run one task (in whatever process); JSON-able result {gid: per-agent summary}."""
    import time

    from harness.batch.agents import Agents
    from harness.batch.trainer import BatchTrainer

    c0 = time.process_time()
    params = Params(task.profile, task.source)
    agents = Agents.from_dict(task.agents)
    logs = None if task.keep_logs is None else Path(task.keep_logs) / task.study
    truth = None if task.truth is None else Params(task.truth, "truth")
    tr = BatchTrainer(params, agents, seed=task.seed, n_slots=task.slots, keep_logs=logs, chain=task.chain,
                      truth=truth)
    out = agent_summaries(tr.run())
    # process CPU seconds per phase of the trainer (BatchTrainer.cpu) and of the whole task
    cpu = {k: round(v, 3) for k, v in tr.cpu.items()}
    cpu["task"] = round(time.process_time() - c0, 3)
    return {"key": task.key(), "study": task.study, "tag": task.tag, "agents": out,
            "slot_ticks": int(tr.ticks) * int(tr.n), "agent_ticks": int(tr.agent_ticks), "wall_s": tr.wall,
            "cpu_s": cpu, "agent_episodes": int(task.work())}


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

    def _path(self, task: Task, cache_dir: Path | None = None) -> Path:
        return Path(cache_dir or self.cache_dir) / task.study / "tasks" / f"{task.key()}.json"

    def _cached(self, task: Task, cache_dir: Path | None = None) -> dict | None:
        """The task's stored result, or None (not run yet, or a torn write, removed)."""
        p = self._path(task, cache_dir)
        if not p.is_file():
            return None
        try:
            res = json.loads(p.read_text())
        except json.JSONDecodeError:
            p.unlink()   # a torn write: run it again
            return None
        self.stats["tasks_cached"] += 1
        return res

    def run(self, tasks: Iterable[Task], desc: str = "tasks") -> list[dict]:
        tasks = list(tasks)
        results: list[dict | None] = [None] * len(tasks)
        todo = []
        for i, t in enumerate(tasks):
            results[i] = self._cached(t)
            if results[i] is None:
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

    def _store(self, task: Task, res: dict, cache_dir: Path | None = None) -> None:
        p = self._path(task, cache_dir)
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
        with worker_pool(min(n, len(tasks))) as ex:
            futs = {ex.submit(run_task, t): i for t, i in zip(tasks, ids)}
            for f in as_completed(futs):
                yield futs[f], f.result()


    def run_jobs(self, jobs: Iterable["Job"], desc: str = "tasks") -> None:
        """Every task of ``jobs``, and of the jobs their ``then`` returns, on one pool (one Dask
        cluster), into the cache: no core idles between the parts of a study, and one pool starts.

        A worker takes, of the tasks ready, first those of a job with a follow-up (they unlock
        work), then the longest (``Task.work``), so that the short ones fill the end. A job's
        ``then`` runs (in this process) as soon as its last task is done. The tasks and their
        results are the ones ``run`` gives; only the order in which they run differs."""
        from tqdm import tqdm

        bar = tqdm(total=0, desc=desc, unit="agent", disable=not self.progress, smoothing=0.05)
        ready: list[tuple] = []          # (priority, sequence, task, job state, index)
        seq = iter(range(1 << 62))

        def add(job: Job) -> None:
            st = {"job": job, "results": [None] * len(job.tasks), "left": len(job.tasks)}
            if not job.tasks:
                follow(st)
            for i, t in enumerate(job.tasks):
                res = self._cached(t, job.cache_dir)
                if res is not None:
                    done(st, i, res)
                else:
                    ready.append(((job.then is None, -t.work()), next(seq), t, st, i))
                    bar.total += t.n_agents()
            bar.refresh()

        def done(st: dict, i: int, res: dict) -> None:
            st["results"][i] = res
            st["left"] -= 1
            if st["left"] == 0:
                follow(st)

        def follow(st: dict) -> None:
            if st["job"].then is not None:
                for j in st["job"].then(st["results"]):
                    add(j)

        def finished(t: Task, st: dict, i: int, res: dict) -> None:
            self._store(t, res, st["job"].cache_dir)
            self.stats["tasks_run"] += 1
            self._count(res)
            bar.update(t.n_agents())
            done(st, i, res)

        for j in jobs:
            add(j)
        n = self.workers or os.cpu_count() or 1

        def take():
            ready.sort(key=lambda r: r[:2])
            return ready.pop(0)[2:]
        if self.scheduler is not None:
            self._run_jobs_dask(ready, take, finished)
        elif n == 1:
            while ready:
                t, st, i = take()
                finished(t, st, i, run_task(t))
        else:
            with worker_pool(n) as ex:
                running: dict = {}
                while ready or running:
                    while ready and len(running) < n:   # n in flight: a task released later can go first
                        t, st, i = take()
                        running[ex.submit(run_task, t)] = (t, st, i)
                    fin, _ = wait(running, return_when=FIRST_COMPLETED)
                    for f in fin:
                        t, st, i = running.pop(f)
                        finished(t, st, i, f.result())
        bar.close()

    def _run_jobs_dask(self, ready: list, take, finished) -> None:
        """run_jobs on the Dask cluster: every ready task submitted at once, with its priority."""
        from dask.distributed import Client, wait as dask_wait

        client = self.scheduler if isinstance(self.scheduler, Client) else Client(str(self.scheduler))
        try:
            running: dict = {}
            while ready or running:
                while ready:
                    rank = len(ready)
                    t, st, i = take()
                    running[client.submit(run_task, t, pure=False, priority=rank)] = (t, st, i)
                fin, _ = dask_wait(list(running), return_when="FIRST_COMPLETED")
                for f in fin:
                    t, st, i = running.pop(f)
                    finished(t, st, i, f.result())
        finally:
            if not isinstance(self.scheduler, Client):
                client.close()


@dataclass
class Job:
    """Tasks for ``Runner.run_jobs`` with their cache folder (the ``--out`` of the study that
    reads them) and what follows: ``then(results)`` (in task order) -> more jobs."""
    tasks: list[Task]
    cache_dir: Path
    then: Callable[[list[dict]], list["Job"]] | None = None


def merge_agents(results: list[dict]) -> dict[int, dict]:
    """{gid: agent summary} over task results."""
    out: dict[int, dict] = {}
    for r in results:
        for g, a in r["agents"].items():
            out[int(g)] = a
    return out


def params_of(args, extra: dict | None = None) -> Params:
    """The profile of a study with its --overlay files, then its --set changes (and ``extra``)."""
    ch = {**(getattr(args, "changes", None) or {}), **(extra or {})}
    from sim.task_world import with_law
    p = load_params(args.params, overlays_of(args))
    return with_law(p.replace(**ch) if ch else p)      # a ceiling's or wall's law in the cache key


def truth_of(args) -> Params:
    """--chain full: the true vehicle's profile (--truth, default <params>_truth)."""
    return load_truth(args.params, args.truth)


def runner_of(args) -> Runner:
    """The task runner of a study's command line (workers, scheduler, progress bar)."""
    return Runner(Path(args.out), workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)


def tasks_for(study: str, args, agents, params: Params, seed: int | None = None, tag: str = "") -> list[Task]:
    """The agents of a study as tasks for ``Runner.run``, on profile ``params``."""
    # a multiple of the workers in tasks of at most --block agents: no core idles at the end
    workers = args.workers or os.cpu_count() or 1
    n_tasks = -(-max(-(-len(agents) // max(1, args.block)), 1) // workers) * workers
    block = max(1, -(-len(agents) // n_tasks))
    chain = getattr(args, "chain", "paper")
    truth = truth_of(args).to_dict() if chain == "full" else None
    return [Task(study, params.to_dict(), args.seed if seed is None else seed, a, slots=args.slots, tag=tag,
                 keep_logs=getattr(args, "keep_logs", None), source=params.source, chain=chain, truth=truth)
            for a in split_agents(agents, block)]
