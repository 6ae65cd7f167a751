"""The rehearsal in Paparazzi's simulator (NPS): the glue built with USE_NPS runs the core in paper
mode on F_ext,z/m = Eq 18 at the simulated height + the profile's filtered noise, computed inside
the module (airflow_oa_nps.c), and flies whole episodes in the project's fake Paparazzi
(tests/test_bebop_build.py FAKE_PAPARAZZI_C, its nps build: no Bebop board, no rotor speeds).

Checked against independent expectations:
- the signal: Eq 18 of sim.groundeffect (the simulator's) and the noise of sim.noise's filter on
  the same unit normals (xorshift32 of sim.rng, Box-Muller), bit for bit in float32; its filtered
  standard deviation is the paper's 0.123 N/kg (section V.A.1);
- noise off (NOISE_SIGMA 0): a policy saving in the bins below -0.25 N/kg saves where Eq 18 + the
  noise mean crosses -0.25 (the top bin's edge), at the height found by inverting Eq 18 in Python (brentq);
- with noise: every logged state signal is Eq 18 at the logged height + noise sample `tick`, every
  decision's state is its bin (sim.actor.state_bin) and previous action, and the ground station's
  own checks (harness.episode_log: trailer, announcement, policy) accept each episode log, which
  its learner (harness.learner, the paper's Q(lambda)) then learns from, as against the drone.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.signal import lfilter

from codegen.columns import NAMES
from codegen.protocol import CODE_TO_INDEX, Action, Outcome, n_states
from codegen.render import render
from codegen.schema import load_params
from harness.critic import CriticConfig, Steps
from harness.episode_log import check_announcement, check_policy, load_episode
from harness.learner import Learner, make_critic, policy_stream_seed
from sim.actor import bin_constants, state_bin
from sim.groundeffect import GroundEffect, f_ext_eq18
from sim.noise import butterworth2_coeffs, filtered_std_ratio
from sim.rng import XorShift32
from sim.task_world import law as task_law
from sim.task_world import task_world
from test_bebop_build import MODDIR, _build_fake, _ev, _policy_payload, _render  # noqa: F401

ROOT = Path(__file__).resolve().parent.parent
P = load_params(ROOT / "params" / "bebop1.toml")
NPS_SEED = 0x2545F491
_E0, _INV_W, _NB = bin_constants(P)
SAVE_BELOW = float(_E0) + (_NB - 2) / float(_INV_W)  # N/kg: the lower edge of the top bin (-0.25; bins 0..7 save)

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")


def nps_signal_reference(z32: np.ndarray, seed: int = NPS_SEED, params=P, sigma: float | None = None) -> np.ndarray:
    """Sample k of the module's NPS signal at float32 height z32[k] (a ceiling or wall task: its
    distance), computed by the simulator's own law (Eq 18; a task's: sim.task_world, the paper-mode
    plant's) and noise filter on the stream's unit normals."""
    n = len(z32)
    st = XorShift32([seed])
    u = np.array([int(st.next()[0]) >> 8 for _ in range(2 * n)], dtype=np.float64)
    u1, u2 = (u[0::2] + 1.0) / 2.0 ** 24, u[1::2] / 2.0 ** 24
    normal = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
    b0, b1, b2, a0, a1 = butterworth2_coeffs(params.filters.noise_cutoff, params.episode.freq)
    y = lfilter([b0, b1, b2], [1.0, a0, a1], normal)
    sigma = params.filters.noise_sigma if sigma is None else sigma
    return (_law(params, np.asarray(z32, np.float64)) + params.filters.noise_mean + sigma * y).astype(np.float32)


def _law(params, d: np.ndarray) -> np.ndarray:
    """The simulator's state signal at distance d: Eq 18 (ground), else the task's world's law."""
    if params.task.obstacle == "ground":
        return f_ext_eq18(d, GroundEffect.from_params(params))
    return task_world(params).force(d)


