"""Eq 13-17 of the generated C core: against sim.estimator, and against the full chain's truth.

Flights (harness.obstacle_chain.hover_at): the true vehicle with its sensors near a wall ahead
(the wall's force along body x, its torque in pitch), a wall to the right (y, roll) and under a
ceiling, with a roll/pitch/yaw set-point wave on top of the hover wobble so every term of Eq
13-17 moves (rates, speeds of both signs, differential rotor speeds); the module profile gets
horizontal drag (bebop1's is 0) so the kD terms of Eq 13-14 are not zero.

1. C against the Python reference on the same sensor struct, within float32 rounding: 64
   float32 epsilons of the magnitude of each equation's terms (the filters run in float32 on
   the signal minus its first sample, so their rounding scales with the signal's span over the
   flight; the rate differences are multiplied by the 512 Hz rate).
2. C against the true vehicle's external forces and torques (the obstacle's wrench, the rotor
   drag, the hover's disturbance torque, the gyroscopic term Eq 15-16 leave out), both sides
   through the module's Butterworth4 (so the filter's lag cancels), with the terms the chain
   knows Eq 13-17 get wrong added (the accelerometer bias, the Coriolis terms of Eq 13-14 that a
   real accelerometer does not see, the rotor torques as Eq 15-17 take them: the Eq 10 gain on the
   squares of the filtered integer rpm, against the truth's gain on the squared speeds, filtered). What is left
   is sensor noise: the accelerometer's white noise through the filter (sim.fullchain's
   calibrated sigma times the filter's noise gain) for the forces, the gyro's through the filter
   and the 512 Hz difference for the torques; every tick within 6 sigma, the mean within 4
   standard errors.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import sosfilt

from codegen.schema import load_params
from harness.module import Core
from harness.obstacle_chain import EST, hover_at
from sim.estimator import RAW, RPM2RADS
from sim.filters import butter_sos, filter_signal
from sim.fullchain import filter_noise_gain

P = load_params("bebop1").replace(vehicle__kd_x=0.15, vehicle__kd_y=0.12)
TRUTH = load_params("bebop1_truth")
FS = int(P.episode.freq)
EPS32 = float(np.finfo(np.float32).eps)
IX = {c: j for j, c in enumerate(RAW)}
SKIP = FS            # the truth's filter starts at its first recorded sample: 1 s of start transient left out


@pytest.fixture(scope="module")
def flights():
    kw = dict(ticks=1024, n=1, att_wave=0.15, settle=1.0)
    return {"wall_ahead": hover_at(P, TRUTH, "wall", TRUTH.wall.d_ref, seed=1, **kw),
            "wall_right": hover_at(P, TRUTH.replace(wall__bearing=math.pi / 2), "wall", TRUTH.wall.d_ref, seed=2,
                                   **kw),
            "ceiling": hover_at(P, TRUTH, "ceiling", 0.25, seed=3, **kw)}


def term_scales(r) -> dict[str, np.ndarray]:
    """Per tick, the magnitude of each equation's terms (the float32 rounding's scale)."""
    y, span, v, k = r["py_filtered"], r["raw_span"], P.vehicle, r["k_over_m_py"]
    f = {c: y[..., j] for c, j in IX.items()}
    om2 = ((y[..., 9:13] * RPM2RADS) ** 2).sum(axis=-1)
    return {
        "f_ext_x": span[:, IX["acc_x"]] + np.abs(f["q"] * f["w"]) + np.abs(f["r"] * f["v"]) + v.kd_x * f["u"] ** 2,
        "f_ext_y": span[:, IX["acc_y"]] + np.abs(f["r"] * f["u"]) + np.abs(f["p"] * f["w"]) + v.kd_y * f["v"] ** 2,
        "f_ext_z": span[:, IX["acc_z"]] + np.abs(f["p"] * f["v"]) + np.abs(f["q"] * f["u"]) + k * om2
        + v.kd_z * f["w"] ** 2,
        "tau_x": 2 * FS * span[:, IX["p"]] + k * om2 * v.arm_x / v.ixx_over_m,
        "tau_y": 2 * FS * span[:, IX["q"]] + k * om2 * v.arm_y / v.iyy_over_m,
        "tau_z": 2 * FS * span[:, IX["r"]] + v.l_over_izz * om2,
    }


def test_every_term_moves(flights):
    """The flights exercise Eq 13-17: rotation on every axis, speeds of both signs, the obstacles' wrench."""
    for name, r in flights.items():
        rates, vel = r["rates"][:, 0], r["vel"][:, 0]
        assert np.all(rates.std(axis=0) > 0.05), (name, rates.std(axis=0))
        assert np.all(vel[:, :2].min(axis=0) < 0) and np.all(vel[:, :2].max(axis=0) > 0), name
        assert np.std(r["omega4"][:, 0, 0] - r["omega4"][:, 0, 1]) > 1.0, name   # differential rotor speeds
    assert flights["wall_ahead"]["wrench"][:, 0, 0].mean() < -0.1          # pushed back from the wall ahead
    assert flights["wall_right"]["wrench"][:, 0, 1].mean() < -0.1          # pushed left from the wall right
    assert flights["ceiling"]["wrench"][:, 0, 2].mean() < -0.1             # pulled up to the ceiling


