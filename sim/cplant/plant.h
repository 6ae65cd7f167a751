/*
 * plant.h -- the batched closed-loop vertical plant (sim/plant.py VerticalPlant) in C.
 *
 * N vehicles at 512 Hz, vertical axis only, level flight. Per tick and vehicle:
 * Paparazzi vertical guidance (guidance_v.c, guidance_v_ref.c, guidance_v_adapt.c as
 * replicated in sim/vertical_loop.py, variant "paparazzi" or "authors") -> throttle to
 * rotor speed -> actuator Butterworth2 (filters/low_pass_filter.h) -> Eq 5 (z row, level
 * flight) with the Eq 18 ground effect -> ground contact.
 *
 * Every operation is the IEEE double operation of the numpy code, in its order, so the
 * results are bit-identical to it (build with -ffp-contract=off: no fused multiply-add).
 * The constants are computed by Python with the numpy plant's own expressions and handed
 * over in cplant_t; the state arrays belong to Python (numpy) and are shared.
 *
 * Units and signs as sim/plant.py: z_ned, w, wd NED (down positive); z, vz up positive;
 * throttle commands in 1/9600 (MAX_PPRZ).
 */
#ifndef CPLANT_H
#define CPLANT_H

#include <stdint.h>

/* one second-order section, y = b0 x + b1 x1 + b0 x2 - a0 y1 - a1 y2 (sim/filters.py) */
typedef struct {
  double b0, b1, a0, a1;
} cplant_sos_t;

typedef struct {
  long n;
  /* switches */
  int authors;      /* the authors' replica: clipped speed set-point, filtered speed */
  int adapt;        /* adaptive hover throttle (guidance_v_adapt.c) */
  int airflow;      /* Eq 18 force applied */
  int pi;           /* P and I terms present (kp or ki nonzero) */
  int ki_pos;       /* ki > 0: reset puts the integrator at the hover command */
  /* vertical loop (sim/vertical_loop.py VerticalLoop) */
  double dt, neg_inv_tau, zd_lo, zd_hi;
  double ref_damp, ref_omega2;            /* -2 zeta omega, omega^2 (HOVER reference) */
  double neg_kd8, neg_kp2, neg_ki256, ki256;
  double x_nominal, inv_x_nominal, ff_nominal;
  /* throttle map, dynamics (ThrottleMap, VerticalDynamics) */
  double map_scale, omega_cap, hover_den;  /* hover_den = n k/m omega_max^2 */
  double k4, neg_k4, kd_z;
  double inflow;                          /* thrust factor 1 + inflow w (full chain's truth; 0 here) */
  cplant_sos_t act, spd;                  /* actuator and (authors) speed filter */
  /* Eq 18 (Eq18Batch) */
  double ge_zmin, ge_c1, ge_c2[3], ge_coef[3], ge_g_e;
  /* the task's world (sim/task_world.py TaskWorld): z, vz are the distance to the obstacle and its rate
     (away positive), the commands move along them; 0 ground (Eq 18, the paper), 1 ceiling at ceil_z
     above the ground (vertical plant, distance = ceil_z - height), 2 wall (a speed loop along the distance) */
  int world;
  double ceil_z, cl_r2_k1, cl_k2, cl_neg_g_gain, cl_cmin;
  double wl_dref, wl_neg_inv_lam, wl_dmin, wl_amp, wl_push, wl_inv_tau, wl_kp;
  /* state, n doubles each (numpy arrays) */
  double *z, *vz, *acc_z, *f_ext;
  double *z_ned, *w, *wd;
  double *omega, *act_x1, *act_x2, *act_y2;       /* omega is the actuator output = y1 */
  double *spd_y, *spd_x1, *spd_x2, *spd_y2;       /* spd_y is the speed filter output = y1 */
  double *z_ref, *zd_ref, *zdd_ref, *z_sp, *sum_err, *x, *p, *cmd;
  int64_t *mode;
  /* the trajectory memo (cplant_memo_build; memo_len 0: off) */
  long memo_len;                          /* descent rows */
  double *memo;                           /* memo_len x CPLANT_MEMO_FIELDS */
  int64_t *memo_at;                       /* n x 4: descent row or -1, chain or -1, depth, recording */
  double memo_z0, memo_vz;                /* from a reset at memo_z0, CLIMB at memo_vz (up) every tick */
  double *chain;                          /* chain_max x chain_nodes x CPLANT_CHAIN_FIELDS */
  long chain_max, chain_nodes, n_chains;  /* chains allotted, nodes each, chains begun */
  int64_t *chain_len, *chain_root;        /* chain_max: nodes recorded, the descent row it leaves */
  int64_t *chain_of_row;                  /* memo_len: the chain leaving that row, or -1 */
} cplant_t;

