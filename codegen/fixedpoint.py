"""The fixed-point core (codegen --numeric fixed): its Q-formats and its arithmetic in Python.

Every signal's range is declared once (codegen.schema.signal_ranges); a format Qf keeps the value
v as round(v 2^f) in an int32 with one bit of headroom (|v| 2^(f+1) <= 2^31 - 1), so a sum of two
or a filter's overshoot still fits. The formats:

  real      aoa_real of the core (heights, speeds, accelerations, rates, attitude, F_ext,z/m,
            throttle): the finest format every such signal fits
  rpm       the rotor speeds (their own: 14 integer bits)
  reward    the Eq 19/20 rewards and an episode's total
  filter_*  each Butterworth4's state (it runs on x - x0, so on twice the signal's range)
  coef      the filters' coefficients (a 3 Hz pole at 512 Hz: a0 = -1.95..., b0 ~ 3e-4)
  k_over_m  k/m of Eq 10 / 12; omega2 the sum of omega_i^2 (their product an int64)

The primitives mirror aoa_fixed.h bit for bit: products in 64 bits, a right shift that rounds half
up ((x + 2^(s-1)) >> s, arithmetic), saturation to +-(2^31 - 1) (-2^31 is AOA_Q_BAD, the float
core's NaN), constants rounded half away from zero. `python -m codegen.fixedpoint` prints the
formats as JSON (the report docs/fixed_point.md cites).
"""
from __future__ import annotations

import json
import math
import sys

INT32_MAX = 2**31 - 1
Q_BAD = -2**31           # an unknown value (the float core's NaN, inf, or a value out of range)
INT64_LIMIT = 2**62      # a product or a sum of products kept below this: no int64 overflow

#: the signals the Butterworth4 filters run on, in AOA_SIG_ order, with their range's name
FILTER_SIGNALS = (("acc_x", "acc"), ("acc_y", "acc"), ("acc_z", "acc"), ("p", "rate"), ("q", "rate"),
                  ("r", "rate"), ("u", "speed"), ("v", "speed"), ("w", "speed"), ("rpm_1", "rpm"),
                  ("rpm_2", "rpm"), ("rpm_3", "rpm"), ("rpm_4", "rpm"))
#: the ranges that share the core's aoa_real format
REAL_RANGES = ("acc", "rate", "speed", "attitude", "height", "f_ext", "throttle")
#: the ranges with a format of their own, and the fields of the core in it
OWN_RANGES = ("rpm", "reward", "k_over_m", "omega2_sum")


def frac_bits(lo: float, hi: float, headroom: int = 1) -> int:
    """The most fraction bits f with max(|lo|, |hi|) 2^(f + headroom) <= 2^31 - 1."""
    m = max(abs(lo), abs(hi))
    if m == 0:
        raise ValueError("a range of zero width has no format")
    f = math.floor(math.log2(INT32_MAX / m)) - headroom
    while m * 2.0 ** (f + headroom) > INT32_MAX:
        f -= 1
    return f


# ---- the primitives (aoa_fixed.h) ----

def sat32(x: int) -> int:
    """aoa_q_sat: saturate to +-(2^31 - 1)."""
    return INT32_MAX if x > INT32_MAX else (-INT32_MAX if x < -INT32_MAX else x)


def rshift(x: int, s: int) -> int:
    """aoa_q_rshift: x / 2^s rounded half up (s >= 1), as the arithmetic shift of an int64."""
    return (x + (1 << (s - 1))) >> s


def add(a: int, b: int) -> int:
    return sat32(a + b)


def sub(a: int, b: int) -> int:
    return sat32(a - b)


def div(n: int, d: int) -> int:
    """aoa_q_div: n / d truncated toward 0 (C's int64 division), 0 < d < 2^62."""
    q = abs(n) // d
    return q if n >= 0 else -q


def mul(a: int, b: int, s: int) -> int:
    """aoa_q_mul: a b / 2^s, rounded, saturated (the product in 64 bits)."""
    return sat32(rshift(a * b, s))


