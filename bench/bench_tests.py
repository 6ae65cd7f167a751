"""Benchmark of `make test`: the suite's wall time and CPU seconds on a fresh clone and warm.

A fresh clone (`git clone` of the committed HEAD into a temporary folder: no build/, so every
extension and C artefact is built) runs the Makefile's test command (TEST_ARGS), then runs it
again in the same clone (warm: build/host filled). Each run is timed from outside: wall
seconds, and the CPU seconds of every process the run waited for (os.wait4: the pytest
controller, its workers and what they reaped). CPU as well as wall because other programs may
share the machine; the per-test figures come from tests/cpu_report.py (AOA_TEST_CPU) and the
compiled extensions from build/host/builds.jsonl (sim.cffi_build).

Writes bench/results/tests.json: per run wall, CPU, outcome line, the extensions built (and any
built twice), the top tests by CPU and by wall.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the Makefile's `test` recipe after `$(PY) -m pytest` (TEST_WORKERS=2; it clears PYTHONDONTWRITEBYTECODE too)
TEST_ARGS = ["-q", "-n", "2", "--dist", "loadgroup"]


def run_suite(clone: Path, python: str, label: str, top: int) -> dict:
    """One run of the suite in clone: wall, CPU of the waited-for tree, per-test and build records."""
    cpu_file = clone / f".cpu_{label}.jsonl"
    cpu_file.unlink(missing_ok=True)
    builds = clone / "build" / "host" / "builds.jsonl"
    built_before = len(builds.read_text().splitlines()) if builds.exists() else 0
    env = dict(os.environ, PYTHONPATH=str(clone), AOA_TEST_CPU=str(cpu_file), PYTHONDONTWRITEBYTECODE="")  # as make test
    log = clone / f".log_{label}.txt"
    t0 = time.monotonic()
    with open(log, "w") as out:
        proc = subprocess.Popen([python, "-m", "pytest", *TEST_ARGS, "-p", "no:cacheprovider"], cwd=clone, env=env,
                                stdout=out, stderr=subprocess.STDOUT)
        _, status, ru = os.wait4(proc.pid, 0)
    wall = time.monotonic() - t0
    lines = log.read_text().splitlines()
    tests = [json.loads(ln) for ln in cpu_file.read_text().splitlines()] if cpu_file.exists() else []
    rows = [json.loads(ln) for ln in builds.read_text().splitlines()[built_before:]] if builds.exists() else []
    return {"label": label, "wall_s": round(wall, 1), "cpu_s": round(ru.ru_utime + ru.ru_stime, 1),
            "exit": os.waitstatus_to_exitcode(status), "outcome": lines[-1] if lines else "", **summary(tests, rows, top)}


def summary(tests: list[dict], builds: list[dict], top: int) -> dict:
    """Per-test lines (tests/cpu_report.py) and build lines (sim.cffi_build) in short: counts, sums,
    extensions built twice, the longest tests by CPU and by wall."""
    for t in tests:
        t["cpu"] = round(t["cpu_self"] + t["cpu_children"], 2)
    twice = sorted(n for n, k in Counter(r["name"] for r in builds).items() if k > 1)
    keep = ("nodeid", "wall", "cpu")
    return {"tests": len(tests), "tests_cpu_s": round(sum(t["cpu"] for t in tests), 1),
            "extensions_built": len(builds), "extensions_cpu_s": round(sum(r["cpu"] for r in builds), 1),
            "extensions_built_twice": twice,
            "top_cpu": [{k: t[k] for k in keep} for t in sorted(tests, key=lambda t: -t["cpu"])[:top]],
            "top_wall": [{k: t[k] for k in keep} for t in sorted(tests, key=lambda t: -t["wall"])[:top]]}


def paired(before: list[dict], after: list[dict], top: int) -> dict:
    """Two runs' per-test lines compared on the tests both finished: CPU sums and the largest changes
    (a run cut short on a loaded machine still gives a like-for-like figure)."""
    cpu = lambda t: t["cpu_self"] + t["cpu_children"]          # noqa: E731
    a, b = {t["nodeid"]: cpu(t) for t in before}, {t["nodeid"]: cpu(t) for t in after}
    common = sorted(set(a) & set(b), key=lambda k: b[k] - a[k])
    return {"tests_before": len(a), "tests_after": len(b), "common": len(common),
            "common_cpu_before_s": round(sum(a[k] for k in common), 1),
            "common_cpu_after_s": round(sum(b[k] for k in common), 1),
            "largest_changes": [{"nodeid": k, "cpu_before": round(a[k], 2), "cpu_after": round(b[k], 2)}
                                for k in common[:top]]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", default="cold,warm", help="cold (fresh clone), warm (again in it); default cold,warm")
    ap.add_argument("--rev", default="HEAD", help="the commit to clone (default HEAD: uncommitted changes are not run)")
    ap.add_argument("--top", type=int, default=15, help="how many of the longest tests to keep (default 15)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "tests.json")
    ap.add_argument("--keep", type=Path, default=None, help="copy each run's per-test lines and log into this folder")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                    help="only compare two runs' per-test lines (AOA_TEST_CPU files); prints JSON")
    a = ap.parse_args(argv)
    if a.compare:
        before, after = ([json.loads(ln) for ln in p.read_text().splitlines()] for p in a.compare)
        print(json.dumps(paired(before, after, a.top), indent=1))
        return 0
    runs = a.runs.split(",")
    if not runs or any(r not in ("cold", "warm") for r in runs):
        ap.error(f"--runs takes cold and/or warm separated by commas, not {a.runs!r}")
    with tempfile.TemporaryDirectory(prefix="bench_tests_") as tmp:
        clone = Path(tmp) / "repo"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        subprocess.run(["git", "-C", str(clone), "checkout", "-q", a.rev], check=True)
        rev = subprocess.run(["git", "-C", str(clone), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        results = []
        for label in runs:
            r = run_suite(clone, sys.executable, label, a.top)
            print(f"{label}: {r['wall_s']} s wall, {r['cpu_s']} CPU s, {r['extensions_built']} extensions built "
                  f"({r['extensions_cpu_s']} CPU s); {r['outcome']}")
            results.append(r)
            if a.keep:
                a.keep.mkdir(parents=True, exist_ok=True)
                for f in (f".cpu_{label}.jsonl", f".log_{label}.txt", "build/host/builds.jsonl"):
                    if (clone / f).exists():
                        shutil.copy(clone / f, a.keep / f"{rev}_{label}_{Path(f).name.lstrip('.')}")
    load = os.getloadavg()
    out = {"name": "make_test", "value": results[0]["wall_s"], "unit": "s", "target": 300, "rev": rev,
           "command": "python bench/bench_tests.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "pytest": TEST_ARGS, "load_after": [round(x, 2) for x in load],
           "machine": {"platform": platform.platform(), "cores": os.cpu_count(), "python": platform.python_version()},
           "runs": results}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0 if all(r["exit"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
