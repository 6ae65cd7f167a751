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
from harness.experiments import cli, snapshot, snr, task_seeds, task_study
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
    files = snapshot.assets("task_ceiling", text)                 # the JSON and every figure the report links
    assert files == ["task_ceiling.json"] + [f"task_ceiling_{f}.png" for f in ("hist", "policy", "noise", "episodes")]
    for f in files:
        assert (d / f).is_file() and (d / f).stat().st_size > 0, f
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
    st = task_params("ceiling").state       # the bins it used, and which ones they are (docs/task_bins.md)
    assert t["bins"]["used"] == {"bin_first_centre": st.bin_first_centre, "bin_width": st.bin_width,
                                 "n_bins": st.n_bins}
    assert (t["bins"]["kind"], g["bins"]["kind"]) == ("ground", "paper")
    assert "The ceiling's state bins are the ground's" in text and "The ground's state bins are the paper's" in text
    assert t["expl"] == g["expl"] == [0.45, 1.0]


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
    for f in snapshot.assets("task_ceiling", doc):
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
    # the wall's own bins (tasks/wall.toml, docs/task_bins.md): the table at its bin width
    wall_bin = obstacle_snr.table(load_truth("bebop1").replace(state__bin_width=wall["bin_width"]))["signals"]
    assert wall["bin_width"] < 0.05
    assert wall["detect_0db_m"] == pytest.approx(truth["wall"]["detect_0db_m"], abs=2e-4)
    assert wall["detect_bin_m"] == pytest.approx(wall_bin["wall"]["detect_bin_m"], abs=2e-4)
    ceil = task_snr.summary(task_params("ceiling"))
    assert ceil["detect_0db_m"] == pytest.approx(truth["ceiling"]["detect_0db_m"], abs=1e-3)
    for s, p in ((wall, task_params("wall")), (ceil, task_params("ceiling"))):
        d = s["leaves_far_bin_m"]       # there the mean state sits on the far bin's edge
        assert s["far_state"] + float(task_snr.signal(p, d)[0]) == pytest.approx(s["far_bin_edge"], abs=2e-3)
        assert p.episode.z_term < d < p.episode.z_ge


def test_the_ground_alone_is_refused(tmp_path, capsys):
    assert cli.main(["task", "--task", "ground", "--out", str(tmp_path)] + TINY) == 2
    assert "--task ceiling or --task wall" in capsys.readouterr().err


# ------------------------------------------------------------------ over seeds (harness.experiments.task_seeds)

@pytest.fixture(scope="module")
def seeds_run(run, tmp_path_factory):
    """The tiny study over seeds 3 and 4, in a copy of the seed-3 run's folder (its cache)."""
    import shutil
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("seeds") / "out"
    shutil.copytree(run, out)
    argv = ["task", "--task", "ceiling", "--out", str(out)] + TINY[:-2] + ["--seeds", "3", "4"]
    p = subprocess.run([sys.executable, "-m", "harness", "experiments"] + argv, capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parents[1])
    assert p.returncode == 0, p.stderr
    return out, p.stderr


def test_a_seed_run_alone_before_is_read_from_the_cache(run, seeds_run):
    out, err = seeds_run
    per_seed_tasks = len(list((run / "tasks").glob("*/*/tasks/*.json")))     # the seed-3 run's tasks
    assert f"{per_seed_tasks} tasks run, {per_seed_tasks} read from the cache" in err
    single = json.loads((run / "tasks" / "ceiling" / "task_ceiling.json").read_text())
    again = json.loads((out / "tasks" / "ceiling" / "seed3" / "task_ceiling.json").read_text())
    assert again == single                       # seed 3's numbers, recomputed from the cache, unchanged
    assert (out / "tasks" / "ceiling" / "seed3" / "REPORT.md").read_text() == task_study.report(single)


def test_the_report_over_seeds_is_generated_from_its_json(seeds_run, tmp_path):
    out, _ = seeds_run
    d = out / "tasks" / "ceiling"
    data = json.loads((d / "task_ceiling.json").read_text())
    text = (d / "REPORT.md").read_text()
    assert text == task_seeds.report(data)
    assert data["seeds"] == [3, 4] and "--seeds 3 4" in data["command"]
    for part in ("Verdict", "Headline per seed", "Signal, SNR and detection distance (the same in every seed)",
                 "Noise sweep over the seeds", "Training length over the seeds"):
        assert f"## {part}" in text
    files = snapshot.assets("task_ceiling", text)
    assert files[0] == "task_ceiling.json" and {"task_ceiling_seeds.png", "task_ceiling_noise.png"} <= set(files)
    (tmp_path / "docs").mkdir()
    assert snapshot.main(["task_ceiling", "--root", str(tmp_path), "--from", str(d)]) == 0
    assert snapshot.report_of(snapshot.path("task_ceiling", tmp_path).read_text()) == text
    for f in files:
        assert (tmp_path / "docs" / f).read_bytes() == (d / f).read_bytes()


