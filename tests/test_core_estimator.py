"""The C estimator (Eq 12, Eq 10 initialisation) against an independent float64 reference.

Reference: every raw signal through Paparazzi's Butterworth4 (sim.filters.filter_signal,
scipy sosfilt, started at steady state at the first sample), then Eq 10/12 in numpy
float64. If sim/estimator.py exists it is compared as well. The fixed core (AOA_FIXED) against
its integer twin sim.estimator_fixed, bit for bit: F_ext,z/m every tick, k/m, the state bin.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.protocol import StatusFlag
from codegen.schema import load_params
from harness.module import Core
from sim.filters import filter_signal

P = load_params("bebop1")
FS = P.episode.freq
INIT = int(round(P.episode.init_hover_time * FS))
SETTLE = int(round(P.episode.init_settle_time * FS))   # first ticks of INIT left out of the Eq 10 mean
SIG = ("acc_x", "acc_y", "acc_z", "p", "q", "r", "u", "v", "w")


def trace(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """A hover, then a descent into ground effect: raw (noisy) IMU, speed and rotor signals."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    g = 9.81
    km = 3.70e-6  # true rotor gain, a little off the profile default
    w = np.where(t > INIT / FS, 0.3, 0.0) * (1 - np.exp(-np.maximum(t - INIT / FS, 0) / 0.3))
    f_true = -0.15 - 0.8 * np.clip(t - 4.0, 0, None) / max(t[-1] - 4.0, 1e-9)  # N/kg, growing push
    p = 0.05 * np.sin(2 * np.pi * 0.7 * t)
    q = 0.04 * np.cos(2 * np.pi * 0.5 * t)
    u = 0.1 * np.sin(2 * np.pi * 0.3 * t)
    v = 0.08 * np.cos(2 * np.pi * 0.2 * t)
    om2 = (g + f_true * 0.0) / km / 4 * (1 + 0.01 * np.sin(2 * np.pi * 1.3 * t))
    rpm = np.sqrt(om2) * 60 / (2 * np.pi)
    rpms = np.stack([rpm * (1 + 0.002 * k) + 15 * rng.standard_normal(n) for k in range(4)], axis=1)
    om2_true = ((rpms * 2 * np.pi / 60) ** 2).sum(axis=1)
    drag = np.where(w > 0, -P.vehicle.kd_z * w * w, P.vehicle.kd_z * w * w)
    acc_z = f_true - p * v + q * u - km * om2_true + drag + 0.3 * rng.standard_normal(n)
    return {"acc_x": 0.2 * rng.standard_normal(n), "acc_y": 0.2 * rng.standard_normal(n), "acc_z": acc_z,
            "p": p + 0.01 * rng.standard_normal(n), "q": q + 0.01 * rng.standard_normal(n),
            "r": 0.01 * rng.standard_normal(n), "u": u, "v": v, "w": w,
            "rpm": rpms, "z": 1.0 - 0.3 * np.clip(t - INIT / FS, 0, None) + 1e-4 * rng.standard_normal(n)}


def reference(tr: dict[str, np.ndarray]) -> tuple[np.ndarray, float, np.ndarray]:
    """float64 Eq 12 with the Eq 10 gain over the INIT window after the filters settle (ticks SETTLE..INIT-1)."""
    f = {k: filter_signal(tr[k].astype(np.float32).astype(np.float64), 4, P.filters.imu_cutoff, FS)
         for k in SIG}
    rpm = filter_signal(tr["rpm"].astype(np.float32).astype(np.float64), 4, P.filters.imu_cutoff, FS, axis=0)
    som2 = ((rpm * 2 * math.pi / 60) ** 2).sum(axis=1)
    ratio = (-f["acc_z"] - f["p"] * f["v"] + f["q"] * f["u"]) / som2
    km = ratio[SETTLE:INIT].mean()
    kmt = np.where(np.arange(len(som2)) >= INIT, km, np.float32(P.vehicle.k_over_m))
    wf = f["w"]
    drag = np.where(wf > 0, -P.vehicle.kd_z * wf * wf, P.vehicle.kd_z * wf * wf)
    fz = f["acc_z"] + f["p"] * f["v"] - f["q"] * f["u"] + kmt * som2 - drag
    scale = np.abs(f["acc_z"]) + kmt * som2  # magnitude of the terms that cancel in Eq 12
    return fz, km, scale


