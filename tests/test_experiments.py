"""The experiments at small scale: the paper's qualitative findings (section V.B) and the
invariance of results to workers, scheduler, task split and interruption."""
from __future__ import annotations

import numpy as np
import pytest

from codegen.schema import load_params
from harness.batch.agents import Agents
from harness.experiments import metrics
from harness.experiments.published import ALWAYS_CRASH, ALWAYS_SAVE_START
from harness.experiments.snr import levels
from harness.experiments.tasks import Runner, Task, merge_agents, split_agents

P = load_params("bebop1")


def _tasks(agents, block, study="t"):
    return [Task(study, P.to_dict(), 3, a, slots=50) for a in split_agents(agents, block)]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """20 agents x 100 episodes (Table 1), 30 evaluation episodes each, on 2 workers."""
    ag = Agents.table1(np.arange(20), 100, 30, P)
    r = Runner(tmp_path_factory.mktemp("train"), workers=2, progress=False)
    return merge_agents(r.run(_tasks(ag, 10)))


def test_trained_agents_beat_always_crash_and_mostly_always_save(trained):
    s = metrics.summarise(trained)
    assert np.mean(s["reward"]) > ALWAYS_CRASH
    # 65% beat it at 100 x 500 (results/train); after 100 episodes only a few do (see docs/experiments.md)
    assert np.mean(s["reward"] > ALWAYS_SAVE_START) >= 0.15
    assert s["reward"].max() > -150


def test_key_intervention_state_is_near_the_papers(trained):
    """Paper: save when -0.65 < F <= -0.55 after no-action (state 12). At 100 x 500 every agent with
    the optimal policy saves in state 12 (results/train); after only 100 episodes the agents that
    save reliably do so after a no-action in state 12 or one or two bins lower (saving later)."""
    s = metrics.summarise(trained)
    good = s["correct"] >= 80
    assert good.any()
    keys = s["key_state"][good]
    assert np.all(keys % 3 == 0)
    assert np.all(np.isin(keys, [6, 9, 12, 15]))
    assert s["key_state"][metrics.top_agent(s)] in (9, 12, 15)


