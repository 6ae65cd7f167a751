/* Paparazzi API declarations (sw/airborne/modules/gps/gps.h); only what the glue uses.
 * A motion-capture system feeds Paparazzi through the GPS interface (gps_datalink);
 * the fix is dropped when its messages stop, so GpsFixValid() tells a fresh position. */
#ifndef GPS_H
#define GPS_H

#include "std.h"

#define GPS_FIX_NONE 0x00  ///< No GPS fix
#define GPS_FIX_3D   0x03  ///< 3D GPS fix

/// The fields of Paparazzi's struct GpsState that the glue reads.
struct GpsState {
  uint8_t fix;                ///< status of fix
  uint32_t last_3dfix_ticks;  ///< cpu time ticks at last valid 3D fix
  uint32_t last_3dfix_time;   ///< cpu time in sec at last valid 3D fix
};

extern struct GpsState gps;

#define GpsFixValid() (gps.fix >= GPS_FIX_3D)

#endif /* GPS_H */
