/* Paparazzi 5.x API declarations (sw/airborne/firmwares/rotorcraft/guidance/guidance_v.h); only
 * what the glue uses: the mode is the global guidance_v_mode, and GUIDED set-points go through
 * guidance_v_set_guided_z/vz/th (true if accepted, i.e. in GUIDANCE_V_MODE_GUIDED). */
#ifndef GUIDANCE_V_H
#define GUIDANCE_V_H

#include "std.h"

#define GUIDANCE_V_MODE_KILL      0
#define GUIDANCE_V_MODE_RC_DIRECT 1
#define GUIDANCE_V_MODE_RC_CLIMB  2
#define GUIDANCE_V_MODE_CLIMB     3
#define GUIDANCE_V_MODE_HOVER     4
#define GUIDANCE_V_MODE_NAV       5
#define GUIDANCE_V_MODE_MODULE    6
#define GUIDANCE_V_MODE_FLIP      7
#define GUIDANCE_V_MODE_GUIDED    8

extern uint8_t guidance_v_mode;

extern void guidance_v_mode_changed(uint8_t new_mode);
extern bool guidance_v_set_guided_z(float z);
extern bool guidance_v_set_guided_vz(float vz);
extern bool guidance_v_set_guided_th(float th);

#endif /* GUIDANCE_V_H */
