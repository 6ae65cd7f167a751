/*
 * fullchain.c -- see fullchain.h. Each line mirrors sim/fullchain.py (same IEEE double
 * operations in the same order; rint is round-half-even as numpy's).
 */
#include <math.h>

#include "plant.h"
#include "fullchain.h"

#define G 9.81
#define HOVER 1
#define ZDD_FRAC 1024.0f

static inline double clip(double x, double lo, double hi)
{
  x = x < lo ? lo : x;
  return x > hi ? hi : x;
}

/* raw counts of a sensor (int16) of reading a, then Paparazzi's BFP value */
static inline double to_bfp(double a, double lsb, double lsb_bfp)
{
  double counts = clip(rint(a / lsb), -32768.0, 32767.0);
  return rint(counts * lsb_bfp);
}

void cfull_sense_one(cfull_t *fc, const cplant_t *pl, long i, const double *nz)
{
  const double om = pl->omega[i];
  const int64_t tick = fc->tick[i];
  const long L = (long)fc->hist_len;
  double ph, vib, a;
  int j;

  /* rotor vibration: triangle wave at the rotor frequency */
  ph = fc->vib_phase[i] + om * fc->dt_cycles;
  ph = ph - floor(ph);
  fc->vib_phase[i] = ph;
  vib = (fabs(ph - 0.5) * 4.0 - 1.0) * fc->vib_amp;
  for (j = 0; j < 3; j++) {
    if (j == 2) {
      a = fc->spec_z[i] + fc->acc_bias[2] + nz[2] * fc->acc_sigma;
      a = a + vib;
    } else {
      a = fc->acc_bias[j] + nz[j] * fc->acc_sigma;
    }
    fc->acc_bfp[3 * i + j] = to_bfp(a, fc->acc_lsb, fc->acc_lsb_bfp);
  }
  for (j = 0; j < 3; j++) {
    a = fc->gyro_bias[j] + nz[3 + j] * fc->gyro_sigma;
    fc->rate_bfp[3 * i + j] = to_bfp(a, fc->gyro_lsb, fc->gyro_lsb_bfp);
  }
  /* ESC report: integer rpm of the true rotor speed */
  if (tick % fc->rpm_period == 0) {
    fc->rpm_obs[i] = clip(rint(om * fc->rads2rpm), 0.0, 32767.0);
  }
  /* motion capture: the fix carries the state of hist_len - 1 ticks ago; INS pass-through */
  fc->z_hist[i * L + (long)(tick % L)] = pl->z[i];
  fc->vz_hist[i * L + (long)(tick % L)] = pl->vz[i];
  if (tick % fc->mocap_period == 0) {
    const long old = i * L + (long)((tick + 1) % L);
    fc->ins_z[i] = fc->z_hist[old] + nz[6] * fc->pos_sigma;
    fc->ins_vz[i] = fc->vz_hist[old] + nz[7] * fc->speed_sigma;
  }
  fc->tick[i] = tick + 1;
}

void cfull_step_one(cfull_t *fc, cplant_t *pl, long i, int64_t mode, double vz_sp, const cplant_in_t *throttle,
                    double z_sp, int set_z)
{
  /* INS acceleration, NED, level flight: ACCEL_FLOAT_OF_BFP(acc z) + g */
  const double zdd = (double)((float)fc->acc_bfp[3 * i + 2] / ZDD_FRAC) + G;
  const double cmd = cplant_guidance(pl, i, mode, -vz_sp, throttle, -fc->ins_z[i], -fc->ins_vz[i], zdd);
  cplant_dynamics(pl, i, cmd);
  fc->spec_z[i] = pl->acc_z[i];
  if (set_z && pl->mode[i] == HOVER) {
    pl->z_sp[i] = -z_sp;
  }
}

static inline double in_at(const cplant_in_t *a, long i)
{
  const char *p = a->data + i * a->stride;
  return a->is_float ? (double)*(const float *)p : *(const double *)p;
}

void cfull_sense(cfull_t *fc, const cplant_t *pl, const double *nz)
{
  long i;
  for (i = 0; i < fc->n; i++) {
    cfull_sense_one(fc, pl, i, nz + CFULL_N_NOISE * i);
  }
}

void cfull_step(cfull_t *fc, cplant_t *pl, const int64_t *mode, const cplant_in_t *vz_sp,
                const cplant_in_t *throttle, const cplant_in_t *z_sp)
{
  long i;
  for (i = 0; i < fc->n; i++) {
    cfull_step_one(fc, pl, i, mode[i], in_at(vz_sp, i), throttle, z_sp ? in_at(z_sp, i) : 0.0, z_sp != 0);
  }
}
