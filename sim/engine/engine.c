/*
 * engine.c -- see engine.h. Each step mirrors a line of the Python reference loop, sim/reference.py
 * (Reference.run: its paper and chain worlds).
 *
 * AOA_N_EXPLORE_FLAGS (len(codegen.protocol.Explore)) is a macro of the build (sim/extension.py).
 */
#include "numpy/random/distributions.h" /* first: it includes Python.h */
#include <math.h>

#include "aoa_core.h"
#include "plant.h"
#include "fullchain.h"
#include "chain_task.h"
#include "engine.h"
#include "chain_glue.h"

/* a sensor value as the core reads it, and back (aoa_types.h; identities in the float core) */
#define AOA_IN(x) aoa_real_from_float((float)(x))
#define AOA_OUT(x) aoa_real_to_float(x)

/* one noise sample: scipy.signal.lfilter's direct form II transposed, then * sigma + mean */
static inline double noise_step(const aoa_engine_t *e, bitgen_t *g, double *z, double sigma)
{
  double x = random_standard_normal(g);
  double y = z[0] + e->nb[0] * x;
  z[0] = z[1] + x * e->nb[1] - y * e->na[1];
  z[1] = x * e->nb[2] - y * e->na[2];
  return y * sigma + e->noise_mean;
}

/* after aoa_step of vehicle i: its decision into the log, the tick's height and state signal
   (tick_z), the end of its episode (RETURN) */
static inline void log_tick(aoa_episodes_t *b, long i, const aoa_t *mi, const aoa_sensors_t *si)
{
  if (mi->state >= 0) {
    const int64_t k = b->ndec[i];
    if (mi->action < 0 || mi->action > 4 || b->code_to_index[mi->action] < 0) {
      b->bad_action++;      /* a decision must be no-action, save or hover */
    } else if (k < b->cap) {
      const long pos = i * b->cap + (long)k;
      b->codes[pos] = (int16_t)((mi->state * AOA_N_ACTIONS + b->code_to_index[mi->action]) * AOA_N_EXPLORE_FLAGS
                                + mi->explore);
      b->decision_z[pos] = AOA_OUT(si->z);
      if (b->decision_tick) {
        b->decision_tick[pos] = (int32_t)mi->ep_tick - 1;
      }
      b->ndec[i] = k + 1;
    } else {
      b->overflow++;
    }
  }
  if (b->tick_z && b->live[i] && mi->phase != b->phase_end && mi->ep_tick > 0) {
    /* ep_tick 0: a policy pending whose episode has not started (no trusted height yet) */
    b->tick_z[i * b->cap + (long)mi->ep_tick - 1] = AOA_OUT(si->z);
    if (b->tick_fext) {
      b->tick_fext[i * b->cap + (long)mi->ep_tick - 1] = AOA_OUT(mi->state_sig);
    }
  }
  if (b->live[i] && mi->phase == b->phase_end) {
    b->live[i] = 0;
    b->ready[i] = 1;
    b->crashed[i] = mi->action == b->action_aborted;
    b->ep_ticks[i] = mi->ep_tick;
    b->z_end[i] = AOA_OUT(si->z);
    if (b->fext_end) {
      b->fext_end[i] = AOA_OUT(mi->state_sig);
    }
    b->agent_ticks += mi->ep_tick;
  }
}

