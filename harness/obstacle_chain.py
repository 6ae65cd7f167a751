"""Full-chain hovers near an obstacle with the generated C core estimating (Eq 12-17).

    rec = hover_at(params, truth, "wall", dist=0.2, ticks=4 * 512)

Each of n vehicles (the true vehicle, sim.cfullchain.CFullChain with `world`) takes off as a
flight does (sim.fullchain.init_height, the core's 2 s Eq 10 window, clear of the ceiling and the
wall), then flies at `speed` (0.3 m/s) to its hover point: `dist` [m] from the obstacle (the
ground: height dist; the ceiling: dist below it; the wall: dist from it, at the take-off height
1 m), holds it `settle` s and records `ticks` ticks. The core only observes (its commands are
not flown): the flight is this file's loop, Paparazzi's vertical loop (CLIMB at the speed, then
HOVER at the point) and, for the wall, a horizontal position hold on the true position (a PI
on the distance into the speed hold's attitude set-point; the motion capture's 1 mm is left out).

Recorded per tick and vehicle: the core's estimates (f_ext_x, f_ext_y, f_ext_z, tau_x, tau_y,
tau_z, float32), sim.estimator's on the same sensor struct (and its filtered signals), and the
truth: the obstacle's wrench, the disturbance torque, the true attitude, body rates, speeds,
rotor speeds and specific force; per vehicle the span of each raw signal over the flight (what
the core's float32 filters round: they run on the signal minus its first sample).
"""
from __future__ import annotations

import math

import numpy as np

from harness.module import Core
from sim.cfullchain import CFullChain
from sim.chain_vehicle import Wobble
from sim.estimator import RAW, Estimator
from sim.fullchain import N_NOISE, init_height
from sim.plant import G
from sim.vertical_loop import CLIMB, HOVER

EST = ("f_ext_x", "f_ext_y", "f_ext_z", "tau_x", "tau_y", "tau_z")
WALL_HEIGHT = 1.0          # m: the wall world's flying height
POS_KP, POS_KI = 2.0, 0.5  # 1/s, 1/s^2: the wall world's position hold (distance to speed set-point)


def _py_est(est: Estimator) -> dict[str, np.ndarray]:
    return {"f_ext_x": est.f_ext_x.copy(), "f_ext_y": est.f_ext_y.copy(), "f_ext_z": est.f_ext_z.copy(),
            "tau_x": est.tau[:, 0].copy(), "tau_y": est.tau[:, 1].copy(), "tau_z": est.tau[:, 2].copy()}


