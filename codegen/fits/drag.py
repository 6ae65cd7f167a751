"""Drag coefficients: kD_z from an up-and-down flight (section III.B, Eq 9/12), kD_x / kD_y
from a forward-backward / sideways flight (Eq 13 / 14, the same way; `fit_drag_horizontal`).

With no external force, Eq 12 solved for the drag gives per sample

    F_drag,z/m = wd_hat + p v - q u + sum_i (k_i/m) omega_i^2

and the model is F_drag,z/m = -kD_z w^2 for w > 0 (descending, body z
down), +kD_z w^2 otherwise, i.e. F_drag,z/m = -kD_z w|w|. kD_z follows by
linear least squares (optionally with a constant offset, which absorbs a
small k/m or accelerometer bias). Every term, including w|w|, is low-passed
with the same 4th-order 3 Hz Butterworth before the regression (zero-phase),
so the regression holds exactly for the filtered terms (the filter is linear).

k/m comes from the profile (vehicle.k_over_m) or --k-over-m. Standard
errors are the least-squares ones scaled by sqrt(n / n_eff),
n_eff = n * 2 fc / fs, for the correlation of filtered samples.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from codegen.fits import FitError, FitResult, lowpass, omegas, require_rows, trim

REQUIRED = ("acc_z", "p", "q", "u", "v", "w", "rpm_1", "rpm_2", "rpm_3", "rpm_4")


def drag_per_mass(log: Mapping[str, np.ndarray], k_over_m: float) -> np.ndarray:
    """F_drag,z/m [N/kg] per sample from Eq 12 with F_ext = 0 (equal k_i)."""
    return (log["acc_z"] + log["p"] * log["v"] - log["q"] * log["u"]
            + k_over_m * (omegas(log) ** 2).sum(axis=0))


def linear_fit(x: np.ndarray, y: np.ndarray, offset: bool, what: str,
               n_eff_ratio: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """y = a x (+ c) by least squares; returns (coefficients, standard errors, residuals).

    Raises FitError when the normal equations are singular (x carries no information).
    """
    X = np.column_stack([x, np.ones_like(x)]) if offset else x[:, None]
    scale = np.sqrt(np.mean(X ** 2, axis=0))
    if np.any(scale == 0) or not np.all(np.isfinite(scale)):
        raise FitError(f"{what}: singular normal equations, the regressor is zero throughout; nothing written")
    Xs = X / scale
    A = Xs.T @ Xs
    cond = np.linalg.cond(A)
    if not np.isfinite(cond) or cond > 1e10:
        raise FitError(f"{what}: singular normal equations (condition number {cond:.3g}): the log has no "
                       "excitation to fit; nothing written")
    coef_s = np.linalg.solve(A, Xs.T @ y)
    res = y - Xs @ coef_s
    dof = max(len(y) - X.shape[1], 1)
    cov = np.linalg.inv(A) * (res @ res / dof)
    coef = coef_s / scale
    se = np.sqrt(np.diag(cov)) / scale * np.sqrt(n_eff_ratio)
    return coef, se, res


def fit_drag(log: Mapping[str, np.ndarray], k_over_m: float, fs: float = 512.0, fc: float = 3.0,
             trim_s: float = 0.25, offset: bool = False, path: str = "up-down log") -> FitResult:
    """kD_z by linear least squares on an up-and-down log (Eq 12, F_ext = 0)."""
    y = lowpass(drag_per_mass(log, k_over_m), fs, fc)
    w = np.asarray(log["w"], dtype=float)
    x = lowpass(-w * np.abs(w), fs, fc)
    sl = trim(len(y), fs, trim_s)
    y, x, wt = y[sl], x[sl], w[sl]
    require_rows(path, len(y), int(1.0 * fs), "drag (1 s of flight after trimming)")
    if np.max(np.abs(wt)) < 0.05:
        raise FitError(f"{path}: singular normal equations: |w| never exceeds 0.05 m/s, the log has no "
                       "vertical motion to fit the drag; nothing written")
    ratio = fs / (2.0 * fc) if fc > 0 else 1.0
    coef, se, res = linear_fit(x, y, offset, f"{path}: drag fit", max(ratio, 1.0))
    kd = float(coef[0])
    if kd < 0:
        raise FitError(f"{path}: the drag fit gives kD_z = {kd:.4g} < 0 (drag pushing along the motion): "
                       "check the sign of w (body z, down positive) and k/m; nothing written")
    extra = {"k/m used": k_over_m, "max |w| [m/s]": float(np.max(np.abs(wt)))}
    if offset:
        extra["offset [N/kg]"] = float(coef[1])
    return FitResult("vertical drag (Eq 12, F_ext = 0, linear least squares)",
                     {("vehicle", "kd_z"): kd}, {("vehicle", "kd_z"): float(se[0])},
                     len(y), float(np.sqrt(np.mean(res ** 2))), "N/kg", extra)


#: the columns of a horizontal drag fit, per axis (Eq 13: acc_x, q w - r v; Eq 14: acc_y, r u - p w)
REQUIRED_XY = {"x": ("acc_x", "q", "r", "u", "v", "w"), "y": ("acc_y", "p", "r", "u", "v", "w")}


def fit_drag_horizontal(log: Mapping[str, np.ndarray], axis: str, fs: float = 512.0, fc: float = 3.0,
                        trim_s: float = 0.25, offset: bool = False, path: str = "horizontal log") -> FitResult:
    """kD_x (axis "x", Eq 13) or kD_y ("y", Eq 14) with F_ext = 0: F_drag/m = acc_x + q w - r v
    (acc_y + r u - p w) fitted to -kD u|u| (-kD v|v|) by linear least squares, every term through
    the module's filter first, as `fit_drag`. No rotor term: the thrust has no x or y part."""
    if axis not in REQUIRED_XY:
        raise FitError(f"axis={axis!r}: use x (Eq 13, kD_x) or y (Eq 14, kD_y)")
    g = {c: np.asarray(log[c], dtype=float) for c in REQUIRED_XY[axis]}
    if axis == "x":
        drag, speed = g["acc_x"] + g["q"] * g["w"] - g["r"] * g["v"], g["u"]
    else:
        drag, speed = g["acc_y"] + g["r"] * g["u"] - g["p"] * g["w"], g["v"]
    name = "u" if axis == "x" else "v"
    y = lowpass(drag, fs, fc)
    x = lowpass(-speed * np.abs(speed), fs, fc)
    sl = trim(len(y), fs, trim_s)
    y, x, st = y[sl], x[sl], speed[sl]
    require_rows(path, len(y), int(1.0 * fs), f"drag {axis} (1 s of flight after trimming)")
    if np.max(np.abs(st)) < 0.05:
        raise FitError(f"{path}: singular normal equations: |{name}| never exceeds 0.05 m/s, the log has no "
                       f"motion along body {axis} to fit the drag; nothing written")
    ratio = fs / (2.0 * fc) if fc > 0 else 1.0
    coef, se, res = linear_fit(x, y, offset, f"{path}: drag {axis} fit", max(ratio, 1.0))
    kd = float(coef[0])
    if kd < 0:
        raise FitError(f"{path}: the drag fit gives kD_{axis} = {kd:.4g} < 0 (drag pushing along the motion): "
                       f"check the sign of {name} and acc_{axis}; nothing written")
    key = ("vehicle", f"kd_{axis}")
    extra = {f"max |{name}| [m/s]": float(np.max(np.abs(st)))}
    if offset:
        extra["offset [N/kg]"] = float(coef[1])
    return FitResult(f"drag along body {axis} (Eq {13 if axis == 'x' else 14}, F_ext = 0, linear least squares)",
                     {key: kd}, {key: float(se[0])}, len(y), float(np.sqrt(np.mean(res ** 2))), "N/kg", extra)
