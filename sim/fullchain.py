"""The full chain: the true vehicle, Paparazzi's loop on the INS, and the sensors the glue reads.

Paper mode (sim.plant + sim.noise) hands the module Eq 18 at the true height plus noise. The
full chain instead flies the *true* vehicle (its own profile, e.g. params/bebop1_truth.toml:
k/m, drag and Eq 18 a few percent off the profile the module was generated from) and
synthesises the signals Paparazzi hands to the glue (airflow_oa.c), so the module's own
estimator (Eq 12 on 13 filtered signals, Eq 10 rotor-gain initialisation) produces the state.

Per 1/512 s tick, in the order of Paparazzi's main loop (`sense`, then the module, then `step`):

  sense(noise)  IMU: accelerometer = true body specific force (thrust, drag, F_ext: what Eq 5
                adds to gravity rotated into the body) + bias + white noise + a rotor-vibration
                component (triangle wave at the mean rotor frequency), quantised to the IMU's
                counts, then to Paparazzi's BFP (int32, 10 fractional bits); gyros = p q r + bias
                + noise likewise (12 bits). ESC: the four observed rotor speeds as integer rpm
                (actuators_bebop rpm_obs), every rpm_period ticks. Motion capture: a fix every
                mocap_period ticks carrying the height, the NED speed (+ white noise) and the
                attitude of mocap_delay ticks ago; the INS passes the last fix through (held
                between fixes, with its rotation matrix in float as Paparazzi's state holds it).
                The hover wobble's disturbance torque takes its normals here (sim.chain_vehicle).
  (the module)  reads `glue()`: the aoa_sensors_t fields exactly as airflow_oa.c converts them
                (ACCEL_FLOAT_OF_BFP, RATE_FLOAT_OF_BFP, rpm_obs & 0x7FFF, ENU height and speed,
                body speed = the INS rotation matrix times the NED speed, in float), as float32.
  step(...)     Paparazzi's vertical loop (sim.vertical_loop) on the INS height, speed and the
                accelerometer's NED acceleration -> throttle map -> the attitude loop and mixer ->
                four 15 Hz actuators -> Eq 5 and Eq 6 with the truth's Eq 18 force
                (sim.chain_vehicle) -> ground contact.

`noise` is (n, N_NOISE) standard normals per tick, drawn by the caller (one seeded stream per
vehicle in the batch), always all of them, used or not, so the streams never depend on the flight.

`FullChain` is the numpy reference; sim.cfullchain.CFullChain is the C port (bit-identical).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from codegen.butterworth import Q_BUTTER2
from sim.filters import butter_sos, section_coeffs
from sim.groundeffect import Eq18Batch, GroundEffect, f_ext_eq18
from sim.chain_vehicle import ChainVehicle, Wobble, cos_poly, sin_poly
from sim.chain_world import ChainWorld, check_world
from sim.plant import G, VerticalPlant, reset_selection
from sim.vertical_loop import HOVER

RADS2RPM = 60.0 / (2.0 * math.pi)
ACC_FRAC, RATE_FRAC = 1024.0, 4096.0      # Paparazzi INT32_ACCEL_FRAC 10, INT32_RATE_FRAC 12
#: normals per vehicle and tick: acc x, y, z, gyro p, q, r, mocap z, vz (up), vx, vy (NED),
#: disturbance torque roll, pitch, yaw
N_NOISE = 13


@dataclass(frozen=True)
class ChainSensors:
    """Sensor model of the full chain: the true vehicle's [sensors] (params/*_truth.toml;
    docs/fullchain.md derives and justifies each value); build it with ``from_params``.

    acc_sigma None: calibrated so the filtered Eq 12 estimate has the paper's flight noise
    (`calibrated_acc_sigma`)."""
    acc_sigma: float | None                    # m/s^2, white, per axis
    acc_bias: tuple[float, float, float]       # m/s^2
    acc_lsb: float                             # m/s^2 per count (MPU-6050 at +-8 g)
    vib_amp: float                             # m/s^2, rotor vibration on acc z left by the IMU anti-alias filter
    gyro_sigma: float                          # rad/s, white
    gyro_bias: tuple[float, float, float]      # rad/s
    gyro_lsb: float                            # rad/s per count (+-2000 deg/s)
    rpm_period: int                            # ticks between ESC rpm reports
    mocap_period: int                          # ticks between motion-capture fixes (64 Hz)
    mocap_delay: int                           # ticks of latency (23 ms)
    pos_sigma: float                           # m
    speed_sigma: float                         # m/s
    target_sigma: float                        # N/kg, filtered estimate noise to calibrate to
    acc_shape_hz: float                        # Hz: accelerometer noise through a 2nd-order Butterworth (0: white)

    @classmethod
    def from_params(cls, truth, **changes) -> "ChainSensors":
        """The true vehicle's [sensors] (acc_sigma calibrated), fields of ``changes`` replaced."""
        s = truth.sensors
        base = dict(acc_sigma=None, acc_bias=(s.acc_bias_x, s.acc_bias_y, s.acc_bias_z), acc_lsb=s.acc_lsb,
                    vib_amp=s.vib_amp, gyro_sigma=s.gyro_sigma, gyro_bias=(s.gyro_bias_x, s.gyro_bias_y, s.gyro_bias_z),
                    gyro_lsb=s.gyro_lsb, rpm_period=s.rpm_period, mocap_period=s.mocap_period,
                    mocap_delay=s.mocap_delay, pos_sigma=s.pos_sigma, speed_sigma=s.speed_sigma,
                    target_sigma=s.target_sigma, acc_shape_hz=s.acc_shape_hz)
        base.update(changes)
        return cls(**base)


