"""bench/bench_authors.py without the authors' code: a missing or wrong --authors folder is exit 2
with one line on stderr naming what was looked for, nothing written; and its statistics."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "bench" / "bench_authors.py"
sys.path.insert(0, str(ROOT / "bench"))
import bench_authors  # noqa: E402


def _run(*args, cwd):
    return subprocess.run([sys.executable, str(BENCH), *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def _fake(tmp_path: Path, good: bool) -> Path:
    """A folder with the expected file names; good=False leaves GroundEnvironment.py without its class."""
    tool = tmp_path / "repo" / "sw" / "tools" / "rl_obstacle_avoidance"
    (tool / "Classes").mkdir(parents=True)
    for f, line in bench_authors.EXPECTED.items():
        (tool / f).write_text((line if good or "GroundEnvironment" not in f else "pass") + "\n")
    return tmp_path / "repo"


@pytest.mark.parametrize("case, words", [
    ("none", ["--authors DIR is required", "GroundEnvironment.py"]),
    ("missing", ["no such folder", "GroundEnvironment.py"]),
    ("empty", ["holds", "GroundEnvironment.py", "7fb7304"]),
    ("wrong", ["class GroundEnvironment", "not the authors' code"]),
])
def test_bad_authors_folder_is_exit_2_one_line(tmp_path, case, words):
    out = tmp_path / "out.json"
    args = {"none": [], "missing": ["--authors", str(tmp_path / "nope")], "empty": ["--authors", str(tmp_path)],
            "wrong": ["--authors", str(_fake(tmp_path, good=False))]}[case]
    r = _run(*args, "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bench_authors: "), r.stderr
    for w in words:
        assert w in lines[0]
    assert not out.exists()


def test_locate_accepts_root_or_tool_folder(tmp_path):
    root = _fake(tmp_path, good=True)
    tool = root / "sw" / "tools" / "rl_obstacle_avoidance"
    assert bench_authors.locate(str(root))[0] == tool.resolve()
    assert bench_authors.locate(str(tool))[0] == tool.resolve()
    assert bench_authors.locate(str(root))[1] is None       # no module .c: the default exploring start
    assert bench_authors.exploring_start(None)[0] == (0.1, 0.45)


def test_exploring_start_read_from_the_module(tmp_path):
    c = tmp_path / "rl_obstacle_avoidance.c"
    c.write_text("x;\n        rl_starting_height = random_float_in_range(0.2, 0.5);\n")
    assert bench_authors.exploring_start(c) == ((0.2, 0.5), "rl_obstacle_avoidance.c:2")


def test_wilson_and_two_proportion():
    lo, hi = bench_authors.wilson(22, 30)   # 73 % of 30 agents: 56-86 %
    assert 0.55 < lo < 0.57 and 0.85 < hi < 0.87
    assert bench_authors.two_proportion_p(22, 30, 22, 30) == pytest.approx(1.0)
    assert bench_authors.two_proportion_p(29, 30, 5, 30) < 1e-6
