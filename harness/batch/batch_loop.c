/*
 * batch_loop.c -- see batch_loop.h. Each step mirrors a line of BatchTrainer.tick.
 *
 * From codegen/protocol.py, as macros of the build (harness/batch/cloop.py): AOA_BATCH_N_FLAGS
 * (len(Explore)), AOA_BATCH_SAVE and AOA_BATCH_HOVER (Column.SAVE, Column.HOVER). A decision is
 * stored as protocol.decision_code: (state * AOA_N_ACTIONS + column) * AOA_BATCH_N_FLAGS + flag.
 */
#include "numpy/random/distributions.h"

#include "aoa_core.h"
#include "plant.h"
#include "fullchain.h"
#include "batch_loop.h"
#include "chain_glue.h"

/* one noise sample: scipy.signal.lfilter's direct form II transposed, then * sigma + mean */
static inline double noise_step(const aoa_batch_t *b, bitgen_t *g, double *z, double sigma)
{
  double x = random_standard_normal(g);
  double y = z[0] + b->nb[0] * x;
  z[0] = z[1] + x * b->nb[1] - y * b->na[1];
  z[1] = x * b->nb[2] - y * b->na[2];
  return y * sigma + b->noise_mean;
}

/* after aoa_step of slot i: its decision into the log, the tick's height and state signal
   (keep_logs), the end of its episode (RETURN) */
static inline void log_tick(aoa_batch_t *b, long i, const aoa_t *mi, const aoa_sensors_t *si)
{
  if (mi->state >= 0) {
    const int64_t k = b->ndec[i];
    if (mi->action < 0 || mi->action > 4 || b->code_to_index[mi->action] < 0) {
      b->bad_action++;      /* a decision must be no-action, save or hover */
    } else if (k < b->cap) {
      const long pos = i * b->cap + (long)k;
      b->codes[pos] = (int16_t)((mi->state * AOA_N_ACTIONS + b->code_to_index[mi->action]) * AOA_BATCH_N_FLAGS
                                + mi->explore);
      b->decision_z[pos] = si->z;
      if (b->decision_tick) {
        b->decision_tick[pos] = (int32_t)mi->ep_tick - 1;
      }
      b->ndec[i] = k + 1;
    } else {
      b->overflow++;
    }
  }
  if (b->tick_z && b->live[i] && mi->phase != b->phase_end) {
    b->tick_z[i * b->cap + (long)mi->ep_tick - 1] = si->z;
    if (b->tick_fext) {
      b->tick_fext[i * b->cap + (long)mi->ep_tick - 1] = (float)mi->f_ext_z;
    }
  }
  if (b->live[i] && mi->phase == b->phase_end) {
    b->live[i] = 0;
    b->ready[i] = 1;
    b->crashed[i] = mi->action == b->action_aborted;
    b->ep_ticks[i] = mi->ep_tick;
    b->z_end[i] = si->z;
    if (b->fext_end) {
      b->fext_end[i] = (float)mi->f_ext_z;
    }
    b->agent_ticks += mi->ep_tick;
  }
}

void aoa_batch_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cplant_t *pl, aoa_batch_t *b,
                   long ticks)
{
  const cplant_in_t thr = {(const char *)&cmd[0].throttle, (long)sizeof(aoa_command_t), 1};
  long t, i;
  for (i = 0; i < b->n; i++) {
    aoa_t *mi = &m[i];
    aoa_sensors_t *si = &in[i];
    aoa_command_t *ci = &cmd[i];
    bitgen_t *g = (bitgen_t *)b->gen[i];
    double *nz = &b->nz[2 * i];
    const double sigma = b->sigma[i];
    if (!b->active[i]) {
      continue;
    }
    for (t = 0; t < ticks; t++) {
      if (!b->live[i] && mi->phase == b->phase_wait && !mi->has_pending) {
        break;                  /* waits for the next round (see batch_loop.h) */
      }
      const double noise = noise_step(b, g, nz, sigma);
      si->z = (aoa_real)(b->live[i] ? pl->z[i] : b->start);
      si->vz = (aoa_real)pl->vz[i];
      si->f_ext_inject = (aoa_real)(pl->f_ext[i] + noise);
      aoa_step(mi, si, ci);
      log_tick(b, i, mi, si);
      cplant_step_one(pl, i, b->cmd_to_plant[ci->mode], ci->vz_sp, &thr);
    }
  }
}

