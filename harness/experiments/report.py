"""REPORT.md helpers: our number next to the paper's, with the tolerance and PASS/MISS."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harness.experiments.published import PAPER, judge


def fmt(v, nd: int = 1) -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{nd}f}"


def comparison_table(rows: list[tuple[str, str, float | None]]) -> str:
    """rows: (label, PAPER key, our value) -> markdown table."""
    out = ["| quantity | ours | paper (tolerance) | verdict | source |", "|---|---|---|---|---|"]
    for label, key, ours in rows:
        paper, verdict = judge(key, ours)
        out.append(f"| {label} | {fmt(ours)} | {paper} | {verdict} | {PAPER[key][3]} |")
    return "\n".join(out)


def write_json(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, default=_default))
    return path


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(type(o))


def write_csv(path: Path, header: list[str], rows) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [",".join(header)] + [",".join(fmt(x, 4) if isinstance(x, float) else str(x) for x in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def scale_note(args) -> str:
    return (f"Scale: {args.agents} agents, {args.episodes} training episodes, {args.eval_episodes} greedy "
            f"evaluation episodes per agent, seed {args.seed}, profile {args.params}"
            + (f", changes {args.changes}" if getattr(args, "changes", None) else "") + ".")


def out_dir(args, name: str) -> Path:
    d = Path(args.out) / name
    d.mkdir(parents=True, exist_ok=True)
    return d
