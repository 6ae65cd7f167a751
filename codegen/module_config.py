"""The module's configuration: every tunable, the one owner of aoa_config.h and the module XML's <doc>.

Paparazzi's convention: a module's tunables are `#ifndef NAME / #define NAME
default` in its sources, and an airframe file overrides them, e.g.

    <module name="airflow_oa">
      <define name="AIRFLOW_OA_Z_TERM" value="0.06"/>
    </module>

(the airframe's module defines reach every source of the module as -D flags).
codegen writes the profile's values as the defaults into one header,
sw/airborne/modules/airflow_oa/aoa_config.h, and lists them with units in
conf/modules/airflow_oa.xml, so another vehicle is an airframe file, not
another source tree. The core uses each core tunable through a typed alias
(AOA_Z_TERM = (aoa_real)(AIRFLOW_OA_Z_TERM)), so an override written as a
double (0.06) still gives float32 arithmetic.

The ground side (critic, simulator) reads the profile, not the airframe: an
override of an episode constant is for flying, not for comparing with a
simulation of the profile.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from codegen.butterworth import Q_BUTTER2, Q_BUTTER4, butter_section
from codegen.derived import derived, flit
from codegen.obstacle_law import ceiling_height, world_constants

PREFIX = "AIRFLOW_OA_"
#: AOA_STATE_SIGNAL codes: the estimate the actor bins (aoa_estimator.c; [task] signal names it)
STATE_SIGNALS = ("f_ext_z", "f_ext_x", "f_ext_y", "tau_x", "tau_y", "tau_z")
#: the level body axis of a wall task's distance per state signal (AIRFLOW_OA_DIST_AXIS 1: x, 2: y):
#: f_ext_x / tau_y read a wall ahead, f_ext_y / tau_x one on the right (sim.obstacles.wall_wrench)
WALL_AXIS = {"f_ext_x": 1, "tau_y": 1, "f_ext_y": 2, "tau_x": 2, "tau_z": 1, "f_ext_z": 1}
#: the force-balance check's sign per state signal: -1 where the obstacle's effect reads positive
#: (a wall on the right lifts the near rotors: tau_x > 0), so sign * signal < ge_check_force is near
GE_CHECK_SIGNS = {"tau_x": -1}


def dist_axis(task) -> tuple[int, int]:
    """(AIRFLOW_OA_DIST_AXIS, AIRFLOW_OA_DIST_SIGN) of a [task]: the axis the distance lies along
    (0 vertical, 1 / 2 level body x / y) and the sign of its acceleration per acceleration along it
    (ground up +1; ceiling -1, away is down; wall -1, moving toward it shrinks it)."""
    if task.obstacle == "ground":
        return 0, 1
    if task.obstacle == "ceiling":
        return 0, -1
    return WALL_AXIS[task.signal], -1
G = 9.81
#: the climb limit's stopping deceleration: half of what zero thrust gives
CLIMB_STOP_ACCEL = G / 2.0
#: the climb limit's look-ahead: the INS height and speed are late by the motion capture (23 ms
#: latency + half its 64 Hz period) and the rotors answer a throttle change in ~20 ms (15 Hz, 2nd order)
CLIMB_LEAD_TIME = 0.05
#: the blind climb's speed loop on the accelerometer (aoa_safety.c aoa_cmd_blind): poles at -1 and -2 1/s,
#: acceleration within +-0.2 g of the nominal hover throttle
BLIND_KP, BLIND_KI, BLIND_ACCEL_MAX = 3.0, 2.0, 0.2 * G


@dataclass(frozen=True)
class Define:
    """One tunable: `#ifndef AIRFLOW_OA_<name> / #define AIRFLOW_OA_<name> <value>` in aoa_config.h."""
    name: str          # full macro name (AIRFLOW_OA_...)
    value: str         # C expression of the default
    description: str
    unit: str = ""
    key: str = ""      # profile key(s) it comes from; "" for a module constant
    alias: str = ""    # the core's typed name (AOA_...), "" for the glue's defines
    ctype: str = ""    # cast of the alias: aoa_real, uint32_t, int32_t, uint8_t (its type in codegen.config_hash)
    doc_value: str = ""  # the default as shown in the XML doc, when not the C value without suffix

    @property
    def xml_value(self) -> str:
        """The default as written in an airframe file (no C quotes or float/unsigned suffix)."""
        v = self.doc_value or self.value
        if v.startswith('"') and v.endswith('"'):
            return v[1:-1]
        if re.fullmatch(r"-?[0-9.]+(e[-+]?[0-9]+)?[fu]", v):
            return v[:-1]
        return v

    @property
    def alias_expr(self) -> str:
        if self.ctype == "aoa_real":  # float32 of the value, or its Q AOA_QR in the fixed core (aoa_types.h)
            return f"AOA_REAL_OF({self.name})"
        return f"(({self.ctype})({self.name}))" if self.ctype else f"({self.name})"


def _real(name, value, unit, description, key="", alias=True) -> Define:
    return Define(PREFIX + name, flit(value), description, unit, key, "AOA_" + name if alias else "",
                  "aoa_real" if alias else "", str(np.float32(value)))  # shortest float32 repr


def _ticks(name, value, description, key) -> Define:
    return Define(PREFIX + name, f"{int(value)}u", description, "ticks", key, "AOA_" + name, "uint32_t")


def core_defines(params) -> tuple[Define, ...]:
    """Tunables of the portable core (episode, state bins, vehicle, filters); values from codegen.derived."""
    d, ep, fl = derived(params), params.episode, params.filters
    out = [
        _ticks("HOVER_TICKS", d["hover_ticks"], "hover action length", "episode.hover_ticks"),
        _ticks("SAVE_TICKS", d["save_ticks"], "save action length", "episode.save_ticks"),
        _ticks("DECISION_TICKS", d["decision_ticks"], "no-action length: ticks between two decisions",
               "episode.decision_ticks"),
        _ticks("EXEC_DELAY_TICKS", d["exec_delay_ticks"], "execution delay of a hover or save (0: at once; "
               "EXEC_AT_PERIOD 1: the period of the execution boundaries, 32 = 16 Hz)", "episode.exec_delay_ticks"),
        Define(PREFIX + "EXEC_AT_PERIOD", str(d["exec_at_period"]),
               "0: a hover or save is executed EXEC_DELAY_TICKS after its decision; 1: on the first episode tick "
               ">= its decision tick that is a multiple of EXEC_DELAY_TICKS", "", "episode.exec_at",
               "AOA_EXEC_AT_PERIOD", "uint8_t"),
        _ticks("TIMEOUT_TICKS", d["timeout_ticks"], "episode time limit", "episode.timeout"),
        _ticks("INIT_TICKS", d["init_ticks"], "rotor-gain initialisation hover (Eq 10)", "episode.init_hover_time"),
        _ticks("INIT_SETTLE_TICKS", d["init_settle_ticks"], "first ticks of the Eq 10 hover left out of its mean "
               "(the filters settle)", "episode.init_settle_time"),
        _ticks("SETTLE_TICKS", d["settle_ticks"], "time back at the start point before the next episode",
               "episode.settle_time"),
        _real("BIN_E0", d["e0"], "N/kg", "first state-bin edge, bin_first_centre + bin_width/2",
              "state.bin_first_centre, state.bin_width"),
        _real("BIN_INV_W", d["inv_w"], "kg/N", "1 / state-bin width", "state.bin_width"),
        _real("Z_TERM", ep.z_term, "m", "crash height: the safety controller ends the episode (Eq 19)",
              "episode.z_term"),
        _real("Z_GE", ep.z_ge, "m", "edge of the ground-effect region (Eq 20)", "episode.z_ge"),
        _real("START_HEIGHT", ep.start_height, "m", "episode start height above the obstacle",
              "episode.start_height"),
        _real("Z_EXPL_MIN", ep.z_expl_min, "m", "exploring-start height, lower bound", "episode.z_expl_min"),
        _real("Z_EXPL_MAX", ep.z_expl_max, "m", "exploring-start height, upper bound", "episode.z_expl_max"),
        _real("DESCENT_SPEED", params.guidance.descent_speed, "m/s", "episode descent speed",
              "guidance.descent_speed"),
        _real("RETURN_SPEED", d["return_speed"], "m/s", "speed back to the start point after an episode",
              "episode.return_speed"),
        _real("RETURN_TOL", d["return_tol"], "m", "back at the start point: within this of the start height",
              "episode.return_tol"),
        _real("K_OVER_M", params.vehicle.k_over_m, "(m/s^2)/(rad/s)^2",
              "rotor gain k/m until the Eq 10 initialisation", "vehicle.k_over_m"),
        _real("KD_Z", params.vehicle.kd_z, "N s^2/m/kg", "vertical drag per unit mass (Eq 12)", "vehicle.kd_z"),
        _real("KD_X", params.vehicle.kd_x, "N s^2/m/kg", "longitudinal drag per unit mass (Eq 13)", "vehicle.kd_x"),
        _real("KD_Y", params.vehicle.kd_y, "N s^2/m/kg", "lateral drag per unit mass (Eq 14)", "vehicle.kd_y"),
        _real("ROLL_ARM_GAIN", params.vehicle.arm_x / params.vehicle.ixx_over_m, "1/m",
              "roll lever per roll inertia, d_x / (Ixx/m) (Eq 15)", "vehicle.arm_x, vehicle.ixx_over_m"),
        _real("PITCH_ARM_GAIN", params.vehicle.arm_y / params.vehicle.iyy_over_m, "1/m",
              "pitch lever per pitch inertia, d_y / (Iyy/m) (Eq 16)", "vehicle.arm_y, vehicle.iyy_over_m"),
        _real("L_OVER_IZZ", params.vehicle.l_over_izz, "1/(rad/s)^2/s^2", "rotor torque gain l/Izz (Eq 17)",
              "vehicle.l_over_izz"),
        Define(PREFIX + "STATE_SIGNAL", f"{STATE_SIGNALS.index(params.task.signal)}u", "the actor's state signal: 0 F_ext,z/m (Eq 12, ground and ceiling), "
               "1 F_ext,x/m (Eq 13), 2 F_ext,y/m (Eq 14), 3 tau_x/Ixx (Eq 15), 4 tau_y/Iyy (Eq 16), "
               "5 tau_z/Izz (Eq 17); the fixed core has 0 only", "", "task.signal", "AOA_STATE_SIGNAL", "uint8_t"),
        _real("SIGNAL_MAX", d["signal_max"], "", "sensor inputs beyond +-this are held like NaN"),
        Define(PREFIX + "SAVE_MODE", d["save_mode"], "what a save commands: AOA_CMD_THROTTLE or AOA_CMD_CLIMB",
               "", "episode.save_form", "AOA_SAVE_MODE", "int32_t"),
        _real("SAVE_THROTTLE", d["save_throttle"], "", "throttle of a save (AOA_CMD_THROTTLE)",
              "episode.save_form, episode.save_throttle"),
        _real("SAVE_CLIMB_SPEED", d["save_climb_speed"], "m/s", "climb speed of a save (AOA_CMD_CLIMB)",
              "episode.save_form, episode.save_climb_speed"),
        Define(PREFIX + "EPS_ON_CHANGE", str(d["eps_on_change"]),
               "1: eps-greedy draws only when the state differs from the one of the previous decision", "",
               "learning.eps_draw", "AOA_EPS_ON_CHANGE", "uint8_t"),
    ]
    out += safety_defines(params)
    for i, (sec, q) in enumerate(zip(d["lp4"], Q_BUTTER4), 1):
        for c in ("a0", "a1", "b0", "b1"):
            out.append(_real(f"LP4_{i}_{c.upper()}", sec[c], "",
                             f"Butterworth4 section {i} (Q {q}) {c} at {fl.imu_cutoff:g} Hz, {ep.freq} Hz",
                             "filters.imu_cutoff"))
    return tuple(out)


def safety_defines(params) -> list[Define]:
    """The sensor checks (docs/sensor_checks.md, [safety]) and the rewards of the log trailer."""
    sf, ep, rw, fr, fl = params.safety, params.episode, params.rewards, params.episode.freq, params.flight
    axis, sign = dist_axis(params.task)
    return [
        _real("K_OVER_M_TOL", sf.k_over_m_tol, "", "Eq 10 result kept only within K_OVER_M * (1 +- this)",
              "safety.k_over_m_tol"),
        _real("HEIGHT_MIN", sf.height_min, "m", "range check: a lower height is not trusted", "safety.height_min"),
        _real("HEIGHT_MAX", sf.height_max, "m", "range check: a higher height is not trusted", "safety.height_max"),
        _real("HEIGHT_RATE_TICK", sf.height_rate_max / fr, "m/tick",
              "rate check: allowed change per tick since the last trusted height", "safety.height_rate_max"),
        _real("HEIGHT_JUMP", sf.height_jump, "m", "rate check: allowed step on top of the rate", "safety.height_jump"),
        _ticks("FROZEN_TICKS", max(1, round(sf.frozen_time * fr)),
               "a height unchanged this long under a climb/descent command is frozen", "safety.frozen_time"),
        _real("FROZEN_TOL", sf.frozen_tol, "m", "frozen height: a change below this is no change",
              "safety.frozen_tol"),
        _real("FROZEN_MIN_SPEED", params.guidance.descent_speed / 2.0, "m/s",
              "commanded climb/descent speed from which a height must change", "guidance.descent_speed"),
        _ticks("FROZEN_CLIMB_TICKS", max(1, round(ep.start_height / ep.return_speed * fr)),
               "frozen height: blind climb at BLIND_CLIMB_SPEED this long, then zero vertical speed",
               "episode.start_height, episode.return_speed"),
        _real("CLIMB_HEIGHT_MAX", fl.climb_height_max, "m",
              "climb limit: a save or a blind climb stops climbing at this height", "flight.climb_height_max"),
        _real("CLIMB_SPEED_MAX", fl.climb_speed_max, "m/s",
              "climb limit: a save is held at this climb speed, a blind climb climbs at most this fast",
              "flight.climb_speed_max"),
        _real("CLIMB_STOP_DIST", 1.0 / (2.0 * CLIMB_STOP_ACCEL), "s^2/m",
              "stopping distance per (m/s)^2 of climb speed, 1 / (2 a) at a = g/2 (the climb limit's margin)"),
        _real("CLIMB_LEAD_TIME", CLIMB_LEAD_TIME, "s",
              "climb limit: look-ahead over the INS's lag (motion capture ~31 ms with its 64 Hz, rotors ~20 ms)"),
        _real("BLIND_CLIMB_SPEED", min(ep.return_speed, fl.climb_speed_max), "m/s",
              "frozen height: blind climb speed, by the accelerometer", "episode.return_speed, flight.climb_speed_max"),
        _real("BLIND_THROTTLE", params.guidance.nominal_throttle, "",
              "frozen height: the blind climb's throttle at zero acceleration", "guidance.nominal_throttle"),
        _real("BLIND_KP", BLIND_KP, "1/s", "frozen height: blind climb speed loop, proportional gain"),
        _real("BLIND_KI", BLIND_KI, "1/s^2", "frozen height: blind climb speed loop, integral gain"),
        _real("BLIND_ACCEL_MAX", BLIND_ACCEL_MAX, "m/s^2", "frozen height: blind climb acceleration bound"),
        _real("G", G, "m/s^2", "gravity"),
        _real("DRIFT_K1", 2.0 * sf.drift_bandwidth / fr, "1/tick",
              "inertial height check: height gain of the complementary filter (2 w dt)", "safety.drift_bandwidth"),
        _real("DRIFT_K2", sf.drift_bandwidth ** 2 / fr, "1/(s tick)",
              "inertial height check: speed gain of the complementary filter (w^2 dt)", "safety.drift_bandwidth"),
        _real("DRIFT_RESIDUAL", sf.drift_residual, "m",
              "inertial height check: a height further than this from the filter is not trusted", "safety.drift_residual"),
        _real("DT", 1.0 / fr, "s", "tick length", "episode.freq"),
        _real("GE_CHECK_FORCE", sf.ge_check_force, "N/kg",
              "force-balance height check: the state signal (F_ext,z/m for the ground) below this is deep in the "
              "obstacle's effect", "safety.ge_check_force"),
        _real("GE_CHECK_HEIGHT", sf.ge_check_height, "m",
              "force-balance height check: a height above this contradicts deep ground effect", "safety.ge_check_height"),
        _ticks("GE_CHECK_TICKS", max(1, round(sf.ge_check_time * fr)),
               "force-balance height check: ticks of deep ground effect before the height is not trusted",
               "safety.ge_check_time"),
        Define(PREFIX + "DIST_AXIS", f"{axis}u", "the distance's axis for the inertial check, the save's look-ahead and "
               "the blind climb: 0 vertical, 1 level body x, 2 level body y (the wall's task signal)", "",
               "task.obstacle, task.signal", "AOA_DIST_AXIS", "uint8_t"),
        Define(PREFIX + "DIST_SIGN", str(sign), "the distance's acceleration per acceleration along its axis: +1 the "
               "ground (up), -1 a ceiling (down is away) or a wall (toward it)", "", "task.obstacle",
               "AOA_DIST_SIGN", "int32_t"),
        Define(PREFIX + "GE_CHECK_SIGN", str(GE_CHECK_SIGNS.get(params.task.signal, 1)),
               "force-balance height check: the state signal times this below GE_CHECK_FORCE is deep in the "
               "obstacle's effect (-1 for tau_x: a wall on the right reads positive)", "", "task.signal",
               "AOA_GE_CHECK_SIGN", "int32_t"),
        _real("REWARD_CRASH", rw.crash, "", "crash penalty (Eq 19), log trailer", "rewards.crash"),
        _real("REWARD_SAVE_HIGH", rw.save_high, "", "save above z_ge (Eq 20)", "rewards.save_high"),
        _real("REWARD_SAVE_LOW", rw.save_low, "", "save at z_term, linear to 0 at z_ge (Eq 20)", "rewards.save_low"),
        _real("REWARD_SAVE_SCALE", 1.0 / (ep.z_ge - ep.z_term), "1/m", "1 / (z_ge - z_term) (Eq 20)",
              "episode.z_ge, episode.z_term"),
        _real("REWARD_HOVER_HIGH", rw.hover_high, "", "hover above z_ge (Eq 20)", "rewards.hover_high"),
        _real("REWARD_HOVER_LOW", rw.hover_low, "", "hover at or below z_ge (Eq 20)", "rewards.hover_low"),
    ]


def glue_defines() -> tuple[Define, ...]:
    """Tunables of the Paparazzi glue (airflow_oa.c)."""
    return (
        Define(PREFIX + "LOG_PATH", '"/data/ftp/internal_000/airflow_oa"',
               "directory on the Bebop's flash for the episode logs ep<N>.csv (FTP-visible)"),
        Define(PREFIX + "SEED", "1u", "seed of the on-board random stream (exploring starts, eps-greedy), non-zero"),
        Define(PREFIX + "INJECT", "0", "1: use the injected state signal instead of the onboard estimate (simulation)"),
        Define(PREFIX + "ENABLED", "1", "module commands vertical guidance at start-up (GCS setting)"),
        Define(PREFIX + "LOG_ENABLED", "1", "write the episode logs (GCS setting)"),
        Define(PREFIX + "OBSTACLE_HEIGHT", "0.0f",
               "ENU height of the obstacle surface above the local origin; z = ENU z - this", "m"),
        Define(PREFIX + "IMU_ID", "ABI_BROADCAST", "ABI sender id of the IMU_ACCEL messages to use"),
        Define(PREFIX + "LOG_CHUNK", "65536", "bytes per log write (two buffers of this size)", "B"),
        Define(PREFIX + "LOG_KEEP", "100u", "acknowledged episode logs kept on the flash, the newest; opening ep<e>.csv "
               "removes ep<e-N-1>.csv (0: keep all)"),
        Define(PREFIX + "STEPS_DOWNLINK", "0", "1: send each episode's decision steps in RL_STEPS just before its "
               "RL_EPISODE, for a ground learning without FTP (--transport telemetry; float core only)"),
        Define(PREFIX + "LOG_FTP_PORT", "0u", "RL_STATUS.log_port: the FTP port of the logs, 0: the one the ground "
               "station was given"),
        Define(PREFIX + "FIX_STALE_TICKS", "128u",
               "position fix not renewed (gps.last_3dfix_*) for this many ticks: height not valid (frozen source)",
               "ticks"),
    )


def wall_edge_distance(params) -> float:
    """How far the arena's edge is from the local origin along the wall task's heading: the
    default wall (AIRFLOW_OA_WALL_DISTANCE), e.g. the arena's net."""
    fl, h = params.flight, math.radians(params.task.heading)
    ts = []
    for d, lo, hi in ((math.cos(h), fl.arena_x_min, fl.arena_x_max), (math.sin(h), fl.arena_y_min, fl.arena_y_max)):
        if abs(d) > 1e-9:
            ts.append((hi if d > 0 else lo) / d)
    return round(min(ts), 3)


