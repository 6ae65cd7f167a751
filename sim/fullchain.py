"""The full chain: the true vehicle, Paparazzi's loop on the INS, and the sensors the glue reads.

Paper mode (sim.plant + sim.noise) hands the module Eq 18 at the true height plus noise. The
full chain instead flies the *true* vehicle (its own profile, e.g. params/bebop1_truth.toml:
k/m, drag and Eq 18 a few percent off the profile the module was generated from) and
synthesises the signals Paparazzi hands to the glue (airflow_oa.c), so the module's own
estimator (Eq 12 on 13 filtered signals, Eq 10 rotor-gain initialisation) produces the state.

Per 1/512 s tick, in the order of Paparazzi's main loop (`sense`, then the module, then `step`):

  sense(noise)  IMU: accelerometer = true specific force + bias + white noise + a rotor-vibration
                component (triangle wave at the rotor frequency), quantised to the IMU's counts,
                then to Paparazzi's BFP (int32, 10 fractional bits); gyros likewise (12 bits).
                ESC: observed rotor speed as integer rpm (actuators_bebop rpm_obs), every
                rpm_period ticks. Motion capture: a fix every mocap_period ticks carrying the
                height and vertical speed of mocap_delay ticks ago plus white noise; the INS
                passes the last fix through (held between fixes).
  (the module)  reads `glue()`: the aoa_sensors_t fields exactly as airflow_oa.c converts them
                (ACCEL_FLOAT_OF_BFP, RATE_FLOAT_OF_BFP, rpm_obs & 0x7FFF, ENU height and speed,
                body speed w = -vz in level flight), as float32.
  step(...)     Paparazzi's vertical loop (sim.vertical_loop) on the INS height, speed and
                accelerometer-derived acceleration -> throttle map -> 15 Hz actuator ->
                Eq 5 (z row) with the truth's Eq 18 force -> ground contact (sim.plant).

The vehicle stays level (no attitude motion: phi = theta = 0, u = v = 0; the gyros read bias
and noise only) and its four rotors turn at one speed. `noise` is (n, N_NOISE) standard normals
per tick, drawn by the caller (one seeded stream per vehicle in the batch), always all of
them, used or not, so the streams never depend on the flight.

`FullChain` is the numpy reference; sim.cfullchain.CFullChain is the C port (bit-identical).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.filters import butter_sos
from sim.groundeffect import Eq18Batch, GroundEffect, f_ext_eq18
from sim.plant import G, VerticalPlant, reset_selection
from sim.vertical_loop import HOVER

RADS2RPM = 60.0 / (2.0 * math.pi)
ACC_FRAC, RATE_FRAC = 1024.0, 4096.0      # Paparazzi INT32_ACCEL_FRAC 10, INT32_RATE_FRAC 12
#: normals per vehicle and tick: acc x, y, z, gyro p, q, r, mocap z, mocap vz
N_NOISE = 8
#: the true rotors' thrust per omega^2 grows by this factor per m/s of descent (w, body z down):
#: blade-element momentum theory for the Bebop 1's 3-blade 0.064 m propellers at hover
#: (docs/fullchain.md: dC_T/C_T = 1.7 % at 0.3 m/s). Eq 12 takes k/m constant.
INFLOW = 0.0567
#: mean of the module's estimate at a hover about its model (the paper's mu_noise, section V.A.1)
NOISE_MEAN = 0.055


@dataclass(frozen=True)
class ChainSensors:
    """Sensor model of the full chain (docs/fullchain.md derives and justifies each value).

    acc_sigma None: calibrated so the filtered Eq 12 estimate has the paper's flight noise
    (`calibrated_acc_sigma`)."""
    acc_sigma: float | None = None            # m/s^2, white, per axis
    acc_bias: tuple[float, float, float] = (0.04, -0.03, 0.02)   # m/s^2
    acc_lsb: float = 9.81 / 4096.0           # m/s^2 per count (MPU-6050 at +-8 g)
    vib_amp: float = 0.02                     # m/s^2, rotor vibration on acc z left by the IMU anti-alias filter
    gyro_sigma: float = 0.02                  # rad/s, white
    gyro_bias: tuple[float, float, float] = (0.003, -0.002, 0.001)  # rad/s
    gyro_lsb: float = math.radians(1.0 / 16.4)   # rad/s per count (+-2000 deg/s)
    rpm_period: int = 1                       # ticks between ESC rpm reports
    mocap_period: int = 8                     # ticks between motion-capture fixes (64 Hz)
    mocap_delay: int = 12                     # ticks of latency (23 ms)
    pos_sigma: float = 0.0005                 # m
    speed_sigma: float = 0.01                 # m/s
    target_sigma: float = 0.123               # N/kg, filtered estimate noise to calibrate to


def init_height(truth, mean: float = NOISE_MEAN) -> float:
    """Take-off hover height at which the Eq 10 initialisation gives the estimate the mean `mean`.

    Eq 10 assumes F_ext = 0, so afterwards the estimate reads F_true(z) - F_true(z_init):
    a flight starts where the truth's ground effect is -mean (docs/fullchain.md)."""
    from scipy.optimize import brentq
    ge = GroundEffect.from_params(truth)
    return float(brentq(lambda z: float(f_ext_eq18(z, ge)) + mean - ge.e, 0.08, 5.0, xtol=1e-9))


