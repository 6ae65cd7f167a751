/*
 * airflow_oa_nps.c -- the NPS state signal (airflow_oa_nps.h). Copied by codegen; do not edit.
 *
 * Eq 18 (Sanchez-Cuevas et al., the fit of the profile's [ground_effect]; the same form as
 * codegen/fits/ground_effect.py eq18_denominator):
 *   ratio(z) = 1 / (1 - (R/4z)^2 - R^2 z/(d^2+4z^2)^1.5 - (R^2/2) z/(2d^2+4z^2)^1.5
 *                   - 2 R^2 z/(b^2+4z^2)^1.5 Kb)
 *   F_ext,z/m = -g (ratio - 1) + e
 * A ceiling or wall task (AIRFLOW_OA_NPS_LAW 1 or 2) reads its own law instead, at the distance
 * the module reads (below the ceiling; to the wall along the heading): aoa_obstacle_law.h, the C
 * of the simulator's paper-mode plant, with the constants of codegen.obstacle_law
 * (AIRFLOW_OA_NPS_CL_* / _WL_*).
 * Noise (sim/noise.py): NOISE_MEAN + NOISE_SIGMA * y, y a unit normal through Paparazzi's
 * Butterworth2 at filters.noise_cutoff (coefficients AIRFLOW_OA_NPS_LP2_*, codegen.butterworth).
 */
#include "airflow_oa_nps.h"
#include "aoa_config.h"
#include "aoa_obstacle_law.h"
#include "aoa_rng.h"

#include <math.h>

#ifndef AIRFLOW_OA_NPS_LAW
#define AIRFLOW_OA_NPS_LAW 0  /* the ground's Eq 18 */
#endif

#define AIRFLOW_OA_NPS_G 9.81

void airflow_oa_nps_init(airflow_oa_nps_t *s, uint32_t seed)
{
  s->rng = aoa_rng_seed(seed);
  s->x[0] = s->x[1] = s->y[0] = s->y[1] = 0.0;
}

double airflow_oa_nps_eq18(double z)
{
  const double R = AIRFLOW_OA_NPS_GE_R, d = AIRFLOW_OA_NPS_GE_D, b = AIRFLOW_OA_NPS_GE_B;
  const double R2 = R * R;
  double z4, den, r4;
  if (!(z >= AIRFLOW_OA_NPS_GE_Z_MIN)) {
    z = AIRFLOW_OA_NPS_GE_Z_MIN;  /* below the model's pole (and NaN): the clamp height */
  }
  z4 = 4.0 * z * z;
  r4 = R / (4.0 * z);
  den = 1.0 - r4 * r4
        - R2 * z / sqrt(pow(d * d + z4, 3.0))
        - 0.5 * R2 * z / sqrt(pow(2.0 * d * d + z4, 3.0))
        - 2.0 * R2 * z / sqrt(pow(b * b + z4, 3.0)) * AIRFLOW_OA_NPS_GE_KB;
  return -AIRFLOW_OA_NPS_G * (1.0 / den - 1.0) + AIRFLOW_OA_NPS_GE_E;
}

double airflow_oa_nps_law(double d)
{
#if AIRFLOW_OA_NPS_LAW == 1
  return aoa_ceiling_law(d, AIRFLOW_OA_NPS_CL_R2_K1, AIRFLOW_OA_NPS_CL_K2, AIRFLOW_OA_NPS_CL_NEG_G_GAIN,
                         AIRFLOW_OA_NPS_CL_C_MIN);
#elif AIRFLOW_OA_NPS_LAW == 2
  return aoa_wall_law(d, AIRFLOW_OA_NPS_WL_D_REF, AIRFLOW_OA_NPS_WL_NEG_INV_LAM, AIRFLOW_OA_NPS_WL_D_MIN,
                      AIRFLOW_OA_NPS_WL_AMP);
#else
  return airflow_oa_nps_eq18(d);
#endif
}

double airflow_oa_nps_normal(uint32_t *rng)
{
  /* u1 in (0, 1], u2 in [0, 1), 24 bits each */
  double u1 = ((double)(aoa_rng_next(rng) >> 8) + 1.0) * (1.0 / 16777216.0);
  double u2 = (double)(aoa_rng_next(rng) >> 8) * (1.0 / 16777216.0);
  return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

float airflow_oa_nps_signal(airflow_oa_nps_t *s, float z)
{
  double x = airflow_oa_nps_normal(&s->rng);
  double y = AIRFLOW_OA_NPS_LP2_B0 * x + AIRFLOW_OA_NPS_LP2_B1 * s->x[0] + AIRFLOW_OA_NPS_LP2_B0 * s->x[1]
             - AIRFLOW_OA_NPS_LP2_A0 * s->y[0] - AIRFLOW_OA_NPS_LP2_A1 * s->y[1];
  s->x[1] = s->x[0];
  s->x[0] = x;
  s->y[1] = s->y[0];
  s->y[0] = y;
  return (float)(airflow_oa_nps_law((double)z) + AIRFLOW_OA_NPS_NOISE_MEAN + AIRFLOW_OA_NPS_NOISE_SIGMA * y);
}
