/* Paparazzi API declarations (sw/airborne/boards/bebop/actuators.h); only what the glue uses.
 * The real struct starts with the I2C transaction to the motor controllers and
 * holds more members; the glue reads only rpm_obs. */
#ifndef ACTUATORS_BEBOP_RAW_H_
#define ACTUATORS_BEBOP_RAW_H_

#include <stdint.h>

struct ActuatorsBebop {
  uint16_t rpm_ref[4];  ///< Reference RPM
  uint16_t rpm_obs[4];  ///< Observed RPM
};

extern struct ActuatorsBebop actuators_bebop;

#endif /* ACTUATORS_BEBOP_RAW_H_ */
