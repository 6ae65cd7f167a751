/* Paparazzi API declarations (sw/airborne/firmwares/rotorcraft/navigation.h, master since the 2022
 * navigation rework); only what the glue uses: the navigation's vertical and horizontal modes. In
 * NAV_VERTICAL_MODE_GUIDED, guidance_v (in GUIDANCE_V_MODE_NAV) runs its guided loop on the
 * set-points of guidance_v_set_z / _vz / _th; in NAV_HORIZONTAL_MODE_GUIDED (the wall task),
 * guidance_h runs its guided loop on those of guidance_h_set_pos / _vel / _heading. */
#ifndef NAVIGATION_H
#define NAVIGATION_H

#include "std.h"

#define NAV_HORIZONTAL_MODE_WAYPOINT  0
#define NAV_HORIZONTAL_MODE_ROUTE     1
#define NAV_HORIZONTAL_MODE_CIRCLE    2
#define NAV_HORIZONTAL_MODE_ATTITUDE  3
#define NAV_HORIZONTAL_MODE_MANUAL    4
#define NAV_HORIZONTAL_MODE_GUIDED    5

#define NAV_VERTICAL_MODE_MANUAL      0
#define NAV_VERTICAL_MODE_CLIMB       1
#define NAV_VERTICAL_MODE_ALT         2
#define NAV_VERTICAL_MODE_GUIDED      3

/** the members of struct RotorcraftNavigation the glue uses (the real one holds many more) */
struct RotorcraftNavigation {
  uint8_t horizontal_mode;
  uint8_t vertical_mode;
  uint8_t setpoint_mode;
  float climb_vspeed;
  float descend_vspeed;
};

extern struct RotorcraftNavigation nav;

#endif /* NAVIGATION_H */
