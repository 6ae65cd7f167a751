/*
 * airflow_oa_nps.h -- the state signal of a rehearsal in Paparazzi's simulator (NPS): F_ext,z/m
 * from the vehicle's fitted Eq 18 at the simulated height (a ceiling or wall task: its own law at
 * the distance, aoa_obstacle_law.h) plus the profile's filtered noise
 * (section V.A.1; the simulator's paper mode, sim/groundeffect.py and sim/noise.py), computed
 * inside the module as the authors' module did under USE_NPS. No Paparazzi include; double
 * precision and libm (an NPS build runs on the PC). Copied by codegen; do not edit.
 *
 * Defaults (the profile's [ground_effect] and [filters]): AIRFLOW_OA_NPS_* in aoa_config.h.
 */
#ifndef AIRFLOW_OA_NPS_H
#define AIRFLOW_OA_NPS_H

#include <stdint.h>

typedef struct {
  uint32_t rng;      /* xorshift32 (aoa_rng.h) of the unit normals */
  double x[2], y[2]; /* Butterworth2 history (filters/low_pass_filter.h, direct form I) */
} airflow_oa_nps_t;

/* a new noise stream from seed (0 is replaced, as the actor's); the filter starts at rest */
void airflow_oa_nps_init(airflow_oa_nps_t *s, uint32_t seed);
/* Eq 18: F_ext,z/m [N/kg] at height z [m] above the obstacle (clamped at AIRFLOW_OA_NPS_GE_Z_MIN) */
double airflow_oa_nps_eq18(double z);
/* the task's law at distance d [m]: Eq 18 (ground), the ceiling's or the wall's (AIRFLOW_OA_NPS_LAW) */
double airflow_oa_nps_law(double d);
/* one standard normal (Box-Muller on two draws of the stream) */
double airflow_oa_nps_normal(uint32_t *rng);
/* one tick: the task's law at z (Eq 18 for the ground) + NOISE_MEAN + NOISE_SIGMA * (Butterworth2-filtered unit normal) */
float airflow_oa_nps_signal(airflow_oa_nps_t *s, float z);

#endif /* AIRFLOW_OA_NPS_H */
