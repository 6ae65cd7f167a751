"""Python reference of the fixed core's estimator (AOA_FIXED, docs/fixed_point.md), bit for bit.

The same definition as sim.estimator (section III.B-C: every raw signal through its Butterworth4,
bad samples held, Eq 10's rotor gain over the INIT window, Eq 12), in the integer arithmetic of
aoa_estimator.c's fixed path: numpy int64, with codegen.fixedpoint's rounding (x + 2^(s-1)) >> s
and saturation to +-(2^31 - 1). Values are Q-format integers (codegen.fixedpoint.formats):

  inputs      the 13 RAW signals (sim.estimator.RAW order), each an int32: Q real, the rotor
              speeds Q rpm (to_q converts floats as the glue does: aoa_q_from_float)
  filters     each runs on x - x0 in its own format (filter[sig]), coefficients Q coef
  Eq 12       omega = rpm 2 pi / 60 (Q rpm), sum omega^2 in Q omega2, k/m in Q k_over_m, their
              product in int64 rounded to Q real; drag kD_z w^2 with the sign of Eq 12
  Eq 10       the ratio by an exact int64 division truncated toward 0 (aoa_q_div), its mean an
              exact int64 sum divided once; kept within k/m (1 +- tol) from half the window
  state bin   fixed_bin: aoa_bin's floor((f - e0) / w) + 1 from the exact int64 product

    est = FixedEstimator(n, params)
    est.step(to_q(raw_floats, params))   # (n, 13) floats in RAW order -> Q integers
    est.f_ext_z, est.k, est.k_default    # Q real, Q k_over_m, bool; fixed_bin(est.f_ext_z, params)
"""
from __future__ import annotations

import numpy as np

from codegen import fixedpoint as fp
from codegen.derived import derived
from sim.estimator import EQ10_COLS, RAW, RPM2RADS

MAX = fp.INT32_MAX
BAD = fp.Q_BAD
RPM = slice(9, 13)


def _f32(x: float) -> float:
    """A tunable as aoa_config.h writes it: the float32 literal of its double."""
    return float(np.float32(x))


def sat(x: np.ndarray) -> np.ndarray:
    """aoa_q_sat."""
    return np.clip(x, -MAX, MAX)


def rshift(x: np.ndarray, s: int) -> np.ndarray:
    """aoa_q_rshift: x / 2^s rounded half up (an arithmetic shift of the int64)."""
    return (x + (np.int64(1) << np.int64(s - 1))) >> np.int64(s)


def mul(a: np.ndarray, b, s: int) -> np.ndarray:
    """aoa_q_mul: a b / 2^s in int64, one rounding, saturated."""
    return sat(rshift(np.asarray(a, np.int64) * np.int64(b), s))


def conv(a: np.ndarray, frm: np.ndarray, to: np.ndarray) -> np.ndarray:
    """aoa_q_conv per column: exact to a finer format, rounded to a coarser one."""
    up = to >= frm
    finer = sat(a * (np.int64(1) << np.where(up, to - frm, 0)))
    sh = np.where(up, 1, frm - to)
    coarser = sat((a + (np.int64(1) << (sh - 1))) >> sh)
    return np.where(up, finer, coarser)


def div(n: np.ndarray, d: np.ndarray) -> np.ndarray:
    """aoa_q_div: n / d truncated toward 0, d > 0."""
    q = np.abs(n) // d
    return np.where(n < 0, -q, q)


def to_q(x: np.ndarray, params) -> np.ndarray:
    """Raw float samples (..., 13) in RAW order as the glue hands them to the fixed core
    (aoa_q_from_float of their float32): Q real, the rotor speeds Q rpm; NaN and +-inf -> Q_BAD."""
    f = fp.formats(params)
    x = np.asarray(x, np.float32).astype(np.float64)
    q = np.full(x.shape[-1], f["real"], np.int64)
    q[RPM] = f["rpm"]
    y = x * 2.0 ** q
    with np.errstate(invalid="ignore"):
        out = np.trunc(y + np.where(x >= 0.0, 0.5, -0.5))
        out = np.where(y >= 2147483647.0, MAX, np.where(y <= -2147483647.0, -MAX, out))
    return np.where(np.isfinite(x), out, BAD).astype(np.int64)


def fixed_bin(f: np.ndarray, params) -> np.ndarray:
    """aoa_bin of the fixed core: 0 for an unknown or absurd F_ext,z/m or one below the first edge."""
    fr = fp.formats(params)["real"]
    d = derived(params)
    e0, inv_w = fp.q_of(_f32(d["e0"]), fr), fp.q_of(_f32(d["inv_w"]), fr)
    smax = fp.q_of(_f32(d["signal_max"]), fr)
    f = np.asarray(f, np.int64)
    t = ((f - e0) * inv_w) >> (2 * fr)
    n = int(d["n_bins"])
    b = np.where(t >= n - 2, n - 1, t + 1)
    return np.where((f == BAD) | (f >= smax) | (f < e0), 0, b)


