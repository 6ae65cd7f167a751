"""Roll and pitch inertia per unit mass from free-flight manoeuvres (section III.B, Eq 15/16).

With no external torque, Eq 15 and 16 read (rotors 1 NW, 2 NE, 3 SE, 4 SW;
equal k_i/m = k/m; arms d_i,x = arm_x, d_i,y = arm_y):

    Eq 15 (roll):  pd = (1/Ixx) (k/m) arm_x (w1^2 - w2^2 - w3^2 + w4^2)
    Eq 16 (pitch): qd = (1/Iyy) (k/m) arm_y (w1^2 + w2^2 - w3^2 - w4^2)

Ixx, Iyy here are per unit mass [m^2]. The angular accelerations pd, qd are
central differences of the low-passed rates; the rotor term is low-passed
with the same 4th-order 3 Hz Butterworth (zero-phase), so both sides carry
the same filter. 1/I is the slope of a least-squares line of pd on the rotor
term, with a constant offset (a small rotor or centre-of-gravity imbalance
gives a constant torque); I = 1/slope. Standard errors are the
least-squares ones scaled for the correlation of filtered samples.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from codegen.fits import FitError, FitResult, derivative, lowpass, omegas, require_rows, trim
from codegen.fits.drag import linear_fit

REQUIRED_ROLL = ("p", "rpm_1", "rpm_2", "rpm_3", "rpm_4")
REQUIRED_PITCH = ("q", "rpm_1", "rpm_2", "rpm_3", "rpm_4")
ROLL_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])   # Eq 15
PITCH_SIGNS = np.array([1.0, 1.0, -1.0, -1.0])  # Eq 16


def _axis_fit(log: Mapping[str, np.ndarray], rate: str, signs: np.ndarray, k_over_m: float, arm: float,
              fs: float, fc: float, trim_s: float, path: str, what: str) -> tuple[float, float, float, int]:
    torque = k_over_m * arm * (signs[:, None] * omegas(log) ** 2).sum(axis=0)
    x = lowpass(torque, fs, fc)
    y = derivative(lowpass(log[rate], fs, fc), fs)
    sl = trim(len(x), fs, trim_s)
    x, y = x[sl], y[sl]
    require_rows(path, len(x), int(0.5 * fs), f"{what} (0.5 s after trimming)")
    ratio = max(fs / (2.0 * fc), 1.0) if fc > 0 else 1.0
    coef, se, res = linear_fit(x - x.mean(), y, True, f"{path}: {what} fit", ratio)
    slope, se_slope = float(coef[0]), float(se[0])
    if slope <= 0 or se_slope > slope:
        raise FitError(f"{path}: {what}: the rotor torque does not explain the angular acceleration "
                       f"(slope {slope:.4g} +- {se_slope:.2g}); check the rotor order (1 NW, 2 NE, 3 SE, 4 SW), "
                       "the rate column and that the log holds the manoeuvre; nothing written")
    inertia = 1.0 / slope
    return inertia, se_slope / slope ** 2, float(np.sqrt(np.mean(res ** 2))), len(x)


def fit_inertia(pitch: Mapping[str, np.ndarray], roll: Mapping[str, np.ndarray], k_over_m: float,
                arm_x: float, arm_y: float, fs: float = 512.0, fc: float = 3.0, trim_s: float = 0.25,
                pitch_path: str = "pitch log", roll_path: str = "roll log") -> FitResult:
    """Iyy/m from the pitch log (Eq 16) and Ixx/m from the roll log (Eq 15)."""
    if arm_x <= 0 or arm_y <= 0:
        raise FitError(f"arm lengths must be positive (arm_x = {arm_x}, arm_y = {arm_y}); set them in the profile")
    iyy, se_y, rms_y, n_y = _axis_fit(pitch, "q", PITCH_SIGNS, k_over_m, arm_y, fs, fc, trim_s,
                                      pitch_path, "pitch inertia (Eq 16)")
    ixx, se_x, rms_x, n_x = _axis_fit(roll, "p", ROLL_SIGNS, k_over_m, arm_x, fs, fc, trim_s,
                                      roll_path, "roll inertia (Eq 15)")
    return FitResult("roll/pitch inertia per unit mass (Eq 15/16, tau_ext = 0)",
                     {("vehicle", "ixx_over_m"): ixx, ("vehicle", "iyy_over_m"): iyy},
                     {("vehicle", "ixx_over_m"): se_x, ("vehicle", "iyy_over_m"): se_y},
                     n_x + n_y, float(np.hypot(rms_x, rms_y) / np.sqrt(2)), "rad/s^2",
                     {"k/m used": k_over_m, "arm_x used [m]": arm_x, "arm_y used [m]": arm_y,
                      "RMS roll [rad/s^2]": rms_x, "RMS pitch [rad/s^2]": rms_y})
