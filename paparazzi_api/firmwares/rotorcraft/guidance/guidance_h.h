/* Paparazzi API declarations (sw/airborne/firmwares/rotorcraft/guidance/guidance_h.h, master);
 * only what the wall task's glue uses. Positions and speeds are local NED (x north, y east), the
 * heading in radians from north, clockwise. In NAV_HORIZONTAL_MODE_GUIDED (navigation.h) the
 * navigation runs guidance_h's guided loop on these set-points (guidance_h_guided_run). */
#ifndef GUIDANCE_H_H
#define GUIDANCE_H_H

#include "std.h"

/** Set horizontal position setpoint. @param x North, @param y East (local NED), in meters. */
extern void guidance_h_set_pos(float x, float y);
/** Set heading setpoint. @param heading Setpoint in radians. */
extern void guidance_h_set_heading(float heading);
/** Set horizontal velocity setpoint. @param vx North, @param vy East (local NED), in meters/second. */
extern void guidance_h_set_vel(float vx, float vy);

#endif /* GUIDANCE_H_H */
