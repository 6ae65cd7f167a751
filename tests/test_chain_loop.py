"""The full chain's C loop (harness.chain_loop) against the Python loop (ChainFlight.tick), and
a vehicle's flight depending only on its seeds, never on the other vehicles of the batch."""
from __future__ import annotations

import numpy as np

from codegen.protocol import Phase
from codegen.schema import load_params
from harness.fullchain import ChainFlight

P, T = load_params("bebop1"), load_params("bebop1_truth")
POLICY = [2 if s // 3 <= 4 else 1 for s in range(27)]
OUT = ("f_ext_z", "phase", "k_over_m", "tick", "action", "state", "episode")


def _fly(fl: ChainFlight, blocks: int, c: bool) -> list[dict]:
    snaps = []
    for blk in range(blocks):
        for i in np.flatnonzero((fl.phase == Phase.WAIT_POLICY) & (fl.core.out["has_pending"] == 0)):
            fl.send_policy(int(i), POLICY, blk + 1, evaluation=True)
        if c:
            fl.run_c(256)
        else:
            for _ in range(256):
                fl.tick()
        snaps.append({k: fl.core.out[k].copy() for k in OUT} | {"z": fl.chain.z.copy(),
                                                                 "ins_z": fl.chain.ins_z.copy()})
    return snaps


def test_c_loop_is_bit_identical_to_the_python_loop():
    a = _fly(ChainFlight(6, P, T, seed=4), 30, c=False)
    b = _fly(ChainFlight(6, P, T, seed=4, loop="c"), 30, c=True)
    for k, (x, y) in enumerate(zip(a, b)):
        for name in x:
            np.testing.assert_array_equal(x[name], y[name], err_msg=f"{name} after block {k}")
    assert a[-1]["episode"].min() >= 5               # several episodes each: saves, crashes, returns


def test_a_vehicle_depends_only_on_its_seeds():
    big = _fly(ChainFlight(7, P, T, seed=9, loop="c"), 12, c=True)
    small = _fly(ChainFlight(3, P, T, seed=9, loop="c"), 12, c=True)
    for x, y in zip(big, small):
        for name in x:
            np.testing.assert_array_equal(x[name][:3], y[name])


# ------------------------------------------------------------------ the fault hook (bench_safety_soak --chain full)

from harness.chain_loop import FAULTS  # noqa: E402
from sim.plant import MODE_OF_COMMAND  # noqa: E402

#: (block, vehicle, fault, ticks, value): during INIT (Eq 10), the descent and the return
SCHEDULE = [(0, 0, "rpm_zero", 300, 0.0), (0, 1, "nan_accel", 40, 0.0), (9, 2, "frozen", 700, 0.0),
            (9, 3, "huge_jump", 60, 1e6), (10, 0, "jump", 80, -0.4), (11, 1, "no_fix", 150, 0.0),
            (12, 4, "rpm_zero", 200, 0.0), (14, 5, "frozen", 400, 0.0), (15, 2, "jump", 30, 1.5)]


def _inject_py(s, i: int, kind: int, value: list) -> None:
    """The reference of chain_loop.c inject(), on the numpy view of the sensor struct."""
    name = FAULTS[kind]
    if name == "nan_accel":
        s["acc_x"][i] = s["acc_y"][i] = s["acc_z"][i] = np.nan
    elif name == "frozen":
        if np.isnan(value[0]):
            value[:] = [float(s["z"][i]), float(s["vz"][i])]
        s["z"][i], s["vz"][i] = value
    elif name == "jump":
        s["z"][i] = float(s["z"][i]) + value[0]
    elif name == "huge_jump":
        s["z"][i] = value[0]
    elif name == "rpm_zero":
        s["rpm"][i] = 0.0
    elif name == "no_fix":
        s["z_valid"][i] = 0


def _tick_py(fl: ChainFlight, active: dict) -> None:
    """ChainFlight.tick with the faults of `active` ({vehicle: [kind, left, value]}) after the glue."""
    from harness.fullchain import GLUE_FIELDS
    from sim.fullchain import N_NOISE
    for i, g in enumerate(fl.gens):
        fl.noise[i] = g.standard_normal(N_NOISE)
    fl.chain.sense(fl.noise)
    s, gl = fl.core.sensors, fl.chain.glue()
    for k in GLUE_FIELDS:
        s[k] = gl[k]
    s["rpm"] = gl["rpm"]
    s["z_valid"] = 1
    for i, f in active.items():
        _inject_py(s, i, f[0], f[2])
    cmd = fl.core.step()
    fl.chain.step(np.take(MODE_OF_COMMAND, cmd["mode"]), cmd["vz_sp"], cmd["throttle"], cmd["z_sp"])
    for i in list(active):
        active[i][1] -= 1
        if active[i][1] == 0:
            del active[i]


def test_injected_faults_match_a_python_reference_and_change_the_flight():
    """The C loop's fault hook against the same faults applied in Python between the glue and the
    core, bit for bit; the faults do reach the core (the flight differs from a clean one), and the
    hook counts the true heights it saw."""
    py = ChainFlight(6, P, T, seed=4)
    c = ChainFlight(6, P, T, seed=4, loop="c")
    clean = ChainFlight(6, P, T, seed=4, loop="c")
    faults = c.c_loop.inject_faults()
    active: dict = {}
    z_low = np.inf
    for blk in range(24):
        for b, i, kind, ticks, value in SCHEDULE:
            if b == blk:
                faults.start(i, kind, ticks, value)
                active[i] = [FAULTS.index(kind), ticks, [np.nan if kind == "frozen" else value, 0.0]]
        for fl in (py, c, clean):
            for i in np.flatnonzero((fl.phase == Phase.WAIT_POLICY) & (fl.core.out["has_pending"] == 0)):
                fl.send_policy(int(i), POLICY, blk + 1, evaluation=True)
        for _ in range(256):
            _tick_py(py, active)
            z_low = min(z_low, float(py.chain.z.min()))
        c.run_c(256)
        clean.run_c(256)
        for name in OUT:
            np.testing.assert_array_equal(py.core.out[name], c.core.out[name], err_msg=f"{name} after block {blk}")
        np.testing.assert_array_equal(py.chain.z, c.chain.z)
    assert not np.array_equal(c.chain.z, clean.chain.z)
    assert not np.array_equal(c.core.out["k_over_m"], clean.core.out["k_over_m"]) or \
        not np.array_equal(c.core.out["f_ext_z"], clean.core.out["f_ext_z"])
    assert faults.z_min.min() == z_low and (faults.kind == 0).all() and (faults.left == 0).all()
    assert faults.contacts.sum() == 0 and z_low > 0