/* the fault active on vehicle i, applied to what the glue filled */
static void inject(aoa_faults_t *f, long i, aoa_sensors_t *s)
{
  double *v = &f->value[2 * i];
  int k;
  switch (f->kind[i]) {
  case AOA_FAULT_NAN_ACCEL:
    s->acc_x = s->acc_y = s->acc_z = AOA_IN(NAN);
    break;
  case AOA_FAULT_FROZEN: /* the height and speed of the fault's first tick, marked valid */
    if (isnan(v[0])) {
      v[0] = AOA_OUT(s->z);
      v[1] = AOA_OUT(s->vz);
    }
    s->z = AOA_IN(v[0]);
    s->vz = AOA_IN(v[1]);
    break;
  case AOA_FAULT_JUMP:
    s->z = AOA_IN(AOA_OUT(s->z) + v[0]);
    break;
  case AOA_FAULT_HUGE_JUMP:
    s->z = AOA_IN(v[0]);
    break;
  case AOA_FAULT_RPM_ZERO:
    for (k = 0; k < 4; k++) {
      s->rpm[k] = AOA_IN(0.0f);
    }
    break;
  case AOA_FAULT_NO_FIX:
    s->z_valid = 0;
    break;
  case AOA_FAULT_DRIFT: /* a slow height drift: the offset grows by value[0] every tick */
    v[1] = v[1] + v[0];
    s->z = AOA_IN(AOA_OUT(s->z) + v[1]);
    break;
  case AOA_FAULT_BIAS:
    s->z = AOA_IN(AOA_OUT(s->z) + v[0]);
    break;
  case AOA_FAULT_ONE_ROTOR_DOUBLE:
    k = (int)v[0] & 3;
    s->rpm[k] = aoa_rpm_from_float(aoa_rpm_to_float(s->rpm[k]) * 2.0f);
    break;
  default:
    break;
  }
}

/* after the tick: the true height seen under the active fault, then the fault counted down */
static void account(aoa_faults_t *f, double z, long i)
{
  double *lo = &f->z_min[i * AOA_N_FAULTS + f->kind[i]];
  if (z < *lo) {
    *lo = z;
  }
  if (z <= 0.0) {
    f->contacts[i]++;
  }
  if (f->left[i] > 0 && --f->left[i] == 0) {
    f->kind[i] = AOA_FAULT_NONE;
  }
}

/* paper world, episodes option: vehicle i is between its episodes (the last one ended, the next
   not started). Teleported back, its core reads the start height; its plant and noise stand
   still (no tick, no draw), since the next episode's start resets both (the batch trainer's
   plant.reset and start_noise) and no state its core keeps from these ticks (RETURN, then
   WAIT_POLICY, at the start height) outlasts that start */
static inline int away(const aoa_episodes_t *b, long i)
{
  return b && !b->live[i];
}

/* vehicle i's tick after aoa_step: the decision log, the command to the world's vehicle (a constant
   `world` where it is called: one copy per world) */
static inline __attribute__((always_inline)) void tick_end(aoa_t *mi, aoa_sensors_t *si, aoa_command_t *ci,
                                                           cfull_t *fc, cplant_t *pl, aoa_engine_t *e, long i,
                                                           const cplant_in_t *thr, const int world)
{
  if (e->episodes) {
    log_tick(e->episodes, i, mi, si);
  }
#if AOA_FIXED  /* the fixed core's command as the float the plant reads (its throttle: this vehicle's element) */
  const float thr_f = AOA_OUT(ci->throttle);
  const cplant_in_t thr_one = {(const char *)&thr_f, 0, 1};
  thr = &thr_one;
#endif
  if (world == AOA_WORLD_PAPER) {
    if (away(e->episodes, i)) {
      return;                   /* between episodes: its world stands still (engine.h) */
    }
    cplant_step_one(pl, i, e->mode_of_command[ci->mode], AOA_OUT(ci->vz_sp), thr);
    if (e->hover_z && pl->mode[i] == e->mode_of_command[AOA_CMD_HOVER]) {
      pl->z_sp[i] = cplant_hover_sp(pl, (double)AOA_OUT(ci->z_sp));   /* the core's distance, in the world */
    }
  } else {
    int64_t mode = e->mode_of_command[ci->mode];
    double vz_sp = (double)AOA_OUT(ci->vz_sp), z_sp = (double)AOA_OUT(ci->z_sp);
    if (e->task) {              /* the command on the task's axis */
      aoa_task_command(e->task, fc, i, ci->mode, &mode, &vz_sp, &z_sp);
    }
    cfull_step_one(fc, pl, i, mode, vz_sp, thr, z_sp, 1);
    if (e->faults) {
      account(e->faults, e->task ? aoa_task_distance(e->task, fc, pl, i) : pl->z[i], i);
    }
  }
}