def q_of(x: float, f: int) -> int:
    """AOA_Q_OF / aoa_q_from_float: round half away from zero, saturated, in double arithmetic;
    NaN -> Q_BAD (the host glue's conversion of a float sensor value)."""
    if x != x:
        return Q_BAD
    y = float(x) * float(2**f)
    if y >= 2147483647.0:
        return INT32_MAX
    if y <= -2147483647.0:
        return -INT32_MAX
    return int(y + (0.5 if x >= 0 else -0.5))


def to_float(q: int, f: int) -> float:
    return math.nan if q == Q_BAD else q / 2.0**f


def f32_bits(x: int, f: int) -> int:
    """aoa_q_to_f32_bits: the IEEE-754 binary32 bits nearest x / 2^f (ties to even), from
    integers alone (the exact quotient rounded once); Q_BAD -> the quiet NaN 0x7FC00000."""
    if x == Q_BAD:
        return 0x7FC00000
    if x == 0:
        return 0
    sign, a = (1 << 31 if x < 0 else 0), abs(x)
    n = a.bit_length() - 1
    if n <= 23:
        m = a << (23 - n)
    else:
        sh = n - 23
        m, rem, half = a >> sh, a & ((1 << sh) - 1), 1 << (sh - 1)
        m += rem > half or (rem == half and m & 1)
        if m == 1 << 24:
            m, n = m >> 1, n + 1
    return sign | ((n + 127 - f) << 23) | (m & 0x7FFFFF)


def lp2_update(st: dict, x: int, qc: int) -> int:
    """aoa_q_lp2_update: Paparazzi's section y = b0 x + b1 x1 + b0 x2 - a0 y1 - a1 y2 (SPEC 2),
    coefficients in Q qc, state in the signal's format, the sum in 64 bits, one rounding."""
    a0, a1, b0, b1 = st["a"][0], st["a"][1], st["b"][0], st["b"][1]
    acc = b0 * x + b1 * st["i"][0] + b0 * st["i"][1] - a0 * st["o"][0] - a1 * st["o"][1]
    out = sat32(rshift(acc, qc))
    st["i"] = [x, st["i"][0]]
    st["o"] = [out, st["o"][0]]
    return out


# ---- the formats of a profile ----

def formats(params) -> dict:
    """The Q-formats of the fixed core of this profile, with the ranges they come from and the
    checks that its products stay inside int64; ValueError naming the problem otherwise."""
    from codegen.derived import derived
    from codegen.schema import signal_ranges
    rng = signal_ranges(params)
    q_real = min(frac_bits(*rng[k][:2]) for k in REAL_RANGES)
    q_rpm, q_rew = frac_bits(*rng["rpm"][:2]), frac_bits(*rng["reward"][:2])
    filt = {}
    for sig, kind in FILTER_SIGNALS:
        lo, hi, _ = rng[kind]
        filt[sig] = frac_bits(-(hi - lo), hi - lo)  # the filter runs on x - x0
        own = q_rpm if kind == "rpm" else q_real
        if filt[sig] < own:
            raise ValueError(f"filter signal {sig}: its deviation range {hi - lo:g} needs Q{filt[sig]}, coarser "
                             f"than its input's Q{own}; narrow codegen.schema.signal_ranges['{kind}']")
    coefs = [abs(sec[c]) for sec in derived(params)["lp4"] for c in ("a0", "a1", "b0", "b1")]
    q_coef = frac_bits(-max(coefs), max(coefs), headroom=0)
    q_km = frac_bits(*rng["k_over_m"][:2])
    q_om2 = frac_bits(*rng["omega2_sum"][:2])
    # products: filter sum |b0|+|b1|+|b0|+|a0|+|a1| times a state < 2^30 and a coefficient < 2^q_coef
    fsum = max(2 * abs(s["b0"]) + abs(s["b1"]) + abs(s["a0"]) + abs(s["a1"]) for s in derived(params)["lp4"])
    checks = {"filter_sum": fsum * 2.0**30 * 2.0**q_coef, "km_times_omega2": 2.0**30 * 2.0**30,
              "rpm_squared": (2.0**30) ** 2}
    for name, v in checks.items():
        if v >= INT64_LIMIT * 2:
            raise ValueError(f"fixed core: the {name} product reaches {v:.3g} >= 2^63; lower a format in "
                             "codegen.fixedpoint.formats")
    if q_km + q_om2 - q_real < 1 or 2 * q_rpm - q_om2 < 1:
        raise ValueError("fixed core: k/m times sum omega^2 needs a right shift; widen codegen.schema "
                         "signal_ranges['k_over_m'] or ['omega2_sum']")
    format_of = {k: q_real for k in REAL_RANGES}
    format_of.update({"k_over_m": q_km, "omega2_sum": q_om2, "rpm": q_rpm, "reward": q_rew})
    return {"real": q_real, "rpm": q_rpm, "reward": q_rew, "filter": filt, "format_of": format_of, "coef": q_coef, "k_over_m": q_km, "omega2": q_om2,
            "ranges": {k: {"lo": lo, "hi": hi, "unit": u} for k, (lo, hi, u) in rng.items()},
            "int64_bounds": {k: math.log2(v) for k, v in checks.items()}}


