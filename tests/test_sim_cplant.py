"""The C vertical plant (sim.cplant.CVerticalPlant) against the numpy plant (sim.plant.VerticalPlant).

The numpy plant is the reference, a second implementation of the same arithmetic: after
long random sequences of modes, set-points and throttles (mode changes, ground contact,
saturations, set_hover_height, partial resets) every state array must be bit-identical,
for both guidance variants, adaptive throttle on and off, airflow on and off.
"""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from codegen.schema import load_params
from sim import cplant
from sim.cplant import CVerticalPlant
from sim.plant import VerticalPlant

P = load_params("bebop1")
STATE = ("z", "vz", "acc_z", "omega", "f_ext")
LOOP = ("z_ref", "zd_ref", "zdd_ref", "z_sp", "sum_err", "x", "p", "cmd", "mode")


def assert_same(a: VerticalPlant, b: CVerticalPlant, where: str = "") -> None:
    for k in STATE:
        np.testing.assert_array_equal(getattr(b, k), getattr(a, k), err_msg=f"{k} {where}")
    for k in LOOP:
        np.testing.assert_array_equal(getattr(b.loop, k), getattr(a.loop, k), err_msg=f"loop.{k} {where}")
    for k in ("z_ned", "w", "wd"):
        np.testing.assert_array_equal(getattr(b.dyn, k), getattr(a.dyn, k), err_msg=f"dyn.{k} {where}")
    # signed zeros too (assert_array_equal treats -0.0 == 0.0)
    for k in ("z", "vz", "cmd"):
        src = a if hasattr(a, k) else a.loop
        dst = b if hasattr(b, k) else b.loop
        np.testing.assert_array_equal(np.signbit(getattr(dst, k)), np.signbit(getattr(src, k)), err_msg=k)


class Scenario:
    """Random per-vehicle command sequences that visit every path of the loop and the plant."""

    def __init__(self, n: int, seed: int, f32: bool = False):
        self.n, self.rng = n, np.random.default_rng(seed)
        self.mode = np.zeros(n, np.int64)
        self.vz = np.zeros(n)
        self.thr = np.zeros(n)
        if f32:   # strided float32 views, as the batch trainer's structured command array
            self._cmd = np.zeros(n, dtype=[("mode", np.int32), ("vz_sp", np.float32), ("throttle", np.float32)])
        self.f32 = f32

    def next(self, tick: int):
        r, n = self.rng, self.n
        ch = r.random(n) < 1 / 150                       # mode changes
        self.mode[ch] = r.integers(0, 3, ch.sum())
        cv = r.random(n) < 1 / 60                        # new set-points: some saturate the reference
        self.vz[cv] = r.choice([-4.0, -1.0, -0.3, 0.0, 0.3, 0.7, 1.0, 4.0], cv.sum()) * r.uniform(0.5, 1.5, cv.sum())
        ct = r.random(n) < 1 / 60                        # throttles: 0 (fall), full, and in between
        self.thr[ct] = r.choice([0.0, 0.05, 0.5, 0.68, 0.95, 1.0, 1.3], ct.sum()) * r.uniform(0.9, 1.1, ct.sum())
        if self.f32:
            self._cmd["vz_sp"] = self.vz
            self._cmd["throttle"] = self.thr
            return self.mode, self._cmd["vz_sp"], self._cmd["throttle"]
        return self.mode, self.vz, self.thr


