/*
 * aoa_obstacle_law.h -- the ceiling's and the wall's state signal at a distance, in double
 * precision: the one C of these laws, used by the simulator's paper-mode plant
 * (sim/cplant/plant.c) and by the NPS rehearsal's glue (airflow_oa_nps.c). Their constants are
 * codegen.obstacle_law.world_constants'. Copied by codegen; do not edit.
 *
 * Each line is one IEEE operation in the order of sim/task_world.py TaskWorld.force (numpy), so
 * the C and the numpy twin give the same bits (build with -ffp-contract=off). A clamp passes NaN
 * as numpy's comparison does.
 */
#ifndef AOA_OBSTACLE_LAW_H
#define AOA_OBSTACLE_LAW_H

#include <math.h>

/* the ceiling, Eq 2 per rotor for a level hover: F_ext,z/m = -g quad_gain (1 / (1 - R^2/K1 / (c + K2)^2) - 1)
   at the distance d below it, clamped at c_min; r2_k1 = R^2 / K1, neg_g_gain = -g quad_gain */
static inline double aoa_ceiling_law(double d, double r2_k1, double k2, double neg_g_gain, double c_min)
{
  double c = d < c_min ? c_min : d;
  double t = c + k2;
  t = t * t;
  t = 1.0 / (1.0 - r2_k1 / t);
  return (t - 1.0) * neg_g_gain;
}

/* the wall: amp exp(-(d - d_ref) / lam) at the distance d from it, clamped at d_min; amp is the
   component the task's signal names at d_ref (signed), neg_inv_lam = -1 / lam */
static inline double aoa_wall_law(double d, double d_ref, double neg_inv_lam, double d_min, double amp)
{
  double c = d < d_min ? d_min : d;
  return exp((c - d_ref) * neg_inv_lam) * amp;
}

#endif /* AOA_OBSTACLE_LAW_H */
