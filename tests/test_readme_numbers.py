"""The docs' numbers are generated from the committed results (harness.experiments.readme): the
blocks in README.md, docs/authors_code.md and docs/mcu.md must equal what the sources give now, and they must
follow a changed source."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from harness.experiments import readme

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("README.md", "docs/authors_code.md", "docs/paper_headline.json", "bench/results/episodes_seeds.json",
           "bench/results/chain_ceiling.json", "bench/results/authors_side_by_side.json",
           "bench/results/authors_side_by_side_100.json", "bench/results/differences.json",
           "docs/mcu.md", "bench/results/mcu_size.json", "docs/obstacles.md", "bench/results/obstacles.json",
           "docs/obstacle_chain.md", "bench/results/obstacle_chain.json",
           "docs/ceiling_init.md", "bench/results/ceiling_init.json")


@pytest.mark.parametrize("rel", sorted(readme.BLOCKS))
def test_generated_numbers_are_current(rel):
    text = (ROOT / rel).read_text()
    assert readme.splice(text, readme.BLOCKS[rel](ROOT)) == text, \
        f"{rel}'s numbers are stale: run `python -m harness experiments readme`"


@pytest.fixture
def copy(tmp_path):
    for rel in SOURCES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    return tmp_path


def test_a_changed_result_makes_the_readme_stale_and_rewriting_fixes_it(copy, capsys):
    es = json.loads((copy / "bench/results/episodes_seeds.json").read_text())
    main = es["main_learner"]
    es["learners"][main]["batch_full"]["share_80"] = 12.5
    (copy / "bench/results/episodes_seeds.json").write_text(json.dumps(es))
    assert readme.main(["--check", "--root", str(copy)]) == 1
    assert "stale" in capsys.readouterr().out
    assert readme.main(["--root", str(copy)]) == 0
    block = (copy / "README.md").read_text()
    row = next(line for line in block.splitlines() if line.startswith("| `make episodes`"))
    assert "12 % of 100 seeds in batch (full chain)" in row     # the main job's cell follows the source
    assert readme.main(["--check", "--root", str(copy)]) == 0


def test_a_changed_difference_reaches_the_authors_table(copy):
    d = json.loads((copy / "bench/results/differences.json").read_text())
    d["variants"]["alpha_k_half"]["runs"][0]["share80"] = 12.0
    (copy / "bench/results/differences.json").write_text(json.dumps(d))
    assert readme.main(["--check", "--root", str(copy)]) == 1
    assert readme.main(["--root", str(copy)]) == 0
    row = next(line for line in (copy / "docs/authors_code.md").read_text().splitlines()
               if line.startswith("| alpha_k_half |"))
    assert row.split(" | ")[2] == "12, 82"


def test_a_changed_mcu_size_reaches_the_mcu_table(copy):
    d = json.loads((copy / "bench/results/mcu_size.json").read_text())
    d["targets"]["cortex-m0"]["flash"]["total"] = 11111
    (copy / "bench/results/mcu_size.json").write_text(json.dumps(d))
    assert readme.main(["--check", "--root", str(copy)]) == 1
    assert readme.main(["--root", str(copy)]) == 0
    row = next(line for line in (copy / "docs/mcu.md").read_text().splitlines() if line.startswith("| cortex-m0 |"))
    assert row.split(" | ")[1].startswith("11111 (")


def test_headline_tally_counts_the_papers_definitions_only():
    rows = [{"label": "a", "key": "a", "ours": "1", "paper": "1", "verdict": "PASS"},
            {"label": "  variant, b", "key": "a", "ours": "1", "paper": "1", "verdict": "PASS"},
            {"label": "c", "key": "c", "ours": "2", "paper": "1", "verdict": "MISS"}]
    s = {"seeds": [1], "claims": rows, "not_judged": {"x": "why"},
         "reconciled": {"name": "n", "seeds": [1], "changes": {}, "rows": rows[:1], "learn": {}}}
    h = readme.headline(s, 10.0)
    assert (h["passed"], h["judged"], h["not_run"]) == (1, 2, ["x"])
    assert (h["reconciled"]["passed"], h["reconciled"]["judged"]) == (1, 1)


def test_a_readme_without_the_markers_is_refused_with_the_fix():
    with pytest.raises(ValueError, match="add the two lines"):
        readme.splice("# no block\n", "x")