def run_pair(ticks: int, n: int, seed: int, params=P, variant=None, airflow=True, f32=False):
    a = VerticalPlant(n, params, variant=variant, airflow=airflow)
    b = CVerticalPlant(n, params, variant=variant, airflow=airflow)
    assert_same(a, b, "after construction")
    sc = Scenario(n, seed, f32)
    rng = np.random.default_rng(seed + 1)
    ground = changes = 0
    for t in range(ticks):
        mode, vz, thr = sc.next(t)
        changes += int((mode != a.loop.mode).sum())
        a.step(mode, vz, thr)
        b.step(mode, vz, thr)
        ground += int((a.z == 0.0).sum())
        if t % 997 == 500:                               # partial reset, heights incl. the ground
            mask = rng.random(n) < 0.3
            z0 = rng.choice([0.0, 0.05, 0.3, 1.0, 2.5], n)
            a.reset(mask, z0)
            b.reset(mask, z0)
        if t % 1500 == 700:
            zs = rng.uniform(0.0, 2.0, n)
            a.set_hover_height(zs)
            b.set_hover_height(zs)
        if t % 2500 == 0:
            assert_same(a, b, f"tick {t}")
    assert_same(a, b, f"tick {ticks}")
    return ground, changes


@pytest.mark.parametrize("variant", ["paparazzi", "authors"])
@pytest.mark.parametrize("adapt", [True, False])
@pytest.mark.parametrize("airflow", [True, False])
def test_bit_identical_to_numpy_over_20000_random_ticks(variant, adapt, airflow):
    params = P if adapt else P.replace(guidance__adapt_throttle=False)
    seed = 100 * (variant == "authors") + 10 * adapt + airflow
    ground, changes = run_pair(20_000, 24, seed=seed, params=params,
                               variant=variant, airflow=airflow)
    assert ground > 1000 and changes > 1000              # the ground and mode changes were visited


def test_float32_strided_inputs_as_in_the_batch_trainer():
    run_pair(5000, 16, seed=3, f32=True)


def test_resets_mask_and_scalar_and_array_heights():
    n = 7
    a, b = VerticalPlant(n, P), CVerticalPlant(n, P)
    m = np.array([1, 0, 1, 0, 0, 1, 1], bool)
    for args in [(m, 0.0), (None, 0.4), (~m, np.linspace(0.0, 3.0, n)), (np.zeros(n, bool), 5.0)]:
        a.reset(*args)
        b.reset(*args)
        assert_same(a, b, f"reset {args}")
        for _ in range(50):
            a.step(np.ones(n, np.int64), np.zeros(n), np.zeros(n))
            b.step(np.ones(n, np.int64), np.zeros(n), np.zeros(n))
        assert_same(a, b, f"after reset {args}")
    for pl in (a, b):
        with pytest.raises(ValueError):
            pl.reset(m, -0.1)
        with pytest.raises(ValueError):
            pl.reset(np.ones(n + 1, bool), 1.0)
    z0 = np.array([0.0, 0.01, 0.02, 0.5, 3.0])
    for x, y in zip(VerticalPlant(1, P).hover_state(z0), CVerticalPlant(1, P).hover_state(z0)):
        np.testing.assert_array_equal(x, y)


def test_attributes_are_views_updated_in_place_and_other_input_types():
    n = 5
    b = CVerticalPlant(n, P)
    a = VerticalPlant(n, P)
    z, vz, f = b.z, b.vz, b.f_ext
    z0 = z.copy()
    for _ in range(100):
        b.step([0] * n, -0.5, np.zeros(n, np.float16))     # a list, a scalar, a float16 array
        a.step(np.zeros(n, np.int64), np.full(n, -0.5), np.zeros(n))
    assert b.z is z and b.vz is vz and b.f_ext is f
    assert (z < z0).all()
    assert_same(a, b)
    with pytest.raises(ValueError):
        CVerticalPlant(0, P)
    with pytest.raises(ValueError):
        CVerticalPlant(2, P, variant="nope")


def test_c_source_is_warning_free_c99(tmp_path):
    src = cplant.SRC_DIR / "plant.c"
    law = cplant.SRC_DIR.parent.parent / "codegen/templates/overlay/sw/airborne/modules/airflow_oa"  # aoa_obstacle_law.h
    res = subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off",
                          f"-I{law}", "-c", str(src), "-o", str(tmp_path / "plant.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
