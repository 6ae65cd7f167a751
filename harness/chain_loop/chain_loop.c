/*
 * chain_loop.c -- see chain_loop.h. Each step mirrors a line of ChainFlight.tick.
 */
#include "numpy/random/distributions.h"

#include "aoa_core.h"
#include "plant.h"
#include "fullchain.h"
#include "chain_loop.h"

/* sim.fullchain.FullChain.glue for vehicle i: float32 of the BFP values, as airflow_oa.c */
static inline void glue(const cfull_t *fc, long i, aoa_sensors_t *s)
{
  int k;
  s->z = (aoa_real)fc->ins_z[i];
  s->z_valid = 1;
  s->vz = (aoa_real)fc->ins_vz[i];
  s->u = 0.0f;
  s->v = 0.0f;
  s->w = (aoa_real)(-fc->ins_vz[i]);
  s->phi = s->theta = s->psi = 0.0f;
  s->p = (float)fc->rate_bfp[3 * i] / 4096.0f;
  s->q = (float)fc->rate_bfp[3 * i + 1] / 4096.0f;
  s->r = (float)fc->rate_bfp[3 * i + 2] / 4096.0f;
  s->acc_x = (float)fc->acc_bfp[3 * i] / 1024.0f;
  s->acc_y = (float)fc->acc_bfp[3 * i + 1] / 1024.0f;
  s->acc_z = (float)fc->acc_bfp[3 * i + 2] / 1024.0f;
  for (k = 0; k < 4; k++) {
    s->rpm[k] = (aoa_real)fc->rpm_obs[i];
  }
  s->f_ext_inject = 0.0f;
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
      aoa_step(&m[i], &in[i], &cmd[i]);
      cfull_step_one(fc, pl, i, b->mode_of_command[cmd[i].mode], (double)cmd[i].vz_sp, &thr,
                     (double)cmd[i].z_sp, 1);
    }
  }
}
