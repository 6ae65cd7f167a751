"""Rotor torque gain l_i/Izz from a yaw manoeuvre (section III.B, Eq 17).

With no external yaw torque and equal l_i (rotor torque T_i = l_i omega_i^2),
Eq 17 gives (rotors 1 NW, 2 NE, 3 SE, 4 SW):

    rd = -(l/Izz) (w1^2 - w2^2 + w3^2 - w4^2)

rd is the central difference of the low-passed yaw rate r; the rotor term
is low-passed with the same 4th-order 3 Hz Butterworth (zero-phase).
l/Izz = -slope of a least-squares line of rd on the rotor term, fitted with
a constant offset (an imbalance of the rotors' torques at hover).
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from codegen.fits import FitError, FitResult, derivative, lowpass, omegas, require_rows, trim
from codegen.fits.drag import linear_fit

REQUIRED = ("r", "rpm_1", "rpm_2", "rpm_3", "rpm_4")
YAW_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])  # Eq 17


def fit_yaw_gains(log: Mapping[str, np.ndarray], fs: float = 512.0, fc: float = 3.0,
                  trim_s: float = 0.25, path: str = "yaw log") -> FitResult:
    """vehicle.l_over_izz from a yaw log (Eq 17, tau_ext,z = 0)."""
    x = lowpass((YAW_SIGNS[:, None] * omegas(log) ** 2).sum(axis=0), fs, fc)
    y = derivative(lowpass(log["r"], fs, fc), fs)
    sl = trim(len(x), fs, trim_s)
    x, y = x[sl], y[sl]
    require_rows(path, len(x), int(0.5 * fs), "yaw-gain (0.5 s after trimming)")
    ratio = max(fs / (2.0 * fc), 1.0) if fc > 0 else 1.0
    coef, se, res = linear_fit(x - x.mean(), y, True, f"{path}: yaw-gain fit", ratio)
    gain, se_gain = -float(coef[0]), float(se[0])
    if gain <= 0 or se_gain > gain:
        raise FitError(f"{path}: Eq 17: the rotor torques do not explain the yaw acceleration "
                       f"(l/Izz = {gain:.4g} +- {se_gain:.2g}); check the rotor order (1 NW, 2 NE, 3 SE, 4 SW) "
                       "and that the log holds a yaw manoeuvre; nothing written")
    return FitResult("rotor torque gain (Eq 17, tau_ext,z = 0)",
                     {("vehicle", "l_over_izz"): gain}, {("vehicle", "l_over_izz"): se_gain},
                     len(x), float(np.sqrt(np.mean(res ** 2))), "rad/s^2",
                     {"offset [rad/s^2]": float(coef[1])})
