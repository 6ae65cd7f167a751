/*
 * engine.h -- the closed-loop engine: many ticks of many vehicles, each the generated core
 * (aoa_step) flying a world, in one C call (sim/engine.py is its Python handle).
 *
 * Two worlds, per vehicle and tick, vehicle after vehicle (they never interact, so one
 * vehicle's ticks run back to back while its state stays in cache):
 *
 *   AOA_WORLD_PAPER (the paper's simulator, section V.A): one standard normal from the vehicle's
 *     numpy bit generator (the one Generator.standard_normal uses) through the Butterworth2 of
 *     sim/noise.py as scipy's lfilter computes it, mean + sigma * y; the sensors z (the start
 *     height outside an episode), vz, acc_z (logged only), f_ext_inject = float(f_ext + noise) from the
 *     plant (sim/cplant/plant.h, Eq 18); aoa_step (paper mode); the command to cplant_step_one (and
 *     with hover_z the HOVER set-point, as Paparazzi's guidance_v_set_z). cplant_step_one replays
 *     the plant's descent memo while a vehicle follows the flight plan's descent from the start
 *     point (harness/batch/cloop.py builds it; the same bits, about a third less time).
 *   AOA_WORLD_CHAIN (the full chain, docs/fullchain.md): CFULL_N_NOISE standard normals from the
 *     vehicle's generator (times scale[i] when scale is set), cfull_sense_one (sensors of the true
 *     vehicle), the sensor struct filled as airflow_oa.c does (chain_glue.h; with a ceiling or wall
 *     task its distance and rate by chain_task.h), aoa_step (estimate mode: the core's own Eq 10 /
 *     Eq 12), the command (on the task's axis) to cfull_step_one (Paparazzi's loop on the INS, the
 *     true vehicle in its world: fc->world's wrench, chainworld.h, the HOVER set-point).
 *
 * Options of the one loop (NULL: off, and the loop is bit-identical to one without them):
 *   episodes: the batch trainer's decision logs and episode ends (harness/batch/trainer.py):
 *     a decision (state >= 0) -> code state*9 + column*3 + explore, z, tick; a live vehicle whose
 *     core entered RETURN ends its episode (ready, crashed, ep_ticks); the paper world of a vehicle
     between episodes (not live: its core reads the start height) stands still, no plant tick and
     no noise drawn (its next episode's start resets both); a vehicle waiting for its
 *     next policy (not live, WAIT_POLICY, none pending) is skipped until the next round sends one
 *     (nothing can change there but its tick counter and its world, which the next episode's
 *     start resets; the full chain: time stands still for it).
 *   faults: sensor faults injected into the sensor struct after the glue (full chain), kinds
 *     AOA_FAULT_*; the caller starts one by setting kind and left, each tick applies it and counts
 *     left down to 0 (kind 0 again); the true height (a task's true distance) seen under it is
 *     recorded after the tick.
 *   active: vehicles with active[i] = 0 are skipped.
 *   the caller's actor (the core's hook, aoa_core.h aoa_step_act; switched on per vehicle by
 *     m[i].hook.on = 1): a vehicle whose core stops at a decision (hook.wait) stops there, before
 *     its world's tick; aoa_engine_act(..., i, action) gives the core the action (an Action code:
 *     no-action, save, hover), ends that tick (log, the world's tick) and returns 0 (-1: vehicle i
 *     waits for no action, or a bad code); the next aoa_engine_run goes on from the next tick.
 *
 * sim/reference.py is this loop in Python, line for line (the test oracle: tests/test_reference.py
 * checks the same bits in every tick of both worlds, with and without the options).
 */
#ifndef AOA_ENGINE_H
#define AOA_ENGINE_H

#include <stdint.h>

enum { AOA_WORLD_PAPER, AOA_WORLD_CHAIN };

enum {
  AOA_FAULT_NONE, AOA_FAULT_NAN_ACCEL, AOA_FAULT_FROZEN, AOA_FAULT_JUMP, AOA_FAULT_HUGE_JUMP,
  AOA_FAULT_RPM_ZERO, AOA_FAULT_NO_FIX, AOA_FAULT_DRIFT, AOA_FAULT_BIAS, AOA_FAULT_ONE_ROTOR_DOUBLE,
  AOA_N_FAULTS
};

