/* Paparazzi API declarations (sw/airborne/modules/nav/waypoints.h, master); only what the glue
 * uses: a waypoint's local ENU altitude, and setting its altitude or its ENU position (float). */
#ifndef WAYPOINTS_H
#define WAYPOINTS_H

#include "std.h"
#include "math/pprz_geodetic_float.h"

extern float waypoint_get_alt(uint8_t wp_id);
extern void waypoint_set_enu(uint8_t wp_id, struct EnuCoor_f *enu);
extern void waypoint_set_alt(uint8_t wp_id, float alt);

#endif /* WAYPOINTS_H */
