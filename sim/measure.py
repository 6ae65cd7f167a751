"""Simulated measurement flights (paper sections III.B, III.D) as CSV logs.

`python -m sim measure --vehicle bebop1 --out DIR [--seed N]` flies the 6-DoF
model (sim.quadrotor, Eq 5/6, with actuator dynamics) with full noisy sensors
(sim.sensors) and writes, with the columns of codegen.columns:

- hover.csv   2 s hover at 1 m (rotor-gain fits, Eq 10/11). The four rotors'
              true k_i/m differ by a few percent so Eq 10 and Eq 11 differ.
- descent.csv 2 s hover at 1 m (estimator initialisation), then a constant
              0.1 m/s descent down to 1 cm (Eq 18 fit).
- updown.csv  free flight up and down at 0.5-1.5 m/s (vertical drag kD_z).
- pitch.csv, roll.csv  attitude square waves (Ixx/m, Iyy/m, Eq 15/16).
- yaw.csv     heading square wave (l_i/Izz, Eq 17).
- truth.json  every true parameter the fits should recover.

Every flight starts in steady hover and runs the on-board estimator
(sim.estimator, Eq 10 init over the first 2 s, then Eq 12): its F_ext,z/m is
the f_ext_z column. Control: Paparazzi's vertical loop (sim.vertical_loop)
for height and speed, plus a small attitude controller of this module (PD on
attitude per unit inertia, a damping loop on horizontal speed, and a mixer
that trims each rotor by k_nominal/k_i so equal commands give equal thrust).

Airflow: the physical force is the ground-effect part of Eq 18,
-g (ratio(z) - 1), in every flight. In the descent flight an extra upward
force e * min(w / 0.05 m/s, 1) acts while descending: an unmodelled
descent-dependent thrust gain that reproduces the bias e of the Eq 18 fit
(the rotor-gain initialisation in hover absorbs any force present in hover,
so a constant bias could not appear in the estimate).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Callable

import numpy as np

from codegen.logio import write_log
from codegen.schema import (COUNT, CommandParser, UsageError, add_profile_arguments, add_seed_argument, load_params,
                            number, output_folder, profile_from_args, run_command)
from sim.estimator import RAW, Estimator
from sim.groundeffect import GroundEffect, quad_ratio
from sim.quadrotor import G, PITCH_SIGN, ROLL_SIGN, YAW_SIGN, Quadrotor
from sim.sensors import SensorNoise, Sensors
from sim.vertical_loop import CLIMB, HOVER, MAX_PPRZ, ThrottleMap, VerticalLoop

FREQ = 512
# relative k_i/m differences; rotor 4 chosen so 1/k1 - 1/k2 + 1/k3 - 1/k4 = 0, which makes
# equal-thrust hover free of rotor yaw torque (an exact equilibrium, as Eq 11 assumes)
_S = (0.02, 0.01, -0.02)
ROTOR_SPREAD = np.array([*_S, 1.0 / (1.0 / (1 + _S[0]) - 1.0 / (1 + _S[1]) + 1.0 / (1 + _S[2])) - 1.0])
DESCENT_SPEED = 0.1
BIAS_SPEED = 0.05
FLIGHTS = ("hover", "descent", "updown", "pitch", "roll", "yaw")

# Schedule: t [s] -> (mode, vz_sp up [m/s], phi_d, theta_d, psi_d, hold_horizontal)
Schedule = Callable[[float], tuple[int, float, float, float, float, bool]]


def _square(t: float, period: float, amp: float) -> float:
    return amp if (t % period) < period / 2 else -amp


def _schedule(name: str) -> tuple[Schedule, float, float]:
    """(schedule, start height [m], duration [s]) of a flight."""
    init = 2.0
    if name == "hover":
        return (lambda t: (HOVER, 0.0, 0.0, 0.0, 0.0, True)), 1.0, 2.0
    if name == "descent":
        return (lambda t: (HOVER, 0.0, 0.0, 0.0, 0.0, True) if t < init
                else (CLIMB, -DESCENT_SPEED, 0.0, 0.0, 0.0, True)), 1.0, 30.0
    if name == "updown":
        steps = [(1.5, 1.0), (1.5, -1.0), (2.0, 0.5), (2.0, -0.5), (1.0, 1.5), (1.0, -1.5), (1.0, 0.0)]
        edges = np.cumsum([init] + [d for d, _ in steps])

        def sched(t):
            if t < init:
                return HOVER, 0.0, 0.0, 0.0, 0.0, True
            i = min(int(np.searchsorted(edges, t, side="right")) - 1, len(steps) - 1)
            return CLIMB, steps[i][1], 0.0, 0.0, 0.0, True
        return sched, 1.0, float(edges[-1])
    if name in ("pitch", "roll"):
        def sched(t, axis=name):
            if t < init or t >= init + 4.0:
                return HOVER, 0.0, 0.0, 0.0, 0.0, True
            a = _square(t - init, 1.0, 0.1)
            return (HOVER, 0.0, a, 0.0, 0.0, False) if axis == "roll" else (HOVER, 0.0, 0.0, a, 0.0, False)
        return sched, 1.5, init + 5.0
    if name == "yaw":
        return (lambda t: (HOVER, 0.0, 0.0, 0.0, 0.0, True) if t < init
                else (HOVER, 0.0, 0.0, 0.0, _square(t - init, 2.0, 0.4), True)), 1.5, init + 6.0
    raise ValueError(f"unknown flight {name!r}; flights are {', '.join(FLIGHTS)}")


def true_rotor_gains(params) -> np.ndarray:
    """True k_i/m of the simulated vehicle (nominal times 1 + ROTOR_SPREAD)."""
    return params.vehicle.k_over_m * (1.0 + ROTOR_SPREAD)


def fly(name: str, params, seed: int = 0, noise_scale: float = 1.0) -> dict[str, np.ndarray]:
    """Fly one measurement flight; returns the log as {column: array}."""
    sched, z0, duration = _schedule(name)
    v = params.vehicle
    k_true = true_rotor_gains(params)
    quad = Quadrotor(1, params, k_over_m=k_true)
    tmap = ThrottleMap(params)
    loop = VerticalLoop(1, params, "paparazzi")
    sens = Sensors(1, SensorNoise(scale=noise_scale), seed=seed)
    est = Estimator(1, params, init="equal_gain")
    ge = GroundEffect.from_params(params)
    trim = (v.k_over_m / k_true)[None, :]                       # equal commands -> equal thrust
    f0 = -G * (float(quad_ratio(z0, ge)) - 1.0)                # steady hover includes the airflow at z0
    hover_cmd = float(tmap.cmd_for_accel(G + f0))
    om_hover = np.sqrt((G + f0) / 4.0 / k_true)[None, :]
    quad.reset(-z0, om_hover)
    quad.acc[:, 2] += f0
    loop.reset(None, np.array([-z0]), hover_cmd)
    kp_att, kd_att, kp_yaw, kd_yaw, k_vel = 150.0, 20.0, 16.0, 6.0, 0.1
    c_roll = v.ixx_over_m / (4.0 * v.k_over_m * v.arm_x)
    c_pitch = v.iyy_over_m / (4.0 * v.k_over_m * v.arm_y)
    c_yaw = 1.0 / (4.0 * v.l_over_izz)
    n_max = int(round(duration * FREQ))
    cols: dict[str, list] = {c: [] for c in ("tick", "z", "vz", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r",
                                             "acc_x", "acc_y", "acc_z", "rpm_1", "rpm_2", "rpm_3", "rpm_4",
                                             "f_ext_z", "state", "action", "explore", "vz_cmd", "throttle_cmd")}
    vz_prev = 0.0
    zdd = np.zeros(1)
    f_ext = np.zeros((1, 3))
    for k in range(n_max):
        t = k / FREQ
        mode, vz_sp, phi_d, th_d, psi_d, hold = sched(t)
        # sensors and on-board estimator (the state at the start of the tick)
        raw = sens.read(quad)
        est.step({c: raw[c] for c in RAW})
        for c in ("z", "vz", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r", "acc_x", "acc_y", "acc_z",
                  "rpm_1", "rpm_2", "rpm_3", "rpm_4"):
            cols[c].append(float(raw[c][0]))
        cols["tick"].append(k)
        cols["f_ext_z"].append(float(est.f_ext_z[0]))
        cols["state"].append(-1)
        cols["action"].append(0)
        cols["explore"].append(0)
        cols["vz_cmd"].append(vz_sp if mode == CLIMB else 0.0)
        cols["throttle_cmd"].append(-1.0)
        if name == "descent" and -quad.z[0] <= 0.01:
            break
        # vertical loop on the true NED height, speed and acceleration
        sph, cph = math.sin(quad.phi[0]), math.cos(quad.phi[0])
        sth, cth = math.sin(quad.theta[0]), math.cos(quad.theta[0])
        vz_ned = float(quad.ned_velocity(sph, cph, sth, cth, math.sin(quad.psi[0]), math.cos(quad.psi[0]))[2][0])
        zdd[0] = (vz_ned - vz_prev) * FREQ if k else 0.0
        vz_prev = vz_ned
        cmd = loop.run(np.array([mode]), np.array([-vz_sp]), np.zeros(1), quad.z.copy(), np.array([vz_ned]),
                       zdd, cos_tilt=max(cph * cth, 0.5))
        base = float(cmd[0]) / MAX_PPRZ * tmap.omega_max ** 2     # omega^2 of equal-thrust rotors
        # attitude controller (per unit inertia) with horizontal speed damping
        if hold:
            th_d += k_vel * quad.u[0]
            phi_d -= k_vel * quad.v[0]
        tx = kp_att * (phi_d - quad.phi[0]) - kd_att * quad.p[0]
        ty = kp_att * (th_d - quad.theta[0]) - kd_att * quad.q[0]
        tz = kp_yaw * (psi_d - quad.psi[0]) - kd_yaw * quad.r[0]
        w2 = base + ROLL_SIGN * (tx * c_roll) + PITCH_SIGN * (ty * c_pitch) - YAW_SIGN * (tz * c_yaw)
        w2 = np.maximum(w2[None, :] * trim, 0.0)
        omega_cmd = np.minimum(np.sqrt(w2), v.rpm_max * 2 * math.pi / 60)
        # airflow: Eq 18 ground-effect part (+ the descent bias in the descent flight)
        z = max(-quad.z[0], 0.0)
        f_ext[0, 2] = -G * (float(quad_ratio(z, ge)) - 1.0)
        if name == "descent":
            f_ext[0, 2] += ge.e * min(max(quad.w[0] / BIAS_SPEED, 0.0), 1.0)
        quad.step(omega_cmd, f_ext)
        if quad.z[0] > 0.0:                      # ground contact
            quad.z[0] = 0.0
            quad.w[0] = min(quad.w[0], 0.0)
    out = {c: np.asarray(vals) for c, vals in cols.items()}
    out["tick"] = out["tick"].astype(np.int64)
    for c in ("state", "action", "explore"):
        out[c] = out[c].astype(np.int64)
    return out


def truth(params, seed: int) -> dict:
    """True parameters of the simulated vehicle, for checking the fits."""
    v, ge = params.vehicle, params.ground_effect
    k = true_rotor_gains(params)
    return {
        "vehicle": v.name, "seed": seed, "freq": FREQ,
        "k_over_m": k.tolist(),
        "k_over_m_eq10": float(4.0 / np.sum(1.0 / k)),   # Eq 10 in equal-thrust hover: harmonic mean
        "k_over_m_eq11": k.tolist(),                      # Eq 11 recovers each rotor in equal-thrust hover
        "kd_x": v.kd_x, "kd_y": v.kd_y, "kd_z": v.kd_z,
        "ixx_over_m": v.ixx_over_m, "iyy_over_m": v.iyy_over_m, "izz_over_m": v.izz_over_m,
        "l_over_izz": [v.l_over_izz] * 4,
        "arm_x": v.arm_x, "arm_y": v.arm_y,
        "ground_effect": {"R": ge.R, "d": ge.d, "b": ge.b, "Kb": ge.Kb, "e": ge.e, "z_min": ge.z_min},
        "ground_effect_notes": ("physical force -g(ratio(z)-1) of Eq 18 in all flights; descent flight adds "
                                f"e*min(w/{BIAS_SPEED},1) while descending; the estimator's hover init at 1 m "
                                "absorbs the force there, so the fitted e is about e + g(ratio(1 m)-1)"),
        "e_expected_in_estimate": float(ge.e + G * (quad_ratio(1.0, GroundEffect.from_params(params)) - 1.0)),
        "descent_speed": DESCENT_SPEED,
        "sensor_noise": SensorNoise().__dict__,
        "actuator_cutoff": v.actuator_cutoff,
        "imu_cutoff": params.filters.imu_cutoff,
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input prints one line and returns 2."""
    return run_command(_main, argv)


