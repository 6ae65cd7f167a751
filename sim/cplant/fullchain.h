/*
 * fullchain.h -- the full chain's sensors and its loop on the INS (sim/fullchain.py FullChain) in C.
 *
 * A cplant_t (plant.h) configured with the *true* vehicle's profile keeps each vehicle's vertical
 * loop and height; this adds per tick, as sim/fullchain.py and sim/chain_vehicle.py do operation
 * by operation (bit-identical, -ffp-contract=off):
 *   cfull_sense: IMU (body specific force + bias + white noise + rotor-vibration triangle wave,
 *     quantised to counts then to Paparazzi's BFP), gyros (p q r + bias + noise) likewise, the
 *     ESCs' four integer rpm, the motion-capture fix (height, NED speed, attitude) through its
 *     latency and the INS pass-through, the hover wobble's disturbance torque;
 *   cfull_step: Paparazzi's vertical loop on the INS height, speed and NED acceleration
 *     (cplant_guidance), the horizontal speed hold, attitude loop and mixer, four actuators,
 *     Eq 5 and Eq 6 of the true vehicle, ground contact, Eq 18, the HOVER height set-point.
 * The state arrays belong to Python (numpy) and are shared; reset is done there (numpy).
 */
#ifndef CFULL_H
#define CFULL_H

#include <stdint.h>

#include "chainworld.h"

/* normals per vehicle and tick: acc x y z, gyro p q r, mocap z vz (up) vx vy (NED), disturbance
   torque roll pitch yaw */
#define CFULL_N_NOISE 13

typedef struct {
  long n;
  /* sensor model (sim.fullchain.ChainSensors), constants computed in Python */
  double dt_cycles;                       /* dt / (2 pi): rotor phase advance per rad/s */
  double vib_amp;
  double acc_sigma, acc_lsb, acc_lsb_bfp, acc_bias[3];
  int64_t acc_shaped;                     /* accelerometer noise through a Butterworth2 section */
  double nf_b0, nf_b1, nf_a0, nf_a1;
  double gyro_sigma, gyro_lsb, gyro_lsb_bfp, gyro_bias[3];
  double pos_sigma, speed_sigma, rads2rpm;
  int64_t rpm_period, mocap_period, hist_len;
  /* the true vehicle's attitude and rotors (sim.chain_vehicle.ChainVehicle), constants */
  double dt, dist_a, dist_b[3];           /* disturbance d = a d + b n */
  double kp[3], kd[3], mix[3], neg_k_g;   /* attitude PD, mixer effectiveness, speed hold -K/g */
  double k, l, arm_x_ixx, arm_y_iyy, c_p, c_q, kd_x, kd_y, neg_mu;
  /* state (numpy arrays) */
  int64_t *tick;
  double *acc_bfp, *rate_bfp;             /* n x 3, integer-valued */
  double *rpm_obs;                        /* n x 4, integer-valued */
  double *ins_z, *ins_vz, *vib_phase;
  double *acc_nf;                         /* n x 12: the shaping section's x1 x2 y1 y2 per axis */
  double *ins_vn, *ins_att, *ins_rmat;    /* n x 2 (NED x y), n x 3, n x 9 (float32 values) */
  double *z_hist, *vz_hist;               /* n x hist_len */
  double *body_hist;                      /* n x hist_len x 6: u v w phi theta psi */
  double *att, *att_sp, *rates, *vel, *dist, *spec;   /* n x 3 */
  double *omega4, *act_x1, *act_x2, *act_y2;          /* n x 4: rotor speeds = actuator y1 */
  /* n x 9, C's own: phi, sin, cos and theta, sin, cos of the attitude the last step left, psi, sin,
     cos of the last fix (sin_poly and cos_poly are not recomputed for the same angle's bits) */
  double *trig;
  /* n x 5 or NULL (the ground world): the obstacle wrench of this step, F_ext x y z / m and tau x y
     per inertia, body frame (sim.chain_world, from the true state before the step) */
  double *wrench;
  /* the ceiling or wall world (chainworld.h; its wrench array is `wrench`), or NULL: cfull_step_one
     evaluates the wrench before the vehicle's step and advances the position after it; NULL with a
     wrench: the caller fills it */
  cworld_t *world;
  /* n x 2 or NULL (none: hold the hover): the horizontal loop's NED speed set-point (north, east) of
     this step, a wall task's glue (sim.chain_task) */
  double *vn_sp;
} cfull_t;

/* this tick's readings of vehicle i from its true state in pl; nz: its CFULL_N_NOISE normals */
void cfull_sense_one(cfull_t *fc, const cplant_t *pl, long i, const double *nz);
/* the loop on vehicle i's INS and its true vehicle for one tick; vz_sp up positive;
   z_sp: HOVER set-point (up) applied for the next tick when set_z */
void cfull_step_one(cfull_t *fc, cplant_t *pl, long i, int64_t mode, double vz_sp, const cplant_in_t *throttle,
                    double z_sp, int set_z);
/* every vehicle: nz is n x CFULL_N_NOISE; z_sp may be NULL (hold the entry height) */
void cfull_sense(cfull_t *fc, const cplant_t *pl, const double *nz);
void cfull_step(cfull_t *fc, cplant_t *pl, const int64_t *mode, const cplant_in_t *vz_sp,
                const cplant_in_t *throttle, const cplant_in_t *z_sp);

#endif /* CFULL_H */
