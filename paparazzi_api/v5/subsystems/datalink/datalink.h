/* Paparazzi 5.x API declarations (sw/airborne/subsystems/datalink/datalink.h); only what the glue
 * uses: the receive buffer is the global dl_buffer[MSG_SIZE]. */
#ifndef DATALINK_H
#define DATALINK_H

#include "std.h"
#include "pprzlink/dl_protocol.h"

#define MSG_SIZE 128
extern uint8_t dl_buffer[MSG_SIZE];

#endif /* DATALINK_H */
