"""The full chain's ceiling and wall worlds (sim.chain_world): the C twin bit-identical, the
wrench where the obstacle is, and what it does to the vehicle (Newton, before the loops react)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.schema import load_params
from sim.cfullchain import CFullChain
from sim.chain_vehicle import Wobble
from sim.engine import Engine
from sim.fullchain import N_NOISE, ChainSensors, FullChain
from sim.obstacles import ceiling_fz, wall_wrench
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


def test_engine_refuses_an_obstacle_world():
    from harness.module import Core
    core = Core(1, load_params("bebop1"), inject=False, log=False)
    chain = CFullChain(1, TRUTH, ext=(core.ffi, core.lib), world="wall")
    with pytest.raises(ValueError, match="ground world only"):
        Engine(core, "chain", chain=chain)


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


def test_chain_flight_in_a_wall_world_with_the_python_loop():
    """ChainFlight(world="wall") runs on the engine's Python reference (the C loop refuses it): each
    vehicle's wrench is its own, the one near the wall is pushed, the far one is not."""
    from harness.fullchain import ChainFlight
    P = load_params("bebop1")
    with pytest.raises(ValueError, match="loop='python'"):
        ChainFlight(1, P, TRUTH, world="wall")
    fl = ChainFlight(2, P, TRUTH, seed=3, loop="python", world="wall")
    w = fl.chain.world
    w.pos[0] = (TRUTH.wall.distance - TRUTH.wall.d_ref) * np.array(w.normal)
    fl.run(200)
    law = wall_wrench(w.dist, TRUTH, bearing=TRUTH.wall.bearing - fl.chain.veh.att[:, 2])
    assert w.dist[0] < 0.25 and w.dist[1] > 0.9
    np.testing.assert_allclose(w.wrench[:, 0], law.fx, rtol=1e-3, atol=1e-9)
    assert w.wrench[0, 0] < -0.1 and abs(w.wrench[1, 0]) < 1e-3