def hash_format(alias: str, f: dict) -> int:
    """The format a real tunable has in the fixed core (its configuration hash hashes that int32)."""
    if alias == "AOA_K_OVER_M":
        return f["k_over_m"]
    if alias.startswith("AOA_LP4_"):
        return f["coef"]
    if alias.startswith("AOA_REWARD_") and alias != "AOA_REWARD_SAVE_SCALE":
        return f["reward"]
    return f["real"]


def tunable_errors(params, f: dict) -> dict[str, dict]:
    """Every real tunable of the core in its format (hash_format): its value, format, the fixed
    value's error and whether it saturates (SIGNAL_MAX does on purpose: any value is inside it)."""
    from codegen.module_config import core_defines
    out = {}
    for d in core_defines(params):
        if d.ctype != "aoa_real":
            continue
        v, fq = float(d.doc_value), hash_format(d.alias, f)
        q = q_of(v, fq)
        out[d.alias] = {"value": v, "format": fq, "fixed": q, "error": q / 2.0**fq - v,
                        "saturated": abs(q) == INT32_MAX}
    return out


def report(params) -> dict:
    """The formats as the JSON report (python -m codegen.fixedpoint)."""
    f = formats(params)
    f["lsb"] = {"real": 2.0**-f["real"], "rpm": 2.0**-f["rpm"], "reward": 2.0**-f["reward"], "k_over_m": 2.0**-f["k_over_m"], "omega2": 2.0**-f["omega2"],
                "coef": 2.0**-f["coef"], **{f"filter_{k}": 2.0**-v for k, v in f["filter"].items()}}
    f["tunables"] = tunable_errors(params, f)
    f["profile"] = str(params.vehicle.name)
    return f


def main(argv=None) -> int:
    """python -m codegen.fixedpoint [--params NAME]: the fixed core's Q-formats as JSON."""
    from codegen.schema import CommandParser, add_profile_arguments, profile_from_args
    ap = CommandParser(prog="python -m codegen.fixedpoint",
                       description="Print the Q-formats of the fixed-point core (codegen --numeric fixed) of a "
                                   "profile as JSON: ranges, fraction bits, LSBs, the tunables' rounding.")
    add_profile_arguments(ap)
    ap.add_argument("--out", help="write the JSON here instead of stdout")
    a = ap.parse_args(argv)
    text = json.dumps(report(profile_from_args(a)), indent=1, sort_keys=True) + "\n"
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    from codegen.schema import run_command
    sys.exit(run_command(main, sys.argv[1:]))