typedef struct {
  int64_t *kind;     /* n: the fault on vehicle i */
  int64_t *left;     /* n: ticks it still lasts */
  double *value;     /* 2n: JUMP step (m), HUGE_JUMP height (m); FROZEN: NaN, then the held z, vz;
                        DRIFT: height change per tick (m) and the offset so far (0 at the start: the
                        height reads z + value[0] * ticks since the start); BIAS: offset (m);
                        ONE_ROTOR_DOUBLE: the rotor (0..3) whose rpm reads doubled */
  double *z_min;     /* n * AOA_N_FAULTS: lowest true height after a tick with that fault active */
  int64_t *contacts; /* n: ticks ending with the true height <= 0 (ground contact) */
} aoa_faults_t;

typedef struct {
  long cap;                /* decisions a vehicle's log holds */
  int32_t phase_end;       /* core phase that ends an episode (Phase.RETURN) */
  int32_t phase_wait;      /* core phase waiting for a policy (Phase.WAIT_POLICY) */
  int32_t action_aborted;  /* action code of a crash (Action.ABORTED) */
  int8_t code_to_index[5]; /* action code -> Q column, -1 no decision (codegen.protocol.CODE_TO_INDEX) */
  uint8_t *live;           /* 1 while the vehicle's episode runs */
  uint8_t *ready;          /* set when its episode ends (read by the learning round) */
  uint8_t *crashed;        /* the episode ended in a crash */
  int64_t *ndec;           /* decisions logged in the episode */
  int16_t *codes;          /* n x cap */
  float *decision_z;       /* n x cap: sensor height at each decision */
  int32_t *decision_tick;  /* n x cap: episode tick of each decision, or NULL */
  float *tick_z;           /* n x cap: sensor height of each episode tick, or NULL */
  float *tick_fext;        /* n x cap: the core's state signal (state_sig: f_ext_z by default) of each episode tick, or NULL */
  float *fext_end;         /* n: the state signal at the tick that ended the episode, or NULL (with tick_fext) */
  int64_t *ep_ticks;       /* ticks of the episode that ended */
  float *z_end;            /* n: sensor height at its last tick */
  int64_t agent_ticks;     /* += ticks of every episode that ends */
  int64_t overflow;        /* decisions that did not fit in cap (must stay 0) */
  int64_t bad_action;      /* decisions with an action other than 1..3 (must stay 0) */
} aoa_episodes_t;

typedef struct {
  long n;                      /* vehicles */
  int32_t world;               /* AOA_WORLD_* */
  int64_t mode_of_command[4];  /* AOA_CMD_* -> plant mode (sim.plant.MODE_OF_COMMAND) */
  void **gen;                  /* n: bitgen_t * of each vehicle's noise generator */
  /* paper world (sim/noise.py): y = b0 x + z0; z0 = z1 + b1 x - a1 y; z1 = b2 x - a2 y */
  double start;                /* height a vehicle outside its episode sees (teleported back) */
  double nb[3], na[3];         /* lfilter's b and a (a[0] = 1) */
  double noise_mean;
  double *nz;                  /* n x 2: filter state */
  const double *sigma;         /* n: unfiltered noise std */
  int32_t hover_z;             /* 1: a HOVER command holds the core's z_sp (the drone flies back), 0: the
                                  height HOVER was entered at (the trainer teleports its vehicles back) */
  /* full chain */
  const double *scale;         /* n: factor on the vehicle's sensor normals, or NULL (none) */
  struct aoa_task *task;       /* a ceiling or wall task's glue (chain_task.h), or NULL: the ground's height */
  /* options */
  const uint8_t *active;       /* n, or NULL (every vehicle) */
  aoa_episodes_t *episodes;    /* or NULL */
  aoa_faults_t *faults;        /* or NULL */
} aoa_engine_t;

/* `ticks` ticks of every active vehicle; m, in, cmd: n core instances with their sensor and command
   records; pl: the plant of n vehicles (the paper world's, or the full chain's true vehicles);
   fc: the full chain (NULL in the paper world) */
void aoa_engine_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                    aoa_engine_t *e, long ticks);

/* the caller's action for vehicle i, stopped at a decision (see "the caller's actor" above) */
int aoa_engine_act(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl, aoa_engine_t *e,
                   long i, int32_t action);

#endif /* AOA_ENGINE_H */
