/* Stand-in for the airframe header Paparazzi generates from the airframe file
 * (var/aircrafts/<AIRCRAFT>/ap/generated/airframe.h); only what the glue uses. */
#ifndef AIRFRAME_H
#define AIRFRAME_H

#ifndef AC_ID
#define AC_ID 1
#endif

#ifndef PERIODIC_FREQUENCY
#define PERIODIC_FREQUENCY 512
#endif

#endif /* AIRFRAME_H */
