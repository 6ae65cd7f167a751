/* Paparazzi API declarations (sw/airborne/modules/datalink/downlink.h); only what the glue uses.
 * DOWNLINK_TRANSPORT / DOWNLINK_DEVICE come from the telemetry module's makefile
 * (a Bebop: pprz_tp over udp0). pprzlink/messages.h is generated from the messages. */
#ifndef DOWNLINK_H
#define DOWNLINK_H

#include <inttypes.h>

#include "generated/airframe.h"
#include "pprzlink/messages.h"
#include "modules/datalink/datalink.h"
#include "modules/datalink/pprz_dl.h"
#include "mcu_periph/udp.h"

#ifndef DOWNLINK_TRANSPORT
#define DOWNLINK_TRANSPORT pprz_tp
#endif
#ifndef DOWNLINK_DEVICE
#define DOWNLINK_DEVICE udp0
#endif

#ifndef DefaultChannel
#define DefaultChannel DOWNLINK_TRANSPORT
#endif

#ifndef DefaultDevice
#define DefaultDevice DOWNLINK_DEVICE
#endif

#endif /* DOWNLINK_H */
