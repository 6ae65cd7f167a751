"""Episode logs -> semi-Markov steps with Eq 19/20 rewards; corrupt logs refused, Q untouched."""
import json

import numpy as np
import pytest

from codegen.logio import write_log
from codegen.schema import load_params
from harness.episode_log import EpisodeLogError, load_episode
from harness.replay import main as replay_main

P = load_params("bebop1")


def make_log(decisions, n_ticks, z_of_tick, episode=3):
    """decisions: {tick: (bin, action code)}; prev action follows the decisions."""
    tick = np.arange(100, 100 + n_ticks)
    state = np.full(n_ticks, -1)
    action = np.zeros(n_ticks, int)
    prev = 0
    col = {1: 0, 2: 1, 3: 2}
    for t, (b, code) in sorted(decisions.items()):
        state[t] = b * 3 + prev
        action[t] = code
        prev = col[code]
    return {"tick": tick, "episode": np.full(n_ticks, episode), "z": z_of_tick(np.arange(n_ticks)),
            "state": state, "action": action, "explore": np.zeros(n_ticks, int)}


def descent(t):
    return 1.0 - 0.3 * t / 512.0


def test_correct_save_after_hover_by_hand():
    # no-action at 0.8 m, hover at 0.3 m (-100), save at z = 0.15 m: -50*(0.25-0.15)/0.2 = -25
    t_hover = int((1.0 - 0.3) / 0.3 * 512)
    t_save = t_hover + 256
    z = lambda t: np.where(t < t_hover, descent(t), np.where(t < t_save, 0.3, 0.15))
    log = make_log({0: (8, 1), t_hover: (6, 3), t_save: (4, 2)}, t_save + 512, z)
    ep = load_episode(log, P)
    assert ep.states.tolist() == [8 * 3 + 0, 6 * 3 + 0, 4 * 3 + 2]
    assert ep.actions.tolist() == [0, 2, 1]
    np.testing.assert_allclose(ep.rewards, [0.0, -100.0, -25.0])
    assert ep.outcome.name == "CORRECT_SAVE"


def test_crash_penalty_goes_to_the_step_it_happened_in():
    n = 3300
    decisions = {t: (8, 1) for t in range(0, n, 1) if descent(t) > 0.05}
    log = make_log(decisions, n, descent)
    ep = load_episode(log, P)
    assert ep.outcome.name == "CRASH"
    assert ep.total_reward == -2000.0
    assert ep.rewards[-1] == -2000.0 and np.all(ep.rewards[:-1] == 0)


@pytest.mark.parametrize("corrupt,words", [
    (lambda L: L.update(tick=np.delete(L["tick"], 5)) or {k: (np.delete(v, 5) if k != "tick" else v) for k, v in L.items()}, "ticks jump"),
    (lambda L: L["action"].__setitem__(0, 9) or L, "unknown action code 9"),
    (lambda L: L["state"].__setitem__(0, 99) or L, "state index outside"),
    (lambda L: L["state"].__setitem__(1, 8 * 3 + 2) or L, "previous action does not match"),
    (lambda L: L["episode"].__setitem__(4, 7) or L, "one episode per log"),
])
def test_corrupt_logs_are_refused(corrupt, words):
    log = make_log({t: (8, 1) for t in range(10)}, 10, descent)
    with pytest.raises(EpisodeLogError, match=words):
        load_episode(corrupt(log), P)


def test_replay_cli_skips_a_truncated_log_and_keeps_q(tmp_path):
    good = make_log({0: (8, 1), 1: (8, 2)}, 600, lambda t: np.full(len(t), 0.2))
    write_log(tmp_path / "ep1.csv", good)
    text = (tmp_path / "ep1.csv").read_text().splitlines()
    (tmp_path / "ep2.csv").write_text("\n".join(text[:40] + [text[40][:7]]) + "\n")  # cut mid-row
    rc = replay_main([str(tmp_path / "ep1.csv"), str(tmp_path / "ep2.csv"), "--out", str(tmp_path / "q.json")])
    assert rc == 1
    q = json.loads((tmp_path / "q.json").read_text())
    assert q["episodes"] == 1
    # save at 0.2 m: -50 * 0.05 / 0.2 = -12.5, learned with alpha0 = 0.5
    assert q["q"][8 * 3 + 0][1] == pytest.approx(-6.25)
    # the no-action before it (same state, trace gamma*lambda = 0.1) gets 0.5 * -12.5 * 0.1
    assert q["q"][24][0] == pytest.approx(-0.625)
    assert q["greedy"][24] == 3  # hover, the only action still at 0


def test_aborted_episode_is_not_learned():
    log = make_log({t: (8, 1) for t in range(10)}, 12, lambda t: np.full(len(t), 0.6))
    log["action"][11] = 4  # safety abort at 0.6 m: the height was lost, not a crash
    with pytest.raises(EpisodeLogError, match="aborted by the safety controller at tick 111"):
        load_episode(log, P)
