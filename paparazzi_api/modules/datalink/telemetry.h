/* Paparazzi API declarations (sw/airborne/modules/datalink/telemetry.h); only what the glue uses. */
#ifndef TELEMETRY_H
#define TELEMETRY_H

#include "std.h"
#include "modules/datalink/telemetry_common.h"
#include "modules/datalink/downlink.h"

/** Global telemetry structure */
extern struct periodic_telemetry pprz_telemetry;

/** Set default periodic telemetry */
#ifndef DefaultPeriodic
#define DefaultPeriodic (&pprz_telemetry)
#endif

#endif /* TELEMETRY_H */