def _main(argv: list[str] | None) -> int:
    ap = CommandParser(prog="python -m sim measure",
                       description="Simulated measurement flights (6-DoF model, noisy sensors) "
                                   "written as CSV logs plus truth.json, for the parameter fits.")
    add_profile_arguments(ap)
    ap.add_argument("--out", required=True, help="output directory (created if missing)")
    add_seed_argument(ap, "sensor-noise seed")
    ap.add_argument("--noise-scale", type=number(0, 100), default=1.0, help="multiply all sensor noise (0 = noise-free)")
    ap.add_argument("--flights", default=",".join(FLIGHTS), help=f"comma-separated subset of {','.join(FLIGHTS)}")
    ap.add_argument("--chain", choices=("paper", "full"), default="paper",
                    help="full: descents of the true vehicle through the full chain, the module's own estimate "
                         "logged (sim.measure_chain; writes descent_full.csv, truth_full.json)")
    ap.add_argument("--truth", default=None, help="true vehicle of --chain full (default <params>_truth)")
    ap.add_argument("--descents", type=COUNT, default=10, help="descents of --chain full (default 10)")
    a = ap.parse_args(argv)
    params = profile_from_args(a)
    if a.chain == "full":
        from sim.measure_chain import write
        if a.descents < 1:
            raise UsageError("--descents must be >= 1")
        truth_p = load_params(a.truth or f"{Path(str(a.params)).stem}_truth")
        csv = write(Path(a.out), params, truth_p, a.descents, a.seed)
        print(f"wrote {csv} and truth_full.json; fit it with: python -m codegen fit ground-effect {csv} "
              f"--delay-samples {json.loads((Path(a.out) / 'truth_full.json').read_text())['delay_samples']}")
        return 0
    names = [f.strip() for f in a.flights.split(",") if f.strip()]
    bad = [f for f in names if f not in FLIGHTS]
    if bad:
        ap.error(f"unknown flight(s) {bad}; choose from {', '.join(FLIGHTS)}")
    out = output_folder(a.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        from tqdm import tqdm
        it = tqdm(names, desc="flights", unit="flight")
    except ImportError:  # pragma: no cover
        it = names
    for i, name in enumerate(it):
        log = fly(name, params, seed=a.seed * 100 + i, noise_scale=a.noise_scale)
        write_log(out / f"{name}.csv", log)
    (out / "truth.json").write_text(json.dumps(truth(params, a.seed), indent=2) + "\n")
    print(f"wrote {', '.join(n + '.csv' for n in names)} and truth.json to {out}")
    return 0