class FixedEstimator:
    """n vehicles' fixed-core estimators from their reset (the core's INIT phase is the first
    init_ticks ticks); see the module docstring."""

    def __init__(self, n: int, params):
        f, d, v = fp.formats(params), derived(params), params.vehicle
        self.n, self.params = n, params
        self.qr, self.qrpm, self.qc, self.qkm, self.qom2 = f["real"], f["rpm"], f["coef"], f["k_over_m"], f["omega2"]
        self.qin = np.array([self.qr] * 9 + [self.qrpm] * 4, np.int64)
        self.qf = np.array([f["filter"][s] for s, _ in fp.FILTER_SIGNALS], np.int64)
        self.coef = [{k: fp.q_of(_f32(sec[k]), self.qc) for k in ("a0", "a1", "b0", "b1")} for sec in d["lp4"]]
        self.smax = fp.q_of(_f32(d["signal_max"]), self.qr)   # AOA_SIGNAL_MAX (saturates: every value is inside)
        self.kd_z = fp.q_of(_f32(v.kd_z), self.qr)
        self.rpm_to_rad = fp.q_of(_f32(RPM2RADS), 30)
        k0, tol = _f32(v.k_over_m), _f32(params.safety.k_over_m_tol)
        self.k_prior = fp.q_of(k0, self.qkm)
        self.k_lo, self.k_hi = fp.q_of(k0 * (1.0 - tol), self.qkm), fp.q_of(k0 * (1.0 + tol), self.qkm)
        self.n_init, self.n_settle = int(d["init_ticks"]), int(d["init_settle_ticks"])
        self.k = np.full(n, self.k_prior, np.int64)
        self.k_default = np.zeros(n, bool)
        self.x0 = np.zeros((n, len(RAW)), np.int64)
        self.prev = np.zeros((n, len(RAW)), np.int64)
        self.primed = np.zeros((n, len(RAW)), bool)
        self.st = np.zeros((n, len(RAW), 2, 4), np.int64)   # per signal, section: i0, i1, o0, o1
        self.f = np.zeros((n, len(RAW)), np.int64)
        self.f_ext_z = np.zeros(n, np.int64)
        self.ticks = np.zeros(n, np.int64)
        self.km_sum = np.zeros(n, np.int64)
        self.km_count = np.zeros(n, np.int64)

    def _lp4(self, x: np.ndarray) -> np.ndarray:
        """Both sections of every filter (aoa_lp2_update: five int64 products, one rounding)."""
        for s, c in enumerate(self.coef):
            h = self.st[:, :, s]
            acc = c["b0"] * x + c["b1"] * h[..., 0] + c["b0"] * h[..., 1] - c["a0"] * h[..., 2] - c["a1"] * h[..., 3]
            out = sat(rshift(acc, self.qc))
            h[..., 1], h[..., 0], h[..., 3], h[..., 2] = h[..., 0], x, h[..., 2], out
            x = out
        return x

    def step(self, raw: np.ndarray) -> None:
        raw = np.asarray(raw, np.int64).reshape(self.n, len(RAW))
        lo = np.where(np.arange(len(RAW)) >= 9, 0, -self.smax)
        good = (raw < self.smax) & (raw > lo)
        prime = good & ~self.primed
        self.x0[prime] = raw[prime]
        self.st[prime] = 0                       # the filter starts at 0 deviation from x0
        self.primed |= prime
        self.prev[good] = raw[good]              # a bad sample: the last good one is held
        dx = conv(sat(self.prev - self.x0), self.qin, self.qf)
        y = self._lp4(dx)
        f = np.where(self.primed, sat(conv(y, self.qf, self.qin) + self.x0), 0)
        self.st[~self.primed] = 0                # never primed: its filter stays at rest
        self.f = f
        om = mul(f[:, RPM], self.rpm_to_rad, 30)
        om2 = rshift((om * om).sum(axis=1), 2 * self.qrpm - self.qom2)
        az, p, q, u, v, w = (f[:, j] for j in (2, 3, 4, 6, 7, 8))
        qr = self.qr
        drag = mul(mul(self.kd_z, w, qr), w, qr)
        drag = np.where(w > 0, -drag, drag)      # Eq 12: F_drag,z/m = -kD_z w^2 descending, + climbing
        pv, qu = mul(p, v, qr), mul(q, u, qr)
        fz = sat(sat(az + pv) - qu)
        shift = self.qkm + self.qom2 - qr
        fz = sat(fz + sat(rshift(self.k * om2, shift)))
        self.f_ext_z = sat(fz - drag)
        active = self.ticks < self.n_init
        if active.any():                         # Eq 10, after the outputs: the new gain from tick n_init
            use = active & (self.ticks >= self.n_settle) & np.all(good[:, EQ10_COLS], axis=1) & (om2 > 0)
            num = sat(sat(-az - pv) + qu)
            lim = np.int64(1) << np.int64(62 - shift)
            num = np.clip(num, -lim, lim)
            ratio = sat(div(num << np.int64(shift), np.where(use, om2, 1)))
            self.km_sum += np.where(use, ratio, 0)
            self.km_count += use
            done = active & (self.ticks == self.n_init - 1)
            if done.any():
                km = np.where(self.km_count > 0, div(self.km_sum, np.maximum(self.km_count, 1)), 0)
                ok = done & (2 * self.km_count >= self.n_init - self.n_settle) & (km >= self.k_lo) & (km <= self.k_hi)
                self.k = np.where(ok, km, self.k)
                self.k_default |= done & ~ok
        self.ticks += 1
