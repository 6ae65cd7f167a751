"""The task section ([task]) and the paper-mode worlds of the ceiling and the wall (sim.task_world).

Ground unchanged: a profile without [task] and one with the ground's are the same profile (values,
keys, configuration hash); the ground's bits are tests/test_reference.py's and test_sim_cplant.py's.
Each world: the numpy plant (sim.plant) equals the C plant (sim/cplant/plant.c) bit for bit; the
engine equals its Python reference (sim.reference) in the batch trainer; with the noise off the
signal the core reads is sim.obstacles' law at the true distance; a threshold policy saves where
that law crosses the bin edge (found by root finding on the law, not by the simulator).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from codegen.config_hash import config_hash
from codegen.protocol import INDEX_TO_CODE, Action, Column, Phase
from codegen.schema import ParamError, load_params
from harness.batch.agents import Agents
from harness.batch.trainer import BatchTrainer
from harness.module import Core, policy_payload
from sim.cplant import CVerticalPlant
from sim.engine import Engine
from sim.groundeffect import GroundEffect, f_ext_eq18
from sim.noise import StateNoise
from sim.plant import VerticalPlant
from sim.task_world import CEILING, GROUND, WALL, law, task_world

P = load_params("bebop1")
TASKS = {t: P.overlay(f"tasks/{t}") for t in ("ground", "ceiling", "wall")}


def signal_law(params, d):
    """The task's state signal at true distance d, from its owner: Eq 18 (sim.groundeffect) or sim.obstacles."""
    if params.task.obstacle == "ground":
        return np.atleast_1d(f_ext_eq18(np.asarray(d, float), GroundEffect.from_params(params)))
    return law(params, d)


# ---------------------------------------------------------------- the profile section
def test_ground_is_the_profile_as_before():
    assert P.task.obstacle == "ground" and "task" not in P.to_dict()        # params/bebop1.toml writes it
    bare = P.to_dict()
    from codegen.schema import Params
    assert Params(bare).to_dict() == P.to_dict() == TASKS["ground"].to_dict()
    assert config_hash(Params(bare)) == config_hash(P) == config_hash(TASKS["ground"])
    assert task_world(P).kind == GROUND and task_world(TASKS["ceiling"]).kind == CEILING
    assert task_world(TASKS["wall"]).kind == WALL


@pytest.mark.parametrize("changes,match", [
    ({"task__obstacle": "ceiling"}, "episode.save_form"),                 # a throttle save only climbs
    ({"task__obstacle": "wall", "episode__save_form": "climb"}, "task.signal"),   # f_ext_z does not sense a wall
    ({"task__heading": 30.0}, "only a wall task has a heading"),
    ({"task__obstacle": "moon"}, "task.obstacle"),
])
def test_a_task_the_profile_cannot_carry_is_refused(changes, match):
    with pytest.raises(ParamError, match=match):
        P.replace(**changes)


def test_a_world_law_without_its_section_names_it(tmp_path):
    prof = tmp_path / "lonely.toml"                                     # no params/lonely_truth.toml
    prof.write_text(open(P.source).read())
    q = load_params(prof).overlay("tasks/ceiling")
    with pytest.raises(ParamError, match=r"\[ceiling\]"):
        task_world(q)


# ---------------------------------------------------------------- the plants, numpy = C
@pytest.mark.parametrize("task", ["ceiling", "wall"])
def test_numpy_plant_equals_the_c_plant(task):
    p = TASKS[task]
    n = 3
    a, b = VerticalPlant(n, p), CVerticalPlant(n, p)
    z0 = np.array([1.0, 0.6, 0.4])
    a.reset(None, z0)
    b.reset(None, z0)
    rng = np.random.default_rng(3)
    # approach (CLIMB at -0.3: towards the obstacle), hover, save (away at 1 m/s), back and forth
    plan = [(0, -0.3, 900), (1, 0.0, 200), (0, 1.0, 300), (0, -0.3, 400), (1, 0.0, 100)]
    nearest = np.inf
    for mode, vz, ticks in plan:
        for _ in range(ticks):
            m = np.full(n, mode, np.int64)
            m[rng.random(n) < 0.01] = 1 - mode
            v = np.full(n, vz) + rng.normal(0, 0.05, n)
            thr = np.zeros(n)
            a.step(m, v, thr)
            b.step(m, v, thr)
            for k in ("z", "vz", "acc_z", "f_ext"):
                np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
            nearest = min(nearest, a.z.min())
        a.set_hover_height(np.array([0.5, 0.7, 0.9]))
        b.set_hover_height(np.array([0.5, 0.7, 0.9]))
    assert nearest < 0.2                                               # it came near the obstacle
    # the force law the plant applies is the owner's (sim.obstacles), at the distance the plant reports
    np.testing.assert_allclose(a.f_ext, signal_law(p, a.z), rtol=1e-12)