def hover_at(params, truth, world: str, dist: float, ticks: int, n: int = 1, seed: int = 0, speed: float = 0.3,
             settle: float = 3.0, wobble: Wobble = Wobble(), att_wave: float = 0.0, max_ticks: int = 60 * 512
             ) -> dict[str, np.ndarray]:
    """Fly n vehicles to `dist` from the obstacle of `world` and record `ticks` ticks of hover
    (arrays (ticks, n)); att_wave [rad]: a roll, pitch and yaw set-point wave of this amplitude
    on top (0.7, 0.5, 0.3 Hz) so every term of Eq 13-17 moves."""
    fs = int(params.episode.freq)
    core = Core(n, params, inject=False, log=False)
    ch = CFullChain(n, truth, ext=(core.ffi, core.lib), world=world, wobble=wobble)
    est = Estimator(n, params)
    gens = [np.random.default_rng(np.random.SeedSequence([seed, i])) for i in range(n)]
    noise = np.zeros((n, N_NOISE))
    z0 = init_height(truth)
    ch.reset(None, z0)
    n_init = int(round(params.episode.init_hover_time * fs))
    if world == "ground":
        z_target = dist
    elif world == "ceiling":
        z_target = truth.ceiling.height - dist
    else:
        z_target = WALL_HEIGHT
    zsp = np.full(n, ch.ins_z[0])
    integ = np.zeros(n)
    rec: dict[str, list] = {k: [] for k in ("c_" + e for e in EST)}
    rec.update({k: [] for k in ("py_" + e for e in EST)})
    rec.update({k: [] for k in ("py_filtered", "wrench", "dist_torque", "rates", "vel", "omega4", "spec", "z", "obst_dist", "att")})
    stage, t_stage, t = 0, 0, 0      # 0 Eq 10 window, 1 vertical, 2 horizontal (wall), 3 settle, 4 record
    while t < max_ticks:
        for i, g in enumerate(gens):
            noise[i] = g.standard_normal(N_NOISE)
        ch.sense(noise)
        gl = ch.glue()
        s = core.sensors
        for k, v in gl.items():
            s[k][:] = v
        s["z_valid"][:] = 1
        s["f_ext_inject"][:] = 0.0
        core.step()
        raw = {c: gl[c].astype(np.float64) for c in RAW[:9]}
        for j in range(4):
            raw[f"rpm_{j + 1}"] = gl["rpm"][:, j].astype(np.float64)
        est.step(raw)
        x = np.column_stack([raw[c] for c in RAW])
        if t == 0:
            first = x.copy()
        span = np.maximum(span, np.abs(x - first)) if t else np.zeros_like(x)
        if stage == 4:
            for e in EST:
                rec["c_" + e].append(core.out[e].astype(np.float64))
            for e, v in _py_est(est).items():
                rec["py_" + e].append(v)
            rec["py_filtered"].append(est.y.copy())
            w = ch.world
            rec["wrench"].append(np.zeros((n, 5)) if w is None else w.wrench.copy())
            rec["obst_dist"].append(ch.z.copy() if w is None else w.distance(ch.z))
            rec["dist_torque"].append(ch.veh.dist.copy())
            rec["rates"].append(ch.veh.rates.copy())
            rec["vel"].append(ch.veh.vel.copy())
            rec["att"].append(ch.veh.att.copy())
            rec["omega4"].append(ch.veh.omega4.copy())
            rec["spec"].append(ch.veh.spec.copy())
            rec["z"].append(ch.z.copy())
            if len(rec["z"]) == ticks:
                break
        # the flight plan
        t_stage += 1
        ins_z = ch.ins_z
        if stage == 0 and t_stage >= n_init:
            stage, t_stage = 1, 0
        elif stage == 1 and np.all(np.abs(ins_z - z_target) < 0.01):
            stage, t_stage = (2 if world == "wall" else 3), 0
        elif stage == 2 and np.all(np.abs(ch.world.distance(ch.z) - dist) < 0.01):
            stage, t_stage = 3, 0
        elif stage == 3 and t_stage >= int(settle * fs):
            stage, t_stage = 4, 0
        if stage == 1:
            up = np.where(ins_z < z_target, 1.0, -1.0)
            mode = np.where(np.abs(ins_z - z_target) < 0.01, HOVER, CLIMB).astype(np.int64)
            vz = up * speed
            zsp[:] = z_target
        else:
            mode, vz = np.full(n, HOVER, np.int64), np.zeros(n)
        sp = np.zeros((n, 3))        # roll, pitch, yaw set-points on top of the speed hold
        if world == "wall" and stage >= 2:
            # PI on the distance: a speed towards the wall, into the speed hold's attitude set-point
            err = ch.world.distance(ch.z) - dist
            if stage >= 3:
                integ += err / fs
            v_sp = np.clip(POS_KP * err + POS_KI * integ, -speed, speed)
            k_all = ch.veh.wobble.speed_gain + ch.veh.wobble.rotor_drag
            an, ae = v_sp * ch.world.normal[0] * k_all / G, v_sp * ch.world.normal[1] * k_all / G
            psi = ch.veh.att[:, 2]
            sp[:, 0] = ae * np.cos(psi) - an * np.sin(psi)
            sp[:, 1] = -(an * np.cos(psi) + ae * np.sin(psi))
        if att_wave and stage >= 3:
            tt = t / fs
            sp[:, 0] += att_wave * math.sin(2 * math.pi * 0.7 * tt)
            sp[:, 1] += att_wave * math.sin(2 * math.pi * 0.5 * tt)
            sp[:, 2] += att_wave * math.sin(2 * math.pi * 0.3 * tt)
        ch.veh.att_sp[:] = sp
        ch.step(mode, vz, np.zeros(n), zsp)
        t += 1
    if len(rec["z"]) < ticks:
        raise RuntimeError(f"hover_at({world}, {dist}): the hover point was not reached in {max_ticks} ticks "
                           f"(stage {stage}); give more max_ticks")
    out = {k: np.array(v) for k, v in rec.items()}
    out["k_over_m_c"] = core.out["k_over_m"].astype(np.float64)
    out["k_over_m_py"] = est.k[:, 0].copy()
    out["acc_sigma"] = np.array(ch.acc_sigma)
    out["raw_span"] = span           # (n, 13): max |raw - first sample| of each signal over the flight
    return out
