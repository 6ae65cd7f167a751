/* pprzlink API declarations (pprzlink C library, pprzlink/pprzlink_device.h); only what the glue uses. */
#ifndef PPRZLINK_DEVICE_H
#define PPRZLINK_DEVICE_H

#include <stdint.h>

/** a link device (UART, UDP, ...); the real struct holds its function pointers */
struct link_device {
  void *periph;
};

#endif /* PPRZLINK_DEVICE_H */