def feed(core: Core, tr: dict[str, np.ndarray], t: int) -> None:
    """Tick t of the trace into vehicle 0's sensor struct."""
    s = core.sensors
    for k in SIG:
        s[k][0] = tr[k][t]
    s["rpm"][0] = tr["rpm"][t]
    s["z"][0] = tr["z"][t]


def run_c(tr: dict[str, np.ndarray]) -> tuple[np.ndarray, float, np.ndarray]:
    n = len(tr["acc_z"])
    core = Core(1, P, inject=False, log=False)
    out = np.empty(n, dtype=np.float32)
    phase = np.empty(n, dtype=np.int64)
    for t in range(n):
        feed(core, tr, t)
        core.step()
        out[t] = core.out["f_ext_z"][0]
        phase[t] = core.out["phase"][0]
    return out, float(core.out["k_over_m"][0]), phase


@pytest.fixture(scope="module")
def runs():
    tr = trace(5 * FS)
    return tr, reference(tr), run_c(tr)


def test_rotor_gain_init_eq10(runs):
    _, (_, km_ref, _), (_, km_c, phase) = runs
    assert phase[0] == 1 and phase[INIT - 1] == 1 and phase[INIT] != 1  # INIT for exactly 2 s
    assert km_c == pytest.approx(km_ref, rel=1e-5)


def test_eq12_matches_float64_reference(runs):
    _, (f_ref, _, scale), (f_c, _, _) = runs
    err = np.abs(f_c.astype(np.float64) - f_ref)
    # 1e-5 relative to the terms of Eq 12 (|acc_z| + k/m sum omega^2 ~ 20 N/kg), and absolute 1e-4
    assert np.all(err <= 1e-5 * scale), float(np.max(err / scale))
    assert np.max(err) < 5e-5
    assert np.all(np.isfinite(f_c))


def _raw(tr: dict[str, np.ndarray]) -> np.ndarray:
    """The trace's 13 raw signals, sim.estimator.RAW order."""
    return np.column_stack([tr[k] for k in SIG] + [tr["rpm"][:, i] for i in range(4)])


def run_fixed(tr: dict[str, np.ndarray]):
    """The fixed core (AOA_FIXED 1) and sim.estimator_fixed on the same Q-format inputs, tick by tick:
    the C and Python F_ext,z/m (Q real), state bins, and at the end k/m (Q k_over_m) and the flag."""
    from sim.estimator_fixed import FixedEstimator, fixed_bin, to_q
    from sim.extension import NUMERIC_DEFINES
    xq = to_q(_raw(tr), P)
    zq = to_q(np.column_stack([tr["z"]] * 13), P)[:, 0]
    core = Core(1, P, inject=False, log=False, defines=NUMERIC_DEFINES["fixed"])
    est = FixedEstimator(1, P)
    n = len(xq)
    c, py = np.empty((2, n), np.int64), np.empty((2, n), np.int64)
    for t in range(n):
        s = core.sensors
        for j, k in enumerate(SIG):
            s[k][0] = xq[t, j]
        s["rpm"][0] = xq[t, 9:13]
        s["z"][0] = zq[t]
        core.step()
        est.step(xq[t][None])
        c[0, t] = core.out["f_ext_z"][0]
        c[1, t] = core.lib.aoa_bin(int(c[0, t]))
        py[0, t], py[1, t] = int(est.f_ext_z[0]), int(fixed_bin(est.f_ext_z, P)[0])
    flags = core.status(0)["flags"] & int(StatusFlag.K_OVER_M_DEFAULT)
    return (c, int(core.out["k_over_m"][0]), bool(flags)), (py, int(est.k[0]), bool(est.k_default[0]))