def task_defines(params) -> tuple[Define, ...]:
    """Where a ceiling or a wall is (the GCS settings' defaults, codegen.paparazzi_context); none for
    the ground (its AIRFLOW_OA_OBSTACLE_HEIGHT is a glue define)."""
    tk = params.task
    if tk.obstacle == "ceiling":
        return (Define(PREFIX + "CEILING_HEIGHT", f"{ceiling_height(params)!r}f",
                       "ENU height of the ceiling above the local origin; distance = this - ENU z (GCS setting)", "m",
                       "ceiling.height"),)
    if tk.obstacle == "wall":
        return (Define(PREFIX + "WALL_HEADING", f"{float(tk.heading)!r}f",
                       "approach direction to the wall, from local east toward north (GCS setting)", "deg",
                       "task.heading"),
                Define(PREFIX + "WALL_DISTANCE", f"{wall_edge_distance(params)!r}f",
                       "the wall's plane this far from the local origin along the heading; default the arena's "
                       "edge (GCS setting)", "m", "flight.arena_*, task.heading"))
    return ()


def nps_defines(params) -> tuple[Define, ...]:
    """The NPS rehearsal's state signal (airflow_oa_nps.c): Eq 18 of [ground_effect] plus the noise of
    [filters], as the simulator's paper mode (sim/groundeffect.py, sim/noise.py); doubles."""
    ge, fl, freq = params.ground_effect, params.filters, params.episode.freq
    lp2 = butter_section(fl.noise_cutoff, freq, Q_BUTTER2)
    out = [
        Define(PREFIX + "NPS_SIGNAL", "AIRFLOW_OA_USE_NPS", "1: the state signal is Eq 18 at the height plus noise, "
               "computed in the module (airflow_oa_nps.c), the core in paper mode; default AIRFLOW_OA_USE_NPS: 1 in "
               "an NPS build (USE_NPS), else 0"),
        Define(PREFIX + "NPS_SEED", "0x2545F491u", "seed of the NPS noise stream (xorshift32), non-zero"),
    ]
    for name, key, unit, doc in (("R", "R", "m", "rotor radius"), ("D", "d", "m", "adjacent-rotor distance"),
                                 ("B", "b", "m", "opposite-rotor distance"), ("KB", "Kb", "", "body-lift coefficient"),
                                 ("E", "e", "N/kg", "bias of the estimate"),
                                 ("Z_MIN", "z_min", "m", "clamp height below the model's pole")):
        out.append(Define(f"{PREFIX}NPS_GE_{name}", repr(float(getattr(ge, key))), f"NPS: Eq 18 {doc}", unit,
                          f"ground_effect.{key}"))
    out += [Define(PREFIX + "NPS_NOISE_MEAN", repr(float(fl.noise_mean)), "NPS: mean of the state noise", "N/kg",
                   "filters.noise_mean"),
            Define(PREFIX + "NPS_NOISE_SIGMA", repr(float(fl.noise_sigma)), "NPS: std of the state noise before its "
                   "filter", "N/kg", "filters.noise_sigma")]
    for c in ("a0", "a1", "b0", "b1"):
        out.append(Define(f"{PREFIX}NPS_LP2_{c.upper()}", repr(lp2[c]), f"NPS: noise Butterworth2 {c} at "
                          f"{fl.noise_cutoff:g} Hz, {freq} Hz", "", "filters.noise_cutoff"))
    return tuple(out) + nps_law_defines(params)


