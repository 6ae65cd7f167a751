/* Paparazzi API declarations (sw/airborne/modules/datalink/telemetry_common.h); only what the glue uses. */
#ifndef TELEMETRY_COMMON_H
#define TELEMETRY_COMMON_H

#include <inttypes.h>
#include "std.h"
#include "pprzlink/pprzlink_device.h"
#include "pprzlink/pprzlink_transport.h"
#include "pprzlink/messages.h"

/** Telemetry callback definition */
typedef void (*telemetry_cb)(struct transport_tx *trans, struct link_device *dev);

/** Periodic telemetry structure (filled by the generated periodic_telemetry.h) */
struct periodic_telemetry {
  uint8_t nb;
  void *cbs;
};

/** Register a telemetry callback function.
 * @param _pt periodic telemetry structure to register
 * @param _id message ID (use PPRZ_MSG_ID_<message_name> define)
 * @param _cb callback function, called according to telemetry mode and specified period
 * @return -1 on failure to register, index of callback otherwise */
#if PERIODIC_TELEMETRY
extern int8_t register_periodic_telemetry(struct periodic_telemetry *_pt, uint8_t _id, telemetry_cb _cb);
#else
static inline int8_t register_periodic_telemetry(struct periodic_telemetry *_pt UNUSED, uint8_t _id UNUSED,
    telemetry_cb _cb UNUSED) { return -1; }
#endif

#endif /* TELEMETRY_COMMON_H */