@pytest.mark.parametrize("numeric", ["float", "fixed"])
def test_matches_sim_estimator(runs, numeric):
    """The C module against its Python reference: the float core against sim.estimator (both entry
    points, to 1e-5 of Eq 12's terms), the fixed core against sim.estimator_fixed bit for bit."""
    from sim.estimator import RAW, Estimator, estimate_log
    tr, (f_own, km_own, scale), (f_c, km_c, _) = runs
    if numeric == "fixed":
        from codegen.fixedpoint import formats
        (c, km_cq, dflt_c), (py, km_py, dflt_py) = run_fixed(tr)
        np.testing.assert_array_equal(c, py)
        assert km_cq == km_py and dflt_c == dflt_py is False
        q = formats(P)
        # and the integer core is the float one to within its formats (the twin is no copy of a wrong core)
        assert km_py / 2.0 ** q["k_over_m"] == pytest.approx(km_c, rel=1e-4)
        assert np.max(np.abs(py[0] / 2.0 ** q["real"] - f_c)) < 2e-3
        assert len(set(py[1])) > 2           # the flight crosses state bins
        return
    log = {k: tr[k].astype(np.float32).astype(np.float64) for k in SIG}
    for i in range(4):
        log[f"rpm_{i + 1}"] = tr["rpm"][:, i].astype(np.float32).astype(np.float64)
    ref = estimate_log(log, P)
    np.testing.assert_allclose(ref["f_ext_z"], f_own, rtol=0, atol=1e-6)  # the references agree (prior k/m: float32 vs double)
    assert ref["k_over_m"][0] == pytest.approx(km_c, rel=1e-5)
    err = np.abs(f_c - ref["f_ext_z"])
    assert np.all(err <= 1e-5 * scale) and np.max(err) < 1e-4
    est = Estimator(1, P)  # per-tick version, first 1100 ticks (through the end of the init window)
    for t in range(1100):
        est.step({k: log[k][t:t + 1] for k in RAW})
        assert abs(est.f_ext_z[0] - f_c[t]) <= 1e-5 * scale[t]


def test_injected_state_signal_paper_mode():
    """Paper mode passes the signal through as it is; an unknown one (NaN, inf, >= 1e6) is not
    held but falls in bin 0 (docs/actor.md), exactly as sim.actor bins it."""
    from sim.actor import state_bin
    core = Core(1, P, inject=True, log=False)
    rng = np.random.default_rng(3)
    x = rng.normal(-0.4, 0.2, 200).astype(np.float32)
    x[50] = np.nan
    x[60] = np.inf
    x[70] = 3e38
    x[80] = -np.inf
    got = []
    for v in x:
        core.sensors["f_ext_inject"][0] = v
        core.sensors["z"][0] = 1.0 + 1e-4 * rng.standard_normal()
        core.sensors["acc_z"][0] = np.nan  # the estimator is not used in paper mode
        core.step()
        got.append(core.out["f_ext_z"][0])
        assert core.lib.aoa_bin(core.out["f_ext_z"][0]) == int(state_bin(v, P))
    np.testing.assert_array_equal(np.array(got, dtype=np.float32), x)
    assert all(core.lib.aoa_bin(float(v)) == 0 for v in x[[50, 60, 70, 80]])
    assert core.out["phase"][0] != 1  # no rotor-gain initialisation in paper mode
    core.sensors["f_ext_inject"][0] = np.nan
    core.step()
    assert core.status(0)["f_ext_z"] == 0.0  # RL_STATUS stays a finite number on the wire


KM_TRUE = 3.70e-6  # the rotor gain of trace()


def _first_ticks_bad(tr: dict[str, np.ndarray], kind: str, n: int = 1) -> dict[str, np.ndarray]:
    tr = {k: v.copy() for k, v in tr.items()}
    if kind == "nan":
        tr["acc_z"][:n] = np.nan
        tr["rpm"][:n] = np.nan
    elif kind == "zero_rpm":
        tr["rpm"][:n] = 0.0
    elif kind == "inf_acc":
        tr["acc_z"][:n] = np.inf
    return tr


def _sim_estimator_km(tr: dict[str, np.ndarray]) -> tuple[float, bool]:
    from sim.estimator import RAW, Estimator
    est = Estimator(1, P)
    for t in range(INIT):
        raw = {k: tr[k][t:t + 1].astype(np.float32).astype(np.float64) for k in SIG}
        for i in range(4):
            raw[f"rpm_{i + 1}"] = tr["rpm"][t:t + 1, i].astype(np.float32).astype(np.float64)
        est.step({k: raw[k] for k in RAW})
    return float(est.k[0, 0]), bool(est.k_default[0])


