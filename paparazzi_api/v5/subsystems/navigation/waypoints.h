/* Paparazzi API declarations (sw/airborne/subsystems/navigation/waypoints.h, the 5.x series from
 * the waypoint_* renaming on: the same names as master's modules/nav/waypoints.h); only what the
 * glue uses. */
#ifndef WAYPOINTS_H
#define WAYPOINTS_H

#include "std.h"
#include "math/pprz_geodetic_float.h"

extern float waypoint_get_alt(uint8_t wp_id);
extern void waypoint_set_enu(uint8_t wp_id, struct EnuCoor_f *enu);
extern void waypoint_set_alt(uint8_t wp_id, float alt);

#endif /* WAYPOINTS_H */