@pytest.mark.parametrize("e", EST)
def test_c_matches_the_python_reference(flights, e):
    for name, r in flights.items():
        err = np.abs(r["c_" + e] - r["py_" + e])
        scale = term_scales(r)[e]
        assert np.all(err <= 64 * EPS32 * scale), (name, float(np.max(err / scale)) / EPS32)
        assert np.all(np.isfinite(r["c_" + e]))


def _lp(x: np.ndarray) -> np.ndarray:
    return filter_signal(x, 4, P.filters.imu_cutoff, FS, axis=0, initial="first")


def _prev(x: np.ndarray) -> np.ndarray:
    """x one tick earlier: the disturbance and the rates of step t-1 are what tick t's sensors read."""
    out = x.copy()
    out[1:] = x[:-1]
    return out


def truth_and_known(r, e: str) -> tuple[np.ndarray, np.ndarray]:
    """(the true external force / torque through the filter, the terms Eq 13-17 are known to add)."""
    tv, s, pv = TRUTH.vehicle, TRUTH.sensors, P.vehicle
    W, dist = r["wrench"], r["dist_torque"]
    p, q, rr = (r["rates"][..., j] for j in range(3))
    u, v, w = (r["vel"][..., j] for j in range(3))
    mu = 0.5                                           # sim.chain_vehicle.Wobble.rotor_drag
    o2 = r["omega4"] ** 2
    c_p = (tv.iyy_over_m - tv.izz_over_m) / tv.ixx_over_m
    c_q = (tv.izz_over_m - tv.ixx_over_m) / tv.iyy_over_m
    km = r["k_over_m_c"]
    if e == "f_ext_x":   # the wrench of the step before the sensors read it (recorded so), rotor and body drag
        return _lp(W[..., 0] - mu * u - tv.kd_x * u * np.abs(u)), _lp(q * w - rr * v) + s.acc_bias_x
    if e == "f_ext_y":
        return _lp(W[..., 1] - mu * v - tv.kd_y * v * np.abs(v)), _lp(rr * u - p * w) + s.acc_bias_y
    # the rotor torques: the truth's (k omega^2 per rotor, through the filter) against the module's,
    # its Eq 10 gain and lever on the squares of the *filtered* integer rpm (Eq 15-17 as written):
    # the gain's error and (LP omega)^2 != LP(omega^2) are known, not noise
    om_obs = _lp(np.rint(r["omega4"] * (60.0 / (2.0 * math.pi))) * RPM2RADS) ** 2
    if e == "tau_x":
        sign = np.array([1.0, -1.0, -1.0, 1.0])
        rotor = _lp(tv.k_over_m * (o2 @ sign)) * tv.arm_x / tv.ixx_over_m - km * (om_obs @ sign) * pv.arm_x / pv.ixx_over_m
        return _lp(W[..., 3] + _prev(dist[..., 0] + q * c_p * rr)), rotor
    if e == "tau_y":
        sign = np.array([1.0, 1.0, -1.0, -1.0])
        rotor = _lp(tv.k_over_m * (o2 @ sign)) * tv.arm_y / tv.iyy_over_m - km * (om_obs @ sign) * pv.arm_y / pv.iyy_over_m
        return _lp(W[..., 4] + _prev(dist[..., 1] + p * c_q * rr)), rotor
    if e == "tau_z":
        sign = np.array([1.0, -1.0, 1.0, -1.0])
        rotor = pv.l_over_izz * (om_obs @ sign) - _lp(tv.l_over_izz * (o2 @ sign))
        return _lp(_prev(dist[..., 2])), rotor
    raise KeyError(e)


def noise_sigma(r, e: str) -> float:
    """The filtered estimate's noise std from the sensor model: the accelerometer's (white, its
    counts' rounding too) for the forces, the gyro's through the filter and the 512 Hz difference."""
    s = TRUTH.sensors
    x = np.zeros(1 << 14)
    x[0] = 1.0
    h = sosfilt(butter_sos(4, P.filters.imu_cutoff, FS), x)
    if e.startswith("f_ext"):
        return math.sqrt(float(r["acc_sigma"]) ** 2 + s.acc_lsb ** 2 / 12.0) * filter_noise_gain(P)
    return math.sqrt(s.gyro_sigma ** 2 + s.gyro_lsb ** 2 / 12.0) * FS * math.sqrt(float(np.sum(np.diff(h) ** 2)))


