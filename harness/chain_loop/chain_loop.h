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

/* faults injected into the sensor struct after the glue (bench/bench_safety_soak.py --chain full),
   kinds as harness.chain_loop.FAULTS; the caller starts one by setting kind and left, each tick
   applies it and counts left down to 0 (kind 0 again). Paparazzi's own loop keeps the true INS. */
enum {
  AOA_FAULT_NONE, AOA_FAULT_NAN_ACCEL, AOA_FAULT_FROZEN, AOA_FAULT_JUMP, AOA_FAULT_HUGE_JUMP,
  AOA_FAULT_RPM_ZERO, AOA_FAULT_NO_FIX, AOA_N_FAULTS
};

typedef struct {
  int64_t *kind;     /* n: the fault on vehicle i */
  int64_t *left;     /* n: ticks it still lasts */
  double *value;     /* 2n: JUMP step (m), HUGE_JUMP height (m); FROZEN: NaN, then the held z, vz */
  double *z_min;     /* n * AOA_N_FAULTS: lowest true height after a tick with that fault active */
  int64_t *contacts; /* n: ticks ending with the true height <= 0 (ground contact) */
} aoa_chain_faults_t;

typedef struct {
  long n;
  void **gen;                 /* n: bitgen_t * of each vehicle's sensor-noise generator */
  int64_t mode_of_command[4]; /* AOA_CMD_* -> plant mode (sim.plant.MODE_OF_COMMAND) */
  aoa_chain_faults_t *faults; /* NULL: no faults, nothing counted (the loop is then bit-identical) */
} aoa_chain_t;

void aoa_chain_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                   const aoa_chain_t *b, long ticks);

#endif /* AOA_CHAIN_LOOP_H */