PROBE_C = r'''
#include <stdio.h>
#include <stdlib.h>
#include "airflow_oa_nps.h"
/* usage: probe N: N signal samples at heights 0.01 .. 1.2 m (k % 1190 mm), one per line */
int main(int argc, char **argv)
{
  airflow_oa_nps_t s;
  long k, n = argc > 1 ? atol(argv[1]) : 1000;
  airflow_oa_nps_init(&s, 0x2545F491u);
  for (k = 0; k < n; k++) {
    float z = 0.01f + 0.001f * (float)(k % 1190);
    printf("%.9g %.9g %.17g %.17g\n", (double)z, (double)airflow_oa_nps_signal(&s, z), airflow_oa_nps_eq18((double)z),
           airflow_oa_nps_law((double)z));
  }
  return 0;
}
'''


@pytest.fixture(scope="module")
def overlay(tmp_path_factory) -> Path:
    return _render(tmp_path_factory.mktemp("nps_overlay"))


def _probe(overlay, tmp_path, n):
    src = tmp_path / "probe.c"
    src.write_text(PROBE_C)
    exe = tmp_path / "probe"
    mod = overlay / MODDIR
    r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{mod}", str(src), str(mod / "airflow_oa_nps.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(exe), str(n)], capture_output=True, text=True, check=True).stdout
    z, f, eq18, law = np.array([ln.split() for ln in out.splitlines()], dtype=np.float64).T
    assert np.array_equal(law, eq18) or overlay.name.startswith("nps_task")  # the ground's law is Eq 18
    return z.astype(np.float32).astype(np.float64), f, law  # the float32 heights the module had


def test_nps_signal_is_the_simulators_eq18_plus_its_noise(overlay, tmp_path):
    z, f, eq18 = _probe(overlay, tmp_path, 20000)
    ge = GroundEffect.from_params(P)
    np.testing.assert_allclose(eq18, f_ext_eq18(z, ge), rtol=1e-12, atol=1e-12)   # the profile's Eq 18
    want = nps_signal_reference(z.astype(np.float32))
    assert np.array_equal(f.astype(np.float32), want)                              # bit for bit in float32


def test_nps_noise_has_the_papers_filtered_statistics(overlay, tmp_path):
    z, f, eq18 = _probe(overlay, tmp_path, 400000)
    noise = f - eq18
    want_std = P.filters.noise_sigma * filtered_std_ratio(P.filters.noise_cutoff, P.episode.freq)
    assert want_std == pytest.approx(0.123, abs=0.001)  # section V.A.1
    assert noise.std() == pytest.approx(want_std, rel=0.05)
    assert noise.mean() == pytest.approx(P.filters.noise_mean, abs=0.01)


