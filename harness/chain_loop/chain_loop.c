/*
 * chain_loop.c -- see chain_loop.h. Each step mirrors a line of ChainFlight.tick.
 */
#include "numpy/random/distributions.h" /* first: it includes Python.h */
#include <math.h>

#include "aoa_core.h"
#include "plant.h"
#include "fullchain.h"
#include "chain_loop.h"

/* sim.fullchain.FullChain.glue for vehicle i: float32 of the INS and BFP values, as airflow_oa.c */
static inline void glue(const cfull_t *fc, long i, aoa_sensors_t *s)
{
  const double *m = &fc->ins_rmat[9 * i];
  float vn[3];
  int k;
  s->z = (aoa_real)fc->ins_z[i];
  s->z_valid = 1;
  s->vz = (aoa_real)fc->ins_vz[i];
  /* body speed = the state's NED-to-body matrix times the NED speed (float_rmat_vmult) */
  vn[0] = (float)fc->ins_vn[2 * i];
  vn[1] = (float)fc->ins_vn[2 * i + 1];
  vn[2] = -s->vz;
  s->u = ((float)m[0] * vn[0] + (float)m[1] * vn[1]) + (float)m[2] * vn[2];
  s->v = ((float)m[3] * vn[0] + (float)m[4] * vn[1]) + (float)m[5] * vn[2];
  s->w = ((float)m[6] * vn[0] + (float)m[7] * vn[1]) + (float)m[8] * vn[2];
  s->phi = (aoa_real)fc->ins_att[3 * i];
  s->theta = (aoa_real)fc->ins_att[3 * i + 1];
  s->psi = (aoa_real)fc->ins_att[3 * i + 2];
  s->p = (float)fc->rate_bfp[3 * i] / 4096.0f;
  s->q = (float)fc->rate_bfp[3 * i + 1] / 4096.0f;
  s->r = (float)fc->rate_bfp[3 * i + 2] / 4096.0f;
  s->acc_x = (float)fc->acc_bfp[3 * i] / 1024.0f;
  s->acc_y = (float)fc->acc_bfp[3 * i + 1] / 1024.0f;
  s->acc_z = (float)fc->acc_bfp[3 * i + 2] / 1024.0f;
  for (k = 0; k < 4; k++) {
    s->rpm[k] = (aoa_real)fc->rpm_obs[4 * i + k];
  }
  s->f_ext_inject = 0.0f;
}

/* the fault active on vehicle i, applied to what the glue filled */
static void inject(aoa_chain_faults_t *f, long i, aoa_sensors_t *s)
{
  double *v = &f->value[2 * i];
  int k;
  switch (f->kind[i]) {
  case AOA_FAULT_NAN_ACCEL:
    s->acc_x = s->acc_y = s->acc_z = NAN;
    break;
  case AOA_FAULT_FROZEN: /* the height and speed of the fault's first tick, marked valid */
    if (isnan(v[0])) {
      v[0] = s->z;
      v[1] = s->vz;
    }
    s->z = (aoa_real)v[0];
    s->vz = (aoa_real)v[1];
    break;
  case AOA_FAULT_JUMP:
    s->z = (aoa_real)(s->z + v[0]);
    break;
  case AOA_FAULT_HUGE_JUMP:
    s->z = (aoa_real)v[0];
    break;
  case AOA_FAULT_RPM_ZERO:
    for (k = 0; k < 4; k++) {
      s->rpm[k] = 0.0f;
    }
    break;
  case AOA_FAULT_NO_FIX:
    s->z_valid = 0;
    break;
  default:
    break;
  }
}

/* after the tick: the true height seen under the active fault, then the fault counted down */
static void account(aoa_chain_faults_t *f, const cplant_t *pl, long i)
{
  const double z = pl->z[i];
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

void aoa_chain_run(aoa_t *m, aoa_sensors_t *in, aoa_command_t *cmd, cfull_t *fc, cplant_t *pl,
                   const aoa_chain_t *b, long ticks)
{
  const cplant_in_t thr = {(const char *)&cmd[0].throttle, (long)sizeof(aoa_command_t), 1};
  double nz[CFULL_N_NOISE];
  long i, t;
  int k;
  for (i = 0; i < b->n; i++) {
    bitgen_t *g = (bitgen_t *)b->gen[i];
    for (t = 0; t < ticks; t++) {
      for (k = 0; k < CFULL_N_NOISE; k++) {
        nz[k] = random_standard_normal(g);
      }
      cfull_sense_one(fc, pl, i, nz);
      glue(fc, i, &in[i]);
      if (b->faults) {
        inject(b->faults, i, &in[i]);
      }
      aoa_step(&m[i], &in[i], &cmd[i]);
      cfull_step_one(fc, pl, i, b->mode_of_command[cmd[i].mode], (double)cmd[i].vz_sp, &thr,
                     (double)cmd[i].z_sp, 1);
      if (b->faults) {
        account(b->faults, pl, i);
      }
    }
  }
}
