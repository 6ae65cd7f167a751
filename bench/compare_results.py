"""Compare two `make paper` results folders (e.g. before and after a change that must not change
any number): every task's per-agent results (by study, tag and gid, whatever the task split),
every JSON (without the runner's counts and timings), CSV and REPORT.md (without the wall-time
line), with each folder's own path taken out. Exit 0 when equal, 1 when not (listing what differs).

    python bench/compare_results.py OLD_RESULTS NEW_RESULTS
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

#: what may differ between two runs of the same study: how it ran, not what it computed
DROP = {"runner", "wall_s", "cpu_s", "key", "slot_ticks", "agent_episodes"}


def clean(o):
    if isinstance(o, dict):
        return {k: clean(v) for k, v in o.items() if k not in DROP}
    return [clean(v) for v in o] if isinstance(o, list) else o


def agents(root: Path) -> dict:
    out = {}
    for p in root.rglob("tasks/*.json"):
        r = json.loads(p.read_text())
        out.update({(str(p.parent.parent.relative_to(root)), r["tag"], g): a for g, a in r["agents"].items()})
    return out


def text(p: Path, root: Path) -> str:
    return p.read_text().replace(str(root), "<out>")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or not all(Path(x).is_dir() for x in argv):
        print("usage: python bench/compare_results.py OLD_RESULTS NEW_RESULTS (two results folders)", file=sys.stderr)
        return 2
    a, b = (Path(x).resolve() for x in argv)
    diffs = []
    ta, tb = agents(a), agents(b)
    if ta.keys() != tb.keys():
        diffs.append(f"different agents: {sorted(set(ta) ^ set(tb))[:5]}")
    diffs += [f"agent {k} differs" for k in sorted(ta.keys() & tb.keys()) if ta[k] != tb[k]][:10]
    n = 0
    for p in sorted(a.rglob("*")):
        if p.is_dir() or "tasks" in p.parts or p.suffix == ".png":
            continue
        q = b / p.relative_to(a)
        n += 1
        if not q.is_file():
            diffs.append(f"missing {q}")
        elif p.suffix == ".json":
            if clean(json.loads(text(p, a))) != clean(json.loads(text(q, b))):
                diffs.append(f"differs: {p.relative_to(a)}")
        elif p.suffix == ".md":
            la, lb = ([ln for ln in text(f, r).splitlines() if not ln.startswith("Wall time")] for f, r in ((p, a), (q, b)))
            if la != lb:
                diffs.append(f"differs: {p.relative_to(a)}")
        elif text(p, a) != text(q, b):
            diffs.append(f"differs: {p.relative_to(a)}")
    print("\n".join(diffs + [f"{len(ta)} agents' task results and {n} files compared: "
                             f"{'equal' if not diffs else f'{len(diffs)} differences'}"]))
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