#: the NPS signal's law per task (airflow_oa_nps.c AIRFLOW_OA_NPS_LAW): 0 the ground's Eq 18 (the
#: default: a ground rendering has none of these defines), 1 the ceiling's, 2 the wall's
#: (aoa_obstacle_law.h), with codegen.obstacle_law's constants: (define suffix, constant, doc, unit)
NPS_LAW = {
    "ceiling": (("CL_R2_K1", "cl_r2_k1", "R^2 / K1", "m^2"), ("CL_K2", "cl_k2", "K2", "m"),
                ("CL_NEG_G_GAIN", "cl_neg_g_gain", "-g quad_gain", "N/kg"),
                ("CL_C_MIN", "cl_cmin", "distance clamp", "m")),
    "wall": (("WL_D_REF", "wl_dref", "d_ref", "m"), ("WL_NEG_INV_LAM", "wl_neg_inv_lam", "-1 / lam", "1/m"),
             ("WL_D_MIN", "wl_dmin", "distance clamp", "m"),
             ("WL_AMP", "wl_amp", "the signal's component at d_ref (task.signal)", "")),
}


def nps_law_defines(params) -> tuple[Define, ...]:
    """The NPS signal's law for a ceiling or wall task: its constants as the paper-mode plant has
    them (codegen.obstacle_law.world_constants); none for the ground (Eq 18 above)."""
    ob = params.task.obstacle
    if ob not in NPS_LAW:
        return ()
    w = world_constants(params)
    out = [Define(PREFIX + "NPS_LAW", str(w["kind"]), f"NPS: the state signal's law, 1 ceiling, 2 wall "
                  f"(aoa_obstacle_law.h; 0 Eq 18)", "", "task.obstacle")]
    for suffix, key, doc, unit in NPS_LAW[ob]:
        out.append(Define(f"{PREFIX}NPS_{suffix}", repr(float(w[key])), f"NPS: the {ob}'s law, {doc}", unit,
                          f"{ob}.*" if ob == "ceiling" else f"{ob}.*, task.signal"))
    return tuple(out)


def defines(params) -> tuple[Define, ...]:
    """Every tunable of the module, core first."""
    return core_defines(params) + glue_defines() + task_defines(params) + nps_defines(params)
