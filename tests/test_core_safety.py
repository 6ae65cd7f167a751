"""Safety controller and episode state machine: crash, timeout, bad height data, the return
to the start point, and NaN robustness (never a NaN command, never a crash of the loop)."""
from __future__ import annotations

import numpy as np

from codegen.protocol import Action, Outcome, Phase
from codegen.schema import load_params
from harness.module import Core, policy_payload

P = load_params("bebop1")
EP = P.episode
DT = 1.0 / EP.freq
CLIMB, HOVER, THROTTLE = 1, 2, 3


class Flight:
    """One instance with a kinematic plant driven by its commands."""

    def __init__(self, inject=True, seed=0):
        self.core = Core(1, P, inject=inject, seeds=[seed + 1], log=True)
        self.rng = np.random.default_rng(seed)
        self.z = EP.start_height
        self.seq = 0
        self.text = []

    def tick(self, valid=1, z=None):
        c = self.core
        c.sensors["z"] = self.z if z is None else z
        c.sensors["z_valid"] = valid
        c.sensors["f_ext_inject"] = -0.2
        cmd = c.step()[0].copy()
        vz = {CLIMB: cmd["vz_sp"], THROTTLE: 1.0}.get(int(cmd["mode"]), 0.0)
        if cmd["mode"] == HOVER:
            vz = np.clip(4.0 * (cmd["z_sp"] - self.z), -1, 1)
        self.z += vz * DT + 1e-6 * self.rng.standard_normal()
        if c.out["log_count"][0] >= 512:
            self.text.append(c.drain(0))
        return cmd

    def until(self, phase, limit=20000):
        for _ in range(limit):
            if self.core.out["phase"][0] == phase:
                return
            self.tick()
        raise AssertionError(f"phase {phase!r} not reached, at {Phase(int(self.core.out['phase'][0]))!r}")

    def send(self, policy, flags=0):
        self.seq += 1
        assert self.core.uplink(0, policy_payload(1, self.seq, self.seq, policy, flags=flags)) == 0


def test_crash_ends_episode_and_returns_to_start():
    fl = Flight()
    fl.until(Phase.WAIT_POLICY)
    fl.send([1] * 27)  # never intervene
    fl.until(Phase.DESCEND)
    fl.until(Phase.RETURN)
    summ = fl.core.episode(0)
    assert summ["outcome"] == Outcome.CRASH and summ["z_end"] <= np.float32(EP.z_term)
    assert summ["ticks"] == int(np.ceil((EP.start_height - EP.z_term) / P.guidance.descent_speed * EP.freq)) \
        or abs(summ["ticks"] - (EP.start_height - EP.z_term) / P.guidance.descent_speed * EP.freq) < 3
    log = ("".join(fl.text) + fl.core.drain(0)).splitlines()
    assert fl.core.status(0)["log_dropped"] == 0
    cols = fl.core.header().strip().split(",")
    rows = [dict(zip(cols, r.split(","))) for r in log]
    last = [r for r in rows if r["episode"] == "1" and r["phase"] == str(int(Phase.RETURN))][0]
    assert int(last["action"]) == Action.ABORTED
    cmd = fl.tick()
    assert cmd["mode"] == CLIMB and cmd["vz_sp"] > 0  # climbing back
    fl.until(Phase.WAIT_POLICY)
    assert abs(fl.z - EP.start_height) < 0.06


def test_timeout_after_10_s():
    fl = Flight()
    fl.until(Phase.WAIT_POLICY)
    fl.send([3] * 27)  # hover forever
    fl.until(Phase.DESCEND)
    while fl.core.out["phase"][0] != Phase.RETURN:
        cmd = fl.tick()
        if fl.core.out["phase"][0] == Phase.HOVERING:
            assert cmd["mode"] == CLIMB and cmd["vz_sp"] == 0.0
    summ = fl.core.episode(0)
    assert summ["outcome"] == Outcome.TIMEOUT and summ["ticks"] == int(EP.timeout * EP.freq)


