/* Paparazzi 5.x API declarations (sw/airborne/subsystems/datalink/downlink.h); only what the glue uses. */
#ifndef DOWNLINK_H
#define DOWNLINK_H

#include "generated/airframe.h"
#include "pprzlink/messages.h"
#include "subsystems/datalink/datalink.h"
#include "modules/datalink/pprz_dl.h"  /* struct pprz_transport pprz_tp (same declaration) */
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
