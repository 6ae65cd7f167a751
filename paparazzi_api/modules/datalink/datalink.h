/* Paparazzi API declarations (sw/airborne/modules/datalink/datalink.h, master); only what the glue
 * uses. Master defines DATALINK_MSG_SIZE (no MSG_SIZE, and dl_buffer is static in datalink.c).
 * pprzlink/dl_protocol.h is generated from the messages (datalink class). */
#ifndef DATALINK_H
#define DATALINK_H

#include "std.h"
#include "pprzlink/dl_protocol.h"

#define DATALINK_MSG_SIZE 256

#endif /* DATALINK_H */