@pytest.mark.parametrize("kind", ["nan", "zero_rpm", "inf_acc"])
def test_bad_first_tick_does_not_poison_the_rotor_gain(kind):
    """A NaN, 0 rpm or infinite-accel first tick (and a burst of 20): the filters start at the
    first good sample and Eq 10 averages the good ticks only, so k/m is the true gain to 1 %
    (not 15.2 or 3.3e5), in C and in the Python reference alike."""
    base = trace(INIT + 50, seed=11)
    _, km_clean, _ = reference(base)  # float64 Eq 10 of the same flight without the bad ticks
    assert km_clean == pytest.approx(KM_TRUE, rel=0.02)
    for n in (1, 20):
        tr = _first_ticks_bad(base, kind, n)
        f_c, km_c, _ = run_c(tr)
        assert km_c == pytest.approx(km_clean, rel=0.01), (kind, n, km_c)
        tol = P.safety.k_over_m_tol
        assert (1 - tol) * P.vehicle.k_over_m <= km_c <= (1 + tol) * P.vehicle.k_over_m
        assert np.all(np.isfinite(f_c))
        km_py, default_py = _sim_estimator_km(tr)
        assert km_py == pytest.approx(km_c, rel=1e-4) and not default_py
    core = Core(1, P, inject=False, log=False)  # the flag is clear after a good init
    for t in range(INIT + 2):
        feed(core, tr, t)
        core.step()
    assert core.status(0)["flags"] & int(StatusFlag.K_OVER_M_DEFAULT) == 0


@pytest.mark.parametrize("case", ["nan", "zero_rpm", "inf_acc", "rotor_gain_off", "all_bad", "absurd"])
def test_the_fixed_core_equals_its_python_twin_on_bad_samples_and_refused_gains(case):
    """Bad first ticks, a burst of bad samples, an implausible Eq 10 gain, too few good ticks and
    absurd values mid-flight: sim.estimator_fixed follows the fixed core bit for bit, flag included."""
    tr = trace(INIT + 300, seed=13)
    if case in ("nan", "zero_rpm", "inf_acc"):
        tr = _first_ticks_bad(tr, case, 20)
    elif case == "rotor_gain_off":
        tr["rpm"] = tr["rpm"] * np.sqrt(KM_TRUE / (2.0 * P.vehicle.k_over_m))
    elif case == "all_bad":
        tr["rpm"][: SETTLE + (INIT - SETTLE) // 2 + 10] = np.nan
    else:
        tr["acc_z"][INIT + 10] = np.nan
        tr["rpm"][INIT + 20, 2] = np.inf
        tr["w"][INIT + 30] = 1e30
        tr["p"][INIT + 40] = -1e7
    (c, km_c, dflt_c), (py, km_py, dflt_py) = run_fixed(tr)
    np.testing.assert_array_equal(c, py)
    assert (km_c, dflt_c) == (km_py, dflt_py)
    assert dflt_c == (case in ("rotor_gain_off", "all_bad"))


@pytest.mark.parametrize("case", ["rotor_gain_off", "all_bad"])
def test_implausible_rotor_gain_keeps_the_profile_value_and_says_so(case):
    """An Eq 10 mean outside k/m (1 +- safety.k_over_m_tol), or too few good samples: the profile's
    k/m stays and RL_STATUS.flags says so (C and the Python reference)."""
    tr = trace(INIT + 50, seed=12)
    if case == "rotor_gain_off":
        tr["rpm"] = tr["rpm"] * np.sqrt(KM_TRUE / (2.0 * P.vehicle.k_over_m))  # looks like k/m = 2x profile
    else:
        tr["rpm"][: SETTLE + (INIT - SETTLE) // 2 + 10] = np.nan  # more than half the averaged window bad
    core = Core(1, P, inject=False, log=False)
    for t in range(INIT + 2):
        feed(core, tr, t)
        core.step()
    st = core.status(0)
    assert st["k_over_m"] == np.float32(P.vehicle.k_over_m)
    assert st["flags"] & int(StatusFlag.K_OVER_M_DEFAULT)
    km_py, default_py = _sim_estimator_km(tr)
    assert km_py == P.vehicle.k_over_m and default_py


def test_nan_input_does_not_poison_the_filters():
    tr = trace(4 * FS, seed=5)
    tr2 = {k: v.copy() for k, v in tr.items()}
    tr2["acc_z"][1500] = np.nan
    tr2["rpm"][1600, 2] = np.inf
    tr2["w"][1700] = 1e30
    f_c, _, _ = run_c(tr2)
    assert np.all(np.isfinite(f_c))
    f_ok, _, _ = run_c(tr)
    assert np.max(np.abs(f_c[-50:] - f_ok[-50:])) < 0.5  # held sample, recovers