def test_each_seeds_numbers_are_its_parts_results(seeds_run):
    out, _ = seeds_run
    data = json.loads((out / "tasks" / "ceiling" / "task_ceiling.json").read_text())
    for s in ("3", "4"):
        own = json.loads((out / "tasks" / "ceiling" / f"seed{s}" / "task_ceiling.json").read_text())
        for side, name in (("task", "ceiling"), ("ground", "ground")):
            assert data["per_seed"][s][side] == {k: v for k, v in own[side].items() if k != "signal"}
            assert data["signal"][side] == own[side]["signal"]              # one signal for every seed
            for study in ("train",) + (("train_climb",) if side == "ground" else ()):
                rows = list(csv.DictReader((out / "tasks" / name / f"seed{s}" / study / "agents.csv").open()))
                share = 100.0 * np.mean([float(r["pct_correct"]) >= 80.0 for r in rows])
                assert data["per_seed"][s][side][study]["share_80pct_saves"] == pytest.approx(share)
                assert data["per_seed"][s][side][study]["mean_reward"] == pytest.approx(
                    np.mean([float(r["avg_reward"]) for r in rows]), abs=1e-3)
            sn = json.loads((out / "tasks" / name / f"seed{s}" / "snr" / "summary.json").read_text())
            assert [lv["mean_reward"] for lv in data["per_seed"][s][side]["snr"]["levels"]] == \
                [lv["mean_reward"] for lv in sn["levels"]]


def test_the_spread_over_seeds(seeds_run):
    out, _ = seeds_run
    data = json.loads((out / "tasks" / "ceiling" / "task_ceiling.json").read_text())
    text = (out / "tasks" / "ceiling" / "REPORT.md").read_text()
    per = [data["per_seed"][s] for s in ("3", "4")]
    for side, study in (("task", "train"), ("ground", "train"), ("ground", "train_climb")):
        for k in task_seeds.HEAD_KEYS:
            v = [p[side][study][k] for p in per]
            st = data["over_seeds"][side][study][k]
            assert st["values"] == v
            assert (st["mean"], st["min"], st["max"]) == pytest.approx((np.mean(v), min(v), max(v)))
            assert st["sd"] == pytest.approx(np.std(v, ddof=1))
    for i, lv in enumerate(data["over_seeds"]["task"]["snr"]):
        v = [p["task"]["snr"]["levels"][i]["share_80pct_saves"] for p in per]
        assert (lv["share_80pct_saves"]["mean"], lv["share_80pct_saves"]["min"]) == pytest.approx((np.mean(v), min(v)))
    for n, e in data["over_seeds"]["ground"]["episodes"].items():
        assert e["share_optimal"]["max"] == max(p["ground"]["episodes"]["per_n"][n]["share_optimal"] for p in per)
    s80 = [data["over_seeds"][side][study]["share_80pct_saves"]
           for side, study in (("task", "train"), ("ground", "train"), ("ground", "train_climb"))]
    row = "| 3 | " + " | ".join(f"{st['values'][0]:.1f}" for st in s80)
    assert row in text
    assert "| spread (min..max) | " + " | ".join(f"{st['min']:.1f}..{st['max']:.1f}" for st in s80) in text


def test_a_signal_that_differs_between_seeds_is_refused(seeds_run):
    out, _ = seeds_run
    one = json.loads((out / "tasks" / "ceiling" / "seed3" / "task_ceiling.json").read_text())
    other = json.loads(json.dumps(one))
    other["task"]["signal"]["detect_0db_m"] = 0.3
    args = cli.parser().parse_args(["task", "--task", "ceiling"] + TINY[:-2])
    args.changes = {}
    with pytest.raises(RuntimeError, match="signal differs between seeds 3 and 4"):
        task_seeds.combine(args, [3, 4], {3: one, 4: other})


def test_the_readme_gives_the_share_over_seeds(seeds_run, tmp_path):
    from harness.experiments import readme

    out, _ = seeds_run
    (tmp_path / "docs").mkdir()
    text = (out / "tasks" / "ceiling" / "task_ceiling.json").read_text()
    (tmp_path / "docs" / "task_ceiling.json").write_text(text)
    data = json.loads(text)
    v = [data["per_seed"][s]["task"]["train"]["share_80pct_saves"] for s in ("3", "4")]
    line = readme._tasks(tmp_path)
    assert line.startswith(f"ceiling {np.mean(v):.0f} % ({min(v):.0f}..{max(v):.0f} over seeds 3, 4) (from ")
    assert "wall: not run" in line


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
