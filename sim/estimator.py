"""Python reference of the on-board external force/torque estimator (section III.B-C).

The generated C module must reproduce this to 1e-5; the definition, per
1/512 s tick and per vehicle, is:

1. Filtering (III.C). Each raw signal acc_x, acc_y, acc_z [m/s^2], p, q, r
   [rad/s], u, v, w [m/s], rpm_1..rpm_4 [rpm] goes through its own Paparazzi
   Butterworth4 low-pass at params.filters.imu_cutoff (sim.filters; sections
   Q = 1.30651 then 0.51184). On the first tick after a reset every filter is
   put at steady state at that tick's sample, then stepped with it (so a
   constant input gives a constant output from the start). Rotor speeds:
   omega_i = rpm_f_i * 2 pi / 60 (filtered rpm, then converted).
   Bad samples (docs/sensor_checks.md): a sample that is not a
   number strictly inside +-SIGNAL_MAX, or a rotor speed <= 0 rpm, is replaced
   by the last good sample of its signal; a filter is primed at the first good
   sample of its signal (never at a NaN or a 0 rpm start), and reads 0 until then.
2. Rotor-gain initialisation (Eq 10, Eq 11) over the first
   n_init = round(init_hover_time * freq) ticks (2 s) after a reset, assumed
   hover with F_ext = drag = 0; with a = -acc_z_f - p_f v_f + q_f u_f:
     Eq 10 (mode "equal_gain"):  k/m = mean_ticks( a / sum_i omega_i^2 ), same for all rotors
     Eq 11 (mode "equal_thrust"): k_i/m = mean_ticks( a / (4 omega_i^2) )
   The means are over the *good* ticks of n_settle .. n_init-1, n_settle =
   round(init_settle_time * freq) (0.5 s: the filters' start transient, their
   first sample's full sensor noise, is left out; every signal of Eq 10 good on
   that tick and primed, sum omega^2 > 0); the new gains are used from
   tick n_init on. Before that the prior gains (params.vehicle.k_over_m, or the
   `k_over_m` given) are used. init mode "none" keeps the prior gains. The
   result is kept only when at least half the averaged ticks were good and
   every gain lies within params.vehicle.k_over_m * (1 +- safety.k_over_m_tol);
   otherwise the prior gains stay (`k_default` True, reported in RL_STATUS).
3. Outputs, every tick (Eq 12-17), with F_drag/m = -kD v|v| per axis:
     f_ext_z = acc_z_f + p_f v_f - q_f u_f + sum_i (k_i/m) omega_i^2 + kD_z w_f |w_f|     (Eq 12)
     f_ext_x = acc_x_f + q_f w_f - r_f v_f + kD_x u_f |u_f|                               (Eq 13)
     f_ext_y = acc_y_f + r_f u_f - p_f w_f + kD_y v_f |v_f|                               (Eq 14)
     tau_x   = pd - [ (k1/m) w1^2 - (k2/m) w2^2 - (k3/m) w3^2 + (k4/m) w4^2 ] d_x / (Ixx/m) (Eq 15)
     tau_y   = qd - [ (k1/m) w1^2 + (k2/m) w2^2 - (k3/m) w3^2 - (k4/m) w4^2 ] d_y / (Iyy/m) (Eq 16)
     tau_z   = rd + (l/Izz) (w1^2 - w2^2 + w3^2 - w4^2)                                   (Eq 17)
   (torques per unit inertia, rad/s^2), where pd = (p_f[t] - p_f[t-1]) * freq
   (0 on the first tick after a reset), likewise qd, rd.

Note: the paper's Eq 12 treats the accelerometer reading as wd - g cos(phi)cos(theta);
a real accelerometer (and sim.sensors) measures the specific force, which
differs by the Coriolis terms q u - p v. They vanish in the vertical flights
where Eq 12 is used; we keep Eq 12 exactly as written.

The fixed core's variant of the same arithmetic (AOA_FIXED: Q-format integers, bit for bit with
the C) is sim.estimator_fixed.FixedEstimator.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from codegen.protocol import SIGNAL_MAX
from sim.filters import SosFilter, filter_signal

RAW = ("acc_x", "acc_y", "acc_z", "p", "q", "r", "u", "v", "w", "rpm_1", "rpm_2", "rpm_3", "rpm_4")
RPM2RADS = 2.0 * math.pi / 60.0
ROLL_SIGN = np.array([1.0, -1.0, -1.0, 1.0])
PITCH_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
YAW_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
INIT_MODES = ("equal_gain", "equal_thrust", "none")
RPM_COLS = slice(9, 13)
#: the signals Eq 10 uses: acc_z, p, q, u, v, rpm_1..4
EQ10_COLS = np.array([2, 3, 4, 6, 7, 9, 10, 11, 12])


def good_samples(x: np.ndarray) -> np.ndarray:
    """Which raw samples (..., 13 in RAW order) are usable: finite, inside +-SIGNAL_MAX, rpm > 0."""
    with np.errstate(invalid="ignore"):
        ok = (x < SIGNAL_MAX) & (x > -SIGNAL_MAX)
        ok[..., RPM_COLS] &= x[..., RPM_COLS] > 0.0
    return ok


def gains_plausible(k: np.ndarray, params) -> np.ndarray:
    """Eq 10 / 11 result (..., 4) within params.vehicle.k_over_m * (1 +- safety.k_over_m_tol), all rotors."""
    k0, tol = params.vehicle.k_over_m, params.safety.k_over_m_tol
    with np.errstate(invalid="ignore"):
        return np.all((k >= k0 * (1.0 - tol)) & (k <= k0 * (1.0 + tol)), axis=-1)


class Estimator:
    """Batched per-tick estimator for n vehicles (see the module docstring).

    `step(raw)` takes a mapping of the RAW signals (arrays of shape (n,)) and
    updates `f_ext_z`, `f_ext_x`, `f_ext_y`, `tau` (n, 3), the gains `k` (n, 4) and
    `y` (n, 13), this tick's filtered signals in RAW order.
    """

    def __init__(self, n: int, params, init: str = "equal_gain", k_over_m: float | np.ndarray | None = None):
        if init not in INIT_MODES:
            raise ValueError(f"init={init!r}: use one of {', '.join(INIT_MODES)}")
        v = params.vehicle
        self.n, self.init = n, init
        self.freq = float(params.episode.freq)
        self.n_init = int(round(params.episode.init_hover_time * self.freq)) if init != "none" else 0
        self.n_settle = int(round(params.episode.init_settle_time * self.freq))   # left out of the Eq 10 mean
        self.kd = (v.kd_x, v.kd_y, v.kd_z)
        self.arm_x, self.arm_y = v.arm_x, v.arm_y
        self.ixx, self.iyy = v.ixx_over_m, v.iyy_over_m
        self.l_over_izz = v.l_over_izz
        self.k_prior = np.broadcast_to(np.asarray(v.k_over_m if k_over_m is None else k_over_m, dtype=np.float64),
                                       (n, 4)).copy()
        self.k = self.k_prior.copy()
        self.params = params
        self.k_default = np.zeros(n, dtype=bool)   # Eq 10 result refused: prior gains kept
        self.filt = SosFilter((n, len(RAW)), 4, params.filters.imu_cutoff, self.freq)
        self.x = np.zeros((n, len(RAW)))
        self.primed = np.zeros((n, len(RAW)), dtype=bool)
        self._good_ticks = np.zeros(n, dtype=np.int64)
        self.f_ext_z, self.f_ext_x, self.f_ext_y = np.zeros(n), np.zeros(n), np.zeros(n)
        self.tau = np.zeros((n, 3))
        self.ticks = np.zeros(n, dtype=np.int64)
        self._acc = np.zeros((n, 4))
        self._prev_rates = np.zeros((n, 3))

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Restart the selected vehicles: filters re-seeded on the next sample, init restarted."""
        m = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.ticks[m] = 0
        self.k[m] = self.k_prior[m]
        self.k_default[m] = False
        self._acc[m] = 0.0
        self._good_ticks[m] = 0
        self.primed[m] = False

    def step(self, raw: Mapping[str, np.ndarray]) -> None:
        x = self.x
        new = np.column_stack([np.asarray(raw[name], dtype=np.float64) for name in RAW])
        good = good_samples(new)
        np.copyto(x, new, where=good)                # bad samples: the last good one is held
        prime = good & ~self.primed
        if prime.any():
            self.filt.reset(prime, x)                # steady state at the first good sample
            self.primed |= prime                     # (never a good sample yet: x stays 0)
        first = self.ticks == 0
        y = self.filt.step(x)
        self.y = y
        ax, ay, az, p, q, r, u, v, w = (y[:, j] for j in range(9))
        om2 = (y[:, 9:13] * RPM2RADS) ** 2
        kd_x, kd_y, kd_z = self.kd
        thrust = self.k * om2
        self.f_ext_z[:] = az + p * v - q * u + thrust.sum(axis=1) + kd_z * w * np.abs(w)       # Eq 12
        self.f_ext_x[:] = ax + q * w - r * v + kd_x * u * np.abs(u)                            # Eq 13
        self.f_ext_y[:] = ay + r * u - p * w + kd_y * v * np.abs(v)                            # Eq 14
        rates = y[:, 3:6]
        rd = np.where(first[:, None], 0.0, (rates - self._prev_rates) * self.freq)
        self._prev_rates[:] = rates
        self.tau[:, 0] = rd[:, 0] - (thrust @ ROLL_SIGN) * self.arm_x / self.ixx               # Eq 15
        self.tau[:, 1] = rd[:, 1] - (thrust @ PITCH_SIGN) * self.arm_y / self.iyy              # Eq 16
        self.tau[:, 2] = rd[:, 2] + self.l_over_izz * (om2 @ YAW_SIGN)                         # Eq 17
        # rotor-gain initialisation, after the outputs: new gains apply from tick n_init (Eq 10 / Eq 11)
        if self.n_init:
            active = self.ticks < self.n_init
            if active.any():
                a = -az - p * v + q * u
                with np.errstate(divide="ignore", invalid="ignore"):
                    if self.init == "equal_gain":
                        s = (a / om2.sum(axis=1))[:, None] * np.ones(4)
                    else:
                        s = a[:, None] / (4.0 * om2)
                use = active & (self.ticks >= self.n_settle) \
                    & np.all(good[:, EQ10_COLS] & self.primed[:, EQ10_COLS], axis=1) \
                    & np.all(np.isfinite(s), axis=1) & (om2.sum(axis=1) > 0)
                self._acc[use] += s[use]
                self._good_ticks[use] += 1
                done = self.ticks == self.n_init - 1
                if done.any():
                    cnt = np.maximum(self._good_ticks, 1)[:, None]
                    k_new = self._acc / cnt
                    ok = done & (2 * self._good_ticks >= self.n_init - self.n_settle) \
                        & gains_plausible(k_new, self.params)
                    self.k[ok] = k_new[ok]
                    self.k_default[done & ~ok] = True
        self.ticks += 1