/* `ticks` ticks of vehicle i in world `world` (a constant where it is called: one copy per world) */
static inline __attribute__((always_inline)) void run_vehicle(aoa_t *mi, aoa_sensors_t *si, aoa_command_t *ci,
                                                              cfull_t *fc, cplant_t *pl, aoa_engine_t *e, long i,
                                                              const cplant_in_t *thr, long ticks, const int world)
{
  aoa_episodes_t *ep = e->episodes;
  aoa_faults_t *faults = e->faults;
  bitgen_t *g = (bitgen_t *)e->gen[i];
  double nz[CFULL_N_NOISE];
  long t;
  int k;
  for (t = 0; t < ticks; t++) {
    if (mi->hook.wait) {
      break;                    /* its tick waits for the caller's action (aoa_engine_act) */
    }
    if (ep && !ep->live[i] && mi->phase == ep->phase_wait && !mi->has_pending) {
      break;                    /* waits for the next round (see engine.h) */
    }
    if (world == AOA_WORLD_PAPER) {
      const int out = away(ep, i);
      const double noise = out ? 0.0 : noise_step(e, g, &e->nz[2 * i], e->sigma[i]);
      si->z = AOA_IN(out ? e->start : pl->z[i]);
      si->vz = AOA_IN(pl->vz[i]);
      si->acc_z = AOA_IN(pl->acc_z[i]);
      si->f_ext_inject = AOA_IN(pl->f_ext[i] + noise);
    } else {
      if (e->scale) {
        const double scale = e->scale[i];
        for (k = 0; k < CFULL_N_NOISE; k++) {
          nz[k] = random_standard_normal(g) * scale;
        }
      } else {
        for (k = 0; k < CFULL_N_NOISE; k++) {
          nz[k] = random_standard_normal(g);
        }
      }
      cfull_sense_one(fc, pl, i, nz);
      aoa_chain_glue(fc, i, si);
      if (e->task) {
        aoa_task_sense(e->task, fc, i, si);
      }
      if (faults) {
        inject(faults, i, si);
      }
    }
    aoa_step(mi, si, ci);
    if (mi->hook.wait) {
      break;                    /* stopped at a decision (the caller's actor): aoa_engine_act ends the tick */
    }
    tick_end(mi, si, ci, fc, pl, e, i, thr, world);
  }
}

/* vehicle i's strided throttle input (plant.h cplant_in_t): element i of the command array */
static cplant_in_t throttle_of(const aoa_command_t *cmd)
{
  const cplant_in_t thr = {(const char *)&cmd[0].throttle, (long)sizeof(aoa_command_t), 1};
  return thr;
}

int aoa_engine_act(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl, aoa_engine_t *e,
                   long i, int32_t action)
{
  const cplant_in_t thr = throttle_of(cmd);
  if (i < 0 || i >= e->n || !m[i].hook.wait || action < AOA_ACTION_NO_ACTION || action > AOA_ACTION_HOVER) {
    return -1;
  }
  aoa_step_act(&m[i], action, &in[i], &cmd[i]);
  if (e->world == AOA_WORLD_PAPER) {
    tick_end(&m[i], &in[i], &cmd[i], fc, pl, e, i, &thr, AOA_WORLD_PAPER);
  } else {
    tick_end(&m[i], &in[i], &cmd[i], fc, pl, e, i, &thr, AOA_WORLD_CHAIN);
  }
  return 0;
}

void aoa_engine_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                    aoa_engine_t *e, long ticks)
{
  const cplant_in_t thr = throttle_of(cmd);
  long i;
  for (i = 0; i < e->n; i++) {
    if (e->active && !e->active[i]) {
      continue;
    }
    if (e->world == AOA_WORLD_PAPER) {
      run_vehicle(&m[i], &in[i], &cmd[i], fc, pl, e, i, &thr, ticks, AOA_WORLD_PAPER);
    } else {
      run_vehicle(&m[i], &in[i], &cmd[i], fc, pl, e, i, &thr, ticks, AOA_WORLD_CHAIN);
    }
  }
}
