/* Stand-in for the ABI header Paparazzi 5.x generates from conf/abi.xml, where the scaled
 * accelerometer message is IMU_ACCEL_INT32 (stamp, struct Int32Vect3 *); only what the glue uses. */
#ifndef ABI_MESSAGES_H
#define ABI_MESSAGES_H

#include "modules/core/abi_common.h"
#include "math/pprz_algebra_int.h"

typedef void (*abi_callbackIMU_ACCEL_INT32)(uint8_t sender_id, uint32_t stamp, struct Int32Vect3 *accel);
extern void AbiBindMsgIMU_ACCEL_INT32(uint8_t sender_id, abi_event *ev, abi_callbackIMU_ACCEL_INT32 cb);

#endif /* ABI_MESSAGES_H */
