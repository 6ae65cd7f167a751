/* Paparazzi API declarations (sw/airborne/mcu_periph/udp.h); only what the glue uses. */
#ifndef MCU_PERIPH_UDP_H
#define MCU_PERIPH_UDP_H

#include "pprzlink/pprzlink_device.h"

struct udp_periph {
  struct link_device device;  ///< generic device interface
};

extern struct udp_periph udp0;

#endif /* MCU_PERIPH_UDP_H */
