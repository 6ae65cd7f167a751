"""docs/fixed_point.md is generated from the committed bench/results/fixed_point.json (bench/fixed_point_doc.py),
and the committed run meets issue 19's figures over at least 100 episodes in each world."""
from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import fixed_point_doc  # noqa: E402


def test_the_report_is_the_rendering_of_its_json():
    d = json.loads((ROOT / "bench" / "results" / "fixed_point.json").read_text())
    assert (ROOT / "docs/fixed_point.md").read_text() == fixed_point_doc.render_doc(d)
    assert (ROOT / "docs/fixed_point_worst.png").stat().st_size > 10000


def test_the_committed_run_meets_the_figures_of_the_issue():
    d = json.loads((ROOT / "bench" / "results" / "fixed_point.json").read_text())
    lim = d["limits"]
    assert set(d["worlds"]) == {"paper", "full"}
    for name, w in d["worlds"].items():
        assert w["episodes"] >= 100, name
        assert w["max_fext_diff"] <= lim["max_fext_diff"], name
        assert w["same_bin"] >= lim["same_bin"] and w["same_action"] >= lim["same_action"], name
        assert w["same_outcome"] >= lim["same_outcome"], name
        assert sum(w["outcomes"]["fixed"].values()) == w["episodes"]
        assert len(w["outcomes"]["fixed"]) >= 2, name   # the episodes end in more than one way


def test_the_headline_with_the_fixed_core_is_within_the_float_cores_seed_spread():
    import re
    d = json.loads((ROOT / "bench" / "results" / "fixed_point.json").read_text())
    hl = d["headline"]
    assert len(hl) >= 3
    com = next(c for c in d["headline_committed"] if c["key"] == "share_80pct_saves")
    lo, hi = map(float, re.search(r"\(([\d.]+)\.\.([\d.]+)\)", com["ours"]).groups())
    fixed = [r["fixed"]["share_80pct_saves"] for r in hl.values()]
    assert lo <= sum(fixed) / len(fixed) <= hi
    for seed, r in hl.items():   # seed by seed, the two cores' studies agree
        assert abs(r["fixed"]["share_80pct_saves"] - r["float"]["share_80pct_saves"]) <= 5.0, seed
        assert r["fixed"]["key_state"] == r["float"]["key_state"], seed
