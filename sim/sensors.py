"""Simulated on-board sensors for the full-chain measurement flights.

From the 6-DoF state (sim.quadrotor.Quadrotor) each tick:
- accelerometer: the specific force acc (non-gravitational force per unit
  mass, body frame; about (0, 0, -9.81) at hover) plus white noise;
- gyroscope: body rates p, q, r plus white noise;
- rotor speed feedback: rpm_1..4 plus white noise, rounded to whole rpm (the
  Bebop reports integers);
- positioning system (motion capture in the paper): height z (up), vertical
  speed vz (up), body speeds u, v, w, each plus white noise;
- attitude phi, theta, psi plus white noise.

Noise levels (std, `SensorNoise` defaults) and why: the paper's estimate of
F_ext,z/m after the 3 Hz filter has ~0.123 N/kg std in flight, dominated by
propeller vibration on the accelerometer. A 4th-order Butterworth at 3 Hz
passes white noise at 512 Hz with a std factor of about sqrt(2 * 1.03 * 3 / 512)
~ 0.11, so accelerometer noise of 1.1 m/s^2 per axis gives ~0.12 N/kg on the
filtered Eq 12 estimate (the rpm noise, 10 rpm, adds ~0.001 N/kg). Gyro noise
0.05 rad/s (vibration level of a small MEMS gyro on a running quadrotor),
positioning 1 mm and 0.02 m/s (motion capture, speeds by differencing),
attitude 0.005 rad. `scale` multiplies all of them (0 gives noise-free sensors).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.quadrotor import Quadrotor

RADS2RPM = 60.0 / (2.0 * np.pi)


@dataclass(frozen=True)
class SensorNoise:
    acc: float = 1.1        # m/s^2
    gyro: float = 0.05      # rad/s
    rpm: float = 10.0       # rpm
    pos: float = 0.001      # m
    speed: float = 0.02     # m/s
    att: float = 0.005      # rad
    scale: float = 1.0


class Sensors:
    """Noisy readings of n vehicles from a seeded numpy Generator."""

    def __init__(self, n: int, noise: SensorNoise = SensorNoise(), seed: int | None = 0,
                 rng: np.random.Generator | None = None):
        self.n = n
        self.noise = noise
        self.rng = np.random.default_rng(seed) if rng is None else rng

    def _nz(self, sigma: float, shape) -> np.ndarray | float:
        s = sigma * self.noise.scale
        return self.rng.normal(0.0, s, shape) if s > 0 else 0.0

    def read(self, quad: Quadrotor) -> dict[str, np.ndarray]:
        """One tick of readings, keyed by log column names (codegen.columns)."""
        n, nz = self.n, self.noise
        acc = quad.acc + self._nz(nz.acc, (n, 3))
        out = {"acc_x": acc[:, 0], "acc_y": acc[:, 1], "acc_z": acc[:, 2]}
        for name, val in (("p", quad.p), ("q", quad.q), ("r", quad.r)):
            out[name] = val + self._nz(nz.gyro, n)
        rpm = np.rint(quad.omega * RADS2RPM + self._nz(nz.rpm, (n, 4)))
        for i in range(4):
            out[f"rpm_{i + 1}"] = rpm[:, i]
        for name, val in (("u", quad.u), ("v", quad.v), ("w", quad.w)):
            out[name] = val + self._nz(nz.speed, n)
        out["z"] = -quad.z + self._nz(nz.pos, n)
        sph, cph = np.sin(quad.phi), np.cos(quad.phi)
        sth, cth = np.sin(quad.theta), np.cos(quad.theta)
        sps, cps = np.sin(quad.psi), np.cos(quad.psi)
        out["vz"] = -quad.ned_velocity(sph, cph, sth, cth, sps, cps)[2] + self._nz(nz.speed, n)
        for name, val in (("phi", quad.phi), ("theta", quad.theta), ("psi", quad.psi)):
            out[name] = val + self._nz(nz.att, n)
        return out
