/* Paparazzi API declarations (sw/airborne/math/pprz_algebra_float.h); only what the glue uses. */
#ifndef PPRZ_ALGEBRA_FLOAT_H
#define PPRZ_ALGEBRA_FLOAT_H

#include "std.h"

struct FloatVect3 {
  float x;
  float y;
  float z;
};

/** rotation matrix, row major */
struct FloatRMat {
  float m[3 * 3];
};

/** euler angles, rad */
struct FloatEulers {
  float phi;
  float theta;
  float psi;
};

/** angular rates, rad/s */
struct FloatRates {
  float p;
  float q;
  float r;
};

#define FLOAT_VECT3_ZERO(_v) { (_v).x = 0.f; (_v).y = 0.f; (_v).z = 0.f; }

/** vb = m_a2b * va */
extern void float_rmat_vmult(struct FloatVect3 *vb, struct FloatRMat *m_a2b, struct FloatVect3 *va);

#endif /* PPRZ_ALGEBRA_FLOAT_H */
