/* Paparazzi API declarations (sw/airborne/modules/core/abi.h); only what the glue uses. */
#ifndef ABI_H
#define ABI_H

#include "modules/core/abi_common.h"
#include "generated/abi_messages.h"

#endif /* ABI_H */
