"""The full chain's ceiling and wall worlds (sim.chain_world, its laws in C: sim/cplant/chainworld.c):
the C law equal to sim.obstacles' (which cites Sanchez-Cuevas and McKinnon), the C twin bit-identical,
the engine's C loop bit-identical to its Python reference over ceiling and wall flights of a task,
the wrench where the obstacle is, and what it does to the vehicle (Newton, before the loops react)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.schema import load_params
from sim.cfullchain import CFullChain
from sim.chain_vehicle import Wobble
from sim.fullchain import N_NOISE, ChainSensors, FullChain
from sim.obstacles import ceiling_fz, ceiling_wrench, wall_wrench
from sim.vertical_loop import HOVER

TRUTH = load_params("bebop1_truth")


def _pair(world: str, n: int = 2, **kw):
    return FullChain(n, TRUTH, world=world, **kw), CFullChain(n, TRUTH, world=world, **kw)


@pytest.mark.parametrize("world", ["ceiling", "wall"])
def test_c_twin_is_bit_identical_in_the_obstacle_worlds(world):
    a, b = _pair(world)
    z0 = TRUTH.ceiling.height - 0.3 if world == "ceiling" else 1.0
    for c in (a, b):
        c.reset(None, z0)
        if world == "wall":
            c.world.pos[:] = (TRUTH.wall.distance - 0.3) * np.array(c.world.normal)
    rng = np.random.default_rng(4)
    for t in range(800):
        nz = rng.standard_normal((2, N_NOISE))
        for c in (a, b):
            c.veh.att_sp[:, 1] = -0.02 * math.sin(t / 100.0)      # some pitch: the wall distance moves
            c.sense(nz)
            c.step(np.full(2, HOVER), np.zeros(2), np.zeros(2))
        for name in ("acc_bfp", "rate_bfp", "rpm_obs", "ins_z", "ins_vn"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (t, name)
        assert np.array_equal(a.veh.spec, b.veh.spec) and np.array_equal(a.veh.rates, b.veh.rates), t
        assert np.array_equal(a.world.wrench, b.world.wrench) and np.array_equal(a.world.pos, b.world.pos), t
    assert np.any(a.world.wrench != 0.0)


def test_ground_world_has_no_wrench():
    a, b = _pair("ground")
    assert a.world is None and b.world is None and b.c_chain.wrench == b.ffi.NULL


def test_bad_world_names_the_choices():
    with pytest.raises(ValueError, match="ground, ceiling, wall"):
        FullChain(1, TRUTH, world="roof")
    with pytest.raises(ValueError, match=r"\[ceiling\] section"):
        FullChain(1, load_params("bebop1"), world="ceiling")


class _State:
    """A true vehicle's state as ChainWorld.update reads it (sim.chain_vehicle.ChainVehicle's arrays)."""

    def __init__(self, att, omega4):
        self.att, self.omega4 = np.ascontiguousarray(att), np.ascontiguousarray(omega4)


@pytest.mark.parametrize("world", ["ceiling", "wall"])
def test_the_c_law_is_sim_obstacles_law(world):
    """chainworld.c against sim.obstacles over random states (a dense cloud: distance from the crash to
    past the onset, +-0.4 rad attitudes, rotor speeds from idle to full): the same numbers, to the bit
    on this machine's numpy (numpy's sin, cos, exp and the batched matmul's sums are libm's and C's);
    at worst 2 ulp of the column's size elsewhere."""
    rng = np.random.default_rng(11)
    n = 20000
    w = CFullChain(n, TRUTH, world=world).world
    st = _State(rng.uniform(-0.4, 0.4, (n, 3)), rng.uniform(200.0, 800.0, (n, 4)))
    if world == "ceiling":
        z = TRUTH.ceiling.height - rng.uniform(0.0, 1.5, n)
        w.update(z, st)
        d = TRUTH.ceiling.height - z
        law = ceiling_wrench(d, TRUTH, st.att[:, 0], st.att[:, 1], st.omega4 * st.omega4 * TRUTH.vehicle.k_over_m)
    else:
        w.pos[:] = rng.uniform(-0.6, 0.95, (n, 2))
        w.update(np.ones(n), st)
        d = TRUTH.wall.distance - w.pos @ np.array(w.normal)
        law = wall_wrench(d, TRUTH, bearing=TRUTH.wall.bearing - st.att[:, 2])
    np.testing.assert_allclose(w.dist, d, rtol=0, atol=1e-15)
    ref = np.column_stack([law.fx, law.fy, law.fz, law.tx, law.ty])
    tol = 2 * np.spacing(np.abs(ref).max(axis=0))
    assert np.all(np.abs(w.wrench - ref) <= tol)
    assert np.abs(ref).max() > 0.1           # the cloud reaches the obstacle's effect
    # the same law seen from the distance alone (level hover / wall ahead): Eq 2's g quad_gain form
    if world == "ceiling":
        st0 = _State(np.zeros((n, 3)), np.full((n, 4), np.sqrt(9.81 / 4 / TRUTH.vehicle.k_over_m)))
        w.update(z, st0)
        np.testing.assert_allclose(w.wrench[:, 2], ceiling_fz(d, TRUTH), rtol=1e-12, atol=1e-15)


