/* Paparazzi 5.x API declarations (sw/airborne/subsystems/gps.h); only what the glue uses. */
#ifndef GPS_H
#define GPS_H

#include "std.h"

#define GPS_FIX_NONE 0x00
#define GPS_FIX_3D   0x03

struct GpsState {
  uint8_t fix;                ///< status of fix
  uint32_t last_3dfix_ticks;  ///< cpu time ticks at last valid 3D fix
  uint32_t last_3dfix_time;   ///< cpu time in sec at last valid 3D fix
};
extern struct GpsState gps;

#define GpsFixValid() (gps.fix >= GPS_FIX_3D)

#endif /* GPS_H */