def init_height(truth, mean: float | None = None, bias: float | None = None) -> float:
    """Take-off hover height at which the Eq 10 initialisation gives the estimate the mean `mean`
    (default the paper's mu_noise, filters.noise_mean; bias default the truth's chain.hover_bias).

    Eq 10 assumes F_ext = 0, so afterwards the estimate reads F_true(z) - F_true(z_init) + bias
    (the chain's own part, measured): a flight starts where the truth's ground effect is
    -(mean - bias) (docs/fullchain.md)."""
    from scipy.optimize import brentq
    mean = truth.filters.noise_mean if mean is None else mean
    bias = truth.chain.hover_bias if bias is None else bias
    ge = GroundEffect.from_params(truth)
    return float(brentq(lambda z: float(f_ext_eq18(z, ge)) + (mean - bias) - ge.e, 0.08, 5.0, xtol=1e-9))


def eq10_height(params, truth) -> float:
    """Where a flight of task params does its Eq 10 hover: a ceiling task at its start point,
    ceiling.height - episode.start_height below the ceiling, as its flight plan does (the take-off
    height would put the start 3 m under a 3.5 m ceiling with the ground's effect in its estimate);
    every other task at init_height(truth)."""
    if params.task.obstacle == "ceiling":
        return float(truth.ceiling.height - params.episode.start_height)
    return init_height(truth)


def filter_noise_gain(params, shape_hz: float = 0.0) -> float:
    """Std of the module's Butterworth4 output per unit std of white input: sqrt(sum h^2); with
    shape_hz > 0 the white input first passes the shaping Butterworth2 at shape_hz
    (ChainSensors.acc_shape_hz)."""
    fs = float(params.episode.freq)
    sos = butter_sos(4, params.filters.imu_cutoff, fs)
    if shape_hz > 0.0:
        sos = np.vstack([butter_sos(2, shape_hz, fs), sos])
    from scipy.signal import sosfilt
    x = np.zeros(1 << 14)
    x[0] = 1.0
    h = sosfilt(sos, x)
    return float(math.sqrt(np.sum(h * h)))


def calibrated_acc_sigma(params, target_sigma: float = 0.123, acc_lsb: float = 9.81 / 4096.0,
                         shape_hz: float = 0.0) -> float:
    """Accelerometer noise (white, or the std of the white drive of its shaping filter) that gives
    the filtered Eq 12 estimate std `target_sigma`.

    Eq 12 adds acc_z one to one; the other terms are quiet at hover (the wobble's p v - q u: 0.020
    N/kg RMS after the filter, +1.3 % in quadrature; integer rpm adds < 1e-3 N/kg), so sigma_acc =
    sqrt(target^2/gain^2 - lsb^2/12) (quantisation noise counted with the white noise; the module's
    filter passes it with the gain of white noise)."""
    q = acc_lsb ** 2 / 12.0 * filter_noise_gain(params) ** 2
    return math.sqrt((target_sigma ** 2 - q) / filter_noise_gain(params, shape_hz) ** 2)