def estimate_log(log: Mapping[str, np.ndarray], params, init: str = "equal_gain",
                 k_over_m: float | np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Whole-log version of `Estimator` (same definition, vectorised over time).

    Returns f_ext_z, f_ext_x, f_ext_y, tau_x, tau_y, tau_z (per row), the
    filtered signals (name + "_f") and k_over_m (4,) used after the init window.
    """
    missing = [c for c in RAW if c not in log]
    if missing:
        raise KeyError(f"log lacks column(s) {missing}; the estimator needs {', '.join(RAW)}")
    if init not in INIT_MODES:
        raise ValueError(f"init={init!r}: use one of {', '.join(INIT_MODES)}")
    v = params.vehicle
    freq = float(params.episode.freq)
    X = np.column_stack([np.asarray(log[c], dtype=np.float64) for c in RAW])
    Y = filter_signal(X, 4, params.filters.imu_cutoff, freq, axis=0, initial="first")
    ax, ay, az, p, q, r, u, vv, w = (Y[:, j] for j in range(9))
    om2 = (Y[:, 9:13] * RPM2RADS) ** 2
    n = X.shape[0]
    k_prior = np.broadcast_to(np.asarray(v.k_over_m if k_over_m is None else k_over_m, dtype=np.float64), (4,))
    k_rows = np.tile(k_prior, (n, 1))
    k_used = k_prior.copy()
    n_init = int(round(params.episode.init_hover_time * freq)) if init != "none" else 0
    n_settle = int(round(params.episode.init_settle_time * freq))    # left out of the Eq 10 mean
    if n_init and n >= n_init:
        win = slice(n_settle, n_init)
        a = (-az - p * vv + q * u)[win]
        with np.errstate(divide="ignore", invalid="ignore"):
            if init == "equal_gain":
                s = (a / om2[win].sum(axis=1))[:, None] * np.ones(4)
            else:
                s = a[:, None] / (4.0 * om2[win])
        use = np.all(np.isfinite(s), axis=1) & (om2[win].sum(axis=1) > 0)   # good ticks only
        k_new = s[use].mean(axis=0) if use.any() else k_prior
        if 2 * int(use.sum()) >= n_init - n_settle and gains_plausible(k_new, params):
            k_used = k_new.copy() if init == "equal_thrust" else np.full(4, k_new[0])
        k_rows[n_init:] = k_used
    thrust = k_rows * om2
    out = {
        "f_ext_z": az + p * vv - q * u + thrust.sum(axis=1) + v.kd_z * w * np.abs(w),
        "f_ext_x": ax + q * w - r * vv + v.kd_x * u * np.abs(u),
        "f_ext_y": ay + r * u - p * w + v.kd_y * vv * np.abs(vv),
    }
    rd = np.zeros((n, 3))
    rd[1:] = np.diff(Y[:, 3:6], axis=0) * freq
    out["tau_x"] = rd[:, 0] - (thrust @ ROLL_SIGN) * v.arm_x / v.ixx_over_m
    out["tau_y"] = rd[:, 1] - (thrust @ PITCH_SIGN) * v.arm_y / v.iyy_over_m
    out["tau_z"] = rd[:, 2] + v.l_over_izz * (om2 @ YAW_SIGN)
    for j, c in enumerate(RAW):
        out[c + "_f"] = Y[:, j]
    out["k_over_m"] = k_used
    return out
