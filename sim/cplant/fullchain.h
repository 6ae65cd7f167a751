/*
 * fullchain.h -- the full chain's sensors and its loop on the INS (sim/fullchain.py FullChain) in C.
 *
 * A cplant_t (plant.h) configured with the *true* vehicle's profile flies each vehicle; this adds
 * per tick, as sim/fullchain.py does operation by operation (bit-identical, -ffp-contract=off):
 *   cfull_sense: IMU (specific force + bias + white noise + rotor-vibration triangle wave,
 *     quantised to counts then to Paparazzi's BFP), gyros likewise, the ESC's integer rpm, the
 *     motion-capture fix through its latency and the INS pass-through;
 *   cfull_step: Paparazzi's vertical loop on the INS height, speed and accelerometer
 *     (cplant_guidance), the true vehicle (cplant_dynamics), the HOVER height set-point.
 * The state arrays belong to Python (numpy) and are shared; reset is done there (numpy).
 */
#ifndef CFULL_H
#define CFULL_H

#include <stdint.h>

#define CFULL_N_NOISE 8   /* normals per vehicle and tick: acc x y z, gyro p q r, mocap z vz */

typedef struct {
  long n;
  /* sensor model (sim.fullchain.ChainSensors), constants computed in Python */
  double dt_cycles;                       /* dt / (2 pi): rotor phase advance per rad/s */
  double vib_amp;
  double acc_sigma, acc_lsb, acc_lsb_bfp, acc_bias[3];
  double gyro_sigma, gyro_lsb, gyro_lsb_bfp, gyro_bias[3];
  double pos_sigma, speed_sigma, rads2rpm;
  int64_t rpm_period, mocap_period, hist_len;
  /* state (numpy arrays) */
  int64_t *tick;
  double *acc_bfp, *rate_bfp;             /* n x 3, integer-valued */
  double *rpm_obs, *ins_z, *ins_vz, *vib_phase, *spec_z;
  double *z_hist, *vz_hist;               /* n x hist_len */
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
