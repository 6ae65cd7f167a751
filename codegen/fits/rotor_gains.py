"""Rotor thrust gains k_i/m from a hover (paper section III.B, Eq 10 and 11).

In hover the external force and the drag are zero, so Eq 12 gives

    Eq 10 (equal gains):  k/m   = (-wd_hat - p v + q u) / sum_i omega_i^2
    Eq 11 (equal thrust): k_i/m = (-wd_hat - p v + q u) / (4 omega_i^2)

with wd_hat the accelerometer's body-z specific force (column acc_z, about
-9.81 m/s^2 in hover) and omega_i = rpm_i * 2 pi / 60 in rad/s. Each term
is low-passed with the same 4th-order 3 Hz Butterworth (section III.C), run
zero-phase offline, and the per-sample gains are averaged over the hover.
Because the filter is linear and the same on every term, the filtered terms
still satisfy the equation sample by sample.

The profile holds one gain, vehicle.k_over_m: the Eq 10 value is written;
the Eq 11 per-rotor values are printed. The standard error is the spread of
the per-sample values over sqrt(n_eff), n_eff = n * 2 fc / fs (samples of a
signal band-limited to fc are correlated over about 1/(2 fc)).
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from codegen.fits import FitError, FitResult, lowpass, omegas, require_rows, trim

REQUIRED = ("acc_z", "p", "q", "u", "v", "rpm_1", "rpm_2", "rpm_3", "rpm_4")


def hover_numerator(log: Mapping[str, np.ndarray]) -> np.ndarray:
    """-wd_hat - p v + q u [m/s^2], the thrust per unit mass in hover (Eq 10/11)."""
    return -log["acc_z"] - log["p"] * log["v"] + log["q"] * log["u"]


def fit_rotor_gains(log: Mapping[str, np.ndarray], fs: float = 512.0, fc: float = 3.0,
                    trim_s: float = 0.25, path: str = "hover log") -> FitResult:
    """Eq 10 and Eq 11 over a hover log; returns vehicle.k_over_m (Eq 10)."""
    om2 = omegas(log) ** 2
    num = lowpass(hover_numerator(log), fs, fc)
    om2 = np.vstack([lowpass(o, fs, fc) for o in om2])
    sl = trim(len(num), fs, trim_s)
    num, om2 = num[sl], om2[:, sl]
    require_rows(path, len(num), int(0.5 * fs), "rotor-gain (0.5 s of hover after trimming)")
    total = om2.sum(axis=0)
    if np.any(om2 <= 1.0):
        raise FitError(f"{path}: a rotor speed is zero during the hover, Eq 10/11 are singular "
                       "(are the rpm columns filled? is the vehicle flying?); nothing written")
    k_t = num / total
    k = float(np.mean(k_t))
    n_eff = max(len(k_t) * 2.0 * fc / fs, 1.0) if fc > 0 else len(k_t)
    se = float(np.std(k_t, ddof=1) / np.sqrt(n_eff))
    k_i = np.mean(num[None, :] / (4.0 * om2), axis=1)
    rms = float(np.sqrt(np.mean((num - k * total) ** 2)))
    if not np.isfinite(k) or k <= 0:
        raise FitError(f"{path}: Eq 10 gives k/m = {k:.4g} (must be positive): acc_z must be the body-z "
                       "specific force, about -9.81 m/s^2 in hover; nothing written")
    extra = {f"Eq 11 k_{i + 1}/m": float(v) for i, v in enumerate(k_i)}
    extra["mean thrust/m [m/s^2]"] = float(np.mean(num))
    hover_rpm = float(np.sqrt(np.mean(total) / 4.0) * 60.0 / (2.0 * np.pi))
    extra["mean rotor speed [rpm]"] = hover_rpm
    return FitResult("rotor gains (Eq 10 equal gains; Eq 11 equal thrust)",
                     {("vehicle", "k_over_m"): k}, {("vehicle", "k_over_m"): se},
                     len(k_t), rms, "m/s^2", extra)
