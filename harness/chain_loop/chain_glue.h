/*
 * chain_glue.h -- the sensor struct filled from the full chain's readings, as airflow_oa.c does
 * (sim.fullchain.FullChain.glue: float32 of the BFP values). One owner for the two C loops that
 * fly the full chain: harness/chain_loop/chain_loop.c (ChainFlight) and harness/batch/batch_loop.c
 * (BatchTrainer(chain="full")). Include after aoa_core.h, plant.h and fullchain.h.
 */
#ifndef AOA_CHAIN_GLUE_H
#define AOA_CHAIN_GLUE_H

static inline void aoa_chain_glue(const cfull_t *fc, long i, aoa_sensors_t *s)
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

#endif /* AOA_CHAIN_GLUE_H */