def test_ceiling_approach_climbs_and_save_descends():
    p = TASKS["ceiling"]
    pl = CVerticalPlant(1, p)
    pl.reset(None, 1.0)
    for _ in range(512):
        pl.step(np.zeros(1, np.int64), np.array([-0.3]), np.zeros(1))   # approach: the distance shrinks
    pl.sync()
    assert 0.7 < pl.z[0] < 0.8 and pl.vz[0] < 0                        # ~0.3 m/s minus the speed-up
    height = -pl.dyn.z_ned[0]
    assert math.isclose(height + pl.z[0], p.flight.land_height)        # up: the ceiling at land_height
    assert height > p.flight.land_height - 1.0                         # it climbed from 2.5 m


# ---------------------------------------------------------------- the closed loop
def _fly(p, policy, ticks=6000):
    """One vehicle, noise off, one evaluation episode of ``policy`` in the paper world: per tick the
    true distance before the tick, the signal the core read, and the save decision's distance."""
    core = Core(1, p, seeds=np.array([5], np.uint32), inject=True, log=False)
    plant = CVerticalPlant(1, p, ext=(core.ffi, core.lib))
    eng = Engine(core, "paper", plant=plant)
    noise = StateNoise(1, p, 1, np.zeros(1))
    nz = eng.set_noise(noise.coeffs, 0.0, np.zeros(1), p.episode.start_height)
    g = noise.start(np.array([0]), np.zeros(1, np.int64))[0]
    eng.set_stream(0, g)
    nz[0] = noise.zi[0]
    sent, z, f, save = False, [], [], None
    out, s = core.out, core.sensors
    for _ in range(ticks):
        if out["phase"][0] == Phase.WAIT_POLICY and not out["has_pending"][0]:
            if sent:
                break
            assert core.uplink(0, policy_payload(1, 1, 1, policy, flags=1)) == 0
            sent = True
        zt = float(plant.z[0])
        eng.run(1)
        if out["phase"][0] != Phase.WAIT_POLICY and sent:
            z.append(zt)
            f.append(float(s["f_ext_inject"][0]))
            if out["state"][0] >= 0 and out["action"][0] == Action.SAVE and save is None:
                save = float(s["z"][0])
    return np.array(z), np.array(f), save


@pytest.mark.parametrize("task", ["ground", "ceiling", "wall"])
def test_the_core_reads_the_law_at_the_true_distance(task):
    p = TASKS[task]
    none = np.full(27, INDEX_TO_CODE[Column.NO_ACTION])
    z, f, _ = _fly(p, none)
    assert z.min() < 2 * p.episode.z_term and z.max() >= p.episode.start_height - 1e-9   # the whole approach
    np.testing.assert_allclose(f, np.float32(signal_law(p, z)), rtol=1e-6, atol=1e-7)


