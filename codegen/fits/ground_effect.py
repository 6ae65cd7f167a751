"""Eq 18 ground-effect model and its fit to a descent log (paper section III.D, Fig 4).

Eq 18 (Sanchez-Cuevas et al. 2017: four rotor images, the fountain effect
under the body, plus a bias e of the force estimate), as the estimated
external force per unit mass, body z down (negative = pushed up):

    ratio(z) = 1 / (1 - (R/(4z))^2
                      - R^2 z / ((d^2 + 4z^2)^(3/2))
                      - (R^2/2) z / ((2d^2 + 4z^2)^(3/2))
                      - 2 R^2 z / ((b^2 + 4z^2)^(3/2)) Kb)
    F_ext,z/m(z) = -g (ratio(z) - 1) + e

Eq 1 (Cheeseman-Bennett, one rotor) is drawn for comparison:
T_g/T_inf = 1 / (1 - (R/(4z))^2).

The fit is scipy.optimize.least_squares(method="trf") with box bounds

    R  in [0.01, 0.30] m     (rotor radius; the Bebop's is 0.064 m)
    d  in [0.05, 0.60] m     (adjacent-rotor distance)
    b  in [0.05, 0.60] m     (opposite-rotor distance; b >= d is physical but
                              not enforced, a fit with b < d is flagged)
    Kb in [0, 3]             (body-lift / fountain coefficient)
    e  in [-1, 1] N/kg       (bias of the force estimate)

from several starting points (the lowest cost wins). Standard errors come
from the Jacobian at the solution, cov = s^2 (J^T J)^-1 with
s^2 = sum(res^2)/(n - 5).

Identifiability: R, d, b and Kb are strongly correlated in Eq 18 (many
combinations give nearly the same curve), so individual values are not
expected to come back exactly, and their standard errors are large. What
is well determined is the curve itself, the rotor radius R (it sets the
steep part below 0.1 m) and the bias e = F(z -> inf). Measured on Eq 18 data
with the paper's Bebop 1 values and its state noise (normal, std 1.392,
2nd-order Butterworth at 1.8 Hz: std 0.12 N/kg), ten descents 1.2 -> 0.03 m
at 0.3 m/s, 512 Hz, worst of 20 noise draws: max |F_fit - F_true| over
0.05..1 m = 0.085 N/kg (median 0.04), |e_fit - e_true| = 0.041 N/kg,
|R_fit - R_true| = 0.0016 m, while d, b, Kb wander over their bounds. The
tests hold a fixed draw to 0.12 N/kg, 0.06 N/kg and 0.004 m; noise-free
data to 1e-3 N/kg on the curve.

Logs of the on-board estimate (Eq 12 through the 4th-order 3 Hz filter):
the estimate lags the height by the filter's delay, about 140 ms = 72 rows
at 512 Hz (--delay-samples 72), and it is not a delayed Eq 18 where F
changes faster than the filter passes (below about 0.06 m) nor while the
descent speed is still settling, so fit those with --zmin 0.06 and a --zmax
below the start of the descent. On a noise-free simulated descent at
0.1 m/s this recovers all five parameters (R to 0.002 m, d 0.01 m, b 0.02 m,
Kb 0.05, e 0.005 N/kg). With sensor noise, one slow descent gives e to
within 0.015 N/kg of the bias the log shows and the shape F - e to about
0.15 N/kg. A signal injected from Eq 18 (the paper's training mode) has no
delay: --delay-samples 0, the default.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from codegen.fits import G, FitError, FitResult
from codegen.logio import LogError

NAMES = ("R", "d", "b", "Kb", "e")
UNITS = ("m", "m", "m", "", "N/kg")
LOWER = np.array([0.01, 0.05, 0.05, 0.0, -1.0])
UPPER = np.array([0.30, 0.60, 0.60, 3.0, 1.0])
DEN_FLOOR = 1e-2  # keeps the residuals finite beyond the model's pole while the solver explores
Z_GE_CHECK = 0.2  # m: a log must reach below this height to show the ground effect
Z_SPREAD_MIN = 0.1  # m: a descent spans at least this much of the window (no spread: no curve)
Z_MAX_PLAUSIBLE = 50.0  # m: higher "heights" are taken for a unit error (mm, cm)


def eq18_denominator(z: np.ndarray | float, R: float, d: float, b: float, Kb: float) -> np.ndarray:
    """T_inf/T_g of Eq 18 at height z [m]: 1 - (R/4z)^2 - the three image-rotor terms.

    The one Eq 18 of the project: the fit below, the simulator (sim.groundeffect) and, through
    ``eq18_coefficients``, the C plant (sim/cplant) use it."""
    z = np.asarray(z, dtype=np.float64)
    R2 = R * R
    z4 = 4.0 * z * z
    return (1.0 - (R / (4.0 * z)) ** 2
            - R2 * z / np.sqrt((d ** 2 + z4) ** 3)
            - 0.5 * R2 * z / np.sqrt((2.0 * d ** 2 + z4) ** 3)
            - 2.0 * R2 * z / np.sqrt((b ** 2 + z4) ** 3) * Kb)


def eq18_coefficients(R: float, d: float, b: float, Kb: float) -> tuple[float, tuple[tuple[float, float], ...]]:
    """Eq 18's denominator as 1 - c1 / z^2 - sum coef * z / (c2 + 4 z^2)^1.5: (c1, ((c2, coef) x 3)),
    the form the batched evaluators (sim.groundeffect.Eq18Batch, the C plant) compute."""
    R2 = R * R
    return (R / 4.0) ** 2, ((d ** 2, R2), (2.0 * d ** 2, 0.5 * R2), (b ** 2, 2.0 * R2 * Kb))


def eq18(z: np.ndarray | float, R: float, d: float, b: float, Kb: float, e: float,
         g: float = G) -> np.ndarray:
    """F_ext,z/m [N/kg] of Eq 18 at height z [m] above the obstacle (the denominator floored at
    DEN_FLOOR, so that the fit's residuals stay finite beyond the model's pole)."""
    den = np.maximum(eq18_denominator(z, R, d, b, Kb), DEN_FLOOR)
    return -g * (1.0 / den - 1.0) + e


def eq1(z: np.ndarray | float, R: float, e: float = 0.0, g: float = G) -> np.ndarray:
    """Cheeseman-Bennett (Eq 1) as F_ext,z/m [N/kg]: -g (T_g/T_inf - 1) + e."""
    z = np.asarray(z, dtype=float)
    den = np.maximum(1.0 - (R / (4.0 * z)) ** 2, DEN_FLOOR)
    return -g * (1.0 / den - 1.0) + e


@dataclass
class GroundEffectFit:
    """Fitted Eq 18 parameters (R, d, b, Kb, e), their standard errors and the fit's data."""

    popt: np.ndarray
    perr: np.ndarray
    result: FitResult
    z: np.ndarray
    f: np.ndarray

    def curve(self, z: np.ndarray | float) -> np.ndarray:
        return eq18(z, *self.popt)


