/* Paparazzi 5.x API declarations (sw/airborne/subsystems/abi.h); only what the glue uses. */
#ifndef ABI_H
#define ABI_H

#include "modules/core/abi_common.h"  /* ABI_BROADCAST, abi_event: unchanged since 5.x */
#include "generated/abi_messages.h"

#endif /* ABI_H */