def _task_flight(task, loop, n=2, episodes=2):
    """Episodes of a threshold policy in the task's full chain; per tick every vehicle's wrench, true
    state (height, body speed, attitude, position) and what the core read and did."""
    from harness.fullchain import ChainFlight
    from sim.reference_policies import reference_policies
    # the paper's bins, whose bin 7 ends at -0.25 N/kg: the wall's fitted bins' lowest edges are crossed by the
    # full chain's estimate far from the wall (tests/test_chain_task_checks.py), and the flight would not near it
    P = load_params("bebop1", overlays=[f"tasks/{task}"]).replace(
        state__bin_first_centre=-1.0, state__bin_width=0.1, state__n_bins=9)
    fl = ChainFlight(n, P, TRUTH, seed=3, loop=loop, world=task)
    rows = []

    def on_tick(f):
        ch, c = f.chain, f.core
        rows.append(np.concatenate([ch.world.wrench.ravel(), ch.plant.z, ch.veh.vel.ravel(), ch.veh.att.ravel(),
                                    ch.world.pos.ravel(), np.asarray(c.sensors["z"], float),
                                    np.asarray(c.sensors["vz"], float), np.asarray(c.out["state_sig"], float),
                                    np.asarray(c.cmd["vz_sp"], float)]))
    fl.run_until_waiting()
    eps = fl.run_episodes(reference_policies(threshold_bin=7)["threshold"], episodes, on_tick=on_tick)
    return np.array(rows), [[e["outcome"] for e in v] for v in eps]


@pytest.mark.parametrize("task", ["ceiling", "wall"])
def test_engine_c_loop_equals_the_python_loop_in_a_task_flight(task):
    """The engine's C loop (chainworld.c in cfull_step_one, chain_task.c's glue) and its Python reference
    (sim.reference) fly the same ceiling / wall episodes: every tick's wrench and state, to the bit."""
    c, out_c = _task_flight(task, "c")
    py, out_py = _task_flight(task, "python")
    assert out_c == out_py and c.shape == py.shape
    assert np.array_equal(c.view(np.uint64), py.view(np.uint64))
    assert np.abs(c[:, :10]).max() > 0.1     # the obstacle acted on the vehicles


def _quiet():
    return ChainSensors.from_params(TRUTH, acc_sigma=0.0, gyro_sigma=0.0, pos_sigma=0.0, speed_sigma=0.0,
                                    vib_amp=0.0, acc_bias=(0.0, 0.0, 0.0), gyro_bias=(0.0, 0.0, 0.0))


def test_the_wall_pushes_the_vehicle_away():
    """At rest and level at d_ref from a wall ahead (noise-free sensors, no disturbance), the first
    ticks' acceleration is the wall's force away from it, sim.obstacles' law (Newton: the loops
    have not reacted yet), and the vehicle sees it on its accelerometer x."""
    ch = FullChain(1, TRUTH, sensors=_quiet(), wobble=Wobble().off(), world="wall")
    ch.reset(None, 1.0)
    ch.world.pos[:] = (TRUTH.wall.distance - TRUTH.wall.d_ref) * np.array(ch.world.normal)
    u0 = ch.veh.vel[0, 0]
    for _ in range(4):
        ch.sense(np.zeros((1, N_NOISE)))
        ch.step(np.full(1, HOVER), np.zeros(1), np.zeros(1))
    accel = (ch.veh.vel[0, 0] - u0) / (4 * ch.dt)
    assert accel == pytest.approx(-TRUTH.wall.force_away, rel=0.02)
    assert ch.world.dist[0] == pytest.approx(TRUTH.wall.d_ref, abs=1e-4)
    assert ch.veh.spec[0, 0] == pytest.approx(wall_wrench(TRUTH.wall.d_ref, TRUTH).fx[0], rel=0.02)


def test_the_ceiling_wrench_follows_the_true_height():
    """Hovering under the ceiling, the wrench's F_ext,z/m is Eq 2's at the true distance (the
    hover's rotors near g/4 each, level within the wobble: 3 %)."""
    ch = FullChain(1, TRUTH, sensors=_quiet(), wobble=Wobble().off(), world="ceiling")
    z0 = TRUTH.ceiling.height - 0.3
    ch.reset(None, z0)
    for _ in range(200):
        ch.sense(np.zeros((1, N_NOISE)))
        ch.step(np.full(1, HOVER), np.zeros(1), np.zeros(1))
        c = TRUTH.ceiling.height - ch.z[0]
    assert ch.world.wrench[0, 2] == pytest.approx(float(ceiling_fz(c, TRUTH)[0]), rel=0.03)
    assert ch.world.wrench[0, 2] < -0.05          # pulled up (-0.086 N/kg at 0.3 m)


@pytest.mark.parametrize("loop", ["c", "python"])
def test_chain_flight_in_a_wall_world(loop):
    """ChainFlight(world="wall") runs on either loop: each vehicle's wrench is its own, the one near the
    wall is pushed, the far one is not."""
    from harness.fullchain import ChainFlight
    P = load_params("bebop1")
    fl = ChainFlight(2, P, TRUTH, seed=3, loop=loop, world="wall")
    w = fl.chain.world
    w.pos[0] = (TRUTH.wall.distance - TRUTH.wall.d_ref) * np.array(w.normal)
    fl.run(200)
    law = wall_wrench(w.dist, TRUTH, bearing=TRUTH.wall.bearing - fl.chain.veh.att[:, 2])
    assert w.dist[0] < 0.25 and w.dist[1] > 0.9
    np.testing.assert_allclose(w.wrench[:, 0], law.fx, rtol=1e-3, atol=1e-9)
    assert w.wrench[0, 0] < -0.1 and abs(w.wrench[1, 0]) < 1e-3
