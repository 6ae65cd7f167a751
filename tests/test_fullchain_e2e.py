"""python -m harness episodes in the full chain: drone (true vehicle + C core in estimate mode) and
critic over a real Ivy bus, a few episodes, the summary names the chain."""
from __future__ import annotations

from harness.bus_session import run
from harness.checkpoint import read_json


def test_episodes_fly_the_full_chain_over_the_bus(tmp_path):
    s = run(tmp_path / "run", 3, 2, chain="full", progress=False)
    assert s["chain"] == "full" and s["episodes"] == 5 and s["rejected"] == [] and s["lost"] == []
    assert (tmp_path / "run" / "summary.json").is_file() and (tmp_path / "run" / "learning_curve.png").is_file()
    assert read_json(tmp_path / "run" / "summary.json")["chain"] == "full"
    logs = sorted((tmp_path / "run" / "flash").glob("*.csv"))
    assert len(logs) == 5
    # the module estimated the state itself: the logged signal is not the injected one (there is none)
    text = logs[0].read_text().splitlines()
    head = text[0].split(",")
    row = dict(zip(head, text[1].split(",")))
    assert float(row["acc_z"]) < -9.0 and float(row["rpm_1"]) > 5000