/* a vehicle's state as one memo row: the 23 state arrays, then mode */
enum { CPLANT_MEMO_FIELDS = 24 };

/* a chain node: z, vz, acc_z, f_ext, mode after the tick, then its command (mode, vz_sp, throttle, float) */
enum { CPLANT_CHAIN_FIELDS = 9 };

/* one input array of step: doubles or floats, `stride` bytes apart */
typedef struct {
  const char *data;
  long stride;
  int is_float;
} cplant_in_t;

/* Eq 18 F_ext,z/m [N/kg] at height z (clamped at z_min), as Eq18Batch.evaluate */
double cplant_eq18(const cplant_t *pl, double z);

/* the world's force at distance d: Eq 18 (ground), or TaskWorld.force (ceiling, wall) */
double cplant_force(const cplant_t *pl, double d);

/* the HOVER set-point the loop holds (NED height; the wall: the distance) for a core's distance z_sp */
double cplant_hover_sp(const cplant_t *pl, double z_sp);

/* vehicles idx[0..m-1] hover at rest at heights z0[0..m-1] (VerticalPlant.reset) */
void cplant_reset(cplant_t *pl, const int64_t *idx, long m, const double *z0);

/* one 1/512 s tick of every vehicle (VerticalPlant.step); mode CLIMB 0, HOVER 1, THROTTLE 2;
   vz_sp up positive [m/s]; throttle in [0, 1] */
void cplant_step(cplant_t *pl, const int64_t *mode, const cplant_in_t *vz_sp, const cplant_in_t *throttle);

/* the same tick for vehicle i alone (the vehicles never interact: same bits as cplant_step) */
void cplant_step_one(cplant_t *pl, long i, int64_t mode, double vz_sp, const cplant_in_t *throttle);

/* The trajectory memo. The plant has no noise and its vehicles never interact, so every vehicle
   reset at z0 and then commanded CLIMB at vz_sp follows one trajectory, the descent: stepped once
   by cplant_memo_build (on vehicle 0, whose state it restores) into memo's len rows. From then on
   a reset at z0 puts a vehicle on row 0 and cplant_step_one with that command moves it one row on.
   The first vehicle to leave the descent from row t (a save, a hover, the end of its episode)
   records its ticks from there, command and outcome, as the chain of row t (up to chain_nodes
   ticks, chain_max chains); a later vehicle leaving row t with the same commands follows the
   chain. A replayed tick writes only what a tick reads (z, vz, acc_z, f_ext, mode); a vehicle
   that leaves a chain midway has its state rebuilt (its row, then the chain's commands) and is
   stepped as before. The same bits as without the memo. memo_at: n x 4 int64; memo: len x
   CPLANT_MEMO_FIELDS; chain: chain_max x chain_nodes x CPLANT_CHAIN_FIELDS; chain_len,
   chain_root: chain_max; chain_of_row: len. */
void cplant_memo_build(cplant_t *pl, double *memo, long len, int64_t *memo_at, double z0, double vz_sp,
                       double *chain, long chain_max, long chain_nodes, int64_t *chain_len, int64_t *chain_root,
                       int64_t *chain_of_row);

/* every vehicle's state arrays made current (a reader of more than what a tick reads), _sync: it
   stays on the memo; _release: it leaves it (for a writer of its state) */
void cplant_memo_sync(cplant_t *pl);
void cplant_memo_release(cplant_t *pl);

/* the two halves of a tick (the full chain runs the loop on the INS, sim/cplant/fullchain.c):
   Paparazzi's vertical loop for vehicle i on measured NED height, speed and acceleration
   (zd_sp NED) -> the throttle command; then the true vehicle at that command, Eq 18 after */
double cplant_guidance(cplant_t *pl, long i, int64_t mode, double zd_sp, const cplant_in_t *throttle,
                       double z_ned, double zd_ned, double zdd_ned);
void cplant_dynamics(cplant_t *pl, long i, double cmd);

#endif /* CPLANT_H */
