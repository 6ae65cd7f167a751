"""What every experiment shares: loading the profile, building agent tables and tasks."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from codegen.schema import load_params
from harness.batch import Agents
from harness.experiments.tasks import Runner, Task, split_agents


def parse_changes(items: list[str] | None) -> dict:
    """['guidance__variant=authors', 'episode__z_expl_min=0.1'] -> dict (numbers parsed)."""
    out = {}
    for it in items or []:
        if "=" not in it or "__" not in it.split("=", 1)[0]:
            raise SystemExit(f"--set {it!r}: write section__key=value, e.g. --set guidance__variant=authors")
        k, v = it.split("=", 1)
        for conv in (int, float):
            try:
                v = conv(v)
                break
            except ValueError:
                pass
        if v in ("true", "false"):
            v = v == "true"
        out[k] = v
    return out


def params_of(args, extra: dict | None = None):
    ch = dict(getattr(args, "changes", {}) or {})
    ch.update(extra or {})
    p = load_params(args.profile)
    return p.replace(**ch) if ch else p, ch


def runner_of(args) -> Runner:
    return Runner(Path(args.out), workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)


def tasks_for(study: str, args, agents: Agents, changes: dict, seed: int | None = None, tag: str = "") -> list[Task]:
    # a multiple of the workers in tasks of at most --block agents: no core idles at the end
    workers = args.workers or os.cpu_count() or 1
    n_tasks = -(-max(-(-len(agents) // max(1, args.block)), 1) // workers) * workers
    block = max(1, -(-len(agents) // n_tasks))
    return [Task(study, args.profile, changes, args.seed if seed is None else seed, a, slots=args.slots, tag=tag,
                 keep_logs=getattr(args, "keep_logs", None)) for a in split_agents(agents, block)]


def out_dir(args, name: str) -> Path:
    d = Path(args.out) / name
    d.mkdir(parents=True, exist_ok=True)
    return d


@dataclass
class Scale:
    agents: int
    episodes: int
    eval_episodes: int
