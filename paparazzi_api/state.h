/* Paparazzi API declarations (sw/airborne/state.h); only what the glue uses.
 * In Paparazzi these are static inline functions on the global `state`;
 * here they are prototypes with the same names and types. */
#ifndef STATE_H
#define STATE_H

#include "std.h"
#include "math/pprz_algebra_float.h"
#include "math/pprz_geodetic_float.h"

/// The global state of the vehicle (struct State in Paparazzi; its members are not used here).
struct State;
extern struct State state;

/// Test if local coordinates are valid.
extern bool stateIsLocalCoordinateValid(void);
/// Get position in local ENU coordinates (float).
extern struct EnuCoor_f *stateGetPositionEnu_f(void);
/// Get ground speed in local ENU coordinates (float).
extern struct EnuCoor_f *stateGetSpeedEnu_f(void);
/// Get ground speed in local NED coordinates (float).
extern struct NedCoor_f *stateGetSpeedNed_f(void);
/// Get vehicle body attitude rotation matrix (float).
extern struct FloatRMat *stateGetNedToBodyRMat_f(void);
/// Get vehicle body attitude euler angles (float).
extern struct FloatEulers *stateGetNedToBodyEulers_f(void);
/// Get vehicle body angular rate (float).
extern struct FloatRates *stateGetBodyRates_f(void);

#endif /* STATE_H */
