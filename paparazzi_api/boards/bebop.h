/* Paparazzi API declarations (sw/airborne/boards/bebop.h); only what the glue uses. The Bebop
 * board makefile passes BOARD_CONFIG="boards/bebop.h" (never -DBOARD_BEBOP): this header is
 * where BOARD_BEBOP comes from. */
#ifndef CONFIG_BEBOP
#define CONFIG_BEBOP

#define BOARD_BEBOP

#include "std.h"

/* Default actuators driver */
#define DEFAULT_ACTUATORS "boards/bebop/actuators.h"

#endif /* CONFIG_BEBOP */