# the wall's bins are fitted to its signal (docs/task_bins.md): its bin 4's edge, -0.104 N/kg, lies inside
# the law's range with the noise (and its mean) off; bin 7's (0.002 N/kg) lies above the law's far value 0
@pytest.mark.parametrize("task,b", [("ground", 7), ("ceiling", 7), ("wall", 4), ("wall", 1), ("ceiling", 6)])
def test_a_threshold_policy_saves_where_the_law_crosses_the_bin(task, b):
    p = TASKS[task]
    st = p.state
    edge = st.bin_first_centre + st.bin_width / 2 + b * st.bin_width      # bin <= b: signal below this
    ns = 3 * st.n_bins
    policy = np.where(np.arange(ns) // 3 <= b, INDEX_TO_CODE[Column.SAVE], INDEX_TO_CODE[Column.NO_ACTION])
    _, _, save = _fly(p, policy)
    d_star = brentq(lambda d: float(signal_law(p, d)[0]) - edge, p.episode.z_term, p.episode.start_height)
    # the first tick below the edge, on an approach of 0.3 m/s (0.6 mm a tick), the law read in float32
    assert save is not None and abs(save - d_star) < 2e-3, (save, d_star)


# ---------------------------------------------------------------- the trainer: C loop = Python loop
@pytest.mark.parametrize("task", ["ceiling", "wall"])
def test_trainer_in_each_world_equals_the_reference(task):
    p = TASKS[task]
    ag = Agents.table1(np.arange(4) * 7 + 3, 6, 3, p, sigma=np.array([0.0, 1.0, 1.392, 3.0]))
    py = BatchTrainer(p, ag, seed=21, loop="python").run()
    c = BatchTrainer(p, ag, seed=21, loop="c").run()
    for g in py:
        for k in ("q", "train_reward", "train_outcome", "eval_outcome", "eval_reward"):
            np.testing.assert_array_equal(getattr(py[g], k), getattr(c[g], k), err_msg=f"{g} {k}")
        assert py[g].ticks == c[g].ticks


@pytest.mark.parametrize("task", ["ceiling", "wall"])
def test_full_chain_trainer_in_each_world_equals_the_reference(task):
    """The batch trainer's full chain (the study's and `experiments --chain full`'s path) flies a ceiling
    or wall task on the engine's C loop (sim/cplant/chainworld.c, sim/engine/chain_task.c) with the
    same Q tables, rewards, outcomes and ticks as on its Python reference; the agents' episodes end."""
    p, truth = TASKS[task], load_params("bebop1_truth")
    ag = Agents.table1(np.array([3, 10]), 2, 1, p)
    py = BatchTrainer(p, ag, seed=21, loop="python", chain="full", truth=truth).run()
    c = BatchTrainer(p, ag, seed=21, loop="c", chain="full", truth=truth).run()
    for g in py:
        for k in ("q", "train_reward", "train_outcome", "eval_outcome", "eval_reward"):
            np.testing.assert_array_equal(getattr(py[g], k), getattr(c[g], k), err_msg=f"{g} {k}")
        assert py[g].ticks == c[g].ticks
        assert np.all(c[g].train_outcome > 0) and np.all(c[g].eval_outcome > 0)


def test_rewards_use_the_tasks_distances():
    """Eq 20 by distance: a wall save at 0.25 m (inside its z_ge 0.3) is correct and scaled between its
    z_term 0.17 and z_ge; at 0.31 m it is false; the ground's edge stays 0.25 m."""
    from sim.rewards import action_reward
    w, g = TASKS["wall"], TASKS["ground"]
    rw = w.rewards
    assert float(action_reward(0.25, Column.SAVE, w)) == pytest.approx(rw.save_low * (0.3 - 0.25) / (0.3 - 0.17))
    assert float(action_reward(0.31, Column.SAVE, w)) == rw.save_high
    assert float(action_reward(0.26, Column.SAVE, g)) == g.rewards.save_high
    assert float(action_reward(0.26, Column.HOVER, w)) == rw.hover_low


# ---------------------------------------------------------------- the command line
def _cli(main, argv, capsys) -> tuple[int, str]:
    rc = main(argv)
    return rc, capsys.readouterr().err


def test_the_full_chain_flies_a_ceiling_or_wall_task_on_both_loops():
    """Both of the engine's loops (the batch's and the drone's C loop, its Python reference) take a
    ceiling or wall task in the full chain; the fixed core only where it has the signal."""
    from codegen.schema import UsageError
    from sim.task_world import check_chain
    for t in ("ceiling", "wall"):
        check_chain(TASKS[t], "full", loop="python")
        check_chain(TASKS[t], "full")
        check_chain(TASKS[t], "paper")
    check_chain(TASKS["ceiling"], "full", loop="python", numeric="fixed")     # F_ext,z/m: the fixed core has it
    with pytest.raises(UsageError, match="fixed core estimates F_ext,z/m only"):
        check_chain(TASKS["wall"], "full", loop="python", numeric="fixed")


def test_a_task_the_profile_cannot_carry_exits_2_naming_the_key(capsys, tmp_path):
    from harness.experiments.cli import main as experiments
    # the reconciled exploring start U(0.1, 0.45) m is inside the wall's crash distance 0.17 m (the wall's overlay
    # starts it at 0.22 m, docs/task_bins.md; --set comes after it)
    rc, err = _cli(experiments, ["train", "--task", "wall", "--overlay", "reconciled",
                                 "--set", "episode__z_expl_min=0.1", "--out", str(tmp_path)], capsys)
    assert rc == 2 and "episode.z_expl_min" in err and err.count("\n") == 1
    lonely = tmp_path / "lonely.toml"                                   # no true world: no [ceiling] law
    lonely.write_text(open(P.source).read())
    rc, err = _cli(experiments, ["train", "--params", str(lonely), "--task", "ceiling", "--out", str(tmp_path)], capsys)
    assert rc == 2 and "[ceiling]" in err and err.count("\n") == 1


def test_task_reaches_the_study_profile():
    from harness.experiments.cli import parser
    from harness.experiments.tasks import params_of
    args = parser().parse_args(["train", "--task", "ceiling", "--set", "guidance__descent_speed=0.2"])
    args.changes = {"guidance__descent_speed": 0.2}
    p = params_of(args)
    assert p.task.obstacle == "ceiling" and p.episode.save_form == "climb" and p.guidance.descent_speed == 0.2
    assert p.ceiling.to_dict() == load_params("bebop1_truth").ceiling.to_dict()   # the law, in the cache key
    assert task_world(p) == task_world(TASKS["ceiling"].replace(guidance__descent_speed=0.2))
    ground = parser().parse_args(["train"])
    ground.changes = {}
    assert params_of(ground).to_dict() == P.to_dict()                  # the ground's key as before


# ---------------------------------------------------------------- where the ceiling is: one key
def _with_ceiling(height: float):
    """The ceiling task with its own [ceiling]: the true world's law, the ceiling at `height`."""
    from codegen.schema import Params
    data = TASKS["ceiling"].to_dict()
    data["ceiling"] = {**load_params("bebop1_truth").to_dict()["ceiling"], "height": height}
    return Params(data, "ceiling at %g m" % height)


def test_one_key_places_the_ceiling_for_the_world_the_module_and_the_flight_plan():
    """ceiling.height moves the paper-mode world, the module's default (AIRFLOW_OA_CEILING_HEIGHT,
    the GCS setting) and the flight plan's START together; flight.land_height moves none of them.
    A ceiling so low that a save would descend into the ground's effect is refused by name."""
    from codegen.module_config import task_defines
    from codegen.paparazzi_context import task_context
    truth_z = load_params("bebop1_truth").ceiling.height
    assert task_world(TASKS["ceiling"]).ceil_z == truth_z                   # the law's profile's key
    p = _with_ceiling(3.0)
    assert task_world(p).ceil_z == 3.0
    (d,) = task_defines(p)
    assert d.name == "AIRFLOW_OA_CEILING_HEIGHT" and d.value == "3.0f" and d.key == "ceiling.height"
    assert task_context(p)["start_height"] == pytest.approx(3.0 - p.episode.start_height)
    q = p.replace(flight__land_height=3.2)
    assert task_world(q).ceil_z == 3.0 and task_context(q)["ceiling_height"] == 3.0
    with pytest.raises(ValueError, match="raise ceiling.height"):
        task_context(_with_ceiling(1.6))    # a save down to 0.1 m: inside episode.z_ge of the ground