def filter_noise_gain(params) -> float:
    """Std of the module's Butterworth4 output per unit std of white input: sqrt(sum h^2)."""
    sos = butter_sos(4, params.filters.imu_cutoff, float(params.episode.freq))
    from scipy.signal import sosfilt
    x = np.zeros(1 << 14)
    x[0] = 1.0
    h = sosfilt(sos, x)
    return float(math.sqrt(np.sum(h * h)))


def calibrated_acc_sigma(params, target_sigma: float = 0.123, acc_lsb: float = 9.81 / 4096.0) -> float:
    """White accelerometer noise that gives the filtered Eq 12 estimate std `target_sigma`.

    Eq 12 adds acc_z one to one; the other terms are quiet in level flight (p v - q u with
    u = v = 0; integer rpm adds < 1e-3 N/kg), so sigma_acc = sqrt(target^2/gain^2 - lsb^2/12)
    (quantisation noise counted with the white noise)."""
    g = filter_noise_gain(params)
    return math.sqrt((target_sigma / g) ** 2 - acc_lsb ** 2 / 12.0)


class FullChain:
    """n true vehicles with their sensors (numpy reference; see the module docstring).

    truth: the true vehicle's profile (codegen.schema.Params). Attributes after `sense`
    (float64, shape (n,) unless noted, integer-valued where the glue reads integers):
    acc_bfp (n, 3), rate_bfp (n, 3), rpm_obs, ins_z, ins_vz; truth: z, vz, f_ext, omega.
    """

    def __init__(self, n: int, truth, sensors: ChainSensors = ChainSensors(), plant=None,
                 inflow: float = INFLOW):
        self.n = n
        self.truth = truth
        self.s = sensors
        self.inflow = float(inflow)
        # the true vehicle in Paparazzi's loop (the C port passes its CVerticalPlant)
        self.plant = VerticalPlant(n, truth) if plant is None else plant
        acc_sigma = sensors.acc_sigma
        if acc_sigma is None:
            acc_sigma = calibrated_acc_sigma(truth, sensors.target_sigma, sensors.acc_lsb)
        self.acc_sigma = acc_sigma
        self.dt = 1.0 / float(truth.episode.freq)
        self.hist_len = sensors.mocap_delay + 1
        f = np.zeros
        self.tick = np.zeros(n, dtype=np.int64)
        self.acc_bfp, self.rate_bfp = f((n, 3)), f((n, 3))
        self.rpm_obs, self.ins_z, self.ins_vz, self.vib_phase = f(n), f(n), f(n), f(n)
        self.z_hist, self.vz_hist = f((n, self.hist_len)), f((n, self.hist_len))
        self.spec_z = f(n)           # true specific force, body z [m/s^2]
        self._rows = np.arange(n)
        self._eq18 = Eq18Batch(n, self.plant.ge)
        self._omega_cmd = f(n)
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

    def reset(self, mask: np.ndarray | None = None, z0: float | np.ndarray = 1.0) -> None:
        """Selected vehicles hover at rest at z0 with their INS on a fresh fix there."""
        picked = reset_selection(self.n, mask, z0)
        if picked is None:
            return
        mask, z0a = picked
        sel = slice(None) if mask is None else mask
        self.plant.reset(mask, z0a if mask is None else self._full(z0a, mask))
        pl = self.plant
        # true specific force at hover: -k4 omega^2 + F_ext (= -g)
        om = pl.omega[sel]
        self.spec_z[sel] = om * om * -pl.dyn.k4 + pl.f_ext[sel]
        self.tick[sel] = 0
        self.vib_phase[sel] = 0.0
        self.ins_z[sel] = z0a
        self.ins_vz[sel] = 0.0
        self.z_hist[sel] = z0a[:, None]
        self.vz_hist[sel] = 0.0
        self.acc_bfp[sel] = 0.0
        self.rate_bfp[sel] = 0.0
        self.rpm_obs[sel] = np.rint(om * RADS2RPM)

    def _full(self, vals: np.ndarray, mask: np.ndarray) -> np.ndarray:
        out = np.zeros(self.n)
        out[mask] = vals
        return out

    # ---------------------------------------------------------------------- sensors
    def sense(self, noise: np.ndarray) -> None:
        """Synthesise this tick's sensor readings from the true state; noise (n, N_NOISE)."""
        s, pl = self.s, self.plant
        nz = np.asarray(noise, dtype=np.float64)
        if nz.shape != (self.n, N_NOISE):
            raise ValueError(f"noise has shape {nz.shape}; expected ({self.n}, {N_NOISE})")
        om = pl.omega
        # rotor vibration: a triangle wave at the rotor frequency (phase in cycles)
        self.vib_phase += om * (self.dt / (2.0 * math.pi))
        self.vib_phase -= np.floor(self.vib_phase)
        vib = (np.abs(self.vib_phase - 0.5) * 4.0 - 1.0) * s.vib_amp
        lsb_bfp = s.acc_lsb * ACC_FRAC
        for j in range(3):
            a = (self.spec_z if j == 2 else 0.0) + s.acc_bias[j] + nz[:, j] * self.acc_sigma
            if j == 2:
                a = a + vib
            counts = np.clip(np.rint(a / s.acc_lsb), -32768.0, 32767.0)
            self.acc_bfp[:, j] = np.rint(counts * lsb_bfp)
        lsb_bfp = s.gyro_lsb * RATE_FRAC
        for j in range(3):
            r = s.gyro_bias[j] + nz[:, 3 + j] * s.gyro_sigma
            counts = np.clip(np.rint(r / s.gyro_lsb), -32768.0, 32767.0)
            self.rate_bfp[:, j] = np.rint(counts * lsb_bfp)
        # ESC report: integer rpm of the true rotor speed (15 bits)
        rep = self.tick % s.rpm_period == 0
        self.rpm_obs[:] = np.where(rep, np.clip(np.rint(om * RADS2RPM), 0.0, 32767.0), self.rpm_obs)
        # motion capture through its latency: the fix carries the state of mocap_delay ticks ago
        k = self.tick % self.hist_len
        self.z_hist[self._rows, k] = pl.z
        self.vz_hist[self._rows, k] = pl.vz
        old = (self.tick + 1) % self.hist_len
        fix = self.tick % s.mocap_period == 0
        self.ins_z[:] = np.where(fix, self.z_hist[self._rows, old] + nz[:, 6] * s.pos_sigma, self.ins_z)
        self.ins_vz[:] = np.where(fix, self.vz_hist[self._rows, old] + nz[:, 7] * s.speed_sigma, self.ins_vz)
        self.tick += 1

    def glue(self) -> dict[str, np.ndarray]:
        """The aoa_sensors_t fields as airflow_oa.c fills them from this tick's readings (float32)."""
        f32 = np.float32
        acc = self.acc_bfp.astype(f32) / f32(ACC_FRAC)
        rate = self.rate_bfp.astype(f32) / f32(RATE_FRAC)
        rpm = self.rpm_obs.astype(f32)          # rpm_obs & 0x7FFF (the sensor never sets bit 15)
        zero = np.zeros(self.n, f32)
        return {"z": self.ins_z.astype(f32), "vz": self.ins_vz.astype(f32), "u": zero, "v": zero,
                "w": (-self.ins_vz).astype(f32), "phi": zero, "theta": zero, "psi": zero,
                "p": rate[:, 0], "q": rate[:, 1], "r": rate[:, 2],
                "acc_x": acc[:, 0], "acc_y": acc[:, 1], "acc_z": acc[:, 2],
                "rpm": np.repeat(rpm[:, None], 4, axis=1)}

    # ----------------------------------------------------------------------- dynamics
    def step(self, mode: np.ndarray, vz_sp: np.ndarray, throttle: np.ndarray,
             z_sp: np.ndarray | None = None) -> None:
        """One tick of the loop on the INS and of the true vehicle (modes as sim.plant);
        z_sp: the height set-point of vehicles in HOVER, applied for the next tick as
        Paparazzi's guidance_v_set_z (None: hold the height HOVER was entered at)."""
        pl = self.plant
        dyn, loop = pl.dyn, pl.loop
        zdd_meas = self.acc_bfp[:, 2].astype(np.float32) / np.float32(ACC_FRAC)
        zdd_meas = zdd_meas.astype(np.float64) + G       # INS: NED acceleration, level flight
        cmd = loop.run(np.asarray(mode), -np.asarray(vz_sp, dtype=np.float64), throttle,
                       -self.ins_z, -self.ins_vz, zdd_meas)
        pl.map.omega(cmd, self._omega_cmd)
        # the truth's rotors: thrust per omega^2 times 1 + inflow w (docs/fullchain.md)
        dyn.step(self._omega_cmd, pl.f_ext if pl.airflow else None, self.inflow)
        if dyn.z_ned.max() >= 0.0:
            pl.ground_contact()
        np.negative(dyn.z_ned, out=pl.z)
        np.negative(dyn.w, out=pl.vz)
        self.spec_z[:] = dyn.acc_z
        if pl.airflow:
            self._eq18.evaluate(pl.z, pl.f_ext)
        if z_sp is not None:
            hov = loop.mode == HOVER
            loop.z_sp[hov] = -np.broadcast_to(np.asarray(z_sp, dtype=np.float64), (self.n,))[hov]

