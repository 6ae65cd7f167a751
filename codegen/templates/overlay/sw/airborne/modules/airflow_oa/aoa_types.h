/*
 * aoa_types.h -- numeric type and filter state of the airflow_oa core.
 * Copied by codegen (numeric = float32); do not edit.
 */
#ifndef AOA_TYPES_H
#define AOA_TYPES_H

#ifndef AOA_CDEF
#include <stdint.h>
#endif

/* the core's numeric type; a fixed-point build replaces it and the literals */
typedef float aoa_real;

/* finite test without libm: x - x is 0 for finite x, NaN for NaN and +-inf */
#define AOA_FINITE(x) (((x) - (x)) == 0.0f)

/* Paparazzi struct SecondOrderLowPass */
typedef struct {
  aoa_real a[2];  /* denominator gains a0, a1 */
  aoa_real b[2];  /* numerator gains b0, b1 (b2 = b0) */
  aoa_real i[2];  /* input history */
  aoa_real o[2];  /* output history */
} aoa_lp2_t;

/* Paparazzi Butterworth4LowPass: two sections in cascade */
typedef struct {
  aoa_lp2_t lp1;
  aoa_lp2_t lp2;
} aoa_lp4_t;

#endif /* AOA_TYPES_H */
