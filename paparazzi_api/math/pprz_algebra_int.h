/* Paparazzi API declarations (sw/airborne/math/pprz_algebra_int.h); only what the glue uses. */
#ifndef PPRZ_ALGEBRA_INT_H
#define PPRZ_ALGEBRA_INT_H

#include "std.h"

struct Int32Vect3 {
  int32_t x;
  int32_t y;
  int32_t z;
};

#define INT32_ACCEL_FRAC 10
#define BFP_OF_REAL(_vr, _frac) ((_vr) * (1 << (_frac)))
#define FLOAT_OF_BFP(_vbfp, _frac) ((float)(_vbfp) / (1 << (_frac)))
#define ACCEL_BFP_OF_REAL(_af) BFP_OF_REAL((_af), INT32_ACCEL_FRAC)
#define ACCEL_FLOAT_OF_BFP(_ai) FLOAT_OF_BFP((_ai), INT32_ACCEL_FRAC)

#endif /* PPRZ_ALGEBRA_INT_H */
