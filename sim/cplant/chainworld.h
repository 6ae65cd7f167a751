/*
 * chainworld.h -- the full chain's ceiling and wall worlds (sim/chain_world.py ChainWorld): the
 * obstacle's wrench on the true vehicle from its true state, and its horizontal position. The one
 * copy of the full chain's obstacle laws: numpy's FullChain, the C chain, the engine's C loop and its
 * Python reference all call these functions (sim.obstacles is the independent statement of the
 * laws the tests compare with).
 *
 *   ceiling (Eq 2 per rotor, Sanchez-Cuevas et al. 2017): rotor j's hub at c_j = c - h_j below the
 *     ceiling (c = ceil_h - z, h_j its height above the centre at roll phi, pitch theta), thrust
 *     T_j = k omega_j^2 gains dT_j = T_j quad_gain (1 / (1 - (1/K1) (R/(max(c_j, c_min) + K2))^2) - 1);
 *     F_ext,z/m = -sum dT_j, the torques per inertia Eq 15-16's lever arms times the differences.
 *   wall (McKinnon, the paper's II.A.3): distance d = wall_d - pos . n, w = exp(-(max(d, d_min) - d_ref)
 *     / lam); force_away w away from the wall, force_down w down, the torque of the downward force on
 *     the wall-side rotor pair, the wall at body bearing wall_bearing - psi.
 * Wrench row: F_ext x y z / m [N/kg], tau x y per inertia [rad/s^2], body frame. Each operation is
 * sim.obstacles' in its order (-ffp-contract=off), libm's sin, cos and exp for numpy's.
 */
#ifndef CWORLD_H
#define CWORLD_H

#include <stdint.h>

enum { CWORLD_CEILING = 1, CWORLD_WALL = 2 };

typedef struct {
  long n;
  int64_t kind;                      /* CWORLD_CEILING or CWORLD_WALL */
  double dt;                         /* s, the tick */
  double k;                          /* k/m of the true vehicle: T_j = k omega_j^2 [N/kg] */
  double arm_x, arm_y, ixx, iyy;     /* roll and pitch levers [m], inertias per mass [m^2] */
  double hub_x[4], hub_y[4];         /* rotor hubs, body x and y [m] (sim.obstacles ROT_X arm_y, ROT_Y arm_x) */
  double roll_sign[4], pitch_sign[4];/* Eq 15-16's patterns */
  /* ceiling */
  double ceil_h, cl_R, cl_inv_k1, cl_k2, cl_gain, cl_cmin;
  /* wall */
  double wall_d, wall_bearing, nx, ny, wl_dref, wl_lam, wl_dmin, wl_away, wl_down;
  /* state (numpy arrays): n x 5 wrench, n x 2 NED position from the take-off point, n distance */
  double *wrench, *pos, *dist;
} cworld_t;

/* the centre-to-obstacle distance [m] of vehicle i at true height z (the ceiling) or at its position */
double cworld_distance(const cworld_t *w, long i, double z);
/* vehicle i's wrench (and dist) from its true height z, attitude att[3] and rotor speeds om[4] */
void cworld_update_one(cworld_t *w, long i, double z, const double *att, const double *om);
/* vehicle i's position after its step: the NED speed R^T (u, v, w) at the new attitude att, body speed vel */
void cworld_advance_one(cworld_t *w, long i, const double *att, const double *vel);
/* vehicles i0 .. i1-1 over n-row arrays z (n), att (n x 3), om (n x 4) / vel (n x 3) */
void cworld_update(cworld_t *w, long i0, long i1, const double *z, const double *att, const double *om);
void cworld_advance(cworld_t *w, long i0, long i1, const double *att, const double *vel);

#endif /* CWORLD_H */
