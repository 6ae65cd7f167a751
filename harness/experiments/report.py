"""REPORT.md helpers: our number (or its mean and spread over seeds) next to the paper's, with the
tolerance fixed in published.py and PASS/MISS."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harness.experiments.published import BY_KEY, judge


def fmt(v, nd: int = 1) -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{nd}f}"


def over_seeds(values: list) -> dict:
    """Mean, spread (sample sd), range of one headline over seeds; ``missing``: seeds where the
    criterion was met nowhere (None)."""
    ok = np.array([float(v) for v in values if v is not None and v == v])
    return {"values": list(values), "n": len(values), "missing": len(values) - len(ok),
            "mean": float(ok.mean()) if len(ok) else None,
            "sd": float(ok.std(ddof=1)) if len(ok) > 1 else None,
            "min": float(ok.min()) if len(ok) else None, "max": float(ok.max()) if len(ok) else None}


def seeded_verdict(key: str, values: list) -> tuple[str, str, str]:
    """(ours, paper (accepted), verdict) of a claim over seeds: MISS when any seed never met the
    criterion; a categorical claim (rule equal) must hold in every seed; else the mean is judged."""
    st = over_seeds(values)
    if BY_KEY[key].rule == "equal":
        paper, _ = judge(key, BY_KEY[key].value)
        ok = st["missing"] == 0 and all(judge(key, v)[1] == "PASS" for v in values)
        return ", ".join(fmt(v, 0) for v in values), paper, "PASS" if ok else "MISS"
    paper, verdict = judge(key, st["mean"])
    if st["missing"]:
        verdict = "MISS"
    if st["n"] == 1:
        return ("never met" if st["missing"] else fmt(values[0])), paper, verdict
    if st["mean"] is None:
        return f"never met (in {st['n']} of {st['n']} seeds)", paper, verdict
    ours = f"{fmt(st['mean'])} ± {fmt(st['sd'])} ({fmt(st['min'])}..{fmt(st['max'])})"
    if st["missing"]:
        ours += f"; never met in {st['missing']} of {st['n']} seeds"
    return ours, paper, verdict


def comparison_table(rows: list[tuple[str, str, object]]) -> str:
    """rows: (label, claim key, our value, or a list of one value per seed) -> markdown table."""
    out = ["| quantity | ours | paper (accepted range) | verdict | source |", "|---|---|---|---|---|"]
    for label, key, ours in rows:
        values = list(ours) if isinstance(ours, (list, tuple)) else [ours]
        o, paper, verdict = seeded_verdict(key, values)
        out.append(f"| {label} | {o} | {paper} | {verdict} | {BY_KEY[key].source} |")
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
            + (f", changes {args.changes}" if getattr(args, "changes", None) else "")
            + (f"; full chain (true vehicle {args.truth or str(args.params) + '_truth'}, the core's own estimate)"
               if getattr(args, "chain", "paper") == "full" else "") + ".")


def out_dir(args, name: str) -> Path:
    """A part's folder: <parts_out or out>/<name>. ``parts_out`` (a task study over seeds) moves a seed's
    files apart while its task cache stays in ``out`` (the runner's), shared by the seeds: a task's
    cache key holds its seed."""
    d = Path(getattr(args, "parts_out", None) or args.out) / name
    d.mkdir(parents=True, exist_ok=True)
    return d