void aoa_batch_chain_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                         aoa_batch_t *b, long ticks)
{
  const cplant_in_t thr = {(const char *)&cmd[0].throttle, (long)sizeof(aoa_command_t), 1};
  double nz[CFULL_N_NOISE];
  long t, i;
  int k;
  for (i = 0; i < b->n; i++) {
    aoa_t *mi = &m[i];
    aoa_sensors_t *si = &in[i];
    aoa_command_t *ci = &cmd[i];
    bitgen_t *g = (bitgen_t *)b->gen[i];
    const double scale = b->chain_scale[i];
    if (!b->active[i]) {
      continue;
    }
    for (t = 0; t < ticks; t++) {
      if (!b->live[i] && mi->phase == b->phase_wait && !mi->has_pending) {
        break;                  /* waits for the next round */
      }
      for (k = 0; k < CFULL_N_NOISE; k++) {
        nz[k] = random_standard_normal(g) * scale;
      }
      cfull_sense_one(fc, pl, i, nz);
      aoa_chain_glue(fc, i, si);
      aoa_step(mi, si, ci);
      log_tick(b, i, mi, si);
      cfull_step_one(fc, pl, i, b->cmd_to_plant[ci->mode], (double)ci->vz_sp, &thr, (double)ci->z_sp, 1);
    }
  }
}

/* Eq 20 of one decision, operation for operation as sim/rewards.py action_reward */
static inline double action_reward(const aoa_rewards_t *rw, double z, int64_t a)
{
  const int low = z <= rw->z_ge;
  double frac = (rw->z_ge - z) * rw->inv_span;
  double save, other;
  frac = frac > 0.0 ? frac : 0.0;
  frac = frac < 1.0 ? frac : 1.0;
  save = low ? rw->save_low * frac : rw->save_high;
  other = (low ? rw->hover_low : rw->hover_high) * (double)(a == AOA_BATCH_HOVER);   /* -0.0 for no-action */
  return a == AOA_BATCH_SAVE ? save : other;
}

/* decision j of slot i: state, Q column and reward (the crash penalty on the last one) */
static inline void decision(const aoa_batch_t *b, const aoa_rewards_t *rw, long i, int64_t j, int64_t n,
                            int64_t *s, int64_t *a, double *r)
{
  const long pos = i * b->cap + (long)j;
  const int64_t code = b->codes[pos];
  *s = code / (AOA_N_ACTIONS * AOA_BATCH_N_FLAGS);
  *a = (code / AOA_BATCH_N_FLAGS) % AOA_N_ACTIONS;
  *r = action_reward(rw, (double)b->decision_z[pos], *a);
  if (j == n - 1 && b->crashed[i]) {
    *r = *r + rw->crash;
  }
}

void aoa_batch_steps(const aoa_batch_t *b, const aoa_rewards_t *rw, const int64_t *slots, long k, long w,
                     int64_t *S, int64_t *A, double *R, int64_t *rep, int64_t *ng, int64_t *X)
{
  long row, c;
  const int fill = S != 0;   /* S == NULL: count the steps only (ng) */
  for (row = 0; row < k; row++) {
    const long i = (long)slots[row];
    const int64_t n = b->ndec[i];
    const long o = fill ? row * w : 0;
    int64_t *Sr = S + o, *Ar = A + o, *repr = rep + o, *Xr = X + o;
    double *Rr = R + o;
    int64_t j, g = -1, s = 0, a = 0, s1 = 0, a1 = 0, x = 0, x1 = 0;
    double r = 0.0, r1 = 0.0;
    int self_prev = 0;
    if (n > 0) {
      decision(b, rw, i, 0, n, &s, &a, &r);
      x = b->codes[i * b->cap] % AOA_BATCH_N_FLAGS;   /* exploration flag */
    }
    for (j = 0; j < n; j++) {
      int self = 0;
      if (j + 1 < n) {
        decision(b, rw, i, j + 1, n, &s1, &a1, &r1);
        x1 = b->codes[i * b->cap + (long)(j + 1)] % AOA_BATCH_N_FLAGS;
        self = s1 == s && a1 == a && x1 == x && r == 0.0;   /* (s, a, 0) -> s, same flag: a self-transition */
      }
      if (!(j >= 1 && self && self_prev)) {      /* a new step, else one more repeat */
        g++;
        if (fill) {
          Sr[g] = s;
          Ar[g] = a;
          Rr[g] = r;
          Xr[g] = x;
          repr[g] = 1;
        }
      } else if (fill) {
        repr[g]++;
      }
      self_prev = self;
      s = s1;
      a = a1;
      r = r1;
      x = x1;
    }
    ng[row] = g + 1;
    for (c = (long)(g + 1); fill && c < w; c++) {
      Sr[c] = 0;
      Ar[c] = 0;
      Rr[c] = 0.0;
      Xr[c] = 0;
      repr[c] = 1;
    }
  }
}
