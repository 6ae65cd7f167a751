"""The vehicle-parameter schema: every key with type, unit, allowed range and doc.

A profile is a TOML file (params/<vehicle>.toml). `load_params` validates it
and returns read-only attribute access, `p.vehicle.mass`, `p.ground_effect.R`.
A number may also be written with its unit as a string, "0.3 m/s"; the unit
must then be the declared one. Anything wrong is refused with a ParamError
naming the key, the value and what is allowed.

An overlay (params/overlays/<name>.toml) holds a few keys of a profile, in the
profile's sections and checked by the same schema, and an [overlay] table with
its name and why; ``load_params(base, overlays=[...])`` or ``Params.overlay``
lays it over a profile, ``--overlay`` on the command line (before --set).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

from codegen.protocol import MAX_BINS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"


class ParamError(ValueError):
    """A profile key is missing, unknown, of the wrong type or unit, or out of range."""


@dataclass(frozen=True)
class Field:
    section: str
    name: str
    kind: type  # float, int, bool or str
    unit: str
    lo: float | None
    hi: float | None
    doc: str
    choices: tuple[str, ...] = ()


def _f(section, name, unit, lo, hi, doc):
    return Field(section, name, float, unit, lo, hi, doc)


def _i(section, name, unit, lo, hi, doc):
    return Field(section, name, int, unit, lo, hi, doc)


def _s(section, name, choices, doc):
    return Field(section, name, str, "", None, None, doc, tuple(choices))


def _b(section, name, doc):
    return Field(section, name, bool, "", None, None, doc)


#: [task] choices: the obstacle, and the state signal each obstacle can be detected by
OBSTACLES = ("ground", "ceiling", "wall")
SIGNALS = ("f_ext_z", "f_ext_x", "f_ext_y", "tau_x", "tau_y")
TASK_SIGNALS = {"ground": ("f_ext_z",), "ceiling": ("f_ext_z",), "wall": ("f_ext_x", "f_ext_y", "tau_x", "tau_y")}
#: the task of a profile without [task]: the paper's ground task (a profile stays what it was)
GROUND_TASK = {"obstacle": "ground", "signal": "f_ext_z", "heading": 0.0}

FIELDS: tuple[Field, ...] = (
    Field("vehicle", "name", str, "", None, None, "profile name"),
    _f("vehicle", "mass", "kg", 0.05, 20.0, "take-off mass"),
    _f("vehicle", "rotor_radius", "m", 0.01, 1.0, "hardware rotor radius"),
    _i("vehicle", "n_rotors", "", 4, 4, "number of rotors (quadrotor)"),
    _f("vehicle", "rpm_max", "rpm", 1000.0, 50000.0, "maximum rotor speed"),
    _f("vehicle", "k_over_m", "(m/s^2)/(rad/s)^2", 1e-8, 1e-3, "rotor thrust gain per unit mass k_i/m (Eq 10)"),
    _f("vehicle", "kd_x", "N s^2/m", 0.0, 10.0, "horizontal drag x per unit mass (Eq 13)"),
    _f("vehicle", "kd_y", "N s^2/m", 0.0, 10.0, "horizontal drag y per unit mass (Eq 14)"),
    _f("vehicle", "kd_z", "N s^2/m", 0.0, 10.0, "vertical drag per unit mass (Eq 12)"),
    _f("vehicle", "arm_x", "m", 0.0, 2.0, "rotor distance to the body x axis d_i,x (Eq 15)"),
    _f("vehicle", "arm_y", "m", 0.0, 2.0, "rotor distance to the body y axis d_i,y (Eq 16)"),
    _f("vehicle", "ixx_over_m", "m^2", 1e-6, 10.0, "roll inertia per unit mass (Eq 6, 15)"),
    _f("vehicle", "iyy_over_m", "m^2", 1e-6, 10.0, "pitch inertia per unit mass (Eq 6, 16)"),
    _f("vehicle", "izz_over_m", "m^2", 1e-6, 10.0, "yaw inertia per unit mass (Eq 6)"),
    _f("vehicle", "l_over_izz", "1/(rad/s)^2/s^2", 0.0, 1e-2, "rotor torque gain l_i/Izz (Eq 17)"),
    _f("vehicle", "actuator_cutoff", "Hz", 1.0, 100.0, "2nd-order Butterworth actuator dynamics"),
    _f("ground_effect", "R", "m", 0.01, 0.5, "rotor radius of the Eq 18 fit"),
    _f("ground_effect", "d", "m", 0.01, 2.0, "distance between adjacent rotors (Eq 18)"),
    _f("ground_effect", "b", "m", 0.01, 3.0, "distance between opposite rotors (Eq 18)"),
    _f("ground_effect", "Kb", "", 0.0, 5.0, "body-lift coefficient (Eq 18)"),
    _f("ground_effect", "e", "N/kg", -2.0, 2.0, "bias of the force estimate (Eq 18)"),
    _f("ground_effect", "z_min", "m", 0.005, 0.2, "heights below this are clamped (pole of Eq 18)"),
    _s("guidance", "variant", ("paparazzi", "authors"), "inner vertical loop: Paparazzi guidance_v or the authors' replica"),
    _f("guidance", "hover_kp", "", 0.0, 2000.0, "GUIDANCE_V_HOVER_KP"),
    _f("guidance", "hover_kd", "", 0.0, 5000.0, "GUIDANCE_V_HOVER_KD"),
    _f("guidance", "hover_ki", "", 0.0, 1000.0, "GUIDANCE_V_HOVER_KI"),
    _f("guidance", "nominal_throttle", "", 0.05, 0.95, "GUIDANCE_V_NOMINAL_HOVER_THROTTLE"),
    _b("guidance", "adapt_throttle", "GUIDANCE_V_ADAPT_THROTTLE_ENABLED"),
    _f("guidance", "ref_tau", "s", 0.01, 5.0, "climb-mode reference model time constant"),
    _f("guidance", "descent_speed", "m/s", 0.01, 3.0, "flight-plan descent speed"),
    _f("guidance", "authors_tau", "s", 0.01, 5.0, "authors' replica: reference time constant"),
    _f("guidance", "authors_kd", "", 0.0, 10.0, "authors' replica: D gain (5*600/2^16)"),
    _f("guidance", "authors_vz_min", "m/s", -5.0, 0.0, "authors' replica: lowest speed reference (up positive)"),
    _f("guidance", "authors_vz_max", "m/s", 0.0, 5.0, "authors' replica: highest speed reference"),
    _f("guidance", "authors_speed_filter", "Hz", 1.0, 100.0, "authors' replica: 2nd-order filter on measured speed"),
    _f("filters", "imu_cutoff", "Hz", 0.1, 100.0, "4th-order Butterworth on IMU, speed, attitude and rotor signals"),
    _f("filters", "noise_cutoff", "Hz", 0.1, 100.0, "2nd-order Butterworth on the simulated state noise"),
    _f("filters", "noise_mean", "N/kg", -5.0, 5.0, "mean of the unfiltered state noise"),
    _f("filters", "noise_sigma", "N/kg", 0.0, 100.0, "std of the unfiltered state noise"),
    _i("episode", "freq", "Hz", 512, 512, "control-loop and agent frequency"),
    _f("episode", "start_height", "m", 0.2, 10.0, "episode start point height"),
    _f("episode", "z_term", "m", 0.0, 1.0, "crash / safety-controller height (Eq 19)"),
    _f("episode", "z_ge", "m", 0.0, 2.0, "edge of the ground-effect region (Eq 20)"),
    _f("episode", "z_expl_min", "m", 0.0, 10.0, "exploring-start height lower bound"),
    _f("episode", "z_expl_max", "m", 0.0, 10.0, "exploring-start height upper bound"),
    _f("episode", "timeout", "s", 0.5, 600.0, "episode time limit"),
    _i("episode", "hover_ticks", "ticks", 1, 100000, "hover action length"),
    _i("episode", "save_ticks", "ticks", 1, 100000, "save action length"),
    _i("episode", "decision_ticks", "ticks", 1, 512,
       "ticks from a no-action decision to the next decision (one semi-Markov step; eps-greedy draws only "
       "on decisions): 1 = every 512 Hz tick (paper, IV); 32 = 16 Hz, the authors' flight module "
       "(flight-plan exceptions at Paparazzi's NAV_FREQ)"),
    _i("episode", "exec_delay_ticks", "ticks", 0, 512,
       "execution delay of a hover or save (the agent still decides at its decision tick; the command "
       "follows the flight plan until the action is executed, its hover_ticks / save_ticks start there): "
       "0 = at once (paper); with exec_at = delay, N ticks after the decision; with exec_at = period, "
       "on the first episode tick >= the decision tick that is a multiple of N (32: Paparazzi's 16 Hz "
       "flight-plan exceptions, NAV_FREQ, that executed the authors' module's interventions)"),
    _s("episode", "exec_at", ("delay", "period"),
       "how exec_delay_ticks is read: a fixed delay (delay) or the period of the execution boundaries (period)"),
    _s("episode", "save_form", ("full_thrust", "throttle", "climb"), "what a save commands"),
    _f("episode", "save_throttle", "", 0.0, 1.0, "throttle of save_form = throttle"),
    _f("episode", "save_climb_speed", "m/s", 0.0, 5.0, "climb speed of save_form = climb"),
    _f("episode", "init_hover_time", "s", 0.1, 60.0, "rotor-gain initialisation hover (Eq 10)"),
    _f("episode", "init_settle_time", "s", 0.0, 30.0,
       "first part of the Eq 10 hover left out of its mean while the filters settle (< init_hover_time / 2)"),
    _f("episode", "return_speed", "m/s", 0.05, 5.0, "climb or descent speed back to the start point after an episode"),
    _f("episode", "return_tol", "m", 0.001, 1.0, "back at the start point: within this of start_height"),
    _f("episode", "settle_time", "s", 0.0, 10.0, "time back at the start point before the next episode may start"),
    _f("safety", "k_over_m_tol", "", 0.01, 0.9,
       "Eq 10 rotor gain accepted only within vehicle.k_over_m * (1 +- this), else the profile's value is kept"),
    _f("safety", "height_min", "m", -10.0, 0.0, "a height below this is not trusted (range check)"),
    _f("safety", "height_max", "m", 1.0, 1000.0, "a height above this is not trusted (range check)"),
    _f("safety", "height_rate_max", "m/s", 0.1, 100.0,
       "rate check: a height further than height_jump + this * (time since the last trusted height) from it "
       "is not trusted"),
    _f("safety", "height_jump", "m", 0.001, 1.0, "rate check: allowed step of the height on top of the rate"),
    _f("safety", "frozen_time", "s", 0.01, 5.0,
       "a height within frozen_tol for this long while a climb or descent is commanded is frozen (not trusted)"),
    _f("safety", "frozen_tol", "m", 0.0, 0.1, "frozen height: change below this counts as no change"),
    _f("safety", "drift_bandwidth", "rad/s", 0.1, 50.0,
       "inertial height check (estimate mode, during an episode): natural frequency of the critically damped "
       "complementary filter of the height and the accelerometer's integrated vertical speed"),
    _f("safety", "drift_residual", "m", 0.005, 5.0,
       "inertial height check: a height further than this from the filter's prediction is not trusted for the "
       "rest of the episode (the episode is aborted, the vehicle climbs)"),
    _f("safety", "ge_check_force", "N/kg", -50.0, 0.0,
       "force-balance height check (estimate mode, descent and hover of an episode): the core's own F_ext,z/m "
       "(Eq 12) below this says deep in ground effect (Eq 18: a few cm above the surface)"),
    _f("safety", "ge_check_height", "m", 0.0, 10.0,
       "force-balance height check: a height reading above this while the estimate says deep in ground effect "
       "is not trusted (the episode is aborted, the vehicle climbs)"),
    _f("safety", "ge_check_time", "s", 0.0, 1.0,
       "force-balance height check: the estimate must stay below ge_check_force this long"),
    _f("flight", "arena_x_min", "m", -100.0, 100.0,
       "arena limit, local east x of the flight plan's origin: outside the arena the flight plan lands"),
    _f("flight", "arena_x_max", "m", -100.0, 100.0, "arena limit, local east x"),
    _f("flight", "arena_y_min", "m", -100.0, 100.0, "arena limit, local north y"),
    _f("flight", "arena_y_max", "m", -100.0, 100.0, "arena limit, local north y"),
    _f("flight", "land_height", "m", 0.5, 100.0, "above this height the flight plan lands (authors: 3.5 m)"),
    _f("flight", "kill_height", "m", 0.5, 100.0, "above this height the flight plan kills the motors (authors: 4.5 m)"),
    _f("flight", "datalink_timeout", "s", 0.5, 60.0, "no datalink for longer than this: the flight plan lands (authors: 5 s)"),
    _i("flight", "episode_budget", "", 0, 65535, "episodes per flight, then the flight plan ends the episodes (0: no limit)"),
    _f("flight", "no_position_timeout", "s", 0.05, 60.0, "no valid, fresh position for this long: the module gives up"),
    _f("flight", "no_rpm_timeout", "s", 0.05, 60.0, "all rotor speeds 0 for this long: the module gives up (no RPM feedback)"),
    _f("flight", "no_policy_timeout", "s", 1.0, 600.0, "no RL_POLICY accepted for this long at the start point: the module gives up"),
    _b("flight", "save_as_flown",
       "true: the Bebop's module (codegen generate), the full chain and the drone process fly the authors' flown save "
       "(THROTTLE flight.save_throttle for flight.save_time; codegen.schema.as_flown); false: [episode]'s save "
       "(save_form, save_ticks), which the paper-mode study always flies"),
    _f("flight", "save_throttle", "", 0.05, 1.0,
       "throttle of the flown save (the authors' rl_training_ground.xml, block Interrupt save: 0.8)"),
    _f("flight", "save_time", "s", 0.01, 10.0, "length of the flown save (the authors' block Interrupt save: 0.5 s)"),
    _f("flight", "climb_height_max", "m", 0.5, 100.0,
       "the module's climb limit: a save or a blind climb stops climbing at this height (hover there, "
       "aoa_safety.c); between episode.start_height and flight.land_height"),
    _f("flight", "climb_speed_max", "m/s", 0.1, 10.0,
       "the module's climb limit: a save climbing faster than this is held at this speed (climb mode), and a "
       "blind climb on a frozen height climbs at most this fast (aoa_safety.c)"),
    _f("rewards", "crash", "", -1e6, 0.0, "added on a crash (Eq 19)"),
    _f("rewards", "save_high", "", -1e6, 0.0, "save above z_ge (Eq 20)"),
    _f("rewards", "save_low", "", -1e6, 0.0, "save at z_term, scaled linearly to 0 at z_ge (Eq 20)"),
    _f("rewards", "hover_high", "", -1e6, 0.0, "hover above z_ge (Eq 20)"),
    _f("rewards", "hover_low", "", -1e6, 0.0, "hover at or below z_ge (Eq 20)"),
    _f("state", "bin_first_centre", "N/kg", -20.0, 5.0, "centre of the lowest F_ext,z/m bin"),
    _f("state", "bin_width", "N/kg", 0.001, 10.0, "bin width"),
    _i("state", "n_bins", "", 2, MAX_BINS, "F_ext,z/m bins (3 states each, 32 at most: RL_POLICY's explore mask is a uint32)"),
    _f("learning", "lambda_", "", 0.0, 1.0, "trace decay lambda (Eq 3)"),
    _f("learning", "gamma", "", 0.0, 1.0, "discount (Eq 4)"),
    _f("learning", "eps_step", "", 0.0, 1.0, "per-tick eps-greedy probability"),
    _s("learning", "eps_draw", ("tick", "state_change"),
       "when eps-greedy draws: at every decision tick (paper) or only when the state differs from the "
       "previous decision's"),
    _f("learning", "alpha0", "", 0.0, 1.0, "initial learning rate (Eq 21)"),
    _f("learning", "eps_episode0", "", 0.0, 1.0, "initial episode-long exploration probability"),
    _s("learning", "alpha_k", ("n_episodes", "half"), "K of Eq 21: N_episodes (paper) or N/2 (authors)"),
    _f("learning", "trace_min", "", 0.0, 1.0,
       "traces below this are pruned (0: none, the paper; 1e-4: the authors' code)"),
    _s("learning", "ties", ("first", "random"),
       "ties of max-Q in the greedy table sent to the vehicle: the lowest column, no-action first (first), "
       "or uniform among the tied actions from the policy builder's seeded stream (random, the authors' critic)"),
    _s("learning", "trace_cut", ("explore", "greedy"),
       "the critic cuts traces after a logged exploratory action (paper, VI.A.1) or after an action not greedy "
       "by Q at update time"),
    _s("learning", "learner", ("paper", "plan"),
       "what the ground station learns with: Watkins's Q(lambda) over each episode once (paper, harness.critic) "
       "or planning on the model estimated from every accepted episode (harness.planning_critic)"),
    _f("continued", "alpha0", "", 0.0, 1.0,
       "Table 1, continued training (a trained agent trains on: the grid's continued sets, the flight part's "
       "(b)): replaces learning.alpha0 (Eq 21)"),
    _f("continued", "eps_episode0", "", 0.0, 1.0,
       "Table 1, continued training: replaces learning.eps_episode0; every other key is [learning]'s"),
    # a true vehicle's profile only (params/*_truth.toml, the full chain's vehicle): TRUTH_SECTIONS
    _f("chain", "inflow", "1/(m/s)", 0.0, 1.0,
       "the true rotors' thrust per omega^2 grows by this factor per m/s of descent (blade-element "
       "momentum theory; Eq 12 takes k/m constant; docs/fullchain.md)"),
    _f("chain", "hover_bias", "N/kg", -1.0, 1.0,
       "what the chain's take-off hover estimate reads above -F_true(z_init) (measured with the hover "
       "wobble; the take-off height aims the estimate's mean at filters.noise_mean, docs/fullchain.md)"),
    _f("sensors", "acc_bias_x", "m/s^2", -1.0, 1.0, "accelerometer bias, body x"),
    _f("sensors", "acc_bias_y", "m/s^2", -1.0, 1.0, "accelerometer bias, body y"),
    _f("sensors", "acc_bias_z", "m/s^2", -1.0, 1.0, "accelerometer bias, body z"),
    _f("sensors", "acc_lsb", "m/s^2", 1e-6, 1.0, "accelerometer resolution per count (MPU-6050 at +-8 g: 9.81/4096)"),
    _f("sensors", "vib_amp", "m/s^2", 0.0, 10.0, "rotor vibration on acc z left by the IMU's anti-alias filter"),
    _f("sensors", "gyro_sigma", "rad/s", 0.0, 1.0, "gyro white noise"),
    _f("sensors", "gyro_bias_x", "rad/s", -0.1, 0.1, "gyro bias, p"),
    _f("sensors", "gyro_bias_y", "rad/s", -0.1, 0.1, "gyro bias, q"),
    _f("sensors", "gyro_bias_z", "rad/s", -0.1, 0.1, "gyro bias, r"),
    _f("sensors", "gyro_lsb", "rad/s", 1e-6, 1.0, "gyro resolution per count (+-2000 deg/s: radians(1/16.4))"),
    _i("sensors", "rpm_period", "ticks", 1, 512, "ticks between the ESCs' rpm reports"),
    _i("sensors", "mocap_period", "ticks", 1, 512, "ticks between motion-capture fixes (8: 64 Hz)"),
    _i("sensors", "mocap_delay", "ticks", 0, 512, "motion-capture latency (12: 23 ms)"),
    _f("sensors", "pos_sigma", "m", 0.0, 1.0, "motion-capture height white noise"),
    _f("sensors", "speed_sigma", "m/s", 0.0, 1.0, "motion-capture speed white noise"),
    _f("sensors", "target_sigma", "N/kg", 0.0, 10.0,
       "std of the filtered Eq 12 estimate the accelerometer noise is calibrated to (the paper's flight noise)"),
    _f("sensors", "acc_shape_hz", "Hz", 0.0, 100.0,
       "accelerometer noise through a 2nd-order Butterworth at this cutoff (0: white)"),
    # the true world's obstacles (sim.obstacles, docs/obstacles.md): truth-only too
    _f("ceiling", "K1", "", 0.5, 100.0,
       "Eq 2 fit constant K1 of a single rotor under a ceiling (Sanchez-Cuevas et al., ICUAS 2017: 6.924)"),
    _f("ceiling", "K2_over_R", "", 0.0, 10.0,
       "Eq 2 fit constant K2 in rotor radii (the source's 3.782 cm on its 11.94 cm rotor: 0.3168)"),
    _f("ceiling", "quad_gain", "", 1.0, 5.0,
       "a quadcopter rotor's ceiling increase over the single rotor's, (ratio - 1) scaled by this "
       "(the paper: larger for a quadcopter; no published number, assumed)"),
    _f("ceiling", "c_min", "m", 0.001, 0.5,
       "rotor-to-ceiling distances below this are clamped (Eq 2's pole is at about 0.063 R)"),
    _f("ceiling", "height", "m", 0.2, 50.0,
       "where the ceiling is: its height above the floor, the one key of the paper-mode world (sim.task_world), "
       "the full chain's (sim.chain_world), the module's default and the ceiling flight plan (codegen.obstacle_law)"),
    _f("wall", "onset", "m", 0.05, 5.0,
       "distance from the wall where its effects rise clearly (McKinnon via the paper II.A.3: 0.35 m)"),
    _f("wall", "onset_fraction", "", 0.001, 0.9, "the wall's effects at onset, as a fraction of those at d_ref"),
    _f("wall", "d_ref", "m", 0.01, 5.0, "reference distance (vehicle centre to wall) where the magnitudes hold"),
    _f("wall", "d_min", "m", 0.0, 5.0, "distances below this are clamped (the rotor tips at the wall)"),
    _f("wall", "force_away", "N/kg", 0.0, 5.0, "specific force away from the wall at d_ref (assumed)"),
    _f("wall", "force_down", "N/kg", 0.0, 5.0,
       "downward specific force at d_ref (assumed); its torque on the wall-side rotor pair is the wall's torque"),
    _f("wall", "distance", "m", 0.0, 50.0,
       "the full chain's wall world: horizontal distance from the take-off point to the wall (sim.chain_world)"),
    _f("wall", "bearing", "rad", -3.1416, 3.1416,
       "the full chain's wall world: NED azimuth of the wall seen from the take-off point (0 north, +x)"),
    # the task (docs/profiles.md "The task"): optional, absent = the ground task; its distances are [episode]'s
    _s("task", "obstacle", OBSTACLES,
       "what the vehicle approaches: ground (below, the paper), ceiling (above) or wall (ahead or beside); "
       "episode.start_height, z_term, z_ge, z_expl_min/max are distances to it, guidance.descent_speed the "
       "approach speed"),
    _s("task", "signal", SIGNALS,
       "the state signal binned by [state]: f_ext_z (F_ext,z/m; ground, ceiling), f_ext_x / f_ext_y (F_ext/m "
       "along body x, the wall ahead / body y, the wall on the right), tau_x / tau_y (the wall's roll / pitch "
       "torque per inertia, wall on the right / ahead)"),
    _f("task", "heading", "deg", -180.0, 180.0,
       "wall: the approach direction in the arena, from local east toward north (the vehicle flies along it "
       "to the wall); ground and ceiling: 0"),
)

#: sections only a true vehicle's profile has (the full chain's vehicle, sensors and world): all keys or none
TRUTH_SECTIONS: tuple[str, ...] = ("chain", "sensors", "ceiling", "wall")
#: sections a profile may leave out (all keys or none): the truth's, and [task] (absent: GROUND_TASK)
OPTIONAL_SECTIONS: tuple[str, ...] = TRUTH_SECTIONS + ("task",)

SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(f.section for f in FIELDS))


class Section:
    """Read-only attribute view of one profile section."""

    def __init__(self, name: str, values: Mapping[str, Any]):
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", MappingProxyType(dict(values)))

    def __getattr__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(f"[{self._name}] has no key {key!r}") from None

    def __setattr__(self, key, value):
        raise AttributeError("profiles are read-only; use Params.replace")

    def to_dict(self) -> dict[str, Any]:
        return dict(self._values)

    def __repr__(self) -> str:
        return f"Section({self._name}, {dict(self._values)})"


class Params:
    """A validated vehicle profile."""

    def __init__(self, data: Mapping[str, Mapping[str, Any]], source: str = "<dict>"):
        clean = validate(data, source)
        if clean.get("task") == GROUND_TASK:
            del clean["task"]      # the ground task is a profile without [task]: same values, same keys
        self.source = source
        self._data = clean
        for sec in clean:
            setattr(self, sec, Section(sec, clean[sec]))
        if "task" not in clean:
            self.task = Section("task", GROUND_TASK)

    def __getattr__(self, name: str):
        if name in TRUTH_SECTIONS:
            raise ParamError(f"{self.source} has no [{name}] section: only a true vehicle's profile has it "
                             f"(the full chain's --truth, e.g. params/bebop1_truth.toml)")
        raise AttributeError(name)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {s: dict(v) for s, v in self._data.items()}

    def overlay(self, overlay: "str | Path | Overlay") -> "Params":
        """A copy with an overlay's keys laid over (``load_overlay``: a name in params/overlays/ or
        a TOML path), validated again as one profile; its source names both files."""
        o = overlay if isinstance(overlay, Overlay) else load_overlay(overlay)
        data = self.to_dict()
        for k, v in o.changes.items():
            sec, _, key = k.partition("__")
            data.setdefault(sec, dict(GROUND_TASK) if sec == "task" else {})[key] = v
        return Params(data, f"{self.source} + {o.source}")

    def replace(self, **changes: Any) -> "Params":
        """A copy with keys changed, given as section__key=value (validated again)."""
        data = self.to_dict()
        for k, v in changes.items():
            sec, _, key = k.partition("__")
            if (sec not in data and sec != "task") or not key:
                raise ParamError(f"replace(): {k!r} is not section__key")
            data.setdefault(sec, dict(GROUND_TASK) if sec == "task" else {})[key] = v
        return Params(data, self.source + " (modified)")


def continued_training(p: Params) -> Params:
    """The profile of continued training (Table 1's second row): [continued] laid over [learning]."""
    return p.replace(learning__alpha0=p.continued.alpha0, learning__eps_episode0=p.continued.eps_episode0)


def as_flown(p: Params) -> Params:
    """The profile a vehicle flies (the Bebop's module, the full chain, the drone process): with
    flight.save_as_flown, the save is the authors' flown one, THROTTLE flight.save_throttle for
    flight.save_time (their rl_training_ground.xml, block "Interrupt save"); else the profile as it
    is. The paper-mode study never calls it: it keeps [episode]'s save (the paper's full thrust for
    1 s, or an overlay's, e.g. the reconciled climb). The one owner of this choice (docs/fullchain.md
    "The save as flown")."""
    fl = p.flight
    if not fl.save_as_flown or p.task.obstacle != "ground":
        return p              # the flown save is the ground's throttle climb; a ceiling's or wall's is [episode]'s
    ticks = int(round(fl.save_time * p.episode.freq))
    ep = p.episode
    if ep.save_form == "throttle" and ep.save_throttle == fl.save_throttle and ep.save_ticks == ticks:
        return p
    return p.replace(episode__save_form="throttle", episode__save_throttle=fl.save_throttle,
                     episode__save_ticks=max(1, ticks))


def _short(raw: Any) -> str:
    """repr(raw), cut to 40 characters (a 400-digit number stays one readable line)."""
    r = repr(raw)
    return r if len(r) <= 40 else f"{r[:20]}...({len(r)} characters)"


def _unit_value(f: Field, raw: Any, where: str) -> Any:
    if isinstance(raw, str) and f.kind in (int, float):
        num, _, unit = raw.strip().partition(" ")
        try:
            value = parse_number(num)
        except ValueError:
            raise ParamError(f"{where} = {_short(raw)}: must be a number in ASCII digits, with its unit "
                             f"{f.unit or '(none)'}") from None
        if unit.strip() != f.unit:
            raise ParamError(f"{where} = {raw!r}: wrong unit {unit.strip()!r}; this key is in {f.unit or 'no unit'!r}")
        return float(value) if f.kind is float else value
    return raw


def _clean(f: Field, value: Any, where: str) -> Any:
    """One key's value checked against its Field (type, unit, range, choices): the typed value."""
    raw = _unit_value(f, value, where)
    if f.kind is bool:
        if not isinstance(raw, bool):
            raise ParamError(f"{where} = {raw!r}: must be true or false")
        return raw
    if f.kind is str:
        if not isinstance(raw, str):
            raise ParamError(f"{where} = {raw!r}: must be a string")
        if f.choices and raw not in f.choices:
            raise ParamError(f"{where} = {raw!r}: must be one of {', '.join(f.choices)}")
        return raw
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ParamError(f"{where} = {_short(raw)}: must be a number in {f.unit or 'no unit'}")
    if isinstance(raw, float) and not math.isfinite(raw):
        raise ParamError(f"{where} = {raw!r}: must be finite (allowed {f.lo}..{f.hi} {f.unit})".rstrip())
    if f.kind is int and isinstance(raw, float) and not raw.is_integer():
        raise ParamError(f"{where} = {raw!r}: must be an integer")
    if (f.lo is not None and raw < f.lo) or (f.hi is not None and raw > f.hi):
        raise ParamError(f"{where} = {_short(raw)} is out of range; allowed {f.lo}..{f.hi} {f.unit}".rstrip())
    return f.kind(raw)


def validate(data: Mapping[str, Mapping[str, Any]], source: str = "<dict>") -> dict[str, dict[str, Any]]:
    """Check every key of a profile against FIELDS; return clean typed values."""
    out: dict[str, dict[str, Any]] = {}
    for sec in data:
        if sec not in SECTIONS:
            raise ParamError(f"{source}: unknown section [{sec}]; known: {', '.join(SECTIONS)}")
    known = {(f.section, f.name) for f in FIELDS}
    for sec, vals in data.items():
        if not isinstance(vals, Mapping):
            raise ParamError(f"{source}: [{sec}] must be a table of keys, not {_short(vals)}")
        for key in vals:
            if (sec, key) not in known:
                raise ParamError(f"{source}: unknown key {sec}.{key}; remove it or check the spelling")
    for f in FIELDS:
        where = f"{source}: {f.section}.{f.name}"
        if f.section in OPTIONAL_SECTIONS and f.section not in data:
            continue
        if f.name not in data.get(f.section, {}):
            rng = f" ({f.lo}..{f.hi} {f.unit})".rstrip() if f.lo is not None else ""
            raise ParamError(f"{where} is missing; add it{rng}: {f.doc}")
        out.setdefault(f.section, {})[f.name] = _clean(f, data[f.section][f.name], where)
    wl = out.get("wall")
    if wl is not None and not wl["d_min"] <= wl["d_ref"] < wl["onset"]:
        raise ParamError(f"{source}: need wall.d_min <= wall.d_ref < wall.onset, got "
                         f"{wl['d_min']}, {wl['d_ref']}, {wl['onset']}")
    ep = out["episode"]
    tk = out.get("task")
    if tk is not None:
        ok = TASK_SIGNALS[tk["obstacle"]]
        if tk["signal"] not in ok:
            raise ParamError(f"{source}: task.signal = {tk['signal']!r} does not sense a {tk['obstacle']}; "
                             f"use one of {', '.join(ok)}")
        if tk["obstacle"] != "ground" and ep["save_form"] != "climb":
            raise ParamError(f"{source}: task.obstacle = {tk['obstacle']!r} needs episode.save_form = \"climb\" "
                             f"(a save moves away from the obstacle at save_climb_speed; a throttle save only "
                             f"climbs), got {ep['save_form']!r}; set it or use --task {tk['obstacle']}")
        if tk["obstacle"] != "ground" and not ep["z_term"] < ep["z_expl_min"]:
            raise ParamError(f"{source}: task.obstacle = {tk['obstacle']!r}: need episode.z_term < episode.z_expl_min "
                             f"(an exploring start inside the crash distance ends before a decision), got "
                             f"{ep['z_term']} and {ep['z_expl_min']}; raise it, e.g. --set episode__z_expl_min="
                             f"{round(ep['z_term'] + 0.05, 3)}")
        if tk["obstacle"] != "wall" and tk["heading"] != 0.0:
            raise ParamError(f"{source}: task.heading = {tk['heading']}: only a wall task has a heading; set 0")
    if not ep["z_term"] < ep["z_ge"] < ep["start_height"]:
        raise ParamError(f"{source}: need episode.z_term < episode.z_ge < episode.start_height, got "
                         f"{ep['z_term']}, {ep['z_ge']}, {ep['start_height']}")
    if not ep["z_expl_min"] <= ep["z_expl_max"] <= ep["start_height"]:
        raise ParamError(f"{source}: need episode.z_expl_min <= episode.z_expl_max <= episode.start_height")
    if not 2.0 * ep["init_settle_time"] < ep["init_hover_time"]:
        raise ParamError(f"{source}: need 2 * episode.init_settle_time < episode.init_hover_time (the Eq 10 mean "
                         f"needs most of the hover), got {ep['init_settle_time']} and {ep['init_hover_time']}")
    fl = out["flight"]
    for ax in ("x", "y"):
        if not fl[f"arena_{ax}_min"] < fl[f"arena_{ax}_max"]:
            raise ParamError(f"{source}: need flight.arena_{ax}_min < flight.arena_{ax}_max, got "
                             f"{fl[f'arena_{ax}_min']} and {fl[f'arena_{ax}_max']}")
    if not ep["start_height"] < fl["climb_height_max"] < fl["land_height"]:
        raise ParamError(f"{source}: need episode.start_height < flight.climb_height_max < flight.land_height (the "
                         f"return flies to the start height, the flight plan lands above land_height), got "
                         f"{ep['start_height']}, {fl['climb_height_max']}, {fl['land_height']}")
    if not ep["start_height"] < fl["land_height"] < fl["kill_height"]:
        raise ParamError(f"{source}: need episode.start_height < flight.land_height < flight.kill_height, got "
                         f"{ep['start_height']}, {fl['land_height']}, {fl['kill_height']}")
    return out


def _read_toml(p: Path) -> dict:
    """The TOML file p as a dict; ParamError naming the file and the fix when it cannot be read."""
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ParamError(f"{p}: not UTF-8 text (byte {exc.start}); save the file as UTF-8 TOML") from None
    except OSError as exc:
        raise ParamError(f"{p}: cannot read it ({exc.strerror}); check the path and its permissions") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamError(f"{p}: not valid TOML: {exc}; fix that line") from None


def load_params(path_or_name: str | Path = "bebop1", overlays: Iterable[str | Path | Overlay] = ()) -> Params:
    """Load and validate a profile: a path to a TOML file, or a name in params/; then each of
    ``overlays`` laid over it in order (``Params.overlay``)."""
    p = Path(path_or_name)
    if not p.suffix:
        p = PARAMS_DIR / f"{path_or_name}.toml"
    if not p.is_file():
        raise ParamError(f"no profile {str(path_or_name)!r}: {p} does not exist "
                         f"(profiles here: {', '.join(sorted(x.stem for x in PARAMS_DIR.glob('*.toml')))})")
    params = Params(_read_toml(p), str(p))
    for o in overlays:
        params = params.overlay(o)
    return params


# --------------------------------------------------------------------------------------
# overlays: a few keys of a profile in a TOML file of their own (params/overlays/)
# --------------------------------------------------------------------------------------
OVERLAYS_DIR = PARAMS_DIR / "overlays"
#: the [overlay] table: what the overlay is (documentation, never a profile key)
OVERLAY_TABLE = {"name": "a short name", "why": "what it changes and why",
                 "order": "its place when its folder is listed (load_overlay_folder), an integer"}


@dataclass(frozen=True)
class Overlay:
    """Profile keys laid over a profile: the sections and keys of the profile's schema (each value
    checked as in a profile), and an [overlay] table with its name and why."""
    name: str
    why: str
    changes: Mapping[str, Any]       # section__key -> typed value, in the file's order
    source: str
    order: int = 0


def _overlays_here() -> str:
    return ", ".join(sorted(x.relative_to(OVERLAYS_DIR).with_suffix("").as_posix()
                            for x in OVERLAYS_DIR.rglob("*.toml"))) or "none"


def load_overlay(path_or_name: str | Path) -> Overlay:
    """An overlay file: a TOML path, or a name in params/overlays/ (``reconciled``, ``variants/k_half``).
    Unknown sections or keys, wrong units, out-of-range values and a missing [overlay] table are one
    ParamError naming the file, the key and the fix."""
    p = Path(path_or_name)
    if not p.suffix:
        p = OVERLAYS_DIR / f"{path_or_name}.toml"
    if not p.is_file():
        raise ParamError(f"no overlay {str(path_or_name)!r}: {p} does not exist; give a TOML path or a name "
                         f"in params/overlays/ ({_overlays_here()})")
    data = _read_toml(p)
    meta = data.pop("overlay", None)
    if not isinstance(meta, Mapping):
        raise ParamError(f"{p}: no [overlay] table; add one with name = \"...\" and why = \"...\" "
                         f"(what the overlay changes and why)")
    for k in meta:
        if k not in OVERLAY_TABLE:
            raise ParamError(f"{p}: unknown key overlay.{k}; [overlay] holds {', '.join(OVERLAY_TABLE)} only "
                             f"(profile keys go in their own sections)")
    for k in ("name", "why"):
        if not isinstance(meta.get(k), str) or not meta[k].strip():
            raise ParamError(f"{p}: overlay.{k} is missing; add {k} = \"...\" ({OVERLAY_TABLE[k]}) to [overlay]")
    order = meta.get("order", 0)
    if isinstance(order, bool) or not isinstance(order, int):
        raise ParamError(f"{p}: overlay.order = {_short(order)}: must be an integer")
    fields = {(f.section, f.name): f for f in FIELDS}
    changes: dict[str, Any] = {}
    for sec, vals in data.items():
        if sec not in SECTIONS:
            raise ParamError(f"{p}: unknown section [{sec}]; an overlay holds the profile's sections: "
                             f"{', '.join(SECTIONS)} (and [overlay])")
        if not isinstance(vals, Mapping):
            raise ParamError(f"{p}: [{sec}] must be a table of keys, not {_short(vals)}")
        for key, value in vals.items():
            f = fields.get((sec, key))
            if f is None:
                raise ParamError(f"{p}: unknown key {sec}.{key}; remove it or check the spelling "
                                 f"(the keys are codegen/schema.py's FIELDS)")
            changes[f"{sec}__{key}"] = _clean(f, value, f"{p}: {sec}.{key}")
    return Overlay(meta["name"], meta["why"], MappingProxyType(changes), str(p), order)


def load_overlay_folder(folder: Path) -> dict[str, Overlay]:
    """Every overlay of a folder (e.g. OVERLAYS_DIR / "variants"), by name, ordered by
    overlay.order then name; each one's name must be its file's name."""
    d = Path(folder)
    if not d.is_dir():
        raise ParamError(f"no overlay folder {str(folder)!r}: {d} is not a folder")
    out = [load_overlay(x) for x in sorted(d.glob("*.toml"))]
    for o in out:
        if o.name != Path(o.source).stem:
            raise ParamError(f"{o.source}: overlay.name = {o.name!r} is not the file's name; rename one of them")
    return {o.name: o for o in sorted(out, key=lambda o: (o.order, o.name))}


def load_truth(params: str | Path, truth: str | Path | None = None) -> Params:
    """The true vehicle of the full chain: ``truth`` (--truth), else <params>_truth in params/.
    A missing default is one ParamError naming the file and the ways on."""
    if truth:
        return load_params(truth)
    name = f"{Path(str(params)).stem}_truth"
    path = PARAMS_DIR / f"{name}.toml"
    if not path.is_file():
        raise ParamError(f"no true vehicle for profile {str(params)!r}: {path} does not exist; write it "
                         f"(params/bebop1_truth.toml is one: the profile's keys with the vehicle's true values), "
                         f"give --truth NAME|PATH, or fly --chain paper")
    return load_params(path)


def load_params_or_exit(path_or_name: str | Path) -> Params:
    """load_params for a command line: a bad profile prints the reason and exits with 2."""
    try:
        return load_params(path_or_name)
    except ParamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


# --------------------------------------------------------------------------------------
# the command-line convention of every command that uses a profile
# --------------------------------------------------------------------------------------
DEFAULT_PROFILE = "bebop1"
DEFAULT_SEED = 1


class UsageError(ValueError):
    """Bad command-line input: the commands print it as one line (problem and fix) and exit with 2."""


def add_profile_arguments(ap, default: str = DEFAULT_PROFILE) -> None:
    """--params NAME|PATH, --overlay NAME|PATH and --set SECTION__KEY=VALUE (read back with
    ``profile_from_args``: the profile, its overlays in order, then the --set changes)."""
    ap.add_argument("--params", default=default, metavar="NAME|PATH",
                    help=f"vehicle profile: a name in params/ or a TOML path (default {default})")
    add_overlay_argument(ap)
    ap.add_argument("--task", choices=OBSTACLES, default=None,
                    help="the task: lay params/overlays/tasks/NAME.toml over the profile, after --overlay and "
                         "before --set (default: the profile's [task], the ground)")
    ap.add_argument("--set", dest="set_", action="append", default=[], metavar="SECTION__KEY=VALUE",
                    help="change a profile key, e.g. --set learning__gamma=0.9 (repeatable)")


def add_overlay_argument(ap) -> None:
    """--overlay NAME|PATH (repeatable, into ``args.overlays``)."""
    ap.add_argument("--overlay", dest="overlays", action="append", default=[], metavar="NAME|PATH",
                    help="lay an overlay's keys over the profile, before --set: a name in params/overlays/ "
                         "(e.g. reconciled, variants/k_half) or a TOML path (repeatable, applied in order)")


def parse_number(text: str) -> int | float:
    """A number typed by a person: ASCII only ('²', Arabic-Indic digits and '1_0' are refused,
    which Python's int() and float() accept or half-accept), at most 64 characters; ValueError else."""
    t = text.strip()
    if not t or len(t) > 64 or not t.isascii() or "_" in t:
        raise ValueError(f"{_short(text)} is not a plain number")
    try:
        return int(t)
    except ValueError:
        return float(t)


def integer(lo: int, hi: int):
    """argparse type: a whole number lo..hi in ASCII digits (counts, ids, seeds)."""
    def conv(text: str) -> int:
        try:
            v = parse_number(text)
        except ValueError:
            v = None
        if not isinstance(v, int) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be a whole number {lo}..{hi}, got {_short(text)}")
        return v
    return conv


def number(lo: float, hi: float):
    """argparse type: a finite number lo..hi (times, scales)."""
    def conv(text: str) -> float:
        try:
            v = float(parse_number(text))
        except ValueError:
            v = math.nan
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be a number {lo:g}..{hi:g}, got {_short(text)}")
        return v
    return conv


#: argparse type of a count of agents, episodes, vehicles, blocks...: 1 .. a million
COUNT = integer(1, 10**6)
#: a Paparazzi aircraft id (uint8 on the wire; 0 is the ground)
AC_ID = integer(1, 255)


#: seeds are uint32 (sim.rng.agent_seed, the C core's stream)
MAX_SEED = 2**32 - 1


def add_seed_argument(ap, what: str = "master seed") -> None:
    ap.add_argument("--seed", type=integer(0, MAX_SEED), default=DEFAULT_SEED,
                    help=f"{what} (default {DEFAULT_SEED})")


class CommandParser(argparse.ArgumentParser):
    """argparse with the convention for bad input: one line on stderr (problem, fix), exit code 2."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def profile_from_args(args) -> Params:
    """The profile of --params with the --overlay files, then the --set changes (ParamError /
    UsageError when bad)."""
    p = load_params(args.params, overlays_of(args))
    changes = parse_changes(args.set_)
    return p.replace(**changes) if changes else p


def overlays_of(args) -> list:
    """The overlays of a command line in order: its --overlay files, then its --task's
    (params/overlays/tasks/NAME.toml)."""
    task = getattr(args, "task", None)
    return list(getattr(args, "overlays", None) or ()) + ([f"tasks/{task}"] if task else [])


def output_folder(path: str | Path, option: str = "--out") -> Path:
    """An output folder named on the command line, checked before any work (nothing is created
    here): it, or the first part of it that exists, must be a folder (UsageError else)."""
    p = Path(path)
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                raise UsageError(f"{option} {path}: {q} is a file, not a folder; remove it or choose another {option}")
            break
    return p


def run_command(main, argv) -> int:
    """``main(argv)`` with the convention for bad input: one line on stderr, exit code 2
    (also when the disk refuses a write: full, read-only, a file where a folder belongs)."""
    try:
        return main(argv)
    except (UsageError, ParamError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}; check the path, its permissions and the free space",
              file=sys.stderr)
        return 2


def dispatch(prog: str, commands: dict[str, tuple[str, str]], argv: list[str] | None) -> int:
    """``python -m <prog> COMMAND ...``: commands maps a name to (what it does, "module:function");
    the function gets the remaining words. --help lists them (exit 0); a missing or unknown
    command is one line on stderr (exit 2)."""
    import importlib

    argv = sys.argv[1:] if argv is None else argv
    usage = "\n".join([f"usage: python -m {prog} {{{','.join(commands)}}} ... (each with --help)", ""]
                      + [f"  {k:12s} {v[0]}" for k, v in commands.items()])
    if argv and argv[0] in ("-h", "--help"):
        print(usage)
        return 0
    if not argv or argv[0] not in commands:
        what = f"unknown command {argv[0]!r}" if argv else "no command"
        print(f"error: {what}; use one of {', '.join(commands)} (python -m {prog} --help)", file=sys.stderr)
        return 2
    module, _, func = commands[argv[0]][1].partition(":")
    return getattr(importlib.import_module(module), func)(argv[1:])


def parse_changes(items: list[str] | None) -> dict:
    """['guidance__variant=authors', 'episode__z_expl_min=0.1'] -> dict (numbers and true/false parsed)."""
    out = {}
    for it in items or []:
        k, eq, v = it.partition("=")
        sec, _, key = k.partition("__")
        if not eq or not key:
            raise UsageError(f"--set {it!r}: write section__key=value, e.g. --set guidance__variant=authors")
        if not any(f.section == sec and f.name == key for f in FIELDS):
            raise UsageError(f"--set {it!r}: the profile has no key {sec}.{key} (see codegen/schema.py)")
        try:
            out[k] = parse_number(v)
        except ValueError:
            out[k] = {"true": True, "false": False}.get(v, v)
    return out


def signal_ranges(p: Params) -> dict[str, tuple[float, float, str]]:
    """The range of every signal of the on-board core, {name: (lo, hi, unit)}: the one owner of the
    ranges the fixed-point core's Q-formats come from (codegen.fixedpoint). Physical bounds of the
    sensors (an IMU of +-8 g, rates of +-35 rad/s: the Bebop's MPU6050 at 2000 deg/s), the
    profile's height check and rotor speed, and what the core computes from them."""
    g, v, ep, rw = 9.81, p.vehicle, p.episode, p.rewards
    n_act = ep.timeout * ep.freq / min(ep.hover_ticks, ep.save_ticks) + 2  # hovers / saves per episode
    worst = min(rw.save_high, rw.save_low, rw.hover_high, rw.hover_low)
    return {
        "acc": (-8.0 * g, 8.0 * g, "m/s^2"),            # specific force, body axes
        "rate": (-35.0, 35.0, "rad/s"),                 # p, q, r
        "rpm": (0.0, 1.25 * v.rpm_max, "rpm"),          # rotor speeds (25 % above the profile's maximum)
        "omega2_sum": (0.0, 4.0 * (1.25 * v.rpm_max * 2.0 * 3.141592653589793 / 60.0) ** 2, "(rad/s)^2"),
        "speed": (-20.0, 20.0, "m/s"),                  # u, v, w, vz
        "attitude": (-3.2, 3.2, "rad"),                 # phi, theta, psi
        "height": (min(p.safety.height_min, -1.0), p.safety.height_max, "m"),
        "f_ext": (-400.0, 400.0, "N/kg"),               # Eq 12 terms: acc, p v, q u, drag at 20 m/s
        "k_over_m": (v.k_over_m * (1.0 - p.safety.k_over_m_tol), v.k_over_m * (1.0 + p.safety.k_over_m_tol),
                     "(m/s^2)/(rad/s)^2"),
        "reward": (n_act * worst + rw.crash, 0.0, ""),  # an episode's Eq 19/20 total
        "throttle": (-1.0, 1.0, ""),
    }
