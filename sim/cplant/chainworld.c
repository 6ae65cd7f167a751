/*
 * chainworld.c -- see chainworld.h. Each line mirrors sim/obstacles.py (ceiling_wrench, wall_wrench)
 * and sim/chain_world.py (distance, advance) operation by operation.
 */
#include <math.h>

#include "chainworld.h"
#include "trig_poly.h"

double cworld_distance(const cworld_t *w, long i, double z)
{
  const double *p = &w->pos[2 * i];
  if (w->kind == CWORLD_CEILING) {
    return w->ceil_h - z;
  }
  return w->wall_d - (p[0] * w->nx + p[1] * w->ny);
}

/* Eq 2 for a quadcopter rotor, 1 + quad_gain (T_c/T_inf - 1), at hub distance c (obstacles.ceiling_rotor_ratio) */
static inline double ceiling_ratio(const cworld_t *w, double c)
{
  double t;
  c = c < w->cl_cmin ? w->cl_cmin : c;
  t = w->cl_R / (c + w->cl_k2);
  t = 1.0 / (1.0 - w->cl_inv_k1 * (t * t));
  return 1.0 + w->cl_gain * (t - 1.0);
}

static void ceiling_wrench(const cworld_t *w, double c, const double *att, const double *om, double *out)
{
  const double sph = sin(att[0]), sth = sin(att[1]), cth = cos(att[1]);
  double dT[4], h, T, roll, pitch;
  int j;
  for (j = 0; j < 4; j++) {
    h = sth * w->hub_x[j] - sph * cth * w->hub_y[j];    /* obstacles.rotor_heights */
    T = om[j] * om[j] * w->k;
    dT[j] = T * (ceiling_ratio(w, c - h) - 1.0);
  }
  /* dT @ sign as numpy's matmul of many rows sums (two lanes: rotors 1+3, 2+4) */
  roll = (dT[0] * w->roll_sign[0] + dT[2] * w->roll_sign[2]) + (dT[1] * w->roll_sign[1] + dT[3] * w->roll_sign[3]);
  pitch = (dT[0] * w->pitch_sign[0] + dT[2] * w->pitch_sign[2]) + (dT[1] * w->pitch_sign[1] + dT[3] * w->pitch_sign[3]);
  out[0] = 0.0;
  out[1] = 0.0;
  out[2] = -(((dT[0] + dT[1]) + dT[2]) + dT[3]);
  out[3] = roll * w->arm_x / w->ixx;
  out[4] = pitch * w->arm_y / w->iyy;
}

static void wall_wrench(const cworld_t *w, double d, double bearing, double *out)
{
  const double dc = d < w->wl_dmin ? w->wl_dmin : d;
  const double s = exp(-(dc - w->wl_dref) / w->wl_lam);
  const double fa = w->wl_away * s, fd = w->wl_down * s;
  const double cb = cos(bearing), sb = sin(bearing);
  out[0] = -fa * cb;
  out[1] = -fa * sb;
  out[2] = fd;
  out[3] = fd * w->arm_x / w->ixx * sb;
  out[4] = -fd * w->arm_y / w->iyy * cb;
}

void cworld_update_one(cworld_t *w, long i, double z, const double *att, const double *om)
{
  const double d = cworld_distance(w, i, z);
  w->dist[i] = d;
  if (w->kind == CWORLD_CEILING) {
    ceiling_wrench(w, d, att, om, &w->wrench[5 * i]);
  } else {
    wall_wrench(w, d, w->wall_bearing - att[2], &w->wrench[5 * i]);
  }
}

void cworld_advance_one(cworld_t *w, long i, const double *att, const double *vel)
{
  const double sph = sin_poly(att[0]), cph = cos_poly(att[0]), sth = sin_poly(att[1]), cth = cos_poly(att[1]);
  const double sps = sin_poly(att[2]), cps = cos_poly(att[2]);
  const double u = vel[0], v = vel[1], ww = vel[2];
  /* the rows of Paparazzi's NED-to-body matrix (sim.fullchain.rmat_n2b), transposed */
  const double vn = ((cth * cps) * u + (sph * sth * cps - cph * sps) * v) + (cph * sth * cps + sph * sps) * ww;
  const double ve = ((cth * sps) * u + (sph * sth * sps + cph * cps) * v) + (cph * sth * sps - sph * cps) * ww;
  double *p = &w->pos[2 * i];
  p[0] = p[0] + vn * w->dt;
  p[1] = p[1] + ve * w->dt;
}

void cworld_update(cworld_t *w, long i0, long i1, const double *z, const double *att, const double *om)
{
  long i;
  for (i = i0; i < i1; i++) {
    cworld_update_one(w, i, z[i], &att[3 * i], &om[4 * i]);
  }
}

void cworld_advance(cworld_t *w, long i0, long i1, const double *att, const double *vel)
{
  long i;
  for (i = i0; i < i1; i++) {
    cworld_advance_one(w, i, &att[3 * i], &vel[3 * i]);
  }
}
