"""State bins fitted to a task's signal (sim/task_bins.py, docs/task_bins.md): the rule gives back
the paper's bins on the ground's Eq 18, the wall's overlay holds the rule's output (a stale number
fails), the wall's exploring start begins outside its crash distance under both configurations, and
the fitted bins do what they are for (the mean state leaves the far bin inside the correct-save band)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from codegen.schema import ParamError, load_overlay, load_params, load_truth
from harness.experiments import task_bins as cmd
from harness.experiments import task_study
from sim import obstacles, task_snr
from sim.groundeffect import GroundEffect, f_ext_eq18
from sim.task_bins import fit_bins, rounded, within_paper_rounding
from sim.task_world import with_law

ROOT = Path(__file__).resolve().parents[1]
PAPER = {"bin_first_centre": -1.0, "bin_width": 0.1, "n_bins": 9}      # section V.A: 9 bins from -1.0 N/kg


def task_params(task: str, *over: str):
    return with_law(load_params("bebop1", [*over, f"tasks/{task}"]))


def test_the_rule_gives_back_the_papers_ground_bins():
    p = load_params("bebop1")
    fit = fit_bins(p)
    # independently: Eq 18 (sim.groundeffect) at the crash height and far away, plus the noise mean
    ge = GroundEffect.from_params(p)
    far = float(f_ext_eq18(1e4, ge)) + p.filters.noise_mean
    crash = float(f_ext_eq18(p.episode.z_term, ge)) + p.filters.noise_mean
    assert fit["bin_first_centre"] == pytest.approx(crash, abs=1e-9)
    assert fit["bin_width"] == pytest.approx((far - crash) / 9, abs=1e-6)
    assert round(fit["bin_first_centre"], 1) == PAPER["bin_first_centre"]      # -1.013 -> -1.0
    assert round(fit["bin_width"], 2) == PAPER["bin_width"]                    # 0.102 -> 0.10
    assert within_paper_rounding(PAPER, fit) and fit["n_bins"] == 9
    assert not within_paper_rounding(PAPER, fit_bins(task_params("wall")))     # the wall's are not the ground's


def test_the_wall_overlay_holds_the_rules_bins():
    p = task_params("wall")
    ov = load_overlay("tasks/wall").changes
    fit = rounded(fit_bins(p))
    assert {k: ov[f"state__{k}"] for k in fit} == fit          # rerun `task-bins --task wall --write` if stale
    assert cmd.main(["--task", "wall", "--check"]) == 0
    # the law's owner, sim.obstacles, at the crash distance and far away: the first centre and the width
    w = obstacles.wall_wrench
    truth = load_truth("bebop1")
    far = float(w(task_snr.FAR, truth, bearing=0.0).fx[0]) + p.filters.noise_mean
    crash = float(w(p.episode.z_term, truth, bearing=0.0).fx[0]) + p.filters.noise_mean
    assert fit["bin_first_centre"] == pytest.approx(crash, abs=1e-4)
    assert fit["bin_width"] == pytest.approx((far - crash) / p.state.n_bins, abs=1e-4)


def test_the_fitted_bins_let_the_wall_state_tell_in_the_band():
    p = task_params("wall")
    ground_bins = p.replace(**{f"state__{k}": v for k, v in PAPER.items()})
    late = task_snr.leaves_far_bin(ground_bins)
    assert late - p.episode.z_term < 0.005                      # the ground's bins: 2.5 mm before the crash
    d = task_snr.leaves_far_bin(p)
    assert p.episode.z_term + 0.1 < d < p.episode.z_ge           # fitted: inside the band, > 100 mm before
    # the mean state at the crash distance is the first bin's centre, far away it is in the last bin
    st = p.state
    crash = task_snr.far_state(p) + float(task_snr.signal(p, p.episode.z_term)[0])
    assert crash == pytest.approx(st.bin_first_centre, abs=1e-4)
    assert task_snr.far_state(p) > task_snr.far_bin_edge(p)


def test_the_ceiling_keeps_the_ground_bins_which_the_rule_would_widen():
    p = task_params("ceiling")
    assert within_paper_rounding({k: getattr(p.state, k) for k in PAPER}, fit_bins(load_params("bebop1")))
    fit = fit_bins(p)
    assert fit["bin_width"] > 2 * PAPER["bin_width"]            # materially different: docs/task_bins.md
    assert cmd.main(["--task", "ceiling", "--check"]) == 1


@pytest.mark.parametrize("config", [[], ["reconciled"]])
def test_the_wall_exploring_start_begins_outside_its_crash_distance(config):
    p = load_params("bebop1", [*config, "tasks/wall"])
    assert p.episode.z_term < p.episode.z_expl_min < p.episode.z_expl_max
    assert p.episode.z_expl_max == load_params("bebop1", config).episode.z_expl_max   # the configuration's end
    with pytest.raises(ParamError, match="z_term < episode.z_expl_min"):                # the old start is refused
        p.replace(episode__z_expl_min=0.1)


def test_write_puts_the_rules_bins_into_a_stale_overlay(tmp_path, monkeypatch):
    (tmp_path / "tasks").mkdir()
    f = tmp_path / "tasks" / "wall.toml"
    shutil.copyfile(cmd.OVERLAYS_DIR / "tasks" / "wall.toml", f)
    f.write_text(f.read_text().replace("bin_width = ", "bin_width = 9").replace("[task]", "# note\n[task]"))
    monkeypatch.setattr(cmd, "OVERLAYS_DIR", tmp_path)
    assert cmd.write_overlay("wall", cmd.state_toml(task_params("wall"))) == str(f)
    written = load_overlay(f).changes
    fit = rounded(fit_bins(task_params("wall")))
    assert {k: written[f"state__{k}"] for k in fit} == fit
    assert written["episode__z_expl_min"] == 0.22 and "# note" in f.read_text()   # the rest kept
    assert f.read_text().count("[state]") == 1


def test_bad_input_is_refused(capsys):
    assert cmd.main(["--task", "ground", "--write"]) == 2
    assert "--task ceiling|wall" in capsys.readouterr().err
    assert cmd.main(["--task", "wall", "--set", "task__signal=tau_x"]) == 2
    assert "falls toward the obstacle" in capsys.readouterr().err


def _data(kind: str, leave: float, share0: float) -> tuple[dict, dict]:
    """A wall study's JSON (docs/task_wall.json's shape) with its bins, leave distance and sigma-0 share set."""
    data = json.loads((ROOT / "docs" / "task_wall.json").read_text())   # the study over seeds: its first seed's
    s = str(data["seeds"][0])
    t, g = (data["per_seed"][s][k] | {"signal": data["signal"][k]} for k in ("task", "ground"))
    t["bins"] = {"used": PAPER if kind == "ground" else rounded(fit_bins(task_params("wall"))),
                 "rule": rounded(fit_bins(task_params("wall"))), "kind": kind, "ground_bins_leave_m": 0.1725}
    g["bins"] = {"used": PAPER, "rule": rounded(fit_bins(load_params("bebop1"))), "kind": "paper"}
    t["signal"]["leaves_far_bin_m"] = leave
    t["train"]["share_80pct_saves"] = 0.0
    next(lv for lv in t["snr"]["levels"] if lv["sigma"] == 0)["share_80pct_saves"] = share0
    return t, g


def test_the_verdict_says_which_bins_and_why():
    t, g = _data("rule", 0.2864, 100.0)
    text = "\n".join(task_study.verdict(t, g))
    assert "state bins are fitted to its signal (9 bins from -0.262 N/kg, 0.0352 N/kg wide" in text
    assert "would leave the far bin at 0.1725 m" in text
    assert "The noise hides it" in text and "116 mm before the crash" in text      # 0.2864 - 0.17
    t, g = _data("ground", 0.1725, 0.0)
    text = "\n".join(task_study.verdict(t, g))
    assert "state bins are the ground's (9 bins from -1.0 N/kg, 0.1 N/kg wide), not fitted" in text
    assert "leaves it only 2.5 mm before the crash distance" in text and "The noise hides it" not in text
    rest = json.loads((ROOT / "docs" / "task_wall.json").read_text())
    scale = rest["scale"] | {"seed": rest["seeds"][0]}
    report = task_study.report({"scale": scale, "command": rest["command"], "task": t, "ground": g})
    assert "The ground's state bins are the paper's" in report and "the same to within the paper's rounding" in report


def test_the_doc_states_the_rules_numbers():
    doc = " ".join((ROOT / "docs" / "task_bins.md").read_text().split())
    for task in ("ground", "wall", "ceiling"):
        p = load_params("bebop1") if task == "ground" else task_params(task)
        fit, crash = rounded(fit_bins(p)), fit_bins(p)["bin_first_centre"]
        far = task_snr.far_state(p)
        assert f"| {far:.3f} / {crash:.3f} | {fit['bin_first_centre']}, {fit['bin_width']} |" in doc, task
    wall = task_params("wall")
    assert f"leaves the far bin at {task_snr.leaves_far_bin(wall):.3f} m" in doc
    assert f"{task_snr.sigma_f(wall) / wall.state.bin_width:.1f} of the wall's bins" in doc
    ceil = task_params("ceiling")
    assert f"{fit_bins(ceil)['bin_width'] / 0.1:.1f} times as wide" in doc
    assert f"{1000 * (task_snr.leaves_far_bin(ceil) - ceil.episode.z_term):.0f} mm before the crash" in doc
