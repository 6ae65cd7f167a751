/*
 * batch_loop.h -- many ticks of the batch trainer in one C call (harness/batch/trainer.py).
 *
 * BatchTrainer.tick's work for `ticks` ticks, slot after slot (the slots never interact,
 * so one slot's ticks can run back to back while its state stays in cache):
 *
 *   state noise: one standard normal from the slot's numpy bit generator (the one numpy's
 *     Generator.standard_normal uses), the Butterworth2 of sim/noise.py as scipy's lfilter
 *     computes it, mean + sigma * y
 *   sensors z (start height outside an episode), vz, f_ext_inject = float(f_ext + noise)
 *   aoa_step (the generated core, paper mode)
 *   a decision (state >= 0) -> code state*9 + action_index*3 + explore, z, tick
 *   a live slot whose core entered RETURN: episode over (ready, crashed, ep_ticks)
 *   core command -> plant mode; cplant_step_one
 *
 * Slots without an agent (active = 0) are skipped, and so is a slot waiting for its next policy
 * (outside an episode, WAIT_POLICY, none pending): until the next round sends one nothing can
 * change there but the core's tick counter and the plant and noise of the slot, which the next
 * episode's start resets. The Python loop (BatchTrainer.tick with sim.noise.StateNoise) is the
 * reference; this one gives the same bits in everything an episode sees (tested).
 */
#ifndef AOA_BATCH_LOOP_H
#define AOA_BATCH_LOOP_H

#include <stdint.h>

typedef struct {
  long n;                  /* slots */
  long cap;                /* decisions a slot's log holds */
  double start;            /* height a slot outside its episode sees (teleported back) */
  int32_t phase_end;       /* core phase that ends an episode (Phase.RETURN) */
  int32_t phase_wait;      /* core phase waiting for a policy (Phase.WAIT_POLICY) */
  int32_t action_aborted;  /* action code of a crash (Action.ABORTED) */
  int64_t cmd_to_plant[4]; /* AOA_CMD_* -> plant mode (sim.plant.MODE_OF_COMMAND) */
  int8_t code_to_index[5]; /* action code -> Q column, -1 no decision (codegen.protocol.CODE_TO_INDEX) */
  /* noise (sim/noise.py): y = b0 x + z0; z0 = z1 + b1 x - a1 y; z1 = b2 x - a2 y */
  double nb[3], na[3];     /* lfilter's b and a (a[0] = 1) */
  double noise_mean;
  void **gen;              /* n: bitgen_t * of the slot's episode generator */
  double *nz;              /* n x 2: filter state */
  const double *sigma;     /* n: unfiltered noise std */
  const uint8_t *active;   /* 1: the slot has an agent */
  uint8_t *live;           /* 1 while the slot's episode runs */
  uint8_t *ready;          /* set when its episode ends (read by the learning round) */
  uint8_t *crashed;        /* the episode ended in a crash */
  int64_t *ndec;           /* decisions logged in the episode */
  int16_t *codes;          /* n x cap */
  float *decision_z;       /* n x cap: sensor height at each decision */
  int32_t *decision_tick;  /* n x cap: episode tick of each decision, or NULL */
  float *tick_z;           /* n x cap: sensor height of each episode tick, or NULL */
  float *tick_fext;        /* n x cap: the core's state signal f_ext_z of each episode tick, or NULL */
  float *fext_end;         /* n: f_ext_z at the tick that ended the episode, or NULL (with tick_fext) */
  int64_t *ep_ticks;       /* ticks of the episode that ended */
  float *z_end;            /* n: sensor height at its last tick */
  int64_t agent_ticks;     /* += ticks of every episode that ends */
  int64_t overflow;        /* decisions that did not fit in cap (must stay 0) */
  int64_t bad_action;      /* decisions with an action other than 1..3 (must stay 0) */
  const double *chain_scale; /* n: full chain: factor on the slot's sensor normals (aoa_batch_chain_run) */
} aoa_batch_t;

/* run `ticks` ticks of every active slot; m, in, cmd: n core instances with their sensor
   and command records; pl: the plant of n vehicles */
void aoa_batch_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cplant_t *pl, aoa_batch_t *b,
                   long ticks);

/* the same ticks in the full chain (BatchTrainer(chain="full")): per tick CFULL_N_NOISE standard
   normals from the slot's generator (gen[i], one stream per agent for its whole flight, drawn
   always) times chain_scale[i], cfull_sense_one, the glue (chain_glue.h), aoa_step (estimate mode:
   the core's own Eq 10 / Eq 12), the decision log and episode end as above, cfull_step_one (the
   loop on the INS, the true vehicle, the HOVER set-point). No teleport: the vehicle flies back
   (RETURN). The noise fields nb, na, noise_mean, nz, sigma are not used; a slot waiting for its
   policy is skipped as above (time stands still for it: the policy arrives at once). fc, pl:
   the chain and its true vehicles (sim/cplant/fullchain.h). */
void aoa_batch_chain_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                         aoa_batch_t *b, long ticks);

/* Eq 19, 20 (sim/rewards.py action_reward), as numpy computes them */
typedef struct {
  double z_ge, inv_span;          /* inv_span = 1 / (z_ge - z_term) */
  double save_low, save_high, hover_low, hover_high, crash;
} aoa_rewards_t;

/* the semi-Markov steps of the episodes just ended in slots[0..k-1], compressed
   (harness.batch.episode_steps with compress): row j of width w gets S, A (Q column), R, rep,
   X (exploration flag) (padding 0, 0, 0.0, 1, 0) and ng[j] steps; w >= every ng[j]. With S = NULL
   (and the other outputs but ng NULL) only ng is counted: the width the filled call needs */
void aoa_batch_steps(const aoa_batch_t *b, const aoa_rewards_t *rw, const int64_t *slots, long k, long w,
                     int64_t *S, int64_t *A, double *R, int64_t *rep, int64_t *ng, int64_t *X);

#endif /* AOA_BATCH_LOOP_H */
