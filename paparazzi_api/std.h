/* Paparazzi API declarations for building the airflow_oa glue outside a Paparazzi tree.
 * Same path and names as Paparazzi master sw/include/std.h; only what the glue uses. */
#ifndef STD_H
#define STD_H

#include <inttypes.h>
#include <stdbool.h>
#include <stdint.h>

#ifndef FALSE
#define FALSE 0
#endif
#ifndef TRUE
#define TRUE (!FALSE)
#endif

#ifndef UNUSED
#define UNUSED __attribute__((unused))
#endif

#endif /* STD_H */
