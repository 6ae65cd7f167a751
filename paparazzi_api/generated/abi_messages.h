/* Stand-in for the ABI header Paparazzi generates from conf/abi.xml
 * (var/include/generated/abi_messages.h); only what the glue uses. */
#ifndef ABI_MESSAGES_H
#define ABI_MESSAGES_H

#include "modules/core/abi_common.h"
#include "math/pprz_algebra_int.h"

/** IMU_ACCEL: scaled accelerometer (specific force) in the body frame, BFP with INT32_ACCEL_FRAC */
typedef void (*abi_callbackIMU_ACCEL)(uint8_t sender_id, uint32_t stamp, struct Int32Vect3 *accel);
extern void AbiBindMsgIMU_ACCEL(uint8_t sender_id, abi_event *ev, abi_callbackIMU_ACCEL cb);

#endif /* ABI_MESSAGES_H */