def _bad_height_aborts(kind):
    fl = Flight(seed=3)
    fl.until(Phase.WAIT_POLICY)
    fl.send([1] * 27)
    fl.until(Phase.DESCEND)
    for _ in range(100):
        fl.tick()
    z_last = np.float32(fl.z)
    if kind == "invalid":
        cmd = fl.tick(valid=0)
    elif kind == "nan":
        cmd = fl.tick(z=np.nan)
    else:
        raise ValueError(kind)
    assert fl.core.out["phase"][0] == Phase.RETURN
    assert fl.core.out["action"][0] == Action.ABORTED
    assert cmd["mode"] == HOVER and np.isfinite(cmd["z_sp"]) and abs(cmd["z_sp"] - z_last) < 0.01
    assert fl.core.episode(0)["outcome"] == Outcome.ABORTED
    for _ in range(10):  # still no height: keep hovering
        cmd = fl.tick(valid=0)
        assert cmd["mode"] == HOVER


def test_invalid_height_aborts():
    _bad_height_aborts("invalid")


def test_nan_height_aborts():
    _bad_height_aborts("nan")


def test_unchanged_height_is_not_stale():
    """A vehicle holding perfectly still (a settled simulation) keeps flying: staleness is
    the glue's z_valid = 0 (positioning fix lost), never inferred from equal values."""
    fl = Flight(seed=3)
    fl.until(Phase.WAIT_POLICY)
    z = np.float32(fl.z)
    for _ in range(4 * P.episode.freq):
        fl.tick(z=z)
    assert fl.core.out["phase"][0] == Phase.WAIT_POLICY


def test_full_chain_init_then_wait():
    fl = Flight(inject=False)
    s = fl.core.sensors
    s["acc_z"] = -9.81
    s["rpm"] = 7740.0
    fl.tick()
    assert fl.core.out["phase"][0] == Phase.INIT
    fl.until(Phase.RETURN)
    assert fl.core.out["tick"][0] == int(EP.init_hover_time * EP.freq) + 1
    km = 9.81 / (4 * (7740.0 * 2 * np.pi / 60) ** 2)
    assert abs(fl.core.out["k_over_m"][0] - km) / km < 1e-5
    fl.until(Phase.WAIT_POLICY)


def test_nan_sensors_never_give_nan_commands():
    rng = np.random.default_rng(9)
    for inject in (False, True):
        core = Core(4, P, inject=inject, log=True)
        names = [n for n in core.sensors.dtype.names if n != "z_valid"]
        z = np.full(4, EP.start_height)
        for t in range(6000):
            s = core.sensors
            s["z"] = z + 1e-5 * rng.standard_normal(4)
            s["acc_z"] = -9.81
            s["rpm"] = 7740.0
            s["f_ext_inject"] = rng.normal(-0.3, 0.3, 4)
            if t % 7 == 0:  # poison random fields with NaN / inf / huge values
                for _ in range(3):
                    k = names[rng.integers(len(names))]
                    bad = rng.choice([np.nan, np.inf, -np.inf, 3e38])
                    if s[k].ndim == 2:
                        s[k][:, rng.integers(4)] = bad
                    else:
                        s[k][rng.integers(4)] = bad
            if t % 101 == 0:
                s["z_valid"][rng.integers(4)] = 0
            if t == 1100 or (t % 1500 == 0):
                for i in range(4):
                    core.uplink(i, policy_payload(1, t + 1, 1, rng.integers(1, 4, 27).tolist(), eps_step=0.1))
            cmd = core.step()
            s["z_valid"] = 1
            assert np.all(np.isfinite(cmd["vz_sp"])) and np.all(np.isfinite(cmd["z_sp"]))
            assert np.all(np.isfinite(cmd["throttle"])) and np.all((cmd["mode"] >= 0) & (cmd["mode"] <= 3))
            vz = np.where(cmd["mode"] == CLIMB, cmd["vz_sp"], np.where(cmd["mode"] == THROTTLE, 1.0, 0.0))
            z = np.clip(z + vz * DT, 0.0, 3.0)
            if t % 500 == 0:
                for i in range(4):
                    core.drain(i)
        assert np.all(core.out["tick"] == 6000)