def select(z: np.ndarray, f: np.ndarray, zmin: float, zmax: float, path: str = "log",
           delay_samples: int = 0, min_points: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Pair heights with forces (optionally delayed) and keep zmin <= z <= zmax.

    Refuses (LogError) heights that look like the wrong unit, a log that never
    comes below Z_GE_CHECK, and a window with fewer than min_points samples.
    """
    if not 0.0 < zmin < zmax:
        raise LogError(f"height window {zmin}..{zmax} m: need 0 < zmin < zmax")
    z = np.asarray(z, dtype=float)
    f = np.asarray(f, dtype=float)
    if delay_samples:
        if delay_samples < 0 or delay_samples >= len(z):
            raise LogError(f"{path}: delay of {delay_samples} samples must be in 0..{len(z) - 1}")
        z, f = z[:-delay_samples], f[delay_samples:]
    if len(z) and np.max(np.abs(z)) > Z_MAX_PLAUSIBLE:
        raise LogError(f"{path}: heights out of range (up to {np.max(np.abs(z)):.4g}); expected metres "
                       f"above the obstacle below {Z_MAX_PLAUSIBLE} m — is the height column in mm or cm?")
    keep = (z >= zmin) & (z <= zmax)
    if len(z) and keep.sum() and z[keep].min() > Z_GE_CHECK:
        raise LogError(f"{path}: heights out of range for a ground-effect fit: the lowest height in "
                       f"{zmin}..{zmax} m is {z[keep].min():.3g} m; the descent must come below "
                       f"{Z_GE_CHECK} m (lower --zmin or log a descent closer to the obstacle)")
    if keep.sum() >= min_points and np.ptp(z[keep]) < Z_SPREAD_MIN:
        raise LogError(f"{path}: no height spread: the heights in {zmin}..{zmax} m span only "
                       f"{np.ptp(z[keep]):.3g} m, Eq 18 needs a descent over at least {Z_SPREAD_MIN} m; "
                       "check --height-column or log a descent")
    if keep.sum() < min_points:
        lo, hi = (f"{z.min():.3g}", f"{z.max():.3g}") if len(z) else ("-", "-")
        raise LogError(f"{path}: heights out of range: only {int(keep.sum())} samples with "
                       f"{zmin} <= z <= {zmax} m (log heights span {lo}..{hi} m), at least "
                       f"{min_points} needed; check --height-column or --zmin/--zmax")
    return z[keep], f[keep]


def _starts(f: np.ndarray, z: np.ndarray, rotor_radius: float) -> list[np.ndarray]:
    far = f[z >= np.quantile(z, 0.75)]
    e0 = float(np.clip(np.median(far), -0.99, 0.99))
    raw = [(rotor_radius, 2.0 * rotor_radius * 1.4, 4.0 * rotor_radius, 0.5, e0),
           (0.05, 0.18, 0.25, 0.5, e0),
           (0.10, 0.30, 0.45, 1.0, e0),
           (0.03, 0.10, 0.15, 0.2, e0)]
    return [np.clip(np.array(r, dtype=float), LOWER + 1e-6, UPPER - 1e-6) for r in raw]


def fit_ground_effect(z: np.ndarray, f: np.ndarray, rotor_radius: float = 0.064,
                      max_nfev: int | None = None) -> GroundEffectFit:
    """Fit Eq 18 to (height, F_ext,z/m) samples by TRF least squares with physical bounds.

    Raises FitError if no start converges (least_squares status <= 0).
    """
    z = np.asarray(z, dtype=float)
    f = np.asarray(f, dtype=float)

    def res(p: np.ndarray) -> np.ndarray:
        return eq18(z, *p) - f

    best = None
    statuses = []
    for x0 in _starts(f, z, rotor_radius):
        sol = least_squares(res, x0, bounds=(LOWER, UPPER), method="trf", x_scale="jac",
                            max_nfev=max_nfev, xtol=1e-12, ftol=1e-12, gtol=1e-10)
        statuses.append((sol.status, sol.message))
        if sol.status > 0 and np.all(np.isfinite(sol.fun)) and (best is None or sol.cost < best.cost):
            best = sol
    if best is None:
        msgs = "; ".join(f"status {s}: {m}" for s, m in statuses)
        raise FitError(f"Eq 18 fit did not converge from any starting point ({msgs}); "
                       "nothing written — check the log or raise --max-nfev")
    n, k = len(z), len(best.x)
    dof = max(n - k, 1)
    s2 = 2.0 * best.cost / dof
    J = best.jac
    try:
        cov = np.linalg.pinv(J.T @ J, rcond=1e-15) * s2
        perr = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        perr = np.full(k, np.inf)
    rms = float(np.sqrt(np.mean(best.fun ** 2)))
    values = {("ground_effect", nm): float(v) for nm, v in zip(NAMES, best.x)}
    stderr = {("ground_effect", nm): float(s) for nm, s in zip(NAMES, perr)}
    notes = []
    at_bound = [nm for nm, a in zip(NAMES, best.active_mask) if a != 0]
    if at_bound:
        notes.append(f"at a bound: {', '.join(at_bound)} (its standard error is not meaningful)")
    if best.x[2] < best.x[1]:
        notes.append("fitted b < d (opposite rotors closer than adjacent ones): unphysical, "
                     "the curve is still usable; R, d, b, Kb are strongly correlated in Eq 18")
    extra = {"F(0.05 m) [N/kg]": float(eq18(0.05, *best.x)),
             "F(0.15 m) [N/kg]": float(eq18(0.15, *best.x)),
             "F(1.00 m) [N/kg]": float(eq18(1.0, *best.x)),
             "F(0.15)-e [N/kg]": float(eq18(0.15, *best.x) - best.x[4]),
             "heights [m] from": float(z.min()), "heights [m] to": float(z.max())}
    result = FitResult("ground effect (Eq 18, TRF)", values, stderr, n, rms, "N/kg", extra, notes)
    return GroundEffectFit(best.x.copy(), perr, result, z, f)


def plot_fig4(fit: GroundEffectFit, path: str, title: str = "") -> str:
    """Fig 4: data, fitted Eq 18 and Cheeseman-Bennett (Eq 1, same R and bias) vs height."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    R, e = fit.popt[0], fit.popt[4]
    zlo = max(float(fit.z.min()), R / 4.0 * 1.6)
    zz = np.linspace(zlo, float(fit.z.max()), 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    step = max(1, len(fit.z) // 4000)
    ax.plot(fit.z[::step], fit.f[::step], ".", ms=2, color="0.6", label="measured $F_{ext,z}/m$")
    ax.plot(zz, fit.curve(zz), "-", lw=2, color="C0",
            label="Eq 18 fit: R=%.3f d=%.3f b=%.3f K$_b$=%.3f e=%.3f" % tuple(fit.popt))
    ax.plot(zz, eq1(zz, R, e), "--", lw=1.5, color="C3", label="Cheeseman-Bennett (Eq 1), same R, e")
    ax.set_xlabel("height above the obstacle z [m]")
    ax.set_ylabel("$F_{ext,z}/m$ [N/kg]")
    lo = float(np.quantile(fit.f, 0.002))
    ax.set_ylim(min(lo, float(fit.curve(zz).min())) - 0.1, float(np.quantile(fit.f, 0.998)) + 0.1)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title or "Ground effect (Fig 4)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
