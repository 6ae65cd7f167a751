"""python -m harness experiments flight at a tiny scale: the three experiments run in the full chain,
learn from the core's own logs, and report; bad input is refused with one line."""
from __future__ import annotations

import json

import numpy as np

from codegen.schema import load_params
from harness.experiments.cli import main as experiments_main
from harness.experiments.flight import ChainTrainer


def test_the_reference_trainer_learns_from_the_cores_logs():
    p, t = load_params("bebop1"), load_params("bebop1_truth")
    tr = ChainTrainer(p, t, 2, seed=3, n_train=3, loop="python")
    res = tr.run(1)
    assert [len(r) for r in res] == [4, 4]
    assert [r["training"] for r in res[0]] == [True, True, True, False]
    assert np.any(tr.q != 0.0)                              # the critic updated on the logged steps
    assert all(r["outcome"] in ("CORRECT_SAVE", "FALSE_SAVE", "CRASH", "TIMEOUT") for x in res for r in x)


def test_flight_report_at_tiny_scale(tmp_path):
    assert experiments_main(["flight", "--out", str(tmp_path), "--seeds", "2", "--train", "2", "--eval", "2",
                             "--study-agents", "2", "--study-episodes", "4"]) == 0
    d = tmp_path / "flight"
    rep = (d / "REPORT.md").read_text()
    for row in ("(a) top policy, full chain", "(a) same policy, paper mode", "(b) the study's top agent",
                "(c) 2 agents", "paper-mode study of 2 agents x 4 episodes"):
        assert row in rep
    # the paper's 80 % of 20 flights, its Wilson 95 % interval 58.4..91.9 % (published.py), judges (a) and (c)
    assert rep.count("| 58..92 |") == 2
    s = json.loads((d / "flight.json").read_text())
    assert len(s["c_scratch"]) == 2 and s["a_full_chain"]["episodes"] == 2
    assert (d / "estimate_vs_truth.png").stat().st_size > 1000 and (d / "learning_curves.png").is_file()


def test_a_missing_policy_file_is_refused(tmp_path, capsys):
    assert experiments_main(["flight", "--out", str(tmp_path), "--policy", str(tmp_path / "nope.json")]) == 2
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "no such file" in out[0]
