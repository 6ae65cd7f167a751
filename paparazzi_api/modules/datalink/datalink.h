/* Paparazzi API declarations (sw/airborne/modules/datalink/datalink.h); only what the glue uses.
 * pprzlink/dl_protocol.h is generated from the messages (datalink class). */
#ifndef DATALINK_H
#define DATALINK_H

#include "std.h"
#include "pprzlink/dl_protocol.h"

#define MSG_SIZE 256
extern uint8_t dl_buffer[MSG_SIZE];

#endif /* DATALINK_H */
