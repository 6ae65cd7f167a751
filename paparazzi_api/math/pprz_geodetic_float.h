/* Paparazzi API declarations (sw/airborne/math/pprz_geodetic_float.h); only what the glue uses. */
#ifndef PPRZ_GEODETIC_FLOAT_H
#define PPRZ_GEODETIC_FLOAT_H

#include "std.h"

/** East North Up local tangent plane, m or m/s */
struct EnuCoor_f {
  float x;  ///< east
  float y;  ///< north
  float z;  ///< up
};

/** North East Down local tangent plane, m or m/s */
struct NedCoor_f {
  float x;  ///< north
  float y;  ///< east
  float z;  ///< down
};

#endif /* PPRZ_GEODETIC_FLOAT_H */
