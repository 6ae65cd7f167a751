/* Paparazzi API declarations (sw/airborne/modules/core/abi_common.h); only what the glue uses. */
#ifndef ABI_COMMON_H
#define ABI_COMMON_H

#include "std.h"

/** Broadcast address: bind to messages from every sender */
#define ABI_BROADCAST 255

/** Generic callback definition */
typedef void (*abi_callback)(void);

/** Event structure to store callbacks in a linked list */
struct abi_struct {
  uint8_t id;
  abi_callback cb;
  struct abi_struct *next;
};
typedef struct abi_struct abi_event;

#endif /* ABI_COMMON_H */
