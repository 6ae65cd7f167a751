/* pprzlink API declarations (pprzlink C library, pprzlink/pprzlink_transport.h); only what the glue uses. */
#ifndef PPRZLINK_TRANSPORT_H
#define PPRZLINK_TRANSPORT_H

#include <stdint.h>

/** a transport (PPRZ, XBee, ...); the real struct holds its function pointers */
struct transport_tx {
  void *impl;
};

#endif /* PPRZLINK_TRANSPORT_H */