def _save_policy(evaluation=True, seq=1, **kw):
    codes = [int(Action.SAVE) if s // 3 <= 7 else int(Action.NO_ACTION) for s in range(n_states(P))]
    return codes, _policy_payload(seq=seq, episode=seq, flags=1 if evaluation else 0, actions=codes, **kw)


def _rows(path: Path) -> dict[str, np.ndarray]:
    lines = [ln for ln in path.read_text().splitlines()[1:] if not ln.startswith("#")]
    data = np.array([ln.split(",") for ln in lines], dtype=np.float64)
    return {n: data[:, i] for i, n in enumerate(NAMES)}


def _fly(overlay, work, policies, defines=()):
    logs = work / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", work, logs, nps=True, defines=defines)
    run = subprocess.run([str(exe), *[p.hex() for p in policies]], capture_output=True, text=True, timeout=300,
                         env={"AOA_LOG_DIR": str(logs)})
    assert run.returncode == 0, run.stderr
    return [ln.split() for ln in run.stdout.splitlines()], logs


def test_nps_without_noise_saves_where_eq18_crosses_the_learnt_bin(overlay, tmp_path):
    codes, pay = _save_policy()
    events, logs = _fly(overlay, tmp_path, [pay], defines=["-DAIRFLOW_OA_NPS_NOISE_SIGMA=0.0"])
    ge, mean = GroundEffect.from_params(P), P.filters.noise_mean
    z_star = brentq(lambda z: f_ext_eq18(z, ge) + mean - SAVE_BELOW, 0.03, 1.0)
    (ep,) = _ev(events, "RL_EPISODE")
    assert int(ep[4]) == Outcome.CORRECT_SAVE and z_star < P.episode.z_ge
    rows = _rows(logs / f"ep{int(ep[8])}.csv")
    dec = rows["action"] > 0
    save = np.flatnonzero(rows["action"] == int(Action.SAVE))[0]
    step = P.guidance.descent_speed / P.episode.freq  # m per tick of the descent
    assert z_star - 1.5 * step <= rows["z"][save] <= z_star
    # every decision before it saw the top bin; the save's state is in bin 7 (no noise: no flicker)
    assert np.all(rows["f_ext_z"][dec & (np.arange(len(dec)) < save)] >= SAVE_BELOW)
    assert int(rows["state"][save]) // 3 == 7
    # the Eq 18 of the module's NPS signal, at every logged height (noise off: its mean)
    z32 = rows["z"].astype(np.float32)
    assert np.array_equal(rows["f_ext_z"].astype(np.float32), (f_ext_eq18(z32.astype(np.float64), ge) + mean).astype(np.float32))
    # paper mode: no rotor-gain initialisation (Eq 10 needs rotor speeds NPS does not have)
    ep0 = _rows(logs / "ep0.csv")
    assert 1 not in set(ep0["phase"].astype(int).tolist())  # Phase.INIT


def test_nps_episodes_are_paper_mode_and_the_ground_learns_them(overlay, tmp_path):
    rng = np.random.default_rng(5)
    ns = n_states(P)
    plans = [_save_policy(seq=1)]
    codes = rng.integers(1, 4, ns).tolist()
    plans.append((codes, _policy_payload(seq=2, episode=2, flags=0, actions=codes, eps=0.05,
                                         explore=int(rng.integers(0, 2 ** ns)))))
    codes = [int(Action.NO_ACTION)] * ns
    plans.append((codes, _policy_payload(seq=3, episode=3, flags=1, actions=codes)))
    plans.append(_save_policy(evaluation=False, seq=4, eps=0.02))
    events, logs = _fly(overlay, tmp_path, [p for _, p in plans])
    eps = _ev(events, "RL_EPISODE")
    assert [int(e[3]) for e in eps] == [1, 2, 3, 4]
    assert int(eps[2][4]) == Outcome.CRASH  # no-action all the way down
    critic = make_critic("paper", 1, CriticConfig.from_params(P, 4), ns)
    learner = Learner.station(critic, XorShift32([policy_stream_seed(1, 0)]), 4, P.learning.ties)
    q0 = learner.q.copy()
    all_rows = [_rows(logs / "ep0.csv")]
    for e, (codes, _) in zip(eps, plans):
        path = logs / f"ep{int(e[8])}.csv"
        steps = load_episode(path, P)  # the ground station's reader: trailer, rows, rewards
        check_announcement(steps, {"episode": int(e[3]), "policy_seq": int(e[7]), "outcome": int(e[4])}, str(path))
        check_policy(steps, codes, str(path))
        assert steps.outcome == int(e[4])
        rows = _rows(path)
        all_rows.append(rows)
        dec = rows["action"] > 0
        dec &= rows["action"] != int(Action.ABORTED)
        # the state of each decision: the bin of its signal and the previous decision's action
        prev = np.concatenate([[0], CODE_TO_INDEX[rows["action"][dec].astype(np.int64)][:-1]])
        np.testing.assert_array_equal(rows["state"][dec], state_bin(rows["f_ext_z"][dec], P) * 3 + prev)
        if int(e[3]) in (2, 4):  # training episodes: the critic learns, as on the ground
            learner.learn(np.zeros(1, np.int64), Steps.from_lists([(steps.states, steps.actions, steps.rewards,
                                                                     steps.explore)]))
    assert not np.array_equal(learner.q, q0)
    # every tick's signal, from the module's start: Eq 18 at its height + noise sample `tick`
    ticks = np.concatenate([r["tick"] for r in all_rows]).astype(np.int64)
    z = np.concatenate([r["z"] for r in all_rows]).astype(np.float32)
    f = np.concatenate([r["f_ext_z"] for r in all_rows]).astype(np.float32)
    order = np.argsort(ticks, kind="stable")
    ticks, z, f = ticks[order], z[order], f[order]
    assert np.array_equal(ticks, np.arange(len(ticks)))  # no tick lost between the files
    assert np.array_equal(f, nps_signal_reference(z))


# ---- a ceiling or wall task (docs/nps.md): the NPS signal is the task's law at the distance ----
TASK_P = {t: load_params(ROOT / "params" / "bebop1.toml", overlays=[f"tasks/{t}"]) for t in ("ceiling", "wall")}


@pytest.fixture(scope="module", params=sorted(TASK_P))
def task_overlay(tmp_path_factory, request):
    task = request.param
    return task, _render(tmp_path_factory.mktemp(f"nps_task_{task}"), task=task)


def test_nps_signal_of_a_task_is_its_law_plus_the_noise(task_overlay, tmp_path):
    """The module's law is sim.obstacles' (the independent owner of the ceiling's Eq 2 and the wall's
    law) at the distance, and the signal equals the paper-mode plant's law (sim.task_world, the same
    C) + sim.noise's filter on the same unit normals, bit for bit in float32."""
    task, overlay = task_overlay
    params = TASK_P[task]
    d, f, law = _probe(overlay, tmp_path, 20000)
    np.testing.assert_allclose(law, task_law(params, d), rtol=1e-12, atol=1e-15)
    assert np.array_equal(law, task_world(params).force(d))                        # the plant's bits
    assert np.array_equal(f.astype(np.float32), nps_signal_reference(d.astype(np.float32), params=params))
    assert law[0] < -0.3 and abs(law[-1]) < 0.02      # steep near the obstacle, about 0 far from it


def test_nps_task_episode_saves_where_its_law_crosses_the_learnt_bin(task_overlay, tmp_path):
    """Noise off, the fake Paparazzi's NPS build of the task's glue flies an episode toward the
    ceiling (up) or the wall (east): the save-below-the-top-bin policy saves at the distance where
    the task's law + the noise mean crosses its top bin's lower edge (brentq on sim.obstacles' law), a correct
    save; every logged signal is the law at the logged distance + the mean."""
    task, overlay = task_overlay
    params = TASK_P[task]
    ep, mean = params.episode, params.filters.noise_mean
    codes, pay = _save_policy()
    events, logs = _fly(overlay, tmp_path, [pay], defines=[f"-DFAKE_TASK={1 if task == 'ceiling' else 2}",
                                                           "-DAIRFLOW_OA_NPS_NOISE_SIGMA=0.0"])
    low = 0.06 if task == "ceiling" else 0.156     # above the clamps (ceiling.c_min, the wall's d_min 0.155 m)
    st = params.state          # the task's bins (the wall's are fitted to its signal, docs/task_bins.md)
    edge = st.bin_first_centre + (st.n_bins - 1.5) * st.bin_width   # the top bin's lower edge (ground: -0.25)
    d_star = brentq(lambda d: float(task_law(params, d)[0]) + mean - edge, low, 1.0)
    (rec,) = _ev(events, "RL_EPISODE")
    assert int(rec[4]) == Outcome.CORRECT_SAVE and d_star < ep.z_ge
    rows = _rows(logs / f"ep{int(rec[8])}.csv")
    save = np.flatnonzero(rows["action"] == int(Action.SAVE))[0]
    step = params.guidance.descent_speed / params.episode.freq
    assert d_star - 1.5 * step <= rows["z"][save] <= d_star + 1e-6
    assert int(rows["state"][save]) // 3 == 7
    z32 = rows["z"].astype(np.float32)
    sig = rows["f_ext_z"].astype(np.float32)
    assert np.array_equal(sig, (task_world(params).force(z32.astype(np.float64)) + mean).astype(np.float32))