def test_correct_saves_rise_with_snr(tmp_path):
    sig, db = levels(P)
    pick = [25, 12, 7, 1]              # from low noise to 10x the Bebop noise
    parts = [Agents.table1(i * 100 + np.arange(8), 60, 20, P, sigma=sig[li]) for i, li in enumerate(pick)]
    res = merge_agents(Runner(tmp_path, workers=2, progress=False).run(_tasks(Agents.concat(parts), 16)))
    corr = [np.mean(metrics.summarise({g: a for g, a in res.items() if g // 100 == i})["correct"])
            for i in range(len(pick))]
    assert corr[0] > corr[-1] + 20
    # no order asserted between the two lowest noise levels: above about 6 dB the default stops
    # improving (many noiseless episodes end in an early random save; REPORT.md judges Fig 13's
    # "almost every episode saved from 12 dB" claim on the full study)
    assert corr[1] >= corr[3]


def test_same_results_for_workers_scheduler_split_and_resume(tmp_path):
    ag = Agents.table1(np.arange(6), 8, 4, P, lambda_=np.array([0.1, 0.5, 0.9, 0.1, 0.0, 0.3]))
    one = merge_agents(Runner(tmp_path / "a", workers=1, progress=False).run(_tasks(ag, 6)))
    two_runner = Runner(tmp_path / "b", workers=2, progress=False)
    tasks = _tasks(ag, 2)
    two = merge_agents(two_runner.run(tasks))
    # interrupted: one task's cache lost, resumed run recomputes only it
    files = sorted((tmp_path / "b" / "t" / "tasks").glob("*.json"))
    assert len(files) == 3
    files[1].unlink()
    resumed_runner = Runner(tmp_path / "b", workers=2, progress=False)
    resumed = merge_agents(resumed_runner.run(tasks))
    assert resumed_runner.stats["tasks_run"] == 1 and resumed_runner.stats["tasks_cached"] == 2
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cl, \
            Client(cl) as client:
        dsk = merge_agents(Runner(tmp_path / "c", scheduler=client, progress=False).run(_tasks(ag, 3)))
    for other in (two, resumed, dsk):
        assert sorted(other) == sorted(one)
        for g in one:
            assert other[g]["q"] == one[g]["q"]
            assert other[g]["train_reward"] == one[g]["train_reward"]
            assert other[g]["eval_outcome"] == one[g]["eval_outcome"]


def test_cli_writes_a_report(tmp_path):
    from harness.experiments.cli import main

    assert main(["train", "--agents", "3", "--episodes", "4", "--eval-episodes", "3", "--out", str(tmp_path),
                 "--workers", "1", "--no-progress"]) == 0
    rep = (tmp_path / "train" / "REPORT.md").read_text()
    assert "| share with the optimal policy [%] |" in rep and "22 (15..31.07)" in rep
    for f in ("fig9.png", "fig10.png", "fig11.png", "agents.csv", "summary.json", "top_policy.json"):
        assert (tmp_path / "train" / f).is_file()


def test_snr_thresholds_read_the_levels_as_defined():
    """Synthetic sweep: >= 90% of agents always save up to -8 dB, >= 10% beat always-save from
    -4 dB on, >= 90% beat it with >= 70% saves from 6 dB on (the noiseless level is left out)."""
    from harness.experiments.snr import thresholds

    db = np.array([np.inf, -10, -8, -6, -4, -2, 0, 2, 4, 6, 8])
    beat = np.array([100, 0, 0, 5, 12, 15, 30, 60, 85, 95, 99.0])
    no_saves = np.array([0, 100, 95, 70, 60, 40, 20, 5, 0, 0, 0.0])
    correct = np.array([99, 0, 1, 10, 20, 30, 40, 60, 69, 75, 90.0])
    th = thresholds(db, beat, no_saves, correct)
    assert th == {"snr_all_save": -8.0, "snr_some_beat": -4.0, "snr_most_beat": 6.0}
    beat[5] = 8.0                                   # a level below 10% after -4 dB: some_beat moves up
    assert thresholds(db, beat, no_saves, correct)["snr_some_beat"] == 0.0


def test_keep_logs_writes_every_episode_as_csv(tmp_path):
    """--keep-logs: the in-memory decision logs on disk, readable by the critic's own loader,
    with the totals the report uses."""
    from harness.episode_log import load_episode
    from harness.experiments.cli import main

    assert main(["train", "--agents", "2", "--episodes", "3", "--eval-episodes", "2", "--out", str(tmp_path / "r"),
                 "--workers", "1", "--no-progress", "--keep-logs", str(tmp_path / "logs")]) == 0
    files = sorted((tmp_path / "logs" / "train").rglob("ep*.csv"))
    assert len(files) == 2 * (3 + 2)
    import json
    res = merge_agents([json.loads(p.read_text()) for p in (tmp_path / "r" / "train" / "tasks").glob("*.json")])
    from harness.replay import replay
    for gid, a in res.items():
        totals = a["train_reward"] + a["eval_reward"]
        logs = [tmp_path / "logs" / "train" / f"agent{gid}" / f"ep{k}.csv" for k in range(len(totals))]
        for path, want in zip(logs, totals):
            assert load_episode(path, P).total_reward == pytest.approx(want, abs=1e-9)
        # the offline critic replaying the training logs learns the batch's Q (uncompressed steps)
        critic, problems = replay(logs[:3], P, n_episodes=3)
        assert not problems
        np.testing.assert_allclose(critic.q[0], np.array(a["q"]), rtol=0, atol=1e-12)
    # the logged state signal is the real one: re-binning f_ext_z (sim.actor.state_bin, the core's
    # float32 rule) with the previous decision's action reproduces the state column of every decision
    from codegen.logio import read_log
    from codegen.protocol import ACTION_INDEX, Action
    from sim.actor import state_bin
    col = {int(k): v for k, v in ACTION_INDEX.items()}
    n_dec = 0
    for path in files:
        log = read_log(path, ("f_ext_z", "state", "action"))
        dec = log["state"] >= 0
        assert np.all(np.isfinite(log["f_ext_z"])) and np.any(log["f_ext_z"] != 0)
        prev = np.concatenate([[col[int(Action.NO_ACTION)]], [col[int(c)] for c in log["action"][dec][:-1]]])
        want = state_bin(log["f_ext_z"][dec].astype(np.float32), P) * 3 + prev
        np.testing.assert_array_equal(log["state"][dec].astype(np.int64), want)
        n_dec += int(dec.sum())
    assert n_dec > 100


def test_paper_runs_every_part_into_one_report(tmp_path):
    import json

    from harness.experiments.cli import main

    assert main(["paper", "--agents", "2", "--episodes", "3", "--eval-episodes", "2", "--levels", "2", "--sets", "2",
                 "--grid-agents", "1", "--blocks", "2", "--per-block", "2", "--ns", "3", "--variants", "save_climb",
                 "--snr-variants", "eps_tick", "--snr-variant-agents", "1", "--out", str(tmp_path), "--workers", "2",
                 "--no-progress"]) == 0
    rep = (tmp_path / "paper" / "REPORT.md").read_text()
    for part in ("| top policy: average reward (4 episodes) |", "## Table 1 from the grid",
                 "| save_climb |", "## Noise study of the variants (1 agents per level", "| eps_tick |"):
        assert part in rep, part
    # every claim of sections V and VI is in the report: judged, or NOT RUN with its reason
    from harness.experiments.published import CLAIMS, tolerance_markdown
    summary_claims = json.loads((tmp_path / "paper" / "summary.json").read_text())
    judged = {r["key"] for r in summary_claims["claims"]}
    for c in CLAIMS:
        assert c.text in rep, c.key
        assert (c.key in judged) != (c.key in summary_claims["not_judged"]), c.key
    # section VI is judged in the full chain (the flight part), per seed, on the seed's top policy
    assert {"flight_top_agent", "flight_from_scratch"} <= judged and "| NOT RUN |" in rep
    fl = json.loads((tmp_path / "flight" / "flight.json").read_text())
    assert fl["policy"] == json.loads((tmp_path / "train" / "top_policy.json").read_text())["policy"]
    row = next(r for r in summary_claims["claims"] if r["key"] == "flight_top_agent")
    assert row["values"] == [100.0 * fl["a_full_chain"]["correct_saves"]]
    assert tolerance_markdown() in rep
    assert (tmp_path / "paper" / "TOLERANCES.md").read_text().endswith(tolerance_markdown() + "\n")
    summary = json.loads((tmp_path / "paper" / "summary.json").read_text())
    assert summary["variants"]["save_climb"]["evaluate"]["blocks"] == 2
    assert set(summary["snr_variants"]["eps_tick"]["thresholds"]) == {"snr_all_save", "snr_some_beat", "snr_most_beat"}
    # the reconciled configuration beside the paper-literal one: its own runs, with its profile
    from harness.experiments.reconciled import RECONCILED
    assert "## Paper-literal and reconciled, side by side" in rep and RECONCILED["name"] in rep
    assert summary["reconciled"]["changes"] == RECONCILED["changes"]
    assert {r["key"] for r in summary["reconciled"]["rows"]} == {r["key"] for r in summary["claims"]
                                                                  if not r["key"].startswith("table1_rank")}
    lit, rec = (tmp_path / d / "train" / "agents.csv" for d in (".", "reconciled"))
    assert rec.exists() and rec.read_text() != lit.read_text()
    for d in ("train", "evaluate", "snr", "episodes", "grid", "variants/save_climb", "variants/eps_tick_snr"):
        assert (tmp_path / d / "REPORT.md").is_file(), d


def test_never_acting_crashes_as_the_paper_says_but_not_under_the_removed_authors_guidance():
    """Section V.B: always no-action scores -2000 (a crash). True of the default profile; the
    authors' guidance replica stalls above z_term and never crashes (it timed out with 0; since
    the core's frozen-height check, issue 11, the stalled height aborts the episode, ABORTED),
    which is why it is no longer one of the paper study's variants (harness/experiments/variants.py)."""
    from codegen.protocol import Outcome
    from harness.batch.trainer import BatchTrainer
    from harness.experiments.evaluate import q_for_policy
    from harness.experiments.variants import VARIANTS

    assert "authors_guidance" not in VARIANTS
    q0 = np.broadcast_to(q_for_policy([1] * 27), (3, 27, 3))           # greedy no-action everywhere
    never_crash = {Outcome.TIMEOUT, Outcome.ABORTED}
    for changes, want in (({}, {Outcome.CRASH}), ({"guidance__variant": "authors"}, never_crash)):
        p = P.replace(**changes) if changes else P
        res = BatchTrainer(p, Agents.table1(np.arange(3), 0, 2, p, q0=q0), seed=5).run()
        for r in res.values():
            assert np.all(np.isin(r.eval_outcome, [int(o) for o in want])), changes
            if want == {Outcome.CRASH}:
                assert np.all(r.eval_reward == ALWAYS_CRASH), changes


def test_a_criterion_never_met_is_a_miss_never_n_a():
    """A threshold met at no SNR level (None), or in only some seeds, is judged MISS."""
    from harness.experiments.published import judge
    from harness.experiments.report import comparison_table, seeded_verdict
    from harness.experiments.snr import thresholds

    db = np.array([np.inf, -10, -8, -6, -4])
    th = thresholds(db, beat=np.zeros(5), saves0=np.zeros(5), correct=np.zeros(5))   # nobody ever beats -500
    assert th["snr_some_beat"] is None and th["snr_most_beat"] is None
    assert judge("snr_most_beat", th["snr_most_beat"])[1] == "MISS"
    assert judge("snr_most_beat", float("nan"))[1] == "MISS"
    assert judge("snr_most_beat", 6.5)[1] == "PASS"
    table = comparison_table([("most beat", "snr_most_beat", th["snr_most_beat"])])
    assert "| MISS |" in table and "n/a" not in table and "never met" in table
    # met in 4 of 5 seeds, each inside the range: still a MISS
    ours, _, verdict = seeded_verdict("snr_most_beat", [6.0, 6.0, None, 6.0, 6.0])
    assert verdict == "MISS" and "never met in 1 of 5 seeds" in ours
    assert seeded_verdict("snr_most_beat", [6.0, 4.5, 7.0])[2] == "PASS"
    # a categorical claim must hold in every seed
    assert seeded_verdict("key_state", [12, 12, 9])[2] == "MISS"


def test_tolerance_table_comes_from_published_py_alone_and_the_papers_spread():
    """The table is computed by importing published.py only (no other part of the harness, no
    result file), and its ranges are the paper's spread: Wilson intervals of shares of 100
    (scipy's binomtest as the second implementation), 1.96 sigma / sqrt(100) for the block means,
    the chi-square interval of a sigma from 100 blocks (tabulated chi2(99) quantiles 73.361 and
    128.422), one 2 dB level around the SNR thresholds."""
    import json
    import subprocess
    import sys

    from scipy.stats import binomtest

    code = ("import sys, json; from harness.experiments.published import tolerance_table; t = tolerance_table(); "
            "print(json.dumps({'mods': sorted(m for m in sys.modules if m.split('.')[0] in "
            "('harness', 'sim', 'codegen')), 'table': t}, default=str))")
    out = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert out["mods"] == ["harness", "harness.experiments", "harness.experiments.published"]
    tol = {r["key"]: (float(r["low"]), float(r["high"])) for r in out["table"]}
    for key, k in (("share_optimal", 22), ("share_80pct_saves", 85), ("optimal_after_50", 25),
                   ("optimal_after_100", 19), ("optimal_after_500", 22)):
        ci = binomtest(k, 100).proportion_ci(0.95, method="wilson")
        assert tol[key] == pytest.approx((100 * ci.low, 100 * ci.high), abs=1e-6), key
    ci = binomtest(16, 20).proportion_ci(0.95, method="wilson")
    assert tol["flight_top_agent"] == pytest.approx((100 * ci.low, 100 * ci.high), abs=1e-6)
    assert tol["optimal_reward"] == pytest.approx((-86.5 - 1.96 * 3.21, -86.5 + 1.96 * 3.21), abs=0.01)
    assert tol["optimal_correct"] == pytest.approx((96.4 - 0.392, 96.4 + 0.392), abs=0.001)
    assert tol["optimal_reward_sigma"] == pytest.approx((32.1 * (99 / 128.422) ** 0.5, 32.1 * (99 / 73.361) ** 0.5),
                                                        abs=0.01)
    assert tol["snr_all_save"] == (-11.0, -7.0) and tol["snr_some_beat"] == (-3.0, 4.0)
    assert tol["snr_most_beat"] == (4.0, 8.0)
    d = 1.96 * (0.19 * 0.81 / 100 + 0.22 * 0.78 / 100) ** 0.5 * 100
    assert tol["like_100_500"] == pytest.approx((3 - d, 3 + d), abs=0.01)


def test_paper_writes_the_tolerances_before_any_experiment(tmp_path, monkeypatch):
    """results/paper/TOLERANCES.md exists, complete, when the first experiment starts."""
    import argparse

    from harness.experiments import paper
    from harness.experiments.published import tolerance_markdown

    seen = []

    def first_experiment(a, only, timed=None):
        seen.append((tmp_path / "paper" / "TOLERANCES.md").read_text())
        raise RuntimeError("stop here")

    monkeypatch.setattr(paper, "jobs", first_experiment)   # the study's tasks, built then run on one pool
    monkeypatch.setattr(paper, "headline", first_experiment)
    args = argparse.Namespace(only=None, out=str(tmp_path), seeds=None, seed=1)
    with pytest.raises(RuntimeError, match="stop here"):
        paper.run(args)
    assert len(seen) == 1 and tolerance_markdown() in seen[0]


def test_results_depend_only_on_the_seed(tmp_path):
    """--seeds 2 3: seed 3's results equal a run of --seed 3 alone (on another worker count),
    and differ from seed 2's; the over-seeds summary lists both."""
    from harness.experiments.cli import main

    common = ["train", "--agents", "3", "--episodes", "4", "--eval-episodes", "3", "--no-progress"]
    assert main(common + ["--seeds", "2", "3", "--out", str(tmp_path / "many"), "--workers", "2"]) == 0
    assert main(common + ["--seed", "3", "--out", str(tmp_path / "one"), "--workers", "1"]) == 0
    import json

    def agents(d):
        return merge_agents([json.loads(p.read_text()) for p in (d / "train" / "tasks").glob("*.json")])
    two, three, alone = agents(tmp_path / "many" / "seed2"), agents(tmp_path / "many" / "seed3"), agents(tmp_path / "one")
    assert three.keys() == alone.keys() == two.keys()
    for g in three:
        for f in ("q", "train_reward", "eval_reward", "eval_outcome", "ticks"):
            assert three[g][f] == alone[g][f], (g, f)
    assert any(two[g]["q"] != three[g]["q"] or two[g]["ticks"] != three[g]["ticks"] for g in two)
    assert (tmp_path / "many" / "seed3" / "train" / "agents.csv").read_text() == \
        (tmp_path / "one" / "train" / "agents.csv").read_text()
    md = (tmp_path / "many" / "train_seeds.md").read_text()
    assert "seeds 2, 3" in md and "| share with the optimal policy [%] |" in md


def test_reconcile_searches_every_combination_and_names_the_conflicts():
    """48 combinations of the open choices, the paper-literal one first (no profile change); the
    report puts it beside the reconciled one (best without an option the paper contradicts) and
    the best over all, and lists the claims no single combination meets together."""
    import argparse

    from codegen.schema import UsageError
    from harness.experiments.reconcile import best, configurations, contradicted, report
    from harness.experiments.reconciled import paper_rows

    confs = configurations()
    assert len(confs) == 3 * 2 * 2 * 2 * 2 and len({n for n, _ in confs}) == 48
    assert confs[0] == ("per_tick+paper+full_thrust+flags+512hz", {})
    assert dict(confs)["per_tick+paper+full_thrust+flags+16hz"] == {"episode__decision_ticks": 32}
    assert contradicted("on_state_change+paper+climb+flags+16hz") == ["on_state_change", "16hz"]
    assert contradicted("per_tick+authors+climb+q+16hz") == ["16hz"]
    assert contradicted("per_tick+authors+climb+q+512hz") == []
    for _, ch in confs:
        P.replace(**ch)                                    # every combination is a valid profile
    with pytest.raises(UsageError, match="unknown"):
        configurations(["no+such+thing+here"])

    def row(label, verdict):
        return {"label": label, "key": "share_optimal", "ours": "1", "paper": "22", "verdict": verdict}
    assert [r["label"] for r in paper_rows([row("A", "PASS"), row("  variant, beating = > -450: A", "PASS")])] == ["A"]
    res = {"lit": {"rows": [row("A", "PASS"), row("B", "MISS"), row("C", "MISS")], "passes": 1, "judged": 3,
                   "learn": {"share_80": 40.0}, "changes": {}, "contradicts": []},
           "open": {"rows": [row("A", "MISS"), row("B", "PASS"), row("C", "MISS")], "passes": 1, "judged": 3,
                    "learn": {"share_80": 60.0}, "changes": {"episode__decision_ticks": 32}, "contradicts": []},
           "x": {"rows": [row("A", "MISS"), row("B", "PASS"), row("C", "MISS")], "passes": 1, "judged": 3,
                 "learn": {"share_80": 90.0}, "changes": {"learning__eps_draw": "state_change"},
                 "contradicts": ["on_state_change"]}}
    assert best(res) == "x"                                 # tie on claims: the main job's reliability
    assert best(res, allowed=True) == "open"                # x has an option the paper contradicts
    md = report(res, argparse.Namespace(agents=1, episodes=1, levels=1, learn_seeds=20, blocks=1, per_block=1,
                                        ns=[50]), [1])
    assert "| reconciled: open |" in md and "| best, any option: x |" in md
    assert "Claims no configuration meets: C." in md
    assert "- A / B" in md                                  # each met, never together


def test_an_edited_profile_or_other_code_runs_the_task_again(tmp_path):
    """The cache is keyed on the profile's content and the code version, not on the profile's name."""
    ag = Agents.table1(np.arange(2), 2, 1, P)
    runner = Runner(tmp_path, workers=1, progress=False)

    def run(params, **kw):
        before = dict(runner.stats)
        runner.run([Task("t", params.to_dict(), 3, a, slots=2, source="bebop1", **kw) for a in split_agents(ag, 2)])
        return runner.stats["tasks_run"] - before["tasks_run"], runner.stats["tasks_cached"] - before["tasks_cached"]

    assert run(P) == (1, 0)
    assert run(P) == (0, 1)                                           # same content: from the cache
    assert run(P.replace(rewards__hover_low=-30.0)) == (1, 0)         # same name, edited value: runs again
    assert run(P, code="0" * 16) == (1, 0)                            # other code: runs again


def test_editing_the_profile_file_reruns_the_study(tmp_path):
    """The stale-cache case from the command line: same path, edited value -> the task runs again."""
    import json
    import shutil

    from codegen.schema import PARAMS_DIR
    from harness.experiments.cli import main

    prof = tmp_path / "vehicle.toml"
    shutil.copy(PARAMS_DIR / "bebop1.toml", prof)
    argv = ["train", "--params", str(prof), "--agents", "2", "--episodes", "2", "--eval-episodes", "1",
            "--workers", "1", "--no-progress", "--out", str(tmp_path / "out")]

    def runner_stats():
        assert main(argv) == 0
        st = json.loads((tmp_path / "out" / "train" / "summary.json").read_text())["runner"]
        return st["tasks_run"], st["tasks_cached"]

    assert runner_stats() == (1, 0)
    assert runner_stats() == (0, 1)
    prof.write_text(prof.read_text().replace("hover_low = -25.0", "hover_low = -30.0"))
    assert runner_stats() == (1, 0)


PAPER_SMALL = ["paper", "--seeds", "2", "--agents", "2", "--episodes", "3", "--eval-episodes", "2", "--levels", "2",
               "--sets", "2", "--grid-agents", "1", "--blocks", "2", "--per-block", "2", "--ns", "3", "--variants",
               "save_climb", "--snr-variants", "eps_tick", "--snr-variant-agents", "1", "--reconciled-seeds", "2", "--no-progress"]


def test_paper_on_one_pool_equals_the_parts_run_one_after_the_other(tmp_path, monkeypatch):
    """`paper` runs every task of every part and seed on one pool first (Runner.run_jobs, with the
    evaluations and the grid's continued training released by their trainings), then the parts
    read them from the cache: no part runs a task of its own, and every task result, summary and
    report equals the one of the parts run one after the other (in process: the worker count
    never changes a result, test_same_results_for_workers_scheduler_split_and_resume)."""
    import json

    from harness.experiments.cli import main

    assert main(PAPER_SMALL + ["--out", str(tmp_path / "pool"), "--workers", "2"]) == 0
    monkeypatch.setattr(Runner, "run_jobs", lambda self, jobs, desc="": None)   # the parts alone
    assert main(PAPER_SMALL + ["--out", str(tmp_path / "parts"), "--workers", "1"]) == 0

    def tasks(root):
        out = {}
        for p in root.rglob("tasks/*.json"):
            r = json.loads(p.read_text())
            out.update({(str(p.parent.parent.relative_to(root)), r["tag"], g): a for g, a in r["agents"].items()})
        return out
    pool, parts = tasks(tmp_path / "pool"), tasks(tmp_path / "parts")
    assert len(pool) > 30 and pool == parts
    def without_runner(o, runners):   # the runner's counts and timings, kept aside
        if isinstance(o, dict):
            runners.extend([o["runner"]] if "runner" in o else [])
            return {k: without_runner(v, runners) for k, v in o.items() if k != "runner"}
        return [without_runner(v, runners) for v in o] if isinstance(o, list) else o

    def summary(f, run, runners):
        return without_runner(json.loads(f.read_text().replace(str(tmp_path / run), "")), runners)
    summaries = sorted((tmp_path / "pool").rglob("summary.json"))
    assert len(summaries) >= 10
    pool_runners: list = []
    for p in summaries:
        q = tmp_path / "parts" / p.relative_to(tmp_path / "pool")
        assert summary(p, "pool", pool_runners) == summary(q, "parts", []), p
    assert len(pool_runners) >= 10 and all(r["tasks_run"] == 0 for r in pool_runners)
    for p in (tmp_path / "pool").rglob("REPORT.md"):
        q = tmp_path / "parts" / p.relative_to(tmp_path / "pool")
        a, b = ([ln.replace(str(tmp_path / d), "") for ln in f.read_text().splitlines() if not ln.startswith("Wall time")]
                for f, d in ((p, "pool"), (q, "parts")))
        assert a == b, p


def test_run_jobs_runs_follow_ups_first_then_the_longest(tmp_path, monkeypatch):
    """Runner.run_jobs on one worker: the tasks of a job with a follow-up first, then the longest;
    a follow-up released when its job's last task ends, with its job's results in task order;
    a cached task is not run again."""
    from harness.experiments import tasks as tasks_mod
    from harness.experiments.tasks import Job

    order = []

    def fake_run_task(t):
        order.append(t.tag)
        return {"key": t.key(), "study": t.study, "tag": t.tag, "agents": {}, "agent_ticks": 0, "slot_ticks": 0,
                "wall_s": 0.0}
    monkeypatch.setattr(tasks_mod, "run_task", fake_run_task)

    def task(tag, n_agents):
        return Task("s", P.to_dict(), 1, Agents.table1(np.arange(n_agents), 2, 1, P).to_dict(), tag=tag)
    seen = []

    def then(results):
        seen.append([r["tag"] for r in results])
        return [Job([task("eval", 4)], tmp_path)]
    r = Runner(tmp_path, workers=1, progress=False)
    r.run_jobs([Job([task("small", 1), task("big", 5)], tmp_path),
                Job([task("train_a", 2), task("train_b", 3)], tmp_path, then)])
    assert order == ["train_b", "train_a", "big", "eval", "small"]   # eval: released, then by length
    assert seen == [["train_a", "train_b"]]
    again = Runner(tmp_path, workers=1, progress=False)
    order.clear()
    again.run_jobs([Job([task("big", 5)], tmp_path)])
    assert order == [] and again.stats["tasks_cached"] == 1


def test_run_jobs_on_dask_stores_what_run_computes(tmp_path):
    """Runner.run_jobs on a Dask cluster (every ready task submitted with its priority, a
    follow-up submitted when its job ends) stores the results Runner.run computes in process."""
    import json

    from dask.distributed import Client, LocalCluster

    from harness.experiments.tasks import Job

    first = _tasks(Agents.table1(np.arange(4), 3, 2, P), 2, study="first")
    follow = _tasks(Agents.table1(np.arange(10, 13), 2, 2, P), 2, study="follow")
    released = []

    def then(results):
        released.append(len(results))
        return [Job(follow, tmp_path / "dask")]
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cl, \
            Client(cl) as client:
        Runner(tmp_path / "dask", scheduler=client, progress=False).run_jobs([Job(first, tmp_path / "dask", then)])
    assert released == [2]
    want = merge_agents(Runner(tmp_path / "local", workers=1, progress=False).run(first + follow))
    got = merge_agents([json.loads(p.read_text()) for p in (tmp_path / "dask").rglob("tasks/*.json")])
    assert got == want and len(got) == 7