def rmat_n2b(phi, theta, psi):
    """Paparazzi's NED-to-body rotation matrix of Z-Y-X Euler angles (float_rmat_of_eulers_321),
    row major, as 9 arrays, in double with sim.chain_vehicle's sin and cos (same bits in C)."""
    sph, cph, sth, cth = sin_poly(phi), cos_poly(phi), sin_poly(theta), cos_poly(theta)
    sps, cps = sin_poly(psi), cos_poly(psi)
    return (cth * cps, cth * sps, -sth,
            sph * sth * cps - cph * sps, sph * sth * sps + cph * cps, sph * cth,
            cph * sth * cps + sph * sps, cph * sth * sps - sph * cps, cph * cth)


class FullChain:
    """n true vehicles with their sensors (numpy reference; see the module docstring).

    truth: the true vehicle's profile (codegen.schema.Params). Attributes after `sense`
    (float64, integer-valued where the glue reads integers): acc_bfp (n, 3), rate_bfp (n, 3),
    rpm_obs (n, 4), ins_z, ins_vz (up), ins_vn (n, 2, NED x y), ins_att (n, 3), ins_rmat (n, 9,
    float32 values); truth: z, vz, f_ext, the plant's omega (mean rotor speed) and `veh`
    (sim.chain_vehicle.ChainVehicle: attitude, rates, body speeds, four rotors).
    """

    def __init__(self, n: int, truth, sensors: ChainSensors | None = None, plant=None,
                 inflow: float | None = None, wobble: Wobble = Wobble(), world: str = "ground", ext=None):
        """sensors, inflow: default the truth's [sensors] and chain.inflow; world: "ground" (Eq 18
        only), "ceiling" or "wall" (sim.chain_world: that obstacle's wrench on top, computed in C on
        the extension ext, (ffi, lib), default sim.cplant's)."""
        check_world(world, truth)
        self.n = n
        self.truth = truth
        self.s = sensors = ChainSensors.from_params(truth) if sensors is None else sensors
        self.inflow = float(truth.chain.inflow if inflow is None else inflow)
        # the true vehicle in Paparazzi's loop (the C port passes its CVerticalPlant)
        self.plant = VerticalPlant(n, truth) if plant is None else plant
        self.veh = ChainVehicle(n, truth, self.plant, wobble, self.inflow)
        self.world = None if world == "ground" else ChainWorld(n, truth, world, ext=ext)
        self.vn_sp = None      # (n, 2) NED speed set-point of the horizontal loop (speed_setpoints)
        self.task = None       # sim.chain_task.ChainTask: the glue of a ceiling or wall task (ChainFlight)
        acc_sigma = sensors.acc_sigma
        if acc_sigma is None:
            acc_sigma = calibrated_acc_sigma(truth, sensors.target_sigma, sensors.acc_lsb, sensors.acc_shape_hz)
        self.acc_sigma = acc_sigma
        # the shaping section (b0, b1, a0, a1) and its state per vehicle, x1 x2 y1 y2 of each axis
        self.acc_shape = (section_coeffs(sensors.acc_shape_hz, float(truth.episode.freq), Q_BUTTER2)
                          if sensors.acc_shape_hz > 0.0 else None)
        self.acc_nf = np.zeros((n, 12))
        self.dt = 1.0 / float(truth.episode.freq)
        self.hist_len = sensors.mocap_delay + 1
        f = np.zeros
        self.tick = np.zeros(n, dtype=np.int64)
        self.acc_bfp, self.rate_bfp, self.rpm_obs = f((n, 3)), f((n, 3)), f((n, 4))
        self.ins_z, self.ins_vz, self.vib_phase = f(n), f(n), f(n)
        self.ins_vn, self.ins_att, self.ins_rmat = f((n, 2)), f((n, 3)), f((n, 9))
        self.z_hist, self.vz_hist = f((n, self.hist_len)), f((n, self.hist_len))
        self.body_hist = f((n, self.hist_len, 6))     # u v w phi theta psi
        self._rows = np.arange(n)
        self._eq18 = Eq18Batch(n, self.plant.ge)
        self.reset(None, truth.episode.start_height)

    # ------------------------------------------------------------------ views of the truth
    @property
    def z(self) -> np.ndarray:
        return self.plant.z

    @property
    def vz(self) -> np.ndarray:
        return self.plant.vz

    @property
    def f_ext(self) -> np.ndarray:
        return self.plant.f_ext

    @property
    def spec(self) -> np.ndarray:
        """true body specific force (n, 3) [m/s^2]"""
        return self.veh.spec

    def speed_setpoints(self) -> np.ndarray:
        """Give the horizontal loop a NED speed set-point per vehicle (north, east; zero: the hover's
        hold, as without one) and return the (n, 2) array the caller writes before each step."""
        if self.vn_sp is None:
            self.vn_sp = np.zeros((self.n, 2))
        return self.vn_sp

    def reset(self, mask: np.ndarray | None = None, z0: float | np.ndarray = 1.0) -> None:
        """Selected vehicles hover level and at rest at z0 with their INS on a fresh fix there."""
        picked = reset_selection(self.n, mask, z0)
        if picked is None:
            return
        mask, z0a = picked
        sel = slice(None) if mask is None else mask
        self.plant.reset(mask, z0a if mask is None else self._full(z0a, mask))
        self.veh.reset(sel)
        if self.world is not None:
            self.world.reset(sel)
        self.tick[sel] = 0
        self.vib_phase[sel] = 0.0
        self.acc_nf[sel] = 0.0
        self.ins_z[sel] = z0a
        self.ins_vz[sel] = 0.0
        self.ins_vn[sel] = 0.0
        self.ins_att[sel] = 0.0
        self.ins_rmat[sel] = np.eye(3).ravel()
        self.z_hist[sel] = z0a[:, None]
        self.vz_hist[sel] = 0.0
        self.body_hist[sel] = 0.0
        self.acc_bfp[sel] = 0.0
        self.rate_bfp[sel] = 0.0
        self.rpm_obs[sel] = np.rint(self.veh.omega4[sel] * RADS2RPM)

    def _full(self, vals: np.ndarray, mask: np.ndarray) -> np.ndarray:
        out = np.zeros(self.n)
        out[mask] = vals
        return out

    # ---------------------------------------------------------------------- sensors
    def sense(self, noise: np.ndarray) -> None:
        """Synthesise this tick's sensor readings from the true state; noise (n, N_NOISE)."""
        s, pl, veh = self.s, self.plant, self.veh
        nz = np.asarray(noise, dtype=np.float64)
        if nz.shape != (self.n, N_NOISE):
            raise ValueError(f"noise has shape {nz.shape}; expected ({self.n}, {N_NOISE})")
        # rotor vibration: a triangle wave at the mean rotor frequency (phase in cycles)
        self.vib_phase += pl.omega * (self.dt / (2.0 * math.pi))
        self.vib_phase -= np.floor(self.vib_phase)
        vib = (np.abs(self.vib_phase - 0.5) * 4.0 - 1.0) * s.vib_amp
        lsb_bfp = s.acc_lsb * ACC_FRAC
        for j in range(3):
            x = nz[:, j]
            if self.acc_shape is not None:   # Paparazzi's section form, as sim.filters and fullchain.c
                b0, b1, a0, a1 = self.acc_shape
                st = self.acc_nf[:, 4 * j:4 * j + 4]
                y = b0 * x + b1 * st[:, 0] + b0 * st[:, 1] - a0 * st[:, 2] - a1 * st[:, 3]
                st[:, 1], st[:, 0], st[:, 3], st[:, 2] = st[:, 0], x, st[:, 2], y
                x = y
            a = (veh.spec[:, j] + s.acc_bias[j]) + x * self.acc_sigma
            if j == 2:
                a = a + vib
            counts = np.clip(np.rint(a / s.acc_lsb), -32768.0, 32767.0)
            self.acc_bfp[:, j] = np.rint(counts * lsb_bfp) + 0.0    # + 0.0: an int32 has no -0
        lsb_bfp = s.gyro_lsb * RATE_FRAC
        for j in range(3):
            r = (veh.rates[:, j] + s.gyro_bias[j]) + nz[:, 3 + j] * s.gyro_sigma
            counts = np.clip(np.rint(r / s.gyro_lsb), -32768.0, 32767.0)
            self.rate_bfp[:, j] = np.rint(counts * lsb_bfp) + 0.0
        # ESC reports: integer rpm of each true rotor speed (15 bits)
        rep = (self.tick % s.rpm_period == 0)[:, None]
        self.rpm_obs[:] = np.where(rep, np.clip(np.rint(veh.omega4 * RADS2RPM), 0.0, 32767.0), self.rpm_obs)
        # motion capture through its latency: the fix carries the state of mocap_delay ticks ago
        k = self.tick % self.hist_len
        self.z_hist[self._rows, k] = pl.z
        self.vz_hist[self._rows, k] = pl.vz
        self.body_hist[self._rows, k, :3] = veh.vel
        self.body_hist[self._rows, k, 3:] = veh.att
        old = (self.tick + 1) % self.hist_len
        fix = self.tick % s.mocap_period == 0
        self.ins_z[:] = np.where(fix, self.z_hist[self._rows, old] + nz[:, 6] * s.pos_sigma, self.ins_z)
        self.ins_vz[:] = np.where(fix, self.vz_hist[self._rows, old] + nz[:, 7] * s.speed_sigma, self.ins_vz)
        if fix.any():
            b = self.body_hist[self._rows[fix], old[fix]]
            u, v, w = b[:, 0], b[:, 1], b[:, 2]
            m = rmat_n2b(b[:, 3], b[:, 4], b[:, 5])
            # NED speed = R^T (u, v, w)
            self.ins_vn[fix, 0] = ((m[0] * u + m[3] * v) + m[6] * w) + nz[fix, 8] * s.speed_sigma
            self.ins_vn[fix, 1] = ((m[1] * u + m[4] * v) + m[7] * w) + nz[fix, 9] * s.speed_sigma
            self.ins_att[fix] = b[:, 3:]
            self.ins_rmat[fix] = np.column_stack(m).astype(np.float32)
        veh.disturb(nz[:, 10:13])
        self.tick += 1

    def glue(self, rows: slice = slice(None)) -> dict[str, np.ndarray]:
        """The aoa_sensors_t fields as airflow_oa.c fills them from this tick's readings (float32),
        of the vehicles ``rows`` (all by default)."""
        f32 = np.float32
        acc = self.acc_bfp[rows].astype(f32) / f32(ACC_FRAC)
        rate = self.rate_bfp[rows].astype(f32) / f32(RATE_FRAC)
        rpm = self.rpm_obs[rows].astype(f32)    # rpm_obs & 0x7FFF (the sensor never sets bit 15)
        vz = self.ins_vz[rows].astype(f32)
        vn = (self.ins_vn[rows, 0].astype(f32), self.ins_vn[rows, 1].astype(f32), -vz)   # stateGetSpeedNed_f
        m = self.ins_rmat[rows].astype(f32)
        u, v, w = ((m[:, 3 * j] * vn[0] + m[:, 3 * j + 1] * vn[1]) + m[:, 3 * j + 2] * vn[2] for j in range(3))
        att = self.ins_att[rows].astype(f32)
        return {"z": self.ins_z[rows].astype(f32), "vz": vz, "u": u, "v": v, "w": w,
                "phi": att[:, 0], "theta": att[:, 1], "psi": att[:, 2],
                "p": rate[:, 0], "q": rate[:, 1], "r": rate[:, 2],
                "acc_x": acc[:, 0], "acc_y": acc[:, 1], "acc_z": acc[:, 2], "rpm": rpm}

    # ----------------------------------------------------------------------- dynamics
    def step(self, mode: np.ndarray, vz_sp: np.ndarray, throttle: np.ndarray,
             z_sp: np.ndarray | None = None) -> None:
        """One tick of the loop on the INS and of the true vehicle (modes as sim.plant);
        z_sp: the height set-point of vehicles in HOVER, applied for the next tick as
        Paparazzi's guidance_v_set_z (None: hold the height HOVER was entered at)."""
        pl = self.plant
        f32 = np.float32
        # INS: NED acceleration = R^T accelerometer (float) + g
        acc = self.acc_bfp.astype(f32) / f32(ACC_FRAC)
        m = self.ins_rmat.astype(f32)
        zdd_meas = ((m[:, 2] * acc[:, 0] + m[:, 5] * acc[:, 1]) + m[:, 8] * acc[:, 2]).astype(np.float64) + G
        cmd = pl.loop.run(np.asarray(mode), -np.asarray(vz_sp, dtype=np.float64), throttle,
                          -self.ins_z, -self.ins_vz, zdd_meas)
        wr = None
        if self.world is not None:
            self.world.update(pl.z, self.veh)
            wr = self.world.wrench
        self.veh.step(cmd, self.rate_bfp / RATE_FRAC, self.ins_vn, self.ins_att[:, 2], pl.f_ext if pl.airflow else None,
                      wr, self.vn_sp)
        if self.world is not None:
            self.world.advance(self.veh)
        if pl.airflow:
            self._eq18.evaluate(pl.z, pl.f_ext)
        if z_sp is not None:
            hov = pl.loop.mode == HOVER
            pl.loop.z_sp[hov] = -np.broadcast_to(np.asarray(z_sp, dtype=np.float64), (self.n,))[hov]
