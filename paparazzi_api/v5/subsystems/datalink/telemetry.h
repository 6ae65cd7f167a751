/* Paparazzi 5.x API declarations (sw/airborne/subsystems/datalink/telemetry.h); only what the glue
 * uses. register_periodic_telemetry and struct periodic_telemetry are as in master. */
#ifndef TELEMETRY_H
#define TELEMETRY_H

#include "std.h"
#include "modules/datalink/telemetry_common.h"
#include "subsystems/datalink/downlink.h"

extern struct periodic_telemetry pprz_telemetry;
#ifndef DefaultPeriodic
#define DefaultPeriodic (&pprz_telemetry)
#endif

#endif /* TELEMETRY_H */
