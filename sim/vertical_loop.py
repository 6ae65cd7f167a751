"""Replica of Paparazzi's rotorcraft vertical guidance in physical units, batched.

Paper section V.A.1: the inner vertical loop is replicated so the simulated
vehicle reacts to the descent, hover and save commands as in flight. This
module follows Paparazzi's guidance_v / guidance_v_ref / guidance_v_adapt
(fixed-point code) with every quantity converted to SI units and float64.
All vertical quantities inside are NED (z down): z_ned = -height.

Reference model (per 1/512 s tick; first integrate, then compute the new
acceleration, as Paparazzi does):

    z_ref += zd_ref dt;  zd_ref += zdd_ref dt
    CLIMB:  zdd_ref = -(zd_ref - zd_sp) / ref_tau                (ref_tau 0.25 s)
    HOVER:  zdd_ref = -2 zeta omega zd_ref + omega^2 (z_sp - z_ref)
            (omega = 100 deg/s = 1.745 rad/s, zeta = 0.85)
    zdd_ref bounded to [-2 g, 0.8 g]; zd_ref bounded to [-3, 3] m/s, and
    zdd_ref zeroed where it would push zd_ref further past its bound.

On entering HOVER the height set-point is the current height and the
reference restarts at (z, 0, 0); on entering CLIMB it restarts at (z, zd, 0);
the error integral is cleared on either.

Feedback, in throttle units of 1/9600 (MAX_PPRZ). Paparazzi stores positions
with 8 fractional bits, speeds with 19, and computes
fb = (-KP e_z >> 7) + (-KD e_zd >> 16) + (-KI sum e_z >> 16). Converting:
-KP (256 e_z)/2^7 = -2 KP e_z; -KD (2^19 e_zd)/2^16 = -8 KD e_zd;
-KI (256 sum e_z)/2^16 = -(KI/256) sum e_z, with e_z in m, e_zd in m/s and
sum e_z the sum over ticks in m (so the I term is per tick, not per second):

    fb = -2 KP e_z - 8 KD e_zd - (KI/256) sum(e_z),  e = ref - measured (NED)
    e_z bounded to +-10 m, e_zd to +-10 m/s, sum(e_z) to +-2e6/256 m.

Feed-forward: ff = (g - zdd_ref) / inv_m / cos(tilt), bounded to [0, 8640]
(0.9 MAX_PPRZ), inv_m = g / (hover_throttle * 9600) either fixed (nominal
throttle) or estimated by the adaptive filter; command = ff + fb bounded to
[0, 9600].

Adaptive hover throttle (guidance_v_adapt.c): a 1-D Kalman filter on
X = inv_m with measurement X_meas = (g - zdd_meas) / thrust_applied, where
zdd_meas is the NED acceleration and thrust_applied the previous command times
cos(tilt). It runs only when 960 <= thrust <= 8640 and |zdd_meas| <= 4 m/s^2:
P += 5e-5; E = P + 50 + 100 |zd_ref|; K = P/E (quantised down to 1/4096 as
Paparazzi's integer gain); P -= K P (capped at P0 = 0.1); X += K (X_meas - X);
X bounded to hover throttles in [0.2, 0.75].

Not reproduced: the RC-stick thrust limit, the 10 m limit of z_ref around the
current height in climb mode, and fixed-point rounding other than K's.

The authors' simplified replica (variant "authors"): climb reference with
time constant authors_tau (0.35 s), speed set-point and reference bounded to
[authors_vz_min, authors_vz_max] (up positive), P = I = 0, and a D term on the
measured speed delayed by a 2nd-order Butterworth at authors_speed_filter
(15 Hz). Its D gain authors_kd (= 5*600/2^16) is read as throttle fraction per
m/s of speed error: fb = -9600 authors_kd e_zd. Feed-forward and adaptive
throttle are as above.

Throttle to rotor speed (see `ThrottleMap`): thrust linear in throttle, as
Paparazzi's inverse model assumes, omega = omega_max sqrt(throttle), with
omega_max chosen so that nominal_throttle hovers the vehicle at its k/m.
"""
from __future__ import annotations

import math

import numpy as np

from sim.filters import SosFilter

try:  # the clip ufunc (no Python-level argument checks, ~2x faster than np.clip)
    from numpy._core.umath import clip as _clip
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip

G = 9.81
MAX_PPRZ = 9600.0
FREQ = 512.0
CLIMB, HOVER, THROTTLE = 0, 1, 2