def _n_eff(n: int) -> float:
    """Independent samples in n ticks of white noise through the filter: n (sum h^2)^2 / sum acf^2."""
    x = np.zeros(1 << 12)
    x[0] = 1.0
    h = sosfilt(butter_sos(4, P.filters.imu_cutoff, FS), x)
    acf = np.correlate(h, h, "full")
    return n * float(np.sum(h * h)) ** 2 / float(np.sum(acf * acf))


@pytest.mark.parametrize("e", ["f_ext_x", "f_ext_y", "tau_x", "tau_y", "tau_z"])
def test_c_matches_the_true_wrench(flights, e):
    for name, r in flights.items():
        truth, known = truth_and_known(r, e)
        res = (r["c_" + e] - truth - known)[SKIP:, 0]
        sig = noise_sigma(r, e)
        assert np.max(np.abs(res)) < 6 * sig, (name, float(np.max(np.abs(res))), sig)
        assert abs(res.mean()) < 4 * sig / math.sqrt(_n_eff(res.size)), (name, float(res.mean()), sig)
        assert res.std() < 1.5 * sig, (name, float(res.std()), sig)


def test_the_wall_shows_in_its_estimates(flights):
    """Held near d_ref (its mean within 6 cm: the attitude wave swings it some 8 cm), the wall's wrench is its level law at the true distance and
    bearing (sim.obstacles: the force away along its normal, the torque of the downward force on
    the wall-side rotor pair; 10 % for the attitude wave), and the estimate, less every other true
    force and the known terms, averages to it within 4 standard errors of the filtered noise."""
    from sim.obstacles import wall_wrench
    for name, e, col, bearing in (("wall_ahead", "f_ext_x", 0, 0.0), ("wall_right", "f_ext_y", 1, math.pi / 2),
                                  ("wall_ahead", "tau_y", 4, 0.0), ("wall_right", "tau_x", 3, math.pi / 2)):
        r = flights[name]
        d = r["obst_dist"][SKIP:, 0]
        assert abs(d.mean() - TRUTH.wall.d_ref) < 0.06, (name, float(d.mean()))
        law = wall_wrench(d, TRUTH, bearing=bearing)
        law = (law.fx, law.fy, law.fz, law.tx, law.ty)[col]
        assert r["wrench"][SKIP:, 0, col].mean() == pytest.approx(law.mean(), rel=0.10), (name, e)
        wall = _lp(r["wrench"][..., col])[SKIP:, 0]
        truth, known = truth_and_known(r, e)
        seen = (r["c_" + e] - known - truth)[SKIP:, 0] + wall
        se = noise_sigma(r, e) / math.sqrt(_n_eff(seen.size))
        assert seen.mean() == pytest.approx(wall.mean(), abs=4 * se), (name, e, float(seen.mean()), se)
        assert abs(seen.mean()) > 2 * se, (name, e)   # and above the noise of a 1 s mean


def test_state_signal_define_picks_the_estimate():
    """AOA_STATE_SIGNAL: 0 (default) the Eq 12 estimate bit for bit; 3 the roll torque; the RL state its bin."""
    rng = np.random.default_rng(5)
    for sig, field in ((0, "f_ext_z"), (3, "tau_x"), (2, "f_ext_y")):
        core = Core(1, P, inject=False, log=False, defines=None if sig == 0 else {"AIRFLOW_OA_STATE_SIGNAL": sig})
        for t in range(300):
            s = core.sensors
            for c in ("acc_x", "acc_y", "p", "q", "r", "u", "v", "w"):
                s[c][0] = 0.3 * rng.standard_normal()
            s["acc_z"][0] = -9.81 + 0.3 * rng.standard_normal()
            s["rpm"][0] = 7700 + 30 * rng.standard_normal(4)
            s["z"][0] = 1.0
            core.step()
            out = core.out[0]
            assert out["state_sig"].tobytes() == out[field].tobytes(), (sig, t)
        assert out["tau_x"] != 0.0 and out["f_ext_y"] != 0.0


def test_log_rows_carry_every_estimate():
    """The episode log's new columns are the core's estimates of that tick (9 significant digits)."""
    import csv
    import io
    core = Core(1, P, inject=False, log=True)
    rng = np.random.default_rng(6)
    want = []
    for t in range(50):
        s = core.sensors
        for c in ("acc_x", "acc_y", "p", "q", "r", "u", "v", "w"):
            s[c][0] = 0.3 * rng.standard_normal()
        s["acc_z"][0] = -9.81
        s["rpm"][0] = 7700 + 30 * rng.standard_normal(4)
        s["z"][0] = 1.0
        core.step()
        want.append([float(core.out[e][0]) for e in EST])
    rows = list(csv.DictReader(io.StringIO(core.header() + core.drain(0))))
    assert len(rows) == 50
    got = np.array([[float(row[e]) for e in EST] for row in rows])
    np.testing.assert_allclose(got, np.array(want), rtol=1e-8, atol=0)
    assert np.all(np.abs(got[1:, EST.index("tau_x")]) > 0)
