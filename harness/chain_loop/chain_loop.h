/*
 * chain_loop.h -- many full-chain ticks of many vehicles in one C call (harness/chain_loop.py).
 *
 * harness.fullchain.ChainFlight.tick for `ticks` ticks, vehicle after vehicle (they never
 * interact): CFULL_N_NOISE standard normals from the vehicle's numpy bit generator (the ones
 * Generator.standard_normal draws), cfull_sense_one, the sensor struct filled as
 * sim.fullchain.FullChain.glue (airflow_oa.c's conversions), aoa_step (the generated core,
 * estimate mode), the command to cfull_step_one. Same bits as the Python loop (tested).
 */
#ifndef AOA_CHAIN_LOOP_H
#define AOA_CHAIN_LOOP_H

#include <stdint.h>

typedef struct {
  long n;
  void **gen;                 /* n: bitgen_t * of each vehicle's sensor-noise generator */
  int64_t mode_of_command[4]; /* AOA_CMD_* -> plant mode (sim.plant.MODE_OF_COMMAND) */
} aoa_chain_t;

void aoa_chain_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                   const aoa_chain_t *b, long ticks);

#endif /* AOA_CHAIN_LOOP_H */