REF_OMEGA = math.radians(100.0)
REF_ZETA = 0.85
ZDD_MIN, ZDD_MAX = -2.0 * G, 0.8 * G
ZD_MAX = 3.0
ERR_Z_MAX = 10.0
ERR_ZD_MAX = 10.0
SUM_ERR_MAX = 2_000_000 / 256.0
FF_MAX = 8640.0
ADAPT_P0, ADAPT_Q, ADAPT_R_HOVER, ADAPT_R_ZD = 0.1, 5e-5, 50.0, 100.0
ADAPT_MIN_CMD, ADAPT_MAX_CMD, ADAPT_MAX_ACCEL = 0.1 * MAX_PPRZ, 0.9 * MAX_PPRZ, 4.0
ADAPT_X_MIN = G / (0.75 * MAX_PPRZ)
ADAPT_X_MAX = G / (0.2 * MAX_PPRZ)


class ThrottleMap:
    """Throttle command (0..9600) -> commanded rotor speed [rad/s].

    Total thrust per unit mass n k/m omega^2 is linear in throttle:
    omega = omega_max sqrt(cmd / 9600), omega_max = sqrt(g / (n (k/m) nominal)),
    capped at rpm_max. Bebop 1: omega_max = 982.6 rad/s (9383 rpm), hover at
    throttle 0.68 -> 810.3 rad/s (7738 rpm).
    """

    def __init__(self, params):
        v = params.vehicle
        self.n_rotors = v.n_rotors
        self.k_over_m = v.k_over_m
        self.omega_max = math.sqrt(G / (v.n_rotors * v.k_over_m * params.guidance.nominal_throttle))
        self.omega_cap = v.rpm_max * 2.0 * math.pi / 60.0
        self.scale = self.omega_max / math.sqrt(MAX_PPRZ)

    def omega(self, cmd: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Commanded rotor speed for throttle commands `cmd` (1/9600 units), into out."""
        np.sqrt(cmd, out=out)
        out *= self.scale
        np.minimum(out, self.omega_cap, out=out)
        return out

    def cmd_for_accel(self, thrust_per_mass: np.ndarray | float) -> np.ndarray:
        """Throttle (1/9600 units) giving total thrust per unit mass `thrust_per_mass`."""
        return np.asarray(thrust_per_mass) / (self.n_rotors * self.k_over_m * self.omega_max ** 2) * MAX_PPRZ


class VerticalLoop:
    """Batched Paparazzi vertical guidance (or the authors' replica) for n vehicles.

    Call `reset` to put vehicles in steady hover, then `run` once per tick; the
    throttle command is in `self.cmd` (1/9600 units).
    """

    def __init__(self, n: int, params, variant: str | None = None):
        g = params.guidance
        self.variant = g.variant if variant is None else variant
        if self.variant not in ("paparazzi", "authors"):
            raise ValueError(f"variant {self.variant!r}: use 'paparazzi' or 'authors'")
        self.n = n
        self.dt = 1.0 / FREQ
        self.authors = self.variant == "authors"
        if self.authors:
            self.kp, self.ki = 0.0, 0.0
            self.kd8 = MAX_PPRZ * g.authors_kd
            self.inv_tau = 1.0 / g.authors_tau
            self.zd_lo, self.zd_hi = -g.authors_vz_max, -g.authors_vz_min   # NED
            self.speed_filter: SosFilter | None = SosFilter(n, 2, g.authors_speed_filter, FREQ)
        else:
            self.kp, self.ki = g.hover_kp, g.hover_ki
            self.kd8 = 8.0 * g.hover_kd
            self.inv_tau = 1.0 / g.ref_tau
            self.zd_lo, self.zd_hi = -ZD_MAX, ZD_MAX
            self.speed_filter = None
        self.kp2 = 2.0 * self.kp
        self.ki256 = self.ki / 256.0
        self.adapt = bool(g.adapt_throttle)
        self.x_nominal = G / (g.nominal_throttle * MAX_PPRZ)
        f = np.zeros
        self.z_ref, self.zd_ref, self.zdd_ref = f(n), f(n), f(n)
        self.z_sp = f(n)
        self.sum_err = f(n)
        self.x = np.full(n, self.x_nominal)       # adaptive inv_m
        self.p = np.full(n, ADAPT_P0)
        self.cmd = f(n)                             # throttle command, 1/9600
        self.ff, self.fb = f(n), f(n)
        self.mode = np.full(n, CLIMB, dtype=np.int64)
        self._t, self._u, self._v = f(n), f(n), f(n)
        self._b = np.zeros(n, dtype=bool)
        self._all_climb = True

    # ------------------------------------------------------------------ reset
    def reset(self, mask: np.ndarray | None, z_ned: np.ndarray | float, hover_cmd: np.ndarray | float) -> None:
        """Steady hover at z_ned with throttle `hover_cmd` (1/9600) for the selected vehicles.

        Reference at (z, 0, 0), climb mode with zero set-point, adaptive
        estimate at its converged value g/hover_cmd (or, without adaptation,
        the integrator holding hover_cmd - nominal feed-forward).
        """
        m = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        n_sel = self.n if mask is None else int(np.count_nonzero(m))
        zb = np.broadcast_to(np.asarray(z_ned, dtype=np.float64), (self.n,))[m] if np.ndim(z_ned) else z_ned
        hc = np.broadcast_to(np.asarray(hover_cmd, dtype=np.float64), (self.n,))[m] if np.ndim(hover_cmd) else hover_cmd
        hc = np.broadcast_to(np.asarray(hc, dtype=np.float64), (n_sel,))
        self.z_ref[m] = zb
        self.z_sp[m] = zb
        self.zd_ref[m] = 0.0
        self.zdd_ref[m] = 0.0
        self.mode[m] = CLIMB
        self._all_climb = bool((self.mode == CLIMB).all())
        self.p[m] = ADAPT_P0
        self.cmd[m] = hc
        if self.adapt:
            self.x[m] = np.clip(G / hc, ADAPT_X_MIN, ADAPT_X_MAX)
            ff = np.minimum(G / self.x[m], FF_MAX)
        else:
            self.x[m] = self.x_nominal
            ff = np.full(n_sel, min(G / self.x_nominal, FF_MAX))
        if self.ki > 0:
            self.sum_err[m] = np.clip(-(hc - ff) / self.ki256, -SUM_ERR_MAX, SUM_ERR_MAX)
        else:
            self.sum_err[m] = 0.0
        if self.speed_filter is not None:
            self.speed_filter.reset(mask, 0.0)

    def enter(self, mask: np.ndarray, new_mode: np.ndarray, z_ned: np.ndarray, zd_ned: np.ndarray) -> None:
        """Mode change for the selected vehicles (Paparazzi's guidance_v_mode_changed)."""
        self.mode[mask] = new_mode[mask]
        self.sum_err[mask] = 0.0
        self.z_ref[mask] = z_ned[mask]
        self.z_sp[mask] = z_ned[mask]
        hov = new_mode[mask] == HOVER
        self.zd_ref[mask] = np.where(hov, 0.0, zd_ned[mask])
        self.zdd_ref[mask] = 0.0

    # -------------------------------------------------------------------- run
    def run(self, mode: np.ndarray, zd_sp: np.ndarray, throttle: np.ndarray,
            z_ned: np.ndarray, zd_ned: np.ndarray, zdd_ned: np.ndarray,
            cos_tilt: np.ndarray | float = 1.0) -> np.ndarray:
        """One tick. mode: CLIMB/HOVER/THROTTLE per vehicle; zd_sp: NED speed
        set-point [m/s] (CLIMB); throttle: [0, 1] (THROTTLE); measured NED
        height, speed and acceleration. Returns the command (1/9600), self.cmd."""
        t, u, b = self._t, self._u, self._b
        dt = self.dt
        tilted = not (np.isscalar(cos_tilt) and cos_tilt == 1.0)
        # all-climb fast path: no mode change, no hover, no throttle vehicle
        simple = self._all_climb and mode.max() == CLIMB and mode.min() == CLIMB
        if not simple:
            np.not_equal(mode, self.mode, out=b)
            if b.any():
                self.enter(b.copy(), np.asarray(mode), z_ned, zd_ned)
            self._all_climb = bool((self.mode == CLIMB).all())

        # adaptive hover throttle, with the previous command (guidance_v_adapt.c)
        if self.adapt:
            self._adapt(zdd_ned, cos_tilt, tilted)

        # reference model (guidance_v_ref.c): integrate, then new acceleration
        np.multiply(self.zd_ref, dt, out=t)
        self.z_ref += t
        np.multiply(self.zdd_ref, dt, out=t)
        self.zd_ref += t
        zdd = self.zdd_ref
        if self.authors:
            _clip(zd_sp, self.zd_lo, self.zd_hi, out=u)
            np.subtract(self.zd_ref, u, out=zdd)
        else:
            np.subtract(self.zd_ref, zd_sp, out=zdd)
        zdd *= -self.inv_tau
        if not simple:
            np.equal(mode, HOVER, out=b)
            if b.any():
                np.multiply(self.zd_ref, -2.0 * REF_ZETA * REF_OMEGA, out=t)
                np.subtract(self.z_sp, self.z_ref, out=u)
                u *= REF_OMEGA ** 2
                t += u
                np.copyto(zdd, t, where=b)
        _clip(zdd, ZDD_MIN, ZDD_MAX, out=zdd)
        if self.zd_ref.max() >= self.zd_hi or self.zd_ref.min() <= self.zd_lo:
            lo = self.zd_ref <= self.zd_lo
            hi = self.zd_ref >= self.zd_hi
            self.zd_ref[lo] = self.zd_lo
            self.zd_ref[hi] = self.zd_hi
            zdd[lo & (zdd < 0)] = 0.0
            zdd[hi & (zdd > 0)] = 0.0

        # feed-forward (g - zdd_ref) / inv_m / cos(tilt), bounded to 0.9 MAX_PPRZ
        ff = self.ff
        np.subtract(G, zdd, out=ff)
        if self.adapt:
            ff /= self.x
        else:
            ff *= 1.0 / self.x_nominal
        if tilted:
            ff /= cos_tilt
        _clip(ff, 0.0, FF_MAX, out=ff)

        # feedback: -2 KP e_z - 8 KD e_zd - KI/256 sum(e_z)
        cmd = self.cmd
        np.subtract(self.zd_ref, self._speed(zd_ned), out=t)
        _clip(t, -ERR_ZD_MAX, ERR_ZD_MAX, out=t)
        t *= -self.kd8
        np.add(ff, t, out=cmd)
        if self.kp or self.ki:
            np.subtract(self.z_ref, z_ned, out=t)
            _clip(t, -ERR_Z_MAX, ERR_Z_MAX, out=t)
            self.sum_err += t
            _clip(self.sum_err, -SUM_ERR_MAX, SUM_ERR_MAX, out=self.sum_err)
            t *= -self.kp2
            cmd += t
            np.multiply(self.sum_err, -self.ki256, out=t)
            cmd += t
        _clip(cmd, 0.0, MAX_PPRZ, out=cmd)

        if not simple:
            np.equal(mode, THROTTLE, out=b)
            if b.any():
                np.multiply(throttle, MAX_PPRZ, out=t)
                _clip(t, 0.0, MAX_PPRZ, out=t)
                np.copyto(cmd, t, where=b)
        return cmd

    def _speed(self, zd_ned: np.ndarray) -> np.ndarray:
        if self.speed_filter is None:
            return zd_ned
        return self.speed_filter.step(zd_ned)

    def _adapt(self, zdd_ned: np.ndarray, cos_tilt, tilted: bool) -> None:
        t, u, v = self._t, self._u, self._v
        if tilted:
            thrust = v
            np.multiply(self.cmd, cos_tilt, out=thrust)
        else:
            thrust = self.cmd
        # run only where MIN_CMD <= thrust <= MAX_CMD and |zdd| <= 4 m/s^2
        all_ok = (thrust.min() >= ADAPT_MIN_CMD and thrust.max() <= ADAPT_MAX_CMD
                  and zdd_ned.max() <= ADAPT_MAX_ACCEL and zdd_ned.min() >= -ADAPT_MAX_ACCEL)
        okf = None
        if not all_ok:
            ok = (thrust >= ADAPT_MIN_CMD) & (thrust <= ADAPT_MAX_CMD) & (np.abs(zdd_ned) <= ADAPT_MAX_ACCEL)
            okf = ok.astype(np.float64)
            thrust = np.maximum(thrust, ADAPT_MIN_CMD)
            self.p += okf * ADAPT_Q
        else:
            self.p += ADAPT_Q
        # K = floor(4096 P / E) / 4096, E = P + 50 + 100 |zd_ref|
        np.abs(self.zd_ref, out=t)
        t *= ADAPT_R_ZD
        t += ADAPT_R_HOVER
        t += self.p
        np.divide(self.p, t, out=t)
        t *= 4096.0
        np.floor(t, out=t)
        t *= 1.0 / 4096.0
        if okf is not None:
            t *= okf
        k = t
        # P -= K P, capped at P0
        np.multiply(k, self.p, out=u)
        self.p -= u
        np.minimum(self.p, ADAPT_P0, out=self.p)
        # X += K (X_meas - X), X_meas = (g - zdd) / thrust
        np.subtract(G, zdd_ned, out=u)
        u /= thrust
        u -= self.x
        u *= k
        self.x += u
        _clip(self.x, ADAPT_X_MIN, ADAPT_X_MAX, out=self.x)
