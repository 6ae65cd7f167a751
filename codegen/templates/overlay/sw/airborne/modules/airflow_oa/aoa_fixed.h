/*
 * aoa_fixed.h -- fixed-point primitives of the integer-only core (AOA_FIXED 1, codegen --numeric
 * fixed). Plain C99, int32 values with 64-bit intermediates; the Python twin is codegen/fixedpoint.py
 * (bit for bit). Copied by codegen; do not edit.
 *
 * A value of format Qf is round(v 2^f); -2^31 (AOA_Q_BAD) is an unknown value (the float core's
 * NaN), every result saturates to +-(2^31 - 1) instead of overflowing.
 */
#ifndef AOA_FIXED_H
#define AOA_FIXED_H

#ifndef AOA_CDEF
#include <stdint.h>
#endif

#define AOA_Q_MAX 2147483647
#define AOA_Q_BAD (-2147483647 - 1)

/* a constant in Q f, folded by the compiler (no run-time float): rounded half away from 0, saturated */
#define AOA_Q_SCALE(f) ((double)(1LL << (f)))
#define AOA_Q_OF(x, f) ((int32_t)((double)(x) * AOA_Q_SCALE(f) >= 2147483647.0 ? AOA_Q_MAX : \
                        ((double)(x) * AOA_Q_SCALE(f) <= -2147483647.0 ? -AOA_Q_MAX : \
                         (int32_t)((double)(x) * AOA_Q_SCALE(f) + ((double)(x) >= 0.0 ? 0.5 : -0.5)))))

static inline int32_t aoa_q_sat(int64_t x)
{
  return x > (int64_t)AOA_Q_MAX ? AOA_Q_MAX : (x < -(int64_t)AOA_Q_MAX ? -AOA_Q_MAX : (int32_t)x);
}

/* x / 2^s rounded half up, s >= 1 (gcc's >> of a negative int64 is arithmetic) */
static inline int64_t aoa_q_rshift(int64_t x, uint32_t s)
{
  return (x + ((int64_t)1 << (s - 1u))) >> s;
}

static inline int32_t aoa_q_add(int32_t a, int32_t b)
{
  return aoa_q_sat((int64_t)a + (int64_t)b);
}

static inline int32_t aoa_q_sub(int32_t a, int32_t b)
{
  return aoa_q_sat((int64_t)a - (int64_t)b);
}

/* a b / 2^s: the product in 64 bits, one rounding, saturated */
static inline int32_t aoa_q_mul(int32_t a, int32_t b, uint32_t s)
{
  return aoa_q_sat(aoa_q_rshift((int64_t)a * (int64_t)b, s));
}

/* a value of Q from in Q to: exact to a finer format, rounded to a coarser one */
static inline int32_t aoa_q_conv(int32_t a, uint32_t from, uint32_t to)
{
  return to >= from ? aoa_q_sat((int64_t)a * ((int64_t)1 << (to - from))) : aoa_q_sat(aoa_q_rshift(a, from - to));
}

/* n / d truncated toward 0 (C's /, codegen.fixedpoint's int division), 0 < d < 2^62, |n| < 2^63:
   restoring shift-and-subtract, one quotient bit a step, so the core links no 64-bit division from
   libgcc (__aeabi_ldivmod and __divdi3: about 700 B on a Cortex-M0); Eq 10 only, during INIT */
static inline int64_t aoa_q_div(int64_t n, int64_t d)
{
  uint64_t a = n < 0 ? (uint64_t)0 - (uint64_t)n : (uint64_t)n, q = 0u, r = 0u;
  const uint64_t b = (uint64_t)d;
  int i;
  for (i = 0; i < 64; i++) {
    r = (r << 1) | (a >> 63);
    a <<= 1;
    q <<= 1;
    if (r >= b) {
      r -= b;
      q |= 1u;
    }
  }
  return n < 0 ? -(int64_t)q : (int64_t)q;
}

/* x / 2^q (Q q) as the bits of the nearest IEEE-754 binary32, ties to even, by integer operations
   only (an M0 links no soft-float helper): RL_STEPS' height and the log's z column
   (codegen.fixedpoint.f32_bits); AOA_Q_BAD -> a quiet NaN; q <= 126 keeps every result normal */
static inline uint32_t aoa_q_to_f32_bits(int32_t x, uint32_t q)
{
  const uint32_t sign = x < 0 ? 0x80000000u : 0u;
  uint32_t a = x < 0 ? 0u - (uint32_t)x : (uint32_t)x, m;
  uint32_t n = 31u;  /* the top bit of |x|: the value is 1.f 2^(n - q) */
  if (x == AOA_Q_BAD) {
    return 0x7FC00000u;
  }
  if (a == 0u) {
    return 0u;
  }
  while (!(a >> n)) {
    n--;
  }
  if (n <= 23u) {
    m = a << (23u - n);  /* exact */
  } else {
    const uint32_t sh = n - 23u, rem = a & ((1u << sh) - 1u), half = 1u << (sh - 1u);
    m = a >> sh;
    if (rem > half || (rem == half && (m & 1u))) {
      m++;  /* to nearest, ties to even */
    }
    if (m == 0x1000000u) {  /* rounded up to the next power of 2 */
      m >>= 1;
      n++;
    }
  }
  return sign | ((n + 127u - q) << 23) | (m & 0x7FFFFFu);
}

#endif /* AOA_FIXED_H */
