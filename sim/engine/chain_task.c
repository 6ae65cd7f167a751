/*
 * chain_task.c -- see chain_task.h. Each line mirrors sim/chain_task.py's former numpy glue.
 */
#include "numpy/random/distributions.h" /* first: it includes Python.h */

#include "aoa_core.h"
#include "plant.h"
#include "fullchain.h"
#include "chain_task.h"

#define CLIMB 0
#define HOVER 1

void aoa_task_sense(const aoa_task_t *t, const cfull_t *fc, long i, aoa_sensors_t *s)
{
  const double *vn = &fc->ins_vn[2 * i];
  double *ip = &t->ins_pos[2 * i], *h;
  int64_t k;
  if (t->kind == CWORLD_CEILING) {
    s->z = aoa_real_from_float((float)(t->ceil_h - fc->ins_z[i]));
    s->vz = aoa_real_from_float(-(float)fc->ins_vz[i]);
    return;
  }
  k = fc->tick[i] - 1;                       /* the tick this sense was */
  h = &t->hist[(i * t->hist_len + k % t->hist_len) * 2];
  h[0] = fc->world->pos[2 * i];
  h[1] = fc->world->pos[2 * i + 1];
  if (k % t->period == 0) {                  /* a fix: the position of hist_len - 1 ticks ago */
    const double *old = &t->hist[(i * t->hist_len + (k + 1) % t->hist_len) * 2];
    bitgen_t *g = (bitgen_t *)t->gen[i];
    const double n0 = random_standard_normal(g), n1 = random_standard_normal(g);
    ip[0] = old[0] + n0 * t->pos_sigma;
    ip[1] = old[1] + n1 * t->pos_sigma;
  }
  t->meas[i] = t->wall_d - (ip[0] * t->nx + ip[1] * t->ny);
  s->z = aoa_real_from_float((float)t->meas[i]);
  s->vz = aoa_real_from_float((float)-(vn[0] * t->nx + vn[1] * t->ny));
}

void aoa_task_command(const aoa_task_t *t, cfull_t *fc, long i, int32_t cmd_mode, int64_t *mode, double *vz_sp,
                      double *z_sp)
{
  const double *vn = &fc->ins_vn[2 * i];
  double v, sp0, sp1;
  if (t->kind == CWORLD_CEILING) {
    if (*mode == CLIMB) {
      *vz_sp = -*vz_sp;
    } else {
      *mode = HOVER;
      *vz_sp = 0.0;
      *z_sp = t->ceil_h - *z_sp;
    }
    return;
  }
  if (cmd_mode == AOA_CMD_CLIMB) {
    v = -*vz_sp;
  } else if (cmd_mode == AOA_CMD_HOVER) {
    v = t->kp * (t->meas[i] - *z_sp);
  } else {
    v = 0.0;
  }
  v = v < -t->vmax ? -t->vmax : v;
  v = v > t->vmax ? t->vmax : v;
  sp0 = v * t->nx;
  sp1 = v * t->ny;
  fc->vn_sp[2 * i] = sp0 + (sp0 - vn[0]) * t->boost;
  fc->vn_sp[2 * i + 1] = sp1 + (sp1 - vn[1]) * t->boost;
  *mode = HOVER;
  *vz_sp = 0.0;
  *z_sp = t->z_fly;
}

double aoa_task_distance(const aoa_task_t *t, const cfull_t *fc, const cplant_t *pl, long i)
{
  (void)t;
  return cworld_distance(fc->world, i, pl->z[i]);
}
