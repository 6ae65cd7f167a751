"""`python -m harness experiments task` (issue 21): a tiny ceiling study beside the ground's makes a
complete report whose numbers are the results' (the report is generated from its JSON, the JSON from
the parts' own results), the snapshot carries it into docs/, and the task's SNR and detection
distances agree with sim.obstacles' laws computed independently."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from codegen.schema import load_params, load_truth
from harness.experiments import cli, snapshot, snr, task_study
from sim import obstacle_snr, obstacles, task_snr
from sim.noise import filtered_std_ratio
from sim.task_world import with_law

TINY = ["--agents", "3", "--episodes", "20", "--eval-episodes", "5", "--levels", "2", "--ns", "5", "20",
        "--workers", "1", "--no-progress", "--seed", "3"]


def task_params(task: str):
    return with_law(load_params("bebop1", [f"tasks/{task}"]))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tasks")
    assert cli.main(["task", "--task", "ceiling", "--out", str(out)] + TINY) == 0
    return out


def test_the_report_is_complete_and_generated_from_its_json(run):
    d = run / "tasks" / "ceiling"
    data = json.loads((d / "task_ceiling.json").read_text())
    text = (d / "REPORT.md").read_text()
    assert text == task_study.report(data)                      # the generator's round trip
    for f in snapshot.ASSETS["task_ceiling"]:
        assert (d / f).is_file() and (d / f).stat().st_size > 0, f
        if f.endswith(".png"):
            assert f"]({f})" in text                             # every figure linked
    for part in ("Verdict", "Training and evaluation", "Signal, SNR and detection distance", "Noise sweep",
                 "Training length"):
        assert f"## {part}" in text
    t, g = data["task"], data["ground"]
    assert (t["task"], g["task"]) == ("ceiling", "ground")
    row = f"| agents with >= 80 % correct saves [%] | {t['train']['share_80pct_saves']:.1f} | " \
          f"{g['train']['share_80pct_saves']:.1f} |"
    assert row in text
    assert f"{t['signal']['detect_0db_m']:.3f} m" in text and f"{g['signal']['detect_0db_m']:.3f} m" in text
    assert len(t["snr"]["levels"]) == len(g["snr"]["levels"]) == 2
    for lv in t["snr"]["levels"]:
        assert f"| {lv['level']} | {lv['snr_db']:.1f} | {lv['mean_reward']:.1f} |" in text
    assert sorted(t["episodes"]["per_n"]) == ["20", "5"]


def test_the_json_holds_the_parts_own_results(run):
    for name in ("ceiling", "ground"):
        d = run / "tasks" / name
        part = json.loads((run / "tasks" / "ceiling" / "task_ceiling.json").read_text())[
            "task" if name == "ceiling" else "ground"]
        for study in ("train",) + (("train_climb",) if name == "ground" else ()):   # the ground's climb control
            rows = list(csv.DictReader((d / study / "agents.csv").open()))
            share = 100.0 * np.mean([float(r["pct_correct"]) >= 80.0 for r in rows])   # recounted from the agents
            assert part[study]["share_80pct_saves"] == pytest.approx(share)
            assert part[study]["mean_reward"] == pytest.approx(np.mean([float(r["avg_reward"]) for r in rows]),
                                                               abs=1e-3)
        sn = json.loads((d / "snr" / "summary.json").read_text())
        for mine, theirs in zip(part["snr"]["levels"], sn["levels"]):
            assert mine["snr_db"] == theirs["snr_db"] and mine["mean_correct"] == theirs["mean_correct"]
            assert mine["share_80pct_saves"] == pytest.approx(100.0 * np.mean(np.array(theirs["correct"]) >= 80.0))
        ep = json.loads((d / "episodes" / "summary.json").read_text())
        assert {n: v["share_optimal"] for n, v in ep["per_n"].items()} == \
            {n: v["share_optimal"] for n, v in part["episodes"]["per_n"].items()}


def test_the_snapshot_copies_the_report_its_json_and_figures(run, tmp_path):
    (tmp_path / "docs").mkdir()
    src = run / "tasks" / "ceiling"
    assert snapshot.main(["task_ceiling", "--root", str(tmp_path), "--from", str(src)]) == 0
    doc = snapshot.path("task_ceiling", tmp_path).read_text()
    assert snapshot.report_of(doc) == (src / "REPORT.md").read_text()
    for f in snapshot.ASSETS["task_ceiling"]:
        assert (tmp_path / "docs" / f).read_bytes() == (src / f).read_bytes()
    (src / "task_ceiling_noise.png").rename(src / "moved.png")   # an unfinished run is refused
    try:
        assert snapshot.main(["task_wall", "--root", str(tmp_path), "--from", str(src)]) == 2
    finally:
        (src / "moved.png").rename(src / "task_ceiling_noise.png")


def test_the_noise_levels_use_the_tasks_own_signal():
    truth = load_truth("bebop1")
    ratio = lambda p: filtered_std_ratio(p.filters.noise_cutoff, p.episode.freq)  # noqa: E731
    for task, ref, a_law in (("ceiling", 0.15, lambda d: obstacles.ceiling_fz(d, task_params("ceiling"))),
                             ("wall", 0.235, lambda d: obstacles.wall_wrench(d, truth, bearing=0.0).fx)):
        p = task_params(task)
        assert task_snr.reference_distance(p) == pytest.approx(ref)   # the middle of [z_term, z_ge]
        a = float(a_law(ref)[0] - a_law(task_snr.FAR)[0])               # sim.obstacles directly
        sig, db = snr.levels(p)
        assert sig[0] == 0 and math.isinf(db[0]) and len(sig) == 26
        assert np.allclose(20 * np.log10(abs(a) / (sig[1:] * ratio(p))), db[1:])
        assert sig[1] == pytest.approx(10 * p.filters.noise_sigma)       # the sweep starts at 10x the noise
        assert np.allclose(np.diff(db[1:]), 2.0)
    g = load_params("bebop1", ["tasks/ground"])
    assert task_snr.amplitude(g) == pytest.approx(-0.2474, abs=1e-4)   # the ground's Eq 22 (sim.noise docstring)


def test_detection_distances_agree_with_the_obstacle_table():
    truth = obstacle_snr.table(load_truth("bebop1"))["signals"]
    wall = task_snr.summary(task_params("wall"))
    assert wall["detect_0db_m"] == pytest.approx(truth["wall"]["detect_0db_m"], abs=2e-4)
    assert wall["detect_bin_m"] == pytest.approx(truth["wall"]["detect_bin_m"], abs=2e-4)
    ceil = task_snr.summary(task_params("ceiling"))
    assert ceil["detect_0db_m"] == pytest.approx(truth["ceiling"]["detect_0db_m"], abs=1e-3)
    for s, p in ((wall, task_params("wall")), (ceil, task_params("ceiling"))):
        d = s["leaves_far_bin_m"]       # there the mean state sits on the far bin's edge
        assert s["far_state"] + float(task_snr.signal(p, d)[0]) == pytest.approx(s["far_bin_edge"], abs=2e-3)
        assert p.episode.z_term < d < p.episode.z_ge


def test_the_ground_alone_is_refused(tmp_path, capsys):
    assert cli.main(["task", "--task", "ground", "--out", str(tmp_path)] + TINY) == 2
    assert "--task ceiling or --task wall" in capsys.readouterr().err


def test_the_full_chain_study_flies_the_task_in_the_full_chain(tmp_path):
    """`experiments task --chain full`: every part's agents run in BatchTrainer's full chain (the true
    vehicle of bebop1_truth in the task's world, tests/test_task_worlds.py), and the report, generated from
    its JSON, says so and carries the command."""
    from codegen.schema import parse_changes
    tiny = ["--agents", "2", "--episodes", "2", "--eval-episodes", "1", "--levels", "2", "--ns", "2",
            "--workers", "1", "--no-progress", "--seed", "3", "--chain", "full"]
    argv = ["task", "--task", "ceiling", "--out", str(tmp_path)] + tiny
    assert cli.main(argv) == 0
    d = tmp_path / "tasks" / "ceiling"
    data = json.loads((d / "task_ceiling.json").read_text())
    text = (d / "REPORT.md").read_text()
    assert text == task_study.report(data)
    assert text.startswith("# The ceiling task against the ground (full chain)") and "--chain full" in text
    assert data["scale"]["chain"] == "full"
    args = cli.parser().parse_args(argv)
    args.changes = parse_changes(args.set_)
    truth = load_truth("bebop1").to_dict()
    for task in ("ceiling", "ground"):
        for job in task_study.jobs(task_study.study_args(args, task)):
            for t in job.tasks:
                assert (t.chain, t.truth) == ("full", truth)
    assert data["task"]["train"]["n_agents"] == 2 and len(data["task"]["snr"]["levels"]) == 2
